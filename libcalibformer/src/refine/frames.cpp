#include "calibformer/refine/frames.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/parallel.h"
#include "calibformer/core/str.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_sequence.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/refine/pairing.h"
#include "calibformer/refine/visibility.h"

namespace calibformer::refine {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Stem -> path of the regular files in `dir` accepted by `keep`. An entry that cannot be
/// inspected (a symbolic link loop, a dangling link) is left out: its frame then lacks the file.
std::map<std::string, fs::path> files_by_stem(const fs::path& dir, bool (*keep)(const fs::path&)) {
  std::map<std::string, fs::path> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::error_code ec;
    if (entry.is_regular_file(ec) && !ec && keep(entry.path())) {
      out[entry.path().stem().string()] = entry.path();
    }
  }
  return out;
}

/// Reads and checks the image; an empty Mat and the reason when it cannot be used.
cv::Mat read_checked_image(const fs::path& path, int max_side, std::string* reason) {
  try {
    if (path.extension() == ".png") {
      const cv::Size size = io::read_png_size(path);
      if (size.width > max_side || size.height > max_side) {
        *reason = str(path.string(), ": image is ", size.width, "x", size.height,
                      " px, larger than the ", max_side, "x", max_side, " px accepted");
        return {};
      }
    }
    cv::Mat rgb = io::read_image_rgb(path);
    if (rgb.cols > max_side || rgb.rows > max_side) {
      *reason = str(path.string(), ": image is ", rgb.cols, "x", rgb.rows, " px, larger than the ",
                    max_side, "x", max_side, " px accepted");
      return {};
    }
    // Fewer than 8 grey levels between the darkest and brightest value: a covered lens, a
    // black or saturated frame; no edge and no histogram to align.
    constexpr double kMinContrast = 8.0;
    double min_value = 0.0, max_value = 0.0;
    cv::minMaxLoc(rgb.reshape(1), &min_value, &max_value);
    if (max_value < kMinContrast) {
      *reason = str(path.string(), ": all-black image (brightest value ", max_value, ")");
      return {};
    }
    if (max_value - min_value < kMinContrast) {
      *reason = str(path.string(), ": uniform image (every value within ", min_value, " to ",
                    max_value, "): nothing to align");
      return {};
    }
    return rgb;
  } catch (const Error& e) {
    *reason = e.what();
    return {};
  }
}

/// The smallest extent [m] along some axis of the returns of a usable scan.
constexpr float kMinSweepExtentM = 1.0f;

/// Reads one of the source's scans into a Scan; false and the reason when it cannot be read or
/// is no sweep.
bool read_scan(const FrameSource& source,
               const fs::path& path,
               double min_range_m,
               Scan* scan,
               std::string* reason) {
  try {
    const auto rows = read_source_scan(source, path);
    *scan = make_scan(rows, min_range_m);
    // A sweep spans metres to tens of metres; returns all within a metre are not one.
    Eigen::AlignedBox3f box;
    for (const auto& p : scan->points) box.extend(p);
    if (!scan->points.empty() && box.sizes().maxCoeff() < kMinSweepExtentM) {
      *reason = str(path.string(), ": all ", scan->points.size(), " returns lie within a ",
                    box.sizes().maxCoeff(), " m box, expected a LiDAR sweep (at least ",
                    kMinSweepExtentM, " m across)");
      return false;
    }
    return true;
  } catch (const Error& e) {
    *reason = e.what();
    return false;
  }
}

int64_t points_in_view(const Scan& scan, const geometry::Pose& T, const camera::Camera& camera) {
  int64_t n = 0;
  for (const auto& p : scan.points) {
    double u = 0.0, v = 0.0;
    if (project_point(camera, camera.width(), camera.height(), T * p.cast<double>(), &u, &v)) ++n;
  }
  return n;
}

