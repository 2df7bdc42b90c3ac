#include "calibformer/synth/dataset_writer.h"

#include <chrono>
#include <cstdio>
#include <future>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/core/str.h"
#include "calibformer/io/camera_calib.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/json_rows.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/kitti_sequence.h"
#include "calibformer/io/rig.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/synth/kitti_rig.h"
#include "calibformer/synth/randomise.h"
#include "calibformer/synth/synth_sequence.h"

namespace calibformer::synth {
namespace fs = std::filesystem;
using io::json_rows;

namespace {

constexpr int kFormatVersion = 1;

double deg(double rad) { return rad * 180.0 / M_PI; }

nlohmann::ordered_json lidar_json(const LidarConfig& l) {
  return {{"model", "spinning LiDAR (synth::lidar_preset)"},
          {"beams", l.beams},
          {"point_order", to_string(l.point_order)},
          {"max_elevation_deg", deg(l.max_elevation_rad)},
          {"block_split_deg", deg(l.block_split_rad)},
          {"min_elevation_deg", deg(l.min_elevation_rad)},
          {"columns", l.columns},
          {"min_range_m", l.min_range_m},
          {"max_range_m", l.max_range_m},
          {"range_noise_m", l.range_noise_m},
          {"dropout", l.dropout},
          {"detection_energy", l.detection_energy},
          {"beam_divergence_rad", l.beam_divergence_rad}};
}

nlohmann::ordered_json range_json(const std::array<double, 2>& r) { return {r[0], r[1]}; }

/// The ranges of a randomised dataset, in the manifest.
nlohmann::ordered_json randomise_json(const RandomiseConfig& r) {
  nlohmann::ordered_json sizes = nlohmann::ordered_json::array();
  for (const auto& s : r.sizes) sizes.push_back({s[0], s[1]});
  std::vector<std::string> lenses;
  for (const auto lens : r.lenses) lenses.push_back(camera::to_string(lens));
  return {{"sizes", sizes},
          {"hfov_deg", {deg(r.min_hfov_rad), deg(r.max_hfov_rad)}},
          {"principal_point_spread", r.principal_point_spread},
          {"lenses", lenses},
          {"headings_deg", {0.0, 90.0, 180.0, -90.0}},
          {"view_jitter_deg", deg(r.view_jitter_rad)},
          {"max_pitch_deg", deg(r.max_pitch_rad)},
          {"max_roll_deg", deg(r.max_roll_rad)},
          {"max_offset_m", r.max_offset_m},
          {"offset_z_m", {r.min_offset_z_m, r.max_offset_z_m}},
          {"lidars", r.lidars},
          {"exposure_gain", range_json(r.exposure_gain)},
          {"sun_gain", range_json(r.sun_gain)},
          {"sky_gain", range_json(r.sky_gain)},
          {"albedo_gain", range_json(r.albedo_gain)},
          {"reflectance_gain", range_json(r.reflectance_gain)},
          {"read_noise_dn", range_json(r.read_noise_dn)},
          {"shot_noise", range_json(r.shot_noise)},
          {"blur", range_json(r.blur)},
          {"vignetting", range_json(r.vignetting)}};
}

/// One sequence's randomised rig, in the manifest.
nlohmann::ordered_json rig_draw_json(const RigDraw& d) {
  const camera::Camera cam = synth_camera(d.camera);
  const Eigen::Vector3d centre =
      -(d.T_cam_lidar.linear().transpose() * d.T_cam_lidar.translation());
  return {
      {"width", d.camera.width},
      {"height", d.camera.height},
      {"lens", camera::to_string(cam.model())},
      {"K", json_rows(cam.K())},
      {"hfov_deg", deg(d.hfov_rad)},
      {"lidar", d.lidar_name},
      {"heading_deg", deg(d.heading_rad)},
      {"camera_centre_in_lidar_m", {centre.x(), centre.y(), centre.z()}},
      {"read_noise_dn", d.camera.read_noise_dn},
      {"shot_noise", d.camera.shot_noise},
      {"blur", d.camera.blur},
      {"vignetting", d.camera.vignetting},
      {"exposure_gain", d.exposure_gain},
      {"sun_gain", d.sun_gain},
      {"sky_gain", d.sky_gain},
      {"albedo_gain", {d.style.albedo_gain.x(), d.style.albedo_gain.y(), d.style.albedo_gain.z()}},
      {"reflectance_gain", d.style.reflectance_gain}};
}

/// Each sequence's true mount, and its rig when randomised.
nlohmann::ordered_json sequences_json(const SynthConfig& config) {
  nlohmann::ordered_json seqs = nlohmann::ordered_json::array();
  for (int64_t s = 0; s < config.num_sequences; ++s) {
    if (config.randomise.enabled) {
      const RigDraw d = draw_rig(config, s);
      seqs.push_back({{"sequence", sequence_name(s)},
                      {"T_cam_lidar", json_rows(d.T_cam_lidar.matrix())},
                      {"rig", rig_draw_json(d)}});
      continue;
    }
    seqs.push_back({{"sequence", sequence_name(s)},
                    {"T_cam_lidar", json_rows(sample_mount(config, s).matrix())}});
  }
  return seqs;
}

struct FramePaths {
  fs::path image, velodyne;
  std::vector<fs::path> rig_images;  ///< image_NAME/ of each rig camera
};

FramePaths frame_paths(const SynthConfig& cfg, const fs::path& seq_dir, int64_t frame) {
  FramePaths paths{seq_dir / "image_2" / (frame_name(frame) + ".png"),
                   seq_dir / "velodyne" / (frame_name(frame) + ".bin"),
                   {}};
  for (const auto& r : cfg.rig_cameras) {
    paths.rig_images.push_back(seq_dir / ("image_" + r.name) / (frame_name(frame) + ".png"));
  }
  return paths;
}

/// Every file of a frame exists (each was renamed into place only once complete).
bool frame_complete(const SynthConfig& cfg, const fs::path& seq_dir, int64_t frame) {
  const FramePaths paths = frame_paths(cfg, seq_dir, frame);
  bool complete = fs::exists(paths.image) && fs::exists(paths.velodyne);
  for (const auto& p : paths.rig_images) complete = complete && fs::exists(p);
  return complete;
}

/// The rig of a sequence with rig cameras: camera 2 as "front" (image_2), each rig camera
/// (image_NAME), the LiDAR (velodyne), and every rig camera's pose from the front camera.
io::Rig synth_rig(const SynthConfig& cfg, const SynthSequence& seq, const fs::path& seq_dir) {
  io::Rig rig;
  const auto add = [&](const std::string& name, const std::string& folder,
                       const camera::Camera& lens, const geometry::Pose& T_cam_lidar) {
    io::RigCamera c;
    c.name = name;
    c.images = seq_dir / folder;
    c.calib.camera = lens;
    c.calib.T_cam_lidar = T_cam_lidar;
    c.calib.format = io::CameraCalibFormat::kRig;
    c.calib.name = name;
    rig.cameras.push_back(c);
  };
  add("front", "image_2", seq.camera(), seq.T_cam_lidar());
  for (size_t i = 0; i < cfg.rig_cameras.size(); ++i) {
    const std::string& name = cfg.rig_cameras[i].name;
    add(name, "image_" + name, seq.rig_camera(i), seq.T_rig_cam(i) * seq.T_cam_lidar());
    rig.pairs.push_back({"front", name, seq.T_rig_cam(i)});
  }
  rig.lidar.scans = seq_dir / "velodyne";
  rig.lidar.format = "kitti";
  return rig;
}

/// calib.txt, times.txt and poses/NN.txt: cheap and deterministic, so rewritten on every run.
void write_sequence_files(const SynthConfig& cfg, const SynthSequence& seq, const fs::path& out) {
  const fs::path seq_dir = out / "sequences" / sequence_name(seq.index());
  const CameraConfig& camera = seq.camera_config();
  const io::KittiCalib calib =
      camera.K ? make_synth_calib(*camera.K, seq.T_cam_lidar())
               : make_synth_calib(camera.width, camera.height, seq.T_cam_lidar());
  core::write_file_atomic(seq_dir / "calib.txt", io::format_kitti_odometry_calib(calib));
  if (!seq.camera().is_pinhole()) {
    // The lens and the mount in a file the readers know. calib.txt keeps the KITTI layout
    // readable, but its P2 is the pinhole default's: it does not describe these images.
    io::CameraCalib lens;
    lens.camera = seq.camera();
    lens.T_cam_lidar = seq.T_cam_lidar();
    lens.format = io::CameraCalibFormat::kKalibr;
    lens.name = "cam0";
    io::write_kalibr_camchain(seq_dir / "camchain.yaml", std::vector<io::CameraCalib>{lens});
  }
  std::vector<double> times;
  std::vector<geometry::Pose> poses;
  for (int64_t f = 0; f < cfg.num_frames; ++f) {
    times.push_back(seq.time(f));
    poses.push_back(seq.kitti_pose(f));
  }
  io::write_kitti_times(seq_dir / "times.txt", times);
  io::write_kitti_poses(out / "poses" / (sequence_name(seq.index()) + ".txt"), poses);
  if (!cfg.rig_cameras.empty()) io::write_rig(seq_dir / "rig.yaml", synth_rig(cfg, seq, seq_dir));
}

void write_frame(const SynthFrame& frame, const FramePaths& paths) {
  for (size_t i = 0; i < paths.rig_images.size(); ++i) {
    const CameraImage& img = frame.rig_images[i];
    const cv::Mat rgb(static_cast<int>(img.height), static_cast<int>(img.width), CV_8UC3,
                      const_cast<uint8_t*>(img.rgb.data()));
    io::write_image_rgb(paths.rig_images[i], rgb);
  }
  const LidarScan& scan = frame.scan;
  io::write_velodyne_bin(paths.velodyne,
                         io::PointCloud::from_rows(scan.points.data(), scan.num_points()));
  const cv::Mat rgb(static_cast<int>(frame.image.height), static_cast<int>(frame.image.width),
                    CV_8UC3, const_cast<uint8_t*>(frame.image.rgb.data()));
  io::write_image_rgb(paths.image, rgb);
}

/// Removes temporaries that a killed run left next to its frame files.
void remove_stale_temporaries(const fs::path& seq_dir) {
  for (const char* sub : {"image_2", "velodyne"}) core::remove_stale_temporaries(seq_dir / sub);
  core::remove_stale_temporaries(seq_dir);
}

/// Refuses to mix two datasets in one folder.
void check_or_write_manifest(const fs::path& out, const std::string& manifest) {
  const fs::path path = out / "synth.json";
  if (fs::exists(path)) {
    if (core::read_file(path, core::kMaxSmallTextBytes, "synth manifest") != manifest) {
      throw ConfigError(str("synth --out ", out.string(), ": ", path.string(),
                            " describes a different dataset (other seed or parameters); "
                            "expected the same parameters to resume, or an empty folder"));
    }
    return;
  }
  core::write_file_atomic(path, manifest);
}

}  // namespace

std::string sequence_name(int64_t sequence) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%02ld", static_cast<long>(sequence));
  return buf;
}

