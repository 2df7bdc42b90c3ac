#include "calibformer/synth/synth_sequence.h"

#include "calibformer/core/keyed_rng.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/synth/kitti_rig.h"
#include "calibformer/synth/randomise.h"

namespace calibformer::synth {
namespace {
constexpr uint64_t kMountTag = 0x4D4F554E54ULL;  // "MOUNT"
}  // namespace

geometry::Pose sample_mount(const SynthConfig& config, int64_t sequence) {
  if (config.mount) return *config.mount;
  geometry::PerturbationRange range;
  range.max_translation_m = config.mount_spread_m;
  range.max_rotation_rad = config.mount_spread_rad;
  range.kind = geometry::PerturbationKind::kEulerUniform;
  core::KeyedRng rng(config.seed, {kMountTag, static_cast<uint64_t>(sequence)});
  return geometry::sample_perturbation(range, rng) * kitti_2011_09_26_T_cam_lidar();
}

SynthSequence::SynthSequence(const SynthConfig& config, int64_t sequence)
    : config_(config), sequence_(sequence) {
  config_.validate();
  const double duration = static_cast<double>(config_.num_frames) / config_.frame_rate_hz;
  world_ = generate_street(config_.seed, static_cast<uint64_t>(sequence), duration);
  if (config_.randomise.enabled) {
    draw_ = draw_rig(config_, sequence);
    config_.camera = draw_->camera;
    config_.lidar = draw_->lidar;
    apply_style(*draw_, &world_.scene);
  }
  T_cam_lidar_ = draw_ ? draw_->T_cam_lidar : sample_mount(config_, sequence);
  T_cam2_cam0_ = config_.camera.K ? T_cam2_cam0_baseline()
                                  : T_cam2_cam0(config_.camera.width, config_.camera.height);
  camera_ = synth_camera(config_.camera);
  K_ = camera_.K();
  for (const auto& r : config_.rig_cameras) {
    rig_lenses_.push_back(synth_camera(r.lens, config_.camera.width, config_.camera.height));
    // Turned about the camera's own y axis, its centre c on camera 2's x axis: p = R (p2 - c).
    geometry::Pose T = geometry::Pose::Identity();
    T.linear() = Eigen::AngleAxisd(-r.yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = -(T.linear() * Eigen::Vector3d(r.baseline_m, 0.0, 0.0));
    T_rig_cam_.push_back(T);
  }
}

double SynthSequence::time(int64_t frame) const {
  return static_cast<double>(frame) / config_.frame_rate_hz;
}

geometry::Pose SynthSequence::T_world_lidar(int64_t frame) const {
  return world_.ego.T_world_lidar(time(frame));
}

geometry::Pose SynthSequence::T_world_camera(int64_t frame) const {
  return T_world_lidar(frame) * T_cam_lidar_.inverse();
}

geometry::Pose SynthSequence::kitti_pose(int64_t frame) const {
  if (frame == 0) return geometry::Pose::Identity();  // by definition, without rounding noise
  const geometry::Pose T_world_cam0_first = T_world_camera(0) * T_cam2_cam0_;
  const geometry::Pose T_world_cam0 = T_world_camera(frame) * T_cam2_cam0_;
  return T_world_cam0_first.inverse() * T_world_cam0;
}

FrameKey SynthSequence::key(int64_t frame) const {
  return {config_.seed, static_cast<uint64_t>(sequence_), static_cast<uint64_t>(frame)};
}

SynthFrame SynthSequence::render(int64_t frame, bool colour) const {
  const SceneSnapshot snapshot(world_.scene, time(frame));
  SynthFrame out;
  out.image = render_camera(snapshot, T_world_camera(frame), camera_, config_.camera, key(frame),
                            colour, config_.threads);
  out.scan =
      simulate_lidar(snapshot, T_world_lidar(frame), config_.lidar, key(frame), config_.threads);
  for (size_t i = 0; i < rig_lenses_.size(); ++i) {
    FrameKey k = key(frame);
    k.frame += static_cast<uint64_t>(i + 1) << 32;  // the rig camera's own noise
    out.rig_images.push_back(
        render_camera(snapshot, T_world_camera(frame) * T_rig_cam_[i].inverse(), rig_lenses_[i],
                      config_.camera, k, colour, config_.threads));
  }
  return out;
}

}  // namespace calibformer::synth