/// Why `camera` cannot describe an image of cols x rows px; empty when it can. A pinhole (a
/// rectified camera's calibration, which names no image size) takes the image's size; a lens
/// model is tied to the size it was calibrated at, and its principal point must lie in it.
std::string camera_mismatch(const camera::Camera& camera,
                            const fs::path& image,
                            int cols,
                            int rows) {
  if (!camera.is_pinhole() && (camera.width() != cols || camera.height() != rows)) {
    return str(image.string(), ": image is ", cols, "x", rows, " px, but the ",
               camera::to_string(camera.model()), " calibration is for ", camera.width(), "x",
               camera.height(), " px images: expected the calibration of this camera");
  }
  if (!(camera.cx() >= 0.0 && camera.cx() <= cols && camera.cy() >= 0.0 && camera.cy() <= rows)) {
    return str(image.string(), ": the calibration's principal point (", camera.cx(), ", ",
               camera.cy(), ") px lies outside the ", cols, "x", rows,
               " px image; expected the calibration of this camera's images");
  }
  return {};
}

/// A scan is taken for motion-compensated when the step across its seam is nearer to the step
/// that de-skewing adds than to none, and that step is large enough to tell the two apart
/// (0.3 m: 3 m/s at 10 Hz; slower, de-skewing changes little either way).
bool already_compensated(double stored_step_m, double deskew_step_m) {
  constexpr double kMinStepM = 0.3;
  if (!std::isfinite(stored_step_m) || !std::isfinite(deskew_step_m)) return false;
  if (std::fabs(deskew_step_m) < kMinStepM) return false;
  return std::fabs(stored_step_m - deskew_step_m) < std::fabs(stored_step_m);
}

void set_velocity(const Vector6d& velocity, const IcpResult& icp, FrameMotion* m) {
  m->speed_m_s = velocity.head<3>().norm();
  m->yaw_rate_deg_s = velocity[5] * 180.0 / M_PI;
  m->icp_rms_m = icp.rms_m;
}

/// De-skews `scan` with the velocity from ICP against its neighbour (two rounds: the second on
/// de-skewed scans). Returns what was done.
FrameMotion deskew_with_neighbour(const FrameSource& source,
                                  Scan& scan,
                                  const PrepareOptions& options) {
  FrameMotion m;
  m.name = source.name;
  const ScanTiming& timing = options.timing;
  m.seam_step_m = seam_step_m(scan, timing);
  if (source.neighbour_cloud.empty()) {
    m.note = "no consecutive scan";
    return m;
  }
  Scan neighbour;
  std::string reason;
  if (!read_scan(source, source.neighbour_cloud, options.lidar.min_range_m, &neighbour, &reason)) {
    m.note = "consecutive scan unreadable: " + reason;
    return m;
  }
  const Scan raw = scan, raw_neighbour = neighbour;
  geometry::Pose T = geometry::Pose::Identity();  // neighbour's frame in this scan's frame
  IcpResult icp;
  Vector6d velocity = Vector6d::Zero();
  for (int round = 0; round < 2; ++round) {
    try {
      icp = icp_point_to_plane(neighbour.points, scan.points, T, options.icp);
    } catch (const InvalidArgument& e) {
      m.note = std::string("ICP failed: ") + e.what();
      scan = raw;
      return m;
    }
    T = icp.T_target_source;
    // The motion from this scan to the neighbour, as a velocity of this scan's sensor.
    velocity = source.neighbour_dt_s > 0
                   ? velocity_from_motion(T, source.neighbour_dt_s)
                   : velocity_from_motion(T.inverse(), -source.neighbour_dt_s);
    scan = raw;
    deskew_scan(scan, velocity, timing);
    if (round > 0) break;
    m.deskew_step_m = seam_step_m(scan, timing) - m.seam_step_m;
    if (options.keep_compensated && already_compensated(m.seam_step_m, m.deskew_step_m)) {
      scan = raw;
      m.compensated = true;
      set_velocity(velocity, icp, &m);
      m.note = str("already motion-compensated: its range steps by ", m.seam_step_m,
                   " m where the sweep starts and ends, as de-skewing would make it (",
                   m.deskew_step_m, " m); left as stored");
      return m;
    }
    neighbour = raw_neighbour;  // the second ICP round aligns the de-skewed pair
    deskew_scan(neighbour, velocity, timing);
  }
  m.deskewed = true;
  set_velocity(velocity, icp, &m);
  return m;
}

}  // namespace

