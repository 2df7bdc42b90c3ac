#pragma once
/// @file The fuzz targets: one function per reader of a user's file. Each writes the
/// input bytes to files in a per-process scratch folder and calls the real reader(s).
/// Success and any calibformer::Error (IoError, FormatError, ConfigError) are accepted
/// outcomes; any other exception escaping a reader is a bug in our error handling and is
/// thrown on as UnexpectedException, and so is an accepted result that breaks the reader's
/// contract (non-finite numbers, a wrong shape, a config that does not save and load back as
/// itself, an image size other than its header's). The libFuzzer entries (fuzz/fuzz_*.cpp) turn
/// that into a trap; the replay test (tests/fuzz/replay_test.cpp) into a test failure.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace calibformer::fuzz {

/// A reader let through an exception that is not a calibformer::Error.
class UnexpectedException : public std::runtime_error {
 public:
  explicit UnexpectedException(const std::string& message) : std::runtime_error(message) {}
};

/// Splits multi-file inputs (raw calib, config `base:` chains) into files.
inline constexpr const char* kFileSeparator = "\n====\n";

/// KITTI odometry calib.txt: read_kitti_odometry_calib, then read_kitti_calib (auto-detection).
void odometry_calib(const uint8_t* data, size_t size);
/// KITTI object calib: read_kitti_object_calib, then read_kitti_calib.
void object_calib(const uint8_t* data, size_t size);
/// KITTI raw: the input split at kFileSeparator into calib_cam_to_cam.txt and
/// calib_velo_to_cam.txt (absent without a separator); read_kitti_raw_calib on the folder and
/// read_kitti_calib on calib_cam_to_cam.txt.
void raw_calib(const uint8_t* data, size_t size);
/// read_scan as KITTI (x.bin) and as nuScenes (x.pcd.bin).
void velodyne(const uint8_t* data, size_t size);
/// read_scan of the input as x.pcd and as x.ply (point_cloud_file.h).
void point_cloud(const uint8_t* data, size_t size);
/// read_kitti_poses and read_kitti_times on the same file.
void poses_times(const uint8_t* data, size_t size);
/// read_deviations, then deviations_for_frames on its rows.
void perturbations(const uint8_t* data, size_t size);
/// read_pose_json.
void pose_json(const uint8_t* data, size_t size);
/// read_camera_calib (every camera file format, detected from the content), then
/// read_kalibr_camchain and read_kitti360_perspective (camera 01) on the same file; an accepted
/// camera must round-trip a pixel through unproject and project.
void camera_calib(const uint8_t* data, size_t size);
/// read_rig on rig.yaml (whose camera folders and calib: files need not exist).
void rig(const uint8_t* data, size_t size);
/// load_config on a.yaml of up to three files a.yaml, b.yaml, c.yaml (split at
/// kFileSeparator, so a `base:` chain can be found), and config_from_yaml on the whole input.
void config(const uint8_t* data, size_t size);
/// read_png_size and read_image_rgb on x.png.
void image_header(const uint8_t* data, size_t size);
/// validate_checkpoint_file and, when it passes, open_checkpoint + read_checkpoint_config.
/// In its own source (checkpoint_target.cpp): it needs calibformer::model.
void checkpoint(const uint8_t* data, size_t size);

}  // namespace calibformer::fuzz
