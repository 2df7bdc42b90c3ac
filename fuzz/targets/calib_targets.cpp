// Fuzz targets of the KITTI calibration readers and the pose JSON reader (fuzz_targets.h).
#include <filesystem>

#include "calibformer/io/kitti_calib.h"
#include "calibformer/geometry/pose.h"
#include "fuzz_targets.h"
#include "target_util.h"

namespace calibformer::fuzz {
namespace fs = std::filesystem;

namespace {
/// What every reader promises of an accepted calibration: finite numbers throughout.
void check_calib(const io::KittiCalib& calib, const char* call) {
  bool finite = calib.K.allFinite() && calib.R0_rect.allFinite() &&
                calib.Tr_velo_to_cam.matrix().allFinite() && calib.T_cam_lidar.matrix().allFinite();
  for (const auto& p : calib.P) finite = finite && p.allFinite();
  expect_result(finite, call, "returned a calibration with non-finite numbers");
}

/// Reads `path` with `reader` and checks the result.
template <typename Reader>
void read_calib(const char* call, Reader&& reader, const fs::path& path) {
  expect_calibformer_errors(call, [&] { check_calib(reader(path), call); });
}
}  // namespace

void odometry_calib(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("odometry_calib") / "calib.txt";
  write_bytes(path, as_text(data, size));
  read_calib("read_kitti_odometry_calib", io::read_kitti_odometry_calib, path);
  read_calib("read_kitti_calib", io::read_kitti_calib, path);
}

void object_calib(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("object_calib") / "000000.txt";
  write_bytes(path, as_text(data, size));
  read_calib("read_kitti_object_calib", io::read_kitti_object_calib, path);
  read_calib("read_kitti_calib", io::read_kitti_calib, path);
}

void raw_calib(const uint8_t* data, size_t size) {
  static const fs::path folder = scratch_dir("raw_calib");
  const auto files = split_files(as_text(data, size), 2);
  write_bytes(folder / "calib_cam_to_cam.txt", files[0]);
  if (files.size() > 1) {
    write_bytes(folder / "calib_velo_to_cam.txt", files[1]);
  } else {
    remove_file(folder / "calib_velo_to_cam.txt");
  }
  read_calib("read_kitti_raw_calib", io::read_kitti_raw_calib, folder);
  read_calib("read_kitti_calib(calib_cam_to_cam.txt)", io::read_kitti_calib,
             folder / "calib_cam_to_cam.txt");
}

void pose_json(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("pose_json") / "pose.json";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_pose_json", [&] {
    const geometry::Pose pose = io::read_pose_json(path);
    expect_result(pose.matrix().allFinite(), "read_pose_json", "returned a non-finite pose");
  });
}

}  // namespace calibformer::fuzz
