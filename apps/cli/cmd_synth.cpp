/// `calibformer synth`: writes synthetic LiDAR + camera sequences in the KITTI odometry layout.
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibformer/camera/camera.h"
#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/synth/dataset_writer.h"
#include "calibformer/synth/synth_config.h"
#include "calibformer/synth/synth_sequence.h"
#include "calibformer/viz/overlay.h"

#include "commands.h"

namespace calibformer::cli {
namespace {

struct SynthArgs {
  CommonOptions common;
  std::string out;
  std::string mount;
  synth::SynthConfig config;
  double spread_t_cm = 5.0;
  double spread_r_deg = 2.0;
  std::string camera_model = camera::to_string(camera::LensModel::kPinhole);
  std::vector<std::string> rig_cameras;  ///< NAME:MODEL:YAW_DEG
  std::string lidar = "hdl64";
  std::string point_order = synth::to_string(synth::PointOrder::kRing);
  bool quiet = false;
  bool randomise_lenses = false;
  std::string contact_sheet;  ///< PNG: one frame of each sequence with its points
};

constexpr int kSheetTileWidth = 320;  ///< [px], 16:9 tiles, each image letterboxed in
constexpr int kSheetTileHeight = 180;
constexpr int kSheetColumns = 4;
constexpr int64_t kSheetMaxSequences = 16;

/// `image` scaled to fit a tile, centred on black.
cv::Mat letterbox(const cv::Mat& image) {
  const double s = std::min(static_cast<double>(kSheetTileWidth) / image.cols,
                            static_cast<double>(kSheetTileHeight) / image.rows);
  cv::Mat scaled;
  cv::resize(image, scaled,
             cv::Size(std::max(1, static_cast<int>(image.cols * s)),
                      std::max(1, static_cast<int>(image.rows * s))),
             0, 0, cv::INTER_AREA);
  cv::Mat tile(kSheetTileHeight, kSheetTileWidth, CV_8UC3, cv::Scalar(0, 0, 0));
  scaled.copyTo(tile(cv::Rect((kSheetTileWidth - scaled.cols) / 2,
                              (kSheetTileHeight - scaled.rows) / 2, scaled.cols, scaled.rows)));
  return tile;
}

/// The middle frame of each sequence (at most 16) read back from the written files, its points
/// projected with the sequence's true mount and coloured by depth, labelled with the rig; cut to
/// 5 bits a channel to keep the file small.
void write_contact_sheet(const synth::SynthConfig& cfg,
                         const std::string& out,
                         const std::string& path) {
  const int64_t frame = cfg.num_frames / 2;
  std::vector<cv::Mat> tiles;
  for (int64_t s = 0; s < std::min(cfg.num_sequences, kSheetMaxSequences); ++s) {
    const synth::SynthSequence seq(cfg, s);
    const std::string dir = out + "/sequences/" + synth::sequence_name(s);
    const cv::Mat rgb = io::read_image_rgb(dir + "/image_2/" + synth::frame_name(frame) + ".png");
    const io::PointCloud cloud =
        io::read_velodyne_bin(dir + "/velodyne/" + synth::frame_name(frame) + ".bin");
    cv::Mat overlay =
        viz::draw_lidar_overlay(rgb, cloud.data(), cloud.size(), seq.camera(), seq.T_cam_lidar());
    cv::Mat tile = letterbox(overlay);
    std::string label = str(synth::sequence_name(s), ": ", rgb.cols, "x", rgb.rows);
    if (seq.draw()) {
      const synth::RigDraw& d = *seq.draw();
      label += str(" ", camera::to_string(seq.camera().model()), " hfov ",
                   static_cast<int>(std::lround(d.hfov_rad * 180 / M_PI)), " ", d.lidar_name,
                   " heading ", static_cast<int>(std::lround(d.heading_rad * 180 / M_PI)));
    }
    viz::draw_label(tile, label);
    tiles.push_back(tile);
  }
  cv::Mat sheet = viz::tile_images(tiles, kSheetColumns);
  sheet &= cv::Scalar(0xF8, 0xF8, 0xF8);  // 5 bits a channel: a third of the file
  io::write_image_rgb(path, sheet);
  std::printf("wrote %s: frame %ld of %zu sequences\n", path.c_str(), static_cast<long>(frame),
              tiles.size());
}

/// The whole of `text` as a number. @throws std::invalid_argument naming what was found.
double parse_number(const std::string& text) {
  size_t used = 0;
  double value = NAN;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) {
    throw std::invalid_argument("expected a number, found '" + text + "'");
  }
  return value;
}

/// NAME:MODEL:YAW_DEG[:BASELINE_M]. @throws ConfigError naming --rig-camera.
synth::RigCameraConfig parse_rig_camera(const std::string& spec) {
  const auto first = spec.find(':'), second = spec.find(':', first + 1);
  if (first == std::string::npos || second == std::string::npos) {
    throw ConfigError("--rig-camera " + spec +
                      ": expected NAME:MODEL:YAW_DEG[:BASELINE_M], e.g. left:equidistant:-90");
  }
  const auto third = spec.find(':', second + 1);
  synth::RigCameraConfig r;
  r.name = spec.substr(0, first);
  try {
    r.lens = camera::parse_lens_model(spec.substr(first + 1, second - first - 1));
    r.yaw_rad = parse_number(spec.substr(second + 1, third - second - 1)) * M_PI / 180.0;
    if (third != std::string::npos) r.baseline_m = parse_number(spec.substr(third + 1));
  } catch (const std::exception& e) {
    throw ConfigError("--rig-camera " + spec + ": " + e.what());
  }
  return r;
}

void run_synth(SynthArgs& a) {
  synth::SynthConfig cfg = a.config;
  cfg.threads = apply_common_options(a.common);
  cfg.mount_spread_m = a.spread_t_cm / 100.0;
  cfg.mount_spread_rad = a.spread_r_deg * M_PI / 180.0;
  if (!a.mount.empty()) cfg.mount = io::read_pose_json(a.mount);
  try {
    cfg.camera.lens = camera::parse_lens_model(a.camera_model);
  } catch (const ConfigError& e) {
    throw ConfigError(std::string("--camera-model: ") + e.what());
  }
  for (const auto& spec : a.rig_cameras) cfg.rig_cameras.push_back(parse_rig_camera(spec));
  cfg.lidar = synth::lidar_preset(a.lidar);
  cfg.lidar.point_order = synth::parse_point_order(a.point_order);
  if (a.randomise_lenses) {
    cfg.randomise.enabled = true;
    using camera::LensModel;
    cfg.randomise.lenses = {LensModel::kPinhole, LensModel::kRadtan, LensModel::kEquidistant,
                            LensModel::kOmni, LensModel::kDoubleSphere};
  }
  cfg.validate();
  const synth::SynthSummary s = synth::write_synth_dataset(cfg, a.out, !a.quiet);
  const double rate = s.seconds > 0 ? static_cast<double>(s.frames_rendered) / s.seconds : 0.0;
  std::printf(
      "wrote %s: %ld sequences x %ld frames (%ld rendered, %ld already there), "
      "%.2f frames/s, %.0f points/scan\n",
      a.out.c_str(), static_cast<long>(cfg.num_sequences), static_cast<long>(cfg.num_frames),
      static_cast<long>(s.frames_rendered), static_cast<long>(s.frames_skipped), rate,
      s.frames_rendered > 0
          ? static_cast<double>(s.points_written) / static_cast<double>(s.frames_rendered)
          : 0.0);
  if (!a.contact_sheet.empty()) write_contact_sheet(cfg, a.out, a.contact_sheet);
}

/// The lenses, the further cameras and the LiDAR.
void add_sensor_options(CLI::App* cmd, SynthArgs* args) {
  cmd->add_option("--camera-model", args->camera_model,
                  "Lens of camera 2: pinhole, radtan, equidistant, omni or double_sphere "
                  "(docs/synth.md \"Lens models\"; a lens model's calibration is written to "
                  "sequences/NN/camchain.yaml)")
      ->capture_default_str();
  cmd->add_option("--rig-camera", args->rig_cameras,
                  "A further camera NAME:MODEL:YAW_DEG[:BASELINE_M] (repeatable): camera 2 "
                  "turned by YAW about its vertical axis (positive: to the right), its centre "
                  "BASELINE_M to the right of camera 2 (a stereo partner: 0.54), images in "
                  "image_NAME/; "
                  "each sequence then holds rig.yaml with every camera and their pairs");
  cmd->add_option("--lidar", args->lidar,
                  "Simulated LiDAR: vlp16, hdl32, hdl64 or os128 (docs/synth.md \"LiDARs\")")
      ->capture_default_str();
  cmd->add_option("--point-order", args->point_order,
                  "How scans are stored: ring (ring by ring, KITTI's), azimuth (firing order, "
                  "nuScenes') or shuffled")
      ->capture_default_str();
}

}  // namespace