std::string frame_name(int64_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06ld", static_cast<long>(frame));
  return buf;
}

std::string format_synth_json(const SynthConfig& config) {
  config.validate();
  nlohmann::ordered_json j;
  j["generator"] = "calibformer synth";
  j["format_version"] = kFormatVersion;
  j["layout"] = "KITTI odometry: sequences/NN/{image_2,velodyne,calib.txt,times.txt}, poses/NN.txt";
  j["seed"] = config.seed;
  j["num_sequences"] = config.num_sequences;
  j["num_frames"] = config.num_frames;
  j["frame_rate_hz"] = config.frame_rate_hz;
  const CameraConfig& c = config.camera;
  j["camera"] = {{"image", "image_2 (rectified camera 2)"},
                 {"width", c.width},
                 {"height", c.height},
                 {"K", json_rows(scaled_intrinsics(c.width, c.height))},
                 {"read_noise_dn", c.read_noise_dn},
                 {"shot_noise", c.shot_noise},
                 {"vignetting", c.vignetting}};
  if (c.lens != camera::LensModel::kPinhole) {
    // Written for lens models only, so that a pinhole set keeps the manifest of earlier builds.
    const camera::Camera cam = synth_camera(c.lens, c.width, c.height);
    j["camera"]["lens"] = {{"model", camera::to_string(cam.model())},
                           {"intrinsics", {cam.fx(), cam.fy(), cam.cx(), cam.cy()}},
                           {"coeffs", cam.coeffs()},
                           {"calibration", "camchain.yaml (Kalibr, with T_cam_lidar)"}};
    j["camera"]["K"] = json_rows(cam.K());
  }
  if (!config.rig_cameras.empty()) {
    // Written for rigs only, so that a one-camera set keeps the manifest of earlier builds.
    nlohmann::ordered_json rig = nlohmann::ordered_json::array();
    for (const auto& r : config.rig_cameras) {
      rig.push_back({{"name", r.name},
                     {"images", "image_" + r.name},
                     {"lens", camera::to_string(r.lens)},
                     {"yaw_deg", deg(r.yaw_rad)}});
      if (r.baseline_m != 0.0) rig.back()["baseline_m"] = r.baseline_m;
    }
    j["rig_cameras"] = rig;
  }
  j["lidar"] = lidar_json(config.lidar);
  if (config.randomise.enabled) {
    j["camera"] = "randomised per sequence: sequences[].rig";
    j["lidar"] = "randomised per sequence: sequences[].rig";
  }
  j["mount"] = {
      {"convention", "T_cam_lidar: LiDAR -> rectified camera 2, p_cam = T_cam_lidar * p_lidar"},
      {"explicit", config.mount.has_value()},
      {"base_T_cam_lidar", json_rows(kitti_2011_09_26_T_cam_lidar().matrix())},
      {"base_source", "KITTI raw 2011_09_26 calibration"},
      {"sampler", "T = dT * T_base, dT = geometry::sample_perturbation (Euler uniform)"},
      {"spread_t_cm", config.mount_spread_m * 100.0},
      {"spread_r_deg", deg(config.mount_spread_rad)}};
  if (config.randomise.enabled) j["randomise"] = randomise_json(config.randomise);
  j["sequences"] = sequences_json(config);
  return j.dump(2) + "\n";
}

