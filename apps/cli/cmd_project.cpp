/// `calibformer project`: overlay of a LiDAR scan on its camera image with a given extrinsic.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/io/camera_calib.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/viz/overlay.h"

#include "commands.h"
#include "frame_input.h"

namespace calibformer::cli {
namespace {

struct ProjectArgs {
  CommonOptions common;
  StartOptions start;
  std::string image, cloud, calib, out;
  bool json = false;
};

nlohmann::json pose_json(const geometry::Pose& p) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) {
    rows.push_back({p.matrix()(i, 0), p.matrix()(i, 1), p.matrix()(i, 2), p.matrix()(i, 3)});
  }
  return rows;
}

/// The calibration's camera for an image of cols x rows px and its extrinsic: a KITTI file's
/// pinhole, or a camera file's lens (tied to its image size). @throws ConfigError when a camera
/// file holds no extrinsic and no --init is given; FormatError for an image of another size.
std::pair<camera::Camera, geometry::Pose> read_calibration(const ProjectArgs& a,
                                                           int cols,
                                                           int rows) {
  if (is_kitti_calib(a.calib)) {
    const io::KittiCalib calib = io::read_kitti_calib(a.calib);
    return {camera::Camera::pinhole(calib.K, cols, rows), calib.T_cam_lidar};
  }
  const io::CameraCalib calib = io::read_camera_calib(a.calib);
  io::check_image_size(calib, a.calib, cols, rows, a.image);
  if (!calib.T_cam_lidar && a.start.init.empty()) {
    throw ConfigError(str(a.calib, ": the ", io::to_string(calib.format),
                          " calibration holds no T_cam_lidar: give it with --init FILE"));
  }
  return {calib.camera, calib.T_cam_lidar.value_or(geometry::Pose::Identity())};
}

/// Points in the image: through the lens for a lens model; for a pinhole, by the LiDAR image's
/// pixel-centre rule and by the naive rectangle rule.
std::pair<int64_t, int64_t> points_in_image(const camera::Camera& camera,
                                            const float* pts,
                                            int64_t n,
                                            const geometry::Pose& T) {
  if (camera.is_pinhole()) {
    const auto spec = geometry::full_image_spec(camera.K(), camera.width(), camera.height());
    return {geometry::count_points_in_image(pts, n, T, spec),
            geometry::count_points_in_rectangle(pts, n, T, spec)};
  }
  int64_t in = 0;
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = T * Eigen::Vector3d(pts[4 * i], pts[4 * i + 1], pts[4 * i + 2]);
    Eigen::Vector2d uv;
    if (p.norm() <= 80.0 && camera.project_to_image(p, &uv)) ++in;
  }
  return {in, in};
}

void run_project(const ProjectArgs& a) {
  apply_common_options(a.common);
  const auto points = io::read_velodyne_bin(a.cloud);
  const cv::Mat rgb = io::read_image_rgb(a.image);
  const auto [camera, T_calib] = read_calibration(a, rgb.cols, rgb.rows);

  const StartPose start = resolve_start(a.start, T_calib);
  const geometry::Pose& T_cam_lidar = start.T_cam_lidar;

  const auto* pts = points.data();
  const int64_t n = points.size();
  const auto [in_image, in_rectangle] = points_in_image(camera, pts, n, T_cam_lidar);
  const cv::Mat overlay = viz::draw_lidar_overlay(rgb, pts, n, camera, T_cam_lidar);
  io::write_image_rgb(a.out, overlay);

  if (a.json) {
    nlohmann::json j;
    j["points_total"] = n;
    j["points_in_image"] = in_image;
    j["points_in_image_rectangle"] = in_rectangle;
    j["image_size"] = {rgb.cols, rgb.rows};
    j["extrinsic_source"] = start.source;
    j["T_cam_lidar"] = pose_json(T_cam_lidar);
    j["overlay"] = a.out;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::fprintf(stderr, "%ld of %ld points in the image; overlay written to %s\n",
                 static_cast<long>(in_image), static_cast<long>(n), a.out.c_str());
  }
}

}  // namespace

void register_project(CLI::App& app) {
  auto args = std::make_shared<ProjectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "project", "Project a LiDAR scan into its camera image and write an overlay PNG");
  cmd->add_option("--image", args->image, "Camera image (PNG/JPEG)")->required();
  cmd->add_option("--cloud", args->cloud, "Velodyne scan (.bin)")->required();
  cmd->add_option("--calib", args->calib,
                  "Calibration: KITTI (odometry calib.txt, object calib, raw calib folder) or a "
                  "camera file (ROS, OpenCV, Kalibr, KITTI-360; docs/camera_files.md)")
      ->required();
  add_start_options(cmd, &args->start);
  cmd->add_option("--out", args->out, "Output overlay PNG")->required();
  cmd->add_flag("--json", args->json, "Print point counts and the extrinsic as JSON on stdout");
  add_common_options(cmd, &args->common);
  cmd->callback([args] { run_project(*args); });
}

}  // namespace calibformer::cli
