#include "frame_input.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/core/str.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/velodyne_io.h"

namespace calibformer::cli {
namespace {
/// Frames refined together at most: 60 frames of 1408 x 376 px stay under 4 GB.
constexpr int64_t kMaxFrames = 60;
/// Largest elevation correction accepted [deg]: beam errors of a sensor are tenths of a degree;
/// more is a unit mistake (radians) or a wrong sign convention, not a calibration.
constexpr double kMaxElevationOffsetDeg = 2.0;

/// --lidar-elevation-offset-deg in radians. @throws ConfigError naming the flag.
double elevation_offset_rad(double deg) {
  if (!std::isfinite(deg) || std::fabs(deg) > kMaxElevationOffsetDeg) {
    throw ConfigError(str("--lidar-elevation-offset-deg ", deg, ": expected a value within +-",
                          kMaxElevationOffsetDeg, " deg (KITTI HDL-64E scans: 0.205)"));
  }
  return deg * M_PI / 180.0;
}

/// --frames and --max-frames. @throws ConfigError naming the flag.
refine::SequenceSelection frame_selection(const FrameOptions& a) {
  refine::SequenceSelection selection;
  if (!a.frames.empty()) selection.range = refine::parse_frame_range(a.frames);
  if (a.max_frames < 1 || a.max_frames > kMaxFrames) {
    throw ConfigError(str("--max-frames ", a.max_frames, ": expected 1 to ", kMaxFrames,
                          " (a 1408 x 376 frame holds ~25 MB of features; docs/refine.md)"));
  }
  selection.max_frames = a.max_frames;
  return selection;
}

/// --images DIR --scans DIR: the pairs (refine/pairing.h), reported on stderr.
std::vector<refine::FrameSource> paired_sources(const FrameOptions& a, FrameRequest* r) {
  refine::SequenceSelection selection = frame_selection(a);
  refine::PairingOptions pairing;
  pairing.max_pair_gap_ms = a.max_pair_gap_ms;
  refine::PairedFrames paired = refine::pair_folder_frames(a.images, a.scans, selection, pairing);
  const int64_t budget = frames_in_budget(paired.sources.front().image);
  if (static_cast<int64_t>(paired.sources.size()) > budget) {
    selection.max_frames = budget;
    paired = refine::pair_folder_frames(a.images, a.scans, selection, pairing);
  }
  r->pairing = refine::to_string(paired.method);
  r->largest_pair_gap_ms = paired.largest_gap_s * 1000.0;
  std::fprintf(stderr,
               "calibformer: paired %zu frames by %s (largest gap %.1f ms, %zu files "
               "skipped)\n",
               paired.sources.size(), r->pairing.c_str(), r->largest_pair_gap_ms,
               paired.skipped.size());
  r->rejected.insert(r->rejected.end(), paired.skipped.begin(), paired.skipped.end());
  return paired.sources;
}

std::vector<refine::FrameSource> frame_sources(const FrameOptions& a, FrameRequest* r) {
  std::vector<refine::RejectedFrame>* rejected = &r->rejected;
  const auto format = io::parse_cloud_format(a.cloud_format);
  const double elevation = elevation_offset_rad(a.lidar_elevation_offset_deg);
  if (!a.images.empty()) {
    auto sources = paired_sources(a, r);
    for (auto& s : sources) {
      s.cloud_format = format;
      s.elevation_offset_rad = elevation;
    }
    return sources;
  }
  if (a.sequence.empty()) {
    refine::FrameSource one{
        std::filesystem::path(a.cloud).stem().string(), a.image, a.cloud, {}, 0.0};
    one.cloud_format = format;
    one.elevation_offset_rad = elevation;
    return {one};
  }
  refine::SequenceSelection selection = frame_selection(a);
  auto sources =
      refine::list_sequence_frames(a.sequence, selection, refine::ScanTiming{}.period_s, rejected);
  const int64_t budget = sources.empty() ? kMaxFrames : frames_in_budget(sources.front().image);
  if (static_cast<int64_t>(sources.size()) > budget) {
    std::fprintf(stderr,
                 "calibformer: warning: %lld frames of this image size fit the "
                 "3.5 GB feature budget; using %lld evenly spaced frames\n",
                 static_cast<long long>(budget), static_cast<long long>(budget));
    selection.max_frames = budget;
    rejected->clear();
    sources = refine::list_sequence_frames(a.sequence, selection, refine::ScanTiming{}.period_s,
                                           rejected);
  }
  for (auto& s : sources) {
    s.cloud_format = format;
    s.elevation_offset_rad = elevation;
  }
  return sources;
}
}  // namespace

/// Frames whose features fit the memory budget. A prepared frame keeps ~62 bytes a pixel with
/// five edge stages (~50 with four); 64 are counted, the rest for the temporaries of the frames
/// being prepared (docs/refine.md).
int64_t frames_in_budget(const std::filesystem::path& first_image) {
  constexpr double kBudgetBytes = 3.5e9, kBytesPerPixel = 64.0;
  try {
    const cv::Size size = io::read_image_size(first_image);
    const double per_frame = kBytesPerPixel * size.width * size.height;
    return std::max<int64_t>(1, static_cast<int64_t>(kBudgetBytes / per_frame));
  } catch (const Error&) {
    return kMaxFrames;  // not an image or unreadable: the frame's own check reports it
  }
}

bool parse_on_off(const std::string& flag, const std::string& value) {
  if (value == "on") return true;
  if (value == "off") return false;
  throw ConfigError(str(flag, " ", value, ": expected on or off"));
}

std::optional<bool> parse_auto_on_off(const std::string& flag, const std::string& value) {
  if (value == "auto") return std::nullopt;
  if (value == "on" || value == "off") return value == "on";
  throw ConfigError(str(flag, " ", value, ": expected auto, on or off"));
}

void apply_deskew_mode(const std::string& value, refine::PrepareOptions* prepare) {
  const std::optional<bool> on = parse_auto_on_off("--deskew", value);
  prepare->deskew = on.value_or(true);
  prepare->keep_compensated = !on.has_value();  // auto leaves compensated scans as stored
}

const char* const kDeskewHelp =
    "auto (default): de-skew scans with the ego-motion from consecutive scans, except scans "
    "already motion-compensated (their range steps where the sweep starts and ends); on: "
    "de-skew every scan; off";

void add_bound_options(CLI::App* cmd, BoundOptions* o) {
  cmd->add_option("--bound-t-cm", o->t_cm,
                  "Largest change of the translation per axis [cm] (at most 500)")
      ->capture_default_str();
  cmd->add_option("--bound-r-deg", o->r_deg,
                  "Largest change of the rotation per axis [deg] (at most 45; "
                  "docs/refine.md, 'How far off may the start be')")
      ->capture_default_str();
}

void apply_bound_options(const BoundOptions& o, refine::SolveOptions* solve) {
  // The ranges SolveOptions::validate accepts (5 m, pi / 4).
  check_flag_range("--bound-t-cm", o.t_cm, 0.0, 500.0, false);
  check_flag_range("--bound-r-deg", o.r_deg, 0.0, 45.0, false);
  solve->bound_translation_m = o.t_cm / 100.0;
  solve->bound_rotation_rad = o.r_deg * M_PI / 180.0;
}

void add_frame_options(CLI::App* cmd, FrameOptions* o) {
  cmd->add_option("--sequence", o->sequence,
                  "KITTI odometry sequence folder (image_2/, velodyne/, calib.txt)");
  cmd->add_option("--frames", o->frames, "Frames A:B of the sequence (0-based, B excluded)");
  cmd->add_option("--max-frames", o->max_frames,
                  str("At most this many evenly spaced frames (at most ", kMaxFrames, ")"))
      ->capture_default_str();
  cmd->add_option("--images", o->images,
                  "A folder of images (with --scans): frames paired by the timestamps in the "
                  "file names, a times.txt in each folder, or sorted index (docs/lidars.md)");
  cmd->add_option("--scans", o->scans, "A folder of scans (.bin, .pcd.bin, .pcd, .ply)");
  cmd->add_option("--max-pair-gap-ms", o->max_pair_gap_ms,
                  "Skip an image whose nearest scan is farther in time")
      ->capture_default_str();
  cmd->add_option("--image", o->image, "One image (with --cloud) instead of a sequence");
  cmd->add_option("--cloud", o->cloud,
                  "Its LiDAR scan (KITTI .bin, nuScenes .pcd.bin, PCD or PLY; docs/lidars.md)");
  cmd->add_option("--cloud-format", o->cloud_format,
                  "auto (default: by the name: *.pcd.bin nuscenes, *.pcd pcd, *.ply ply, kitti "
                  "otherwise), kitti, nuscenes, pcd, ply");
  cmd->add_option("--lidar-elevation-offset-deg", o->lidar_elevation_offset_deg,
                  "Raise every LiDAR return's elevation by this angle before use (default 0; "
                  "KITTI's HDL-64E scans: 0.205, docs/refine.md)");
  cmd->add_option("--calib", o->calib,
                  "Calibration: KITTI (odometry calib.txt, object calib or raw calib folder; "
                  "default with --sequence: DIR/calib.txt) or a camera file (ROS, OpenCV, "
                  "Kalibr, KITTI-360; docs/camera_files.md)");
  cmd->add_option("--rig", o->rig,
                  "rig.yaml: calibrate every camera of the rig against its LiDAR in one run "
                  "(docs/camera_files.md; excludes --sequence, --image, --cloud, --calib)");
}

bool is_kitti_calib(const std::filesystem::path& path) {
  if (std::filesystem::is_directory(path)) return true;
  std::string text;
  try {
    text = core::read_file(path, core::kMaxSmallTextBytes, "calibration");
  } catch (const Error&) {
    return true;  // the KITTI reader names the problem
  }
  for (const char* key : {"Tr:", "Tr_velo_to_cam", "Tr_velo_cam", "P_rect_02"}) {
    if (text.find(key) != std::string::npos) return true;
  }
  return false;
}

namespace {
/// A request's camera file as the rest of the run takes it: its camera, the file itself, and
/// a KITTI calibration of its K and T_cam_lidar (identity when it holds none) for what reads
/// one (the start, the outputs' calib.txt).
void set_camera_file(io::CameraCalib c, FrameRequest* r) {
  std::array<io::Matrix34d, 4> P;
  for (auto& p : P) p << c.camera.K(), Eigen::Vector3d::Zero();
  r->calib = io::make_kitti_calib(P, Eigen::Matrix3d::Identity(),
                                  c.T_cam_lidar.value_or(geometry::Pose::Identity()),
                                  io::CalibFormat::kOdometry);
  r->camera = c.camera;
  r->camera_file = std::move(c);
}
}  // namespace

namespace {
/// A lens model is tied to its image size: the first frame's image must have it (the others
/// are checked as they are prepared). @throws FormatError naming both files and sizes.
void check_first_image(const FrameRequest& r) {
  if (r.camera.is_pinhole() || r.sources.empty()) return;
  cv::Size size;
  try {
    size = io::read_image_size(r.sources.front().image);
  } catch (const Error&) {
    return;  // that frame is rejected naming its image
  }
  io::check_image_size(*r.camera_file, r.calib_path, size.width, size.height,
                       r.sources.front().image);
}
}  // namespace

FrameRequest resolve_frames(const FrameOptions& a) {
  if (!a.rig.empty()) throw ConfigError("--rig: internal error, use resolve_rig_frames");
  const bool one_frame = !a.image.empty() && !a.cloud.empty();
  const bool a_frame_flag = !a.image.empty() || !a.cloud.empty();
  const bool folders = !a.images.empty() && !a.scans.empty();
  const bool a_folder_flag = !a.images.empty() || !a.scans.empty();
  const int given = (a.sequence.empty() ? 0 : 1) + (a_frame_flag ? 1 : 0) + (a_folder_flag ? 1 : 0);
  if (given != 1 || (a_frame_flag && !one_frame) || (a_folder_flag && !folders)) {
    throw ConfigError(
        "give one of --sequence DIR, --images DIR with --scans DIR, or --image IMG "
        "with --cloud SCAN");
  }
  if (one_frame && !a.frames.empty()) {
    throw ConfigError("--frames needs --sequence or --images/--scans");
  }
  if (!a.sequence.empty() && !std::filesystem::is_directory(a.sequence)) {
    throw ConfigError(str("--sequence '", a.sequence,
                          "': no such folder (expected a KITTI "
                          "odometry sequence with image_2/, velodyne/ and calib.txt)"));
  }
  const std::string calib_path =
      a.calib.empty() && !a.sequence.empty() ? a.sequence + "/calib.txt" : a.calib;
  if (calib_path.empty()) {
    throw ConfigError("--calib is required with --image/--cloud and --images/--scans");
  }
  FrameRequest r;
  r.calib_path = calib_path;
  r.sources = frame_sources(a, &r);
  if (is_kitti_calib(calib_path)) {
    r.calib = io::read_kitti_calib(calib_path);
    r.camera = refine::pinhole_for_sources(r.calib.K, r.sources);
  } else {
    set_camera_file(io::read_camera_calib(calib_path), &r);
    check_first_image(r);
  }
  return r;
}

std::vector<FrameRequest> resolve_rig_frames(const FrameOptions& a,
                                             const io::Rig& rig,
                                             int64_t budget_frames) {
  if (!a.sequence.empty() || !a.image.empty() || !a.cloud.empty() || !a.calib.empty() ||
      !a.images.empty() || !a.scans.empty()) {
    throw ConfigError(
        "--rig names the frames and calibrations: give no --sequence, --image, "
        "--cloud, --images, --scans or --calib with it");
  }
  refine::SequenceSelection selection;
  if (!a.frames.empty()) selection.range = refine::parse_frame_range(a.frames);
  selection.max_frames = std::min(a.max_frames, std::max<int64_t>(1, budget_frames));
  const auto format = io::parse_cloud_format(rig.lidar.format);
  const std::filesystem::path times = rig.lidar.scans.parent_path() / "times.txt";
  std::vector<FrameRequest> requests;
  for (const auto& cam : rig.cameras) {
    FrameRequest r;
    r.sources = refine::list_folder_frames(cam.images, rig.lidar.scans, times, selection,
                                           refine::ScanTiming{}.period_s, &r.rejected);
    for (auto& s : r.sources) {
      s.cloud_format = format;
      s.elevation_offset_rad = rig.lidar.elevation_offset_rad;
    }
    io::CameraCalib calib = cam.calib;
    calib.name = cam.name;
    if (!cam.calib_file.empty()) {
      r.calib_path = cam.calib_file;  // written back in its format, under its name
    } else {
      r.calib_path = a.rig;
      calib.format = io::CameraCalibFormat::kRig;  // inline: rig.yaml alone
    }
    set_camera_file(std::move(calib), &r);
    check_first_image(r);
    requests.push_back(std::move(r));
  }
  return requests;
}

StartPose prepare_run(const FrameRequest& request,
                      const StartOptions& start,
                      const std::string& gt,
                      const refine::PrepareOptions& options,
                      const std::string& command,
                      refine::RefineRun* run,
                      bool progress) {
  run->calib = request.calib;
  run->camera = request.camera;
  run->camera_file = request.camera_file;
  run->calib_file = request.calib_path;
  if (request.camera_file && !request.camera_file->T_cam_lidar && start.init.empty()) {
    throw ConfigError(str(request.calib_path.string(), ": the ",
                          io::to_string(request.camera_file->format),
                          " calibration holds no T_cam_lidar: give the start with --init FILE"));
  }
  const StartPose begin = resolve_start(start, run->calib.T_cam_lidar);
  run->start_source = begin.source;
  if (begin.perturbed) {
    run->T_gt = run->calib.T_cam_lidar;
    run->perturbation = {start.perturb_t_cm, start.perturb_r_deg, start.seed};
  }
  if (!gt.empty()) run->T_gt = io::read_kitti_calib(gt).T_cam_lidar;
  run->sources = request.sources;
  run->pairing = request.pairing;
  run->largest_pair_gap_ms = request.largest_pair_gap_ms;
  run->prepare = options;
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<core::ProgressBar> bar;
  if (progress) bar.emplace("frames", static_cast<int64_t>(request.sources.size()), "frame");
  auto prepared = refine::prepare_frames(request.sources, request.camera, begin.T_cam_lidar,
                                         options, [&](int64_t done) {
                                           if (bar) bar->update(done);
                                         });
  prepared.rejected.insert(prepared.rejected.begin(), request.rejected.begin(),
                           request.rejected.end());
  if (bar) bar->finish(str(prepared.frames.size(), " used"));
  for (const auto& f : prepared.rejected) {
    std::fprintf(stderr, "calibformer %s: warning: frame %s skipped: %s\n", command.c_str(),
                 f.name.c_str(), f.reason.c_str());
  }
  if (prepared.frames.empty()) {
    throw Error(str("no usable frame (", prepared.rejected.size(),
                    " rejected, reasons above); nothing written"));
  }
  run->prepared = std::move(prepared);
  run->prepare_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return begin;
}

}  // namespace calibformer::cli