io::PointCloud read_source_scan(const FrameSource& source, const fs::path& cloud) {
  auto rows = io::read_scan(cloud, source.cloud_format);
  io::raise_elevation(rows, source.elevation_offset_rad);
  return rows;
}

void write_scan(const fs::path& path, const Scan& scan) {
  io::PointCloud rows;
  rows.rows.resize(4 * scan.points.size());
  float* a = rows.data();
  for (size_t i = 0; i < scan.points.size(); ++i) {
    for (size_t c = 0; c < 3; ++c) a[4 * i + c] = scan.points[i][static_cast<Eigen::Index>(c)];
    a[4 * i + 3] = scan.reflectance[i];
  }
  io::write_velodyne_bin(path, rows);
}

void write_compensated_scan(const fs::path& cloud,
                            const fs::path& out,
                            const Vector6d& velocity,
                            const ScanTiming& timing) {
  const auto rows = io::read_scan(cloud);
  Scan scan = make_scan(rows, 0.0);
  deskew_scan(scan, velocity, timing);
  write_scan(out, scan);
}

std::pair<int64_t, int64_t> parse_frame_range(const std::string& text) {
  const auto colon = text.find(':');
  long long a = -1, b = -1;
  size_t used_a = 0, used_b = 0;
  try {
    if (colon != std::string::npos) {
      a = std::stoll(text.substr(0, colon), &used_a);
      b = std::stoll(text.substr(colon + 1), &used_b);
    }
  } catch (const std::exception&) {
    a = b = -1;
  }
  if (colon == std::string::npos || used_a != colon || used_b != text.size() - colon - 1 || a < 0 ||
      b <= a) {
    throw ConfigError(str("--frames ", text,
                          ": expected A:B with 0 <= A < B (0-based, B "
                          "excluded)"));
  }
  return {a, b};
}

std::vector<FrameSource> list_sequence_frames(const fs::path& sequence,
                                              const SequenceSelection& selection,
                                              double period_s,
                                              std::vector<RejectedFrame>* rejected) {
  const fs::path image_dir = sequence / "image_2", cloud_dir = sequence / "velodyne";
  for (const auto& d : {sequence, image_dir, cloud_dir}) {
    if (!fs::is_directory(d)) {
      throw IoError(str("--sequence: '", d.string(),
                        "' is not a folder (expected a KITTI odometry sequence with "
                        "image_2/ and velodyne/)"));
    }
  }
  return list_folder_frames(image_dir, cloud_dir, sequence / "times.txt", selection, period_s,
                            rejected);
}

