/// `calibformer project`: overlay of a LiDAR scan on its camera image with a given extrinsic.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/data/image_io.h"
#include "calibformer/data/kitti_calib.h"
#include "calibformer/data/velodyne_io.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/viz/overlay.h"
#include "commands.h"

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

void run_project(const ProjectArgs& a) {
  apply_common_options(a.common);
  const data::KittiCalib calib = data::read_kitti_calib(a.calib);
  const auto points = data::read_velodyne_bin(a.cloud);
  const cv::Mat rgb = data::read_image_rgb(a.image);

  const StartPose start = resolve_start(a.start, calib.T_cam_lidar);
  const geometry::Pose& T_cam_lidar = start.T_cam_lidar;

  const auto* pts = points.data_ptr<float>();
  const int64_t n = points.size(0);
  const auto spec = geometry::full_image_spec(calib.K, rgb.cols, rgb.rows);
  const int64_t in_image = geometry::count_points_in_image(pts, n, T_cam_lidar, spec);
  const int64_t in_rectangle = geometry::count_points_in_rectangle(pts, n, T_cam_lidar, spec);
  const cv::Mat overlay = viz::draw_lidar_overlay(rgb, pts, n, calib.K, T_cam_lidar);
  data::write_image_rgb(a.out, overlay);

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
                  "KITTI calibration: odometry calib.txt, object calib, or raw calib folder")
      ->required();
  add_start_options(cmd, &args->start);
  cmd->add_option("--out", args->out, "Output overlay PNG")->required();
  cmd->add_flag("--json", args->json, "Print point counts and the extrinsic as JSON on stdout");
  add_common_options(cmd, &args->common);
  cmd->callback([args] { run_project(*args); });
}

}  // namespace calibformer::cli
