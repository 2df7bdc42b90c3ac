#pragma once
/// @file The frames a refinement reads: a KITTI odometry sequence folder or one image and scan,
/// checked and turned into RefineFrames. A frame that cannot be used is rejected with its
/// reason, and the others go on.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/refine/motion.h"
#include "calibformer/refine/refiner.h"

namespace calibformer::refine {

struct FrameSource {
  std::string name;                       ///< e.g. "000012"
  std::filesystem::path image;            ///< rectified pinhole image (PNG/JPEG)
  std::filesystem::path cloud;            ///< KITTI .bin or nuScenes .pcd.bin scan
  std::filesystem::path neighbour_cloud;  ///< a consecutive scan for the ego-motion; empty: none
  double neighbour_dt_s = 0.0;            ///< its time minus this scan's [s]
  io::CloudFormat cloud_format = io::CloudFormat::kAuto;  ///< of both scans
  double elevation_offset_rad = 0.0;  ///< added to every return's elevation (io::raise_elevation)
};

/// Reads `cloud` (the source's scan or its neighbour) in the source's format, with its elevation
/// correction. @throws IoError / FormatError.
io::PointCloud read_source_scan(const FrameSource& source, const std::filesystem::path& cloud);

/// Writes `scan` as KITTI 16-byte records (x, y, z, reflectance), atomically: the inverse of
/// make_scan, e.g. for a de-skewed copy of a scan. @throws IoError.
void write_scan(const std::filesystem::path& path, const Scan& scan);

/// Writes the scan `cloud` (KITTI .bin) to `out` with every return moved into the sensor frame
/// of the scan's time stamp for `velocity` (deskew_scan): a motion-compensated scan, as KITTI's
/// odometry benchmark ships its scans. @throws IoError / FormatError naming the file.
void write_compensated_scan(const std::filesystem::path& cloud,
                            const std::filesystem::path& out,
                            const Vector6d& velocity,
                            const ScanTiming& timing = {});

struct RejectedFrame {
  std::string name;
  std::string reason;
};

struct SequenceSelection {
  std::optional<std::pair<int64_t, int64_t>> range;  ///< --frames A:B, 0-based, half-open
  int64_t max_frames = 40;                           ///< evenly spaced within the range
};

/// Parses "A:B" (0-based, half-open, A < B). @throws ConfigError naming --frames.
std::pair<int64_t, int64_t> parse_frame_range(const std::string& text);

/// The frames of a sequence folder (image_2/, velodyne/, optional times.txt): the sorted union of
/// the image and scan names; a name with only one of the two is rejected. A frame's time is its
/// line of times.txt: in order where it has one line a frame, else the line of the frame number
/// that the name is (a folder holding some frames of a sequence with the sequence's times.txt).
/// Without times.txt frames are `period_s` apart per frame number (per position where the names
/// are not numbers).
/// @throws IoError when the folder or its image_2/ or velodyne/ is missing; ConfigError when
///         the range lies outside the sequence or times.txt fits neither way.
std::vector<FrameSource> list_sequence_frames(const std::filesystem::path& sequence,
                                              const SequenceSelection& selection,
                                              double period_s,
                                              std::vector<RejectedFrame>* rejected);

/// The frames of an image folder and a scan folder (a rig's camera and its LiDAR), paired by
/// file name, with their times from `times_path` where it exists: list_sequence_frames' rules.
/// @throws IoError when a folder is missing; ConfigError as list_sequence_frames.
std::vector<FrameSource> list_folder_frames(const std::filesystem::path& images,
                                            const std::filesystem::path& scans,
                                            const std::filesystem::path& times_path,
                                            const SequenceSelection& selection,
                                            double period_s,
                                            std::vector<RejectedFrame>* rejected);

struct PrepareOptions {
  ImageFeatureOptions image;
  LidarFeatureOptions lidar;
  IcpOptions icp;
  ScanTiming timing;
  bool deskew = true;  ///< de-skew scans that have a neighbour
  /// ... except a scan that is already motion-compensated: its range steps across the sweep's
  /// seam by what de-skewing would add (seam_step_m; `--deskew auto`).
  bool keep_compensated = true;
  int64_t min_points_in_view = 100;  ///< fewer returns in the image at T_start: rejected
  int max_image_side = 8192;         ///< larger images are refused [px]
  int threads = 1;                   ///< frames prepared at once
};

struct FrameMotion {
  std::string name;
  bool deskewed = false;
  double speed_m_s = 0.0;  ///< |v| of the estimated velocity
  double yaw_rate_deg_s = 0.0;
  double icp_rms_m = 0.0;
  double seam_step_m = std::nan("");    ///< of the scan as stored (seam_step_m; NaN: not measured)
  double deskew_step_m = std::nan("");  ///< the step de-skewing would add
  bool compensated = false;  ///< the scan was found motion-compensated already (left as stored)
  std::string note;          ///< why it was not de-skewed
};

struct PreparedFrames {
  std::vector<RefineFrame> frames;
  std::vector<RejectedFrame> rejected;
  std::vector<FrameMotion> motion;
  double features_s = 0.0;  ///< reading and feature extraction, summed over frames (CPU time)
  double motion_s = 0.0;    ///< ICP and de-skewing, summed over frames
};

/// The returns of `scan` that can come into view: one flag per return, set for those in front
/// of the camera that project into the image at T widened by 20 % of its size on every side
/// (the refinement's bounds move points by less). prepare_frames extracts the LiDAR features of
/// these returns alone.
std::vector<uint8_t> view_mask(const Scan& scan,
                               const geometry::Pose& T,
                               const camera::Camera& camera);

/// The pinhole camera of a rectified calibration's K (which names no image size) at the size of
/// the first source image whose header reads (1 x 1 when none does: every frame is then
/// rejected for its image anyway). prepare_frames gives each frame its own image's size.
camera::Camera pinhole_for_sources(const Eigen::Matrix3d& K,
                                   const std::vector<FrameSource>& sources);

/// Reads, checks and prepares every frame; rejected frames are listed with their reason.
/// `camera`: the calibration's camera. A pinhole takes each image's size (a rectified camera's
/// K names none); any other lens model is tied to its image size, and a frame of another size
/// is rejected naming both.
PreparedFrames prepare_frames(const std::vector<FrameSource>& sources,
                              const camera::Camera& camera,
                              const geometry::Pose& T_start,
                              const PrepareOptions& options,
                              const std::function<void(int64_t done)>& progress = {});

/// Frees every prepared frame's features and keeps its name, which is all the outputs need: a
/// command calls it once the refinement is done, before the report reads an image again.
void release_features(PreparedFrames* prepared);

/// The sources of the prepared (used) frames, in their order. @throws InvalidArgument when a
/// prepared frame has no source.
std::vector<FrameSource> used_sources(const std::vector<FrameSource>& sources,
                                      const PreparedFrames& prepared);

}  // namespace calibformer::refine