namespace {

/// The sorted union of the image and scan names (stems).
std::vector<std::string> frame_names(const std::map<std::string, fs::path>& images,
                                     const std::map<std::string, fs::path>& clouds) {
  std::vector<std::string> names;
  for (const auto& [n, p] : images) names.push_back(n);
  for (const auto& [n, p] : clouds) {
    if (!images.count(n)) names.push_back(n);
  }
  std::sort(names.begin(), names.end());
  return names;
}

/// A frame's time: its line of times.txt, in order when there is one a frame, else by the
/// frame number that its name is (a folder holding every 10th frame of a sequence, with the
/// sequence's times.txt); without times.txt the frame number (or position) times period_s.
class FrameClock {
 public:
  /// @throws ConfigError naming times_path when its lines fit neither rule.
  FrameClock(const std::vector<std::string>& names,
             std::vector<double> times,
             const fs::path& times_path,
             double period_s)
      : times_(std::move(times)), frames_(names.size()), period_s_(period_s) {
    // Each frame's number: the number its name is, or its position where some name is not one.
    for (const auto& name : names) {
      if (name.empty() || name.size() > 9 ||
          name.find_first_not_of("0123456789") != std::string::npos) {
        numbers_.clear();
        break;
      }
      numbers_.push_back(std::stoll(name));
    }
    const bool numbered = !numbers_.empty();
    for (int64_t i = 0; !numbered && i < static_cast<int64_t>(names.size()); ++i) {
      numbers_.push_back(i);
    }
    if (times_.empty() || times_.size() == names.size()) return;
    const auto last = static_cast<size_t>(std::max_element(numbers_.begin(), numbers_.end()) -
                                          numbers_.begin());  // names.size() > 0
    if (!numbered || numbers_[last] >= static_cast<int64_t>(times_.size())) {
      throw ConfigError(
          str(times_path.string(), ": ", times_.size(), " times for ", names.size(), " frames",
              numbered ? str(" numbered up to ", names[last]) : std::string(" not numbered"),
              "; expected one line a frame, or a line for every frame number"));
    }
  }

  double at(int64_t i) const {
    const auto k = static_cast<size_t>(i);
    if (times_.size() == frames_) return times_[k];
    return times_.empty() ? static_cast<double>(numbers_[k]) * period_s_
                          : times_[static_cast<size_t>(numbers_[k])];
  }

 private:
  std::vector<double> times_;
  size_t frames_;
  double period_s_;
  std::vector<int64_t> numbers_;
};

/// The scan of the frame next to frame i in time (after it, else before it), within 1 s, for
/// the de-skewing; `s` keeps none where there is none.
void attach_neighbour(const std::vector<std::string>& names,
                      const std::map<std::string, fs::path>& clouds,
                      const FrameClock& clock,
                      int64_t i,
                      FrameSource* s) {
  const auto n = static_cast<int64_t>(names.size());
  for (const int64_t j : {i + 1, i - 1}) {
    if (j < 0 || j >= n || !clouds.count(names[static_cast<size_t>(j)])) continue;
    const double dt = clock.at(j) - clock.at(i);
    if (!(std::fabs(dt) > 1e-4 && std::fabs(dt) < 1.0)) continue;
    s->neighbour_cloud = clouds.at(names[static_cast<size_t>(j)]);
    s->neighbour_dt_s = dt;
    return;
  }
}

}  // namespace

std::vector<FrameSource> list_folder_frames(const fs::path& image_dir,
                                            const fs::path& cloud_dir,
                                            const fs::path& times_path,
                                            const SequenceSelection& selection,
                                            double period_s,
                                            std::vector<RejectedFrame>* rejected) {
  for (const auto& d : {image_dir, cloud_dir}) {
    if (!fs::is_directory(d)) {
      throw IoError(str("'", d.string(), "' is not a folder (expected a folder of ",
                        d == image_dir ? "images" : "scans", ")"));
    }
  }
  const auto images = files_by_stem(image_dir, is_image_file);
  const auto clouds =
      files_by_stem(cloud_dir, [](const fs::path& p) { return p.extension() == ".bin"; });
  const std::vector<std::string> names = frame_names(images, clouds);
  std::vector<double> times;
  if (!times_path.empty() && fs::exists(times_path)) times = io::read_kitti_times(times_path);
  const auto n = static_cast<int64_t>(names.size());
  const auto [begin, end] = selection.range.value_or(std::make_pair(int64_t{0}, n));
  if (n == 0 || end > n) {
    throw ConfigError(
        str("--frames ", begin, ":", end, ": '", image_dir.string(), "' has ", n, " frames"));
  }
  const FrameClock clock(names, std::move(times), times_path, period_s);
  const int64_t count = std::min(end - begin, selection.max_frames);
  std::vector<FrameSource> out;
  for (int64_t k = 0; k < count; ++k) {
    const int64_t i = begin + (k * (end - begin)) / count;
    const std::string& name = names[static_cast<size_t>(i)];
    if (!images.count(name) || !clouds.count(name)) {
      const fs::path missing =
          images.count(name) ? cloud_dir / (name + ".bin") : image_dir / (name + ".png");
      rejected->push_back({name, str("missing ", missing.string())});
      continue;
    }
    FrameSource s{name, images.at(name), clouds.at(name), {}, 0.0};
    attach_neighbour(names, clouds, clock, i, &s);
    out.push_back(std::move(s));
  }
  return out;
}

