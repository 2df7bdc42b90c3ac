#pragma once
/// @file The native rig file, rig.yaml: the cameras of a rig (images, lens, T_cam_lidar), its
/// LiDAR and optional known camera-to-camera transforms (docs/camera_files.md).
///
/// Example:
///   cameras:
///     - name: front
///       images: image_2              # folder, relative to the rig file's folder
///       calib: calib/front.yaml      # any file read_camera_calib reads (camera: picks one of
///                                    # a camchain); or the camera inline:
///     - name: left
///       images: image_3
///       model: equidistant           # pinhole | radtan | equidistant | omni | double_sphere
///       size: [1280, 960]
///       intrinsics: [fx, fy, cx, cy] # optional skew:
///       coeffs: [k1, k2, k3, k4]
///       T_cam_lidar: [[...], [...], [...], [0, 0, 0, 1]]
///   lidar:
///     scans: velodyne
///     format: auto                   # auto | kitti | nuscenes
///     elevation_offset_deg: 0.0
///   pairs:
///     - {from: front, to: left, T_to_from: [[...4x4...]]}
///
/// Every camera needs T_cam_lidar, inline or from its calib: file (not both). Unknown keys are
/// errors. Degrees appear in the file only; the structs hold radians.
#include <filesystem>
#include <string>
#include <vector>

#include "calibformer/geometry/pose.h"
#include "calibformer/io/camera_calib.h"

namespace calibformer::io {

struct RigCamera {
  std::string name;              ///< unique in the rig
  std::filesystem::path images;  ///< image folder, absolute (resolved against the rig's folder)
  CameraCalib calib;             ///< lens and T_cam_lidar (always set in a rig read by read_rig)
  std::filesystem::path calib_file;  ///< the calib: file (absolute), empty when given inline
};

struct RigLidar {
  std::filesystem::path scans;        ///< scan folder, absolute
  std::string format = "auto";        ///< auto | kitti | nuscenes
  double elevation_offset_rad = 0.0;  ///< written as elevation_offset_deg
};

/// A known transform between two cameras of the rig.
struct RigPair {
  std::string from, to;      ///< camera names
  geometry::Pose T_to_from;  ///< maps points from camera `from` to camera `to`
};

struct Rig {
  std::vector<RigCamera> cameras;
  RigLidar lidar;
  std::vector<RigPair> pairs;
};

/// Reads a rig.yaml. Paths are resolved against the file's folder.
/// @throws IoError when it (or a calib: file) cannot be read; FormatError naming the file, the
///         key and the line for: a camera without T_cam_lidar, or with it both inline and in its
///         calib: file; calib: together with inline lens keys; duplicate camera names; a pair
///         naming an unknown camera (or a camera and itself); a non-rigid 4x4 (max |R R^T - I|
///         > 1e-6 or last row not 0 0 0 1); an unknown key (listing the known ones); a missing
///         cameras: or lidar:; an unknown lidar format; a bad calib: file (its own error, with
///         the rig's file and camera in front).
Rig read_rig(const std::filesystem::path& path);

/// Writes `rig` atomically with every camera inline (model, size, intrinsics, skew when not 0,
/// coeffs, T_cam_lidar), so the file needs no other calibration file; folders are written
/// relative to the file's folder where they lie below it, absolute otherwise.
/// read_rig(path) then gives back every field (calib.format kRig, calib.name the camera name,
/// calib_file empty).
/// @throws ConfigError for a rig read_rig would refuse (a camera without T_cam_lidar, an empty
///         or duplicate name, a pair naming an unknown camera, an unknown lidar format); IoError.
void write_rig(const std::filesystem::path& path, const Rig& rig);

}  // namespace calibformer::io