SynthSummary write_synth_dataset(const SynthConfig& config,
                                 const fs::path& out_dir,
                                 bool progress) {
  const auto start = std::chrono::steady_clock::now();
  config.validate();
  core::remove_stale_temporaries(out_dir);
  core::remove_stale_temporaries(out_dir / "poses");
  check_or_write_manifest(out_dir, format_synth_json(config));
  SynthSummary summary;
  int64_t to_render = 0;  // the bar counts only frames still missing, so rate and ETA are real
  for (int64_t s = 0; s < config.num_sequences; ++s) {
    for (int64_t f = 0; f < config.num_frames; ++f) {
      to_render += frame_complete(config, out_dir / "sequences" / sequence_name(s), f) ? 0 : 1;
    }
  }
  core::ProgressBar bar("synth", to_render, "frames");
  std::future<void> pending;  // the previous frame's files are written while this one renders
  for (int64_t s = 0; s < config.num_sequences; ++s) {
    const SynthSequence seq(config, s);
    const fs::path seq_dir = out_dir / "sequences" / sequence_name(s);
    remove_stale_temporaries(seq_dir);
    write_sequence_files(config, seq, out_dir);
    for (int64_t f = 0; f < config.num_frames; ++f) {
      if (frame_complete(config, seq_dir, f)) {
        ++summary.frames_skipped;
        continue;
      }
      auto frame = std::make_shared<SynthFrame>(seq.render(f));
      summary.points_written += frame->scan.num_points();
      ++summary.frames_rendered;
      if (pending.valid()) pending.get();
      pending = std::async(std::launch::async, [frame, paths = frame_paths(config, seq_dir, f)]() {
        write_frame(*frame, paths);
      });
      if (progress) bar.update(summary.frames_rendered, "sequence " + sequence_name(s));
    }
  }
  if (pending.valid()) pending.get();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (progress) {
    bar.finish(
        str(summary.frames_rendered, " rendered, ", summary.frames_skipped, " already there"));
  }
  return summary;
}

}  // namespace calibformer::synth
