#include "calibformer/synth/randomise.h"

#include <cmath>

#include "calibformer/core/keyed_rng.h"
#include "calibformer/synth/kitti_rig.h"

namespace calibformer::synth {
namespace {

constexpr uint64_t kRandomiseTag = 0x52414E444F4DULL;  // "RANDOM"
constexpr int kMaxOffsetTries = 64;

double draw(core::KeyedRng& rng, const std::array<double, 2>& range) {
  return rng.uniform(range[0], range[1]);
}

/// A pinhole of a drawn size, field of view and principal point, or a lens model's camera.
CameraConfig draw_camera(const RandomiseConfig& r, core::KeyedRng& rng, double* hfov_rad) {
  CameraConfig c;
  const auto& size = r.sizes[rng.uniform_index(r.sizes.size())];
  c.width = size[0];
  c.height = size[1];
  c.lens = r.lenses[rng.uniform_index(r.lenses.size())];
  *hfov_rad = rng.uniform(r.min_hfov_rad, r.max_hfov_rad);
  const double w = static_cast<double>(c.width), h = static_cast<double>(c.height);
  const double f = 0.5 * w / std::tan(0.5 * *hfov_rad);
  const double cx = 0.5 * (w - 1.0) + rng.uniform(-1.0, 1.0) * r.principal_point_spread * w;
  const double cy = 0.5 * (h - 1.0) + rng.uniform(-1.0, 1.0) * r.principal_point_spread * h;
  if (c.lens == camera::LensModel::kPinhole) {
    Eigen::Matrix3d K;
    K << f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0;
    c.K = K;
  } else {
    *hfov_rad = 0.0;  // the lens model's own field of view (synth_camera)
  }
  c.read_noise_dn = draw(rng, r.read_noise_dn);
  c.shot_noise = draw(rng, r.shot_noise);
  c.blur = draw(rng, r.blur);
  c.vignetting = draw(rng, r.vignetting);
  return c;
}

/// The camera centre in the LiDAR frame: uniform in the offset box, within max_offset_m.
Eigen::Vector3d draw_offset(const RandomiseConfig& r, core::KeyedRng& rng) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int i = 0; i < kMaxOffsetTries; ++i) {
    c = {rng.uniform(-r.max_offset_m, r.max_offset_m), rng.uniform(-r.max_offset_m, r.max_offset_m),
         rng.uniform(r.min_offset_z_m, r.max_offset_z_m)};
    if (c.norm() <= r.max_offset_m) return c;
  }
  return c * (r.max_offset_m / c.norm());  // practically never: 64 misses in a row
}

/// Heading (forwards, left, right or backwards, jittered), pitch and roll about the camera's own
/// x and z axes, on top of KITTI's forward-looking mount rotation.
geometry::Pose draw_mount(const RandomiseConfig& r, core::KeyedRng& rng, double* heading_rad) {
  *heading_rad = static_cast<double>(rng.uniform_index(4)) * 0.5 * M_PI;
  *heading_rad =
      std::remainder(*heading_rad + rng.uniform(-1.0, 1.0) * r.view_jitter_rad, 2 * M_PI);
  const double pitch = rng.uniform(-1.0, 1.0) * r.max_pitch_rad;
  const double roll = rng.uniform(-1.0, 1.0) * r.max_roll_rad;
  const Eigen::Matrix3d R_base_lidar_cam = kitti_2011_09_26_T_cam_lidar().linear().transpose();
  const Eigen::Matrix3d R_lidar_cam =
      Eigen::AngleAxisd(*heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      R_base_lidar_cam * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix() *
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d centre = draw_offset(r, rng);
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() = R_lidar_cam.transpose();
  T.translation() = -(R_lidar_cam.transpose() * centre);
  return T;
}

}  // namespace

RigDraw draw_rig(const SynthConfig& config, int64_t sequence) {
  const RandomiseConfig& r = config.randomise;
  r.validate();
  core::KeyedRng rng(config.seed, {kRandomiseTag, static_cast<uint64_t>(sequence)});
  RigDraw d;
  d.camera = draw_camera(r, rng, &d.hfov_rad);
  d.lidar_name = r.lidars[rng.uniform_index(r.lidars.size())];
  d.lidar = lidar_preset(d.lidar_name);
  d.lidar.point_order = config.lidar.point_order;
  d.T_cam_lidar = draw_mount(r, rng, &d.heading_rad);
  d.exposure_gain = draw(rng, r.exposure_gain);
  d.sun_gain = draw(rng, r.sun_gain);
  d.sky_gain = draw(rng, r.sky_gain);
  for (int c = 0; c < 3; ++c) d.style.albedo_gain[c] = static_cast<float>(draw(rng, r.albedo_gain));
  d.style.reflectance_gain = static_cast<float>(draw(rng, r.reflectance_gain));
  return d;
}

void apply_style(const RigDraw& draw, Scene* scene) {
  scene->style = draw.style;
  Lighting& l = scene->lighting;
  l.exposure *= static_cast<float>(draw.exposure_gain);
  l.sun_rgb *= static_cast<float>(draw.sun_gain);
  const auto sky = static_cast<float>(draw.sky_gain);
  l.ambient_rgb *= sky;
  l.sky_zenith *= sky;
  l.sky_horizon *= sky;
}

}  // namespace calibformer::synth