void register_synth(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Generate synthetic LiDAR + camera sequences in the KITTI odometry layout");
  cmd->add_option("--out", args->out, "Output folder (DIR/sequences/NN, DIR/poses)")->required();
  cmd->add_option("--sequences", args->config.num_sequences, "Number of sequences")
      ->capture_default_str();
  cmd->add_option("--frames", args->config.num_frames, "Frames per sequence")
      ->capture_default_str();
  cmd->add_option("--seed", args->config.seed, "Random seed")
      ->capture_default_str()
      ->check(non_negative_seed());
  cmd->add_option("--frame-rate-hz", args->config.frame_rate_hz,
                  "Frames per second of the drive (a lower rate spreads the frames along a longer "
                  "street)")
      ->capture_default_str();
  cmd->add_option("--width", args->config.camera.width, "Image width [px]")->capture_default_str();
  cmd->add_option("--height", args->config.camera.height, "Image height [px]")
      ->capture_default_str();
  auto* spread_t = cmd->add_option("--mount-spread-t-cm", args->spread_t_cm,
                                   "Per-axis bound of the mount's translation deviation [cm]")
                       ->capture_default_str();
  auto* spread_r = cmd->add_option("--mount-spread-r-deg", args->spread_r_deg,
                                   "Per-axis bound of the mount's Euler deviation [deg]")
                       ->capture_default_str();
  cmd->add_option("--mount", args->mount,
                  "JSON file with \"T_cam_lidar\" (4x4): the same explicit mount for every "
                  "sequence")
      ->excludes(spread_t)
      ->excludes(spread_r);
  add_sensor_options(cmd, args.get());
  cmd->add_flag("--randomise", args->config.randomise.enabled,
                "Domain randomisation: each sequence draws its own camera, LiDAR, mount and scene "
                "style (docs/synth.md); replaces --width/--height/--lidar/--mount-spread-*");
  cmd->add_flag("--randomise-lenses", args->randomise_lenses,
                "--randomise, drawing the lens model too (writes camchain.yaml; the training "
                "loader reads pinhole calib.txt only)");
  cmd->add_option("--contact-sheet", args->contact_sheet,
                  "Also write this PNG: the middle frame of each sequence (at most 16) with its "
                  "points, labelled with its rig");
  cmd->add_flag("--quiet", args->quiet, "No progress bar");
  add_common_options(cmd, &args->common);
  cmd->callback([args]() { run_synth(*args); });
}

}  // namespace calibformer::cli