namespace {

/// One frame's outcome: the frame, or why it was rejected, and what the de-skewing did.
struct FrameOutcome {
  std::optional<RefineFrame> frame;
  std::optional<RejectedFrame> rejected;
  std::optional<FrameMotion> motion;
  double features_s = 0.0, motion_s = 0.0;
};

FrameOutcome prepare_frame(const FrameSource& source,
                           const camera::Camera& calibrated,
                           const geometry::Pose& T_start,
                           const PrepareOptions& options) {
  FrameOutcome out;
  auto t0 = Clock::now();
  std::string reason;
  const cv::Mat rgb = read_checked_image(source.image, options.max_image_side, &reason);
  Scan scan;
  if (!rgb.empty()) read_scan(source, source.cloud, options.lidar.min_range_m, &scan, &reason);
  if (reason.empty()) reason = camera_mismatch(calibrated, source.image, rgb.cols, rgb.rows);
  const camera::Camera camera = reason.empty() && calibrated.is_pinhole()
                                    ? camera::Camera::pinhole(calibrated.K(), rgb.cols, rgb.rows)
                                    : calibrated;
  if (reason.empty()) {
    const int64_t seen = points_in_view(scan, T_start, camera);
    if (seen < options.min_points_in_view) {
      reason = str(source.cloud.string(), ": ", seen, " LiDAR points in view of ",
                   source.image.string(), " (expected at least ", options.min_points_in_view, ")");
    }
  }
  out.features_s += seconds_since(t0);
  if (!reason.empty()) {
    out.rejected = RejectedFrame{source.name, reason};
    return out;
  }
  if (options.deskew) {
    t0 = Clock::now();
    out.motion = deskew_with_neighbour(source, scan, options);
    out.motion_s = seconds_since(t0);
  }
  t0 = Clock::now();
  RefineFrame frame;
  frame.name = source.name;
  frame.camera = camera;
  frame.image = compute_image_features(rgb, options.image);
  frame.lidar = extract_lidar_features(scan, view_mask(scan, T_start, camera), options.lidar);
  out.features_s += seconds_since(t0);
  out.frame = std::move(frame);
  return out;
}

/// One calibration describes one camera: frames whose image size differs from the most common
/// one (the first frame's among equally common sizes) are rejected, naming both sizes.
void reject_other_image_sizes(std::vector<FrameOutcome>* outcomes) {
  const auto size_of = [](const RefineFrame& f) { return cv::Size(f.image.width, f.image.height); };
  std::vector<std::pair<cv::Size, int64_t>> counts;  // in order of first appearance
  for (const auto& o : *outcomes) {
    if (!o.frame) continue;
    const cv::Size size = size_of(*o.frame);
    const auto it =
        std::find_if(counts.begin(), counts.end(), [&](const auto& c) { return c.first == size; });
    if (it != counts.end()) {
      ++it->second;
    } else {
      counts.push_back({size, 1});
    }
  }
  if (counts.size() < 2) return;
  // max_element returns the first of equally common sizes.
  const cv::Size common =
      std::max_element(counts.begin(), counts.end(), [](const auto& a, const auto& b) {
        return a.second < b.second;
      })->first;
  for (auto& o : *outcomes) {
    if (!o.frame) continue;
    const cv::Size size = size_of(*o.frame);
    if (size == common) continue;
    o.rejected = RejectedFrame{
        o.frame->name,
        str("image is ", size.width, "x", size.height, " px, the other frames' ", common.width, "x",
            common.height, " px: one calibration describes one camera")};
    o.frame.reset();
    o.motion.reset();
  }
}

}  // namespace

