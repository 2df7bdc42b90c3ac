// Fuzz targets of the KITTI calibration readers and the pose JSON reader (fuzz_targets.h).
#include <filesystem>

#include "calibformer/geometry/pose.h"
#include "calibformer/io/camera_calib.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/rig.h"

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

namespace {
/// A camera's contract: finite intrinsics, and the principal point's ray projects back to it.
void check_camera(const camera::Camera& cam, const char* call) {
  expect_result(cam.K().allFinite() && cam.width() > 0 && cam.height() > 0, call,
                "returned a camera with non-finite intrinsics or no size");
  Eigen::Vector3d ray;
  const Eigen::Vector2d centre(cam.cx(), cam.cy());
  if (!cam.unproject(centre, &ray)) return;  // a principal point outside the field of view
  Eigen::Vector2d uv;
  expect_result(cam.project(ray, &uv) && (uv - centre).norm() < 1e-6, call,
                "returned a camera whose principal point does not round-trip");
}
}  // namespace

void camera_calib(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("camera_calib") / "camera.yaml";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_camera_calib", [&] {
    const io::CameraCalib c = io::read_camera_calib(path);
    check_camera(c.camera, "read_camera_calib");
    if (c.T_cam_lidar) {
      expect_result(c.T_cam_lidar->matrix().allFinite(), "read_camera_calib",
                    "returned a non-finite T_cam_lidar");
    }
  });
  expect_calibformer_errors("read_kalibr_camchain", [&] {
    for (const auto& c : io::read_kalibr_camchain(path).cameras) {
      check_camera(c.camera, "read_kalibr_camchain");
    }
  });
  expect_calibformer_errors("read_kitti360_perspective", [&] {
    check_camera(io::read_kitti360_perspective(path, "01").camera, "read_kitti360_perspective");
  });
}

void rig(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("rig") / "rig.yaml";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_rig", [&] {
    for (const auto& cam : io::read_rig(path).cameras) {
      check_camera(cam.calib.camera, "read_rig");
      expect_result(cam.calib.T_cam_lidar.has_value(), "read_rig",
                    "returned a camera without T_cam_lidar");
    }
  });
}

}  // namespace calibformer::fuzz