std::vector<uint8_t> view_mask(const Scan& scan,
                               const geometry::Pose& T,
                               const camera::Camera& camera) {
  const int width = camera.width(), height = camera.height();
  const double margin_u = 0.2 * width, margin_v = 0.2 * height;
  std::vector<uint8_t> mask(scan.points.size(), 0);
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const Eigen::Vector3d p = T * scan.points[i].cast<double>();
    double u = 0.0, v = 0.0;
    if (camera.is_pinhole()) {
      if (p.z() < 0.3) continue;
      u = (camera.fx() * p.x() + camera.skew() * p.y()) / p.z() + camera.cx();
      v = camera.fy() * p.y() / p.z() + camera.cy();
    } else {
      double uv[2];
      if (p.norm() < 0.3 || !camera.project(p.data(), uv)) continue;
      u = uv[0];
      v = uv[1];
    }
    mask[i] = u > -margin_u && u < width + margin_u && v > -margin_v && v < height + margin_v;
  }
  return mask;
}

camera::Camera pinhole_for_sources(const Eigen::Matrix3d& K,
                                   const std::vector<FrameSource>& sources) {
  for (const auto& s : sources) {
    try {
      const cv::Size size = io::read_image_size(s.image);
      if (size.width > 0 && size.height > 0) {
        return camera::Camera::pinhole(K, size.width, size.height);
      }
    } catch (const Error&) {
      // this frame's image is rejected when it is prepared; try the next
    }
  }
  return camera::Camera::pinhole(K, 1, 1);
}

void release_features(PreparedFrames* prepared) {
  for (auto& f : prepared->frames) {
    f.image = ImageFeatures{};
    f.lidar = LidarFeatures{};
  }
}

PreparedFrames prepare_frames(const std::vector<FrameSource>& sources,
                              const camera::Camera& camera,
                              const geometry::Pose& T_start,
                              const PrepareOptions& options,
                              const std::function<void(int64_t)>& progress) {
  options.image.validate();
  options.lidar.validate();
  CALIBFORMER_CHECK(options.threads >= 1, "prepare_frames: threads = ", options.threads);
  std::vector<FrameOutcome> outcomes(sources.size());
  std::atomic<int64_t> done{0};
  std::mutex progress_mutex;
  PrepareOptions staged = options;  // the stages of this camera's lens
  staged.image.edge_widths_px = stage_widths_px(options.image, camera);
  core::parallel_for(static_cast<int64_t>(sources.size()), options.threads, 1, [&](int64_t i) {
    outcomes[static_cast<size_t>(i)] =
        prepare_frame(sources[static_cast<size_t>(i)], camera, T_start, staged);
    const int64_t n = ++done;
    const std::lock_guard<std::mutex> lock(progress_mutex);
    if (progress) progress(n);
  });
  reject_other_image_sizes(&outcomes);
  PreparedFrames out;
  for (auto& o : outcomes) {
    if (o.frame) out.frames.push_back(std::move(*o.frame));
    if (o.rejected) out.rejected.push_back(*o.rejected);
    if (o.motion) out.motion.push_back(*o.motion);
    out.features_s += o.features_s;
    out.motion_s += o.motion_s;
  }
  return out;
}

std::vector<FrameSource> used_sources(const std::vector<FrameSource>& sources,
                                      const PreparedFrames& prepared) {
  std::vector<FrameSource> out;
  for (const auto& f : prepared.frames) {
    const auto it = std::find_if(sources.begin(), sources.end(),
                                 [&](const FrameSource& s) { return s.name == f.name; });
    CALIBFORMER_CHECK(it != sources.end(), "prepared frame ", f.name, " has no source");
    out.push_back(*it);
  }
  return out;
}

}  // namespace calibformer::refine
