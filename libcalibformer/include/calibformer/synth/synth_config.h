#pragma once
/// @file Parameters of the synthetic dataset generator (`calibformer synth`).
/// Example:
///   synth::SynthConfig cfg;
///   cfg.num_sequences = 1; cfg.num_frames = 3; cfg.camera.width = 416; cfg.camera.height = 128;
///   cfg.validate();
///   synth::write_synth_dataset(cfg, "/tmp/synth");
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::synth {

/// Pinhole camera 2 (image_2). Intrinsics are KITTI 2011_09_26's P_rect_02, scaled by
/// width / 1241 and height / 376 when the size differs from the default.
/// With a lens model other than pinhole the camera is synth_camera()'s lens of that model
/// (kitti_rig.h), rendered through its unprojection, one ray per pixel.
struct CameraConfig {
  int64_t width = 1241;                                  ///< [px]
  int64_t height = 376;                                  ///< [px]
  camera::LensModel lens = camera::LensModel::kPinhole;  ///< `--camera-model`
  double read_noise_dn = 1.8;  ///< sensor read noise, standard deviation [8-bit DN]
  double shot_noise = 0.12;    ///< shot noise: sigma = shot_noise * sqrt(DN)
  double vignetting = 0.22;    ///< brightness loss in the image corners, in [0, 1)
  double blur = 0.5;           ///< weight of the 3x3 binomial blur mixed into each pixel, [0, 1]
  /// Explicit pinhole intrinsics (domain randomisation); unset: KITTI's, scaled to the size.
  std::optional<Eigen::Matrix3d> K;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// How a simulated scan is stored: ring by ring (KITTI's order), in firing (azimuth) order with
/// the beams of one azimuth together (nuScenes' order), or shuffled. Only the order differs.
enum class PointOrder : uint8_t { kRing = 0, kAzimuth = 1, kShuffled = 2 };
/// "ring" | "azimuth" | "shuffled". @throws ConfigError naming --point-order.
PointOrder parse_point_order(const std::string& name);
std::string to_string(PointOrder order);

/// Spinning LiDAR; the defaults model the Velodyne HDL-64E (KITTI's): two blocks of beams,
/// the upper half evenly from max_elevation to block_split, the lower half from just below
/// block_split to min_elevation. lidar_preset() gives the other sensors.
struct LidarConfig {
  int64_t beams = 64;
  double max_elevation_rad = 2.0 * M_PI / 180.0;
  double block_split_rad = -8.33 * M_PI / 180.0;  ///< lowest beam of the upper block
  double min_elevation_rad = -24.9 * M_PI / 180.0;
  int64_t columns = 2083;  ///< azimuth steps per revolution (0.1728 deg, HDL-64E at 10 Hz)
  double min_range_m = 0.9;
  double max_range_m = 120.0;
  double range_noise_m = 0.01;     ///< standard deviation of the range error [m]
  double dropout = 0.02;           ///< probability of a lost return on any surface
  double detection_energy = 2e-4;  ///< weak-return scale: P(detect) = 1 - exp(-E / this), with
                                   ///< E = reflectance * cos(incidence) / (range / 20 m)^2
  double beam_divergence_rad = 0.002;
  PointOrder point_order = PointOrder::kRing;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// The sensors of `calibformer synth --lidar` (docs/synth.md "LiDARs"), at 10 Hz:
/// - vlp16: Velodyne VLP-16, 16 beams every 2 deg over +-15 deg, 1800 columns (0.2 deg);
/// - hdl32: Velodyne HDL-32E, 32 beams every 1.33 deg from +10.67 to -30.67 deg, 2250 columns
///   (0.16 deg);
/// - hdl64: Velodyne HDL-64E, LidarConfig's defaults (KITTI);
/// - os128: Ouster OS1-128, 128 beams evenly over +-22.5 deg (0.354 deg), 2048 columns.
/// The others keep the HDL-64E's range, noise and dropout.
LidarConfig lidar_preset(const std::string& name);
/// The names lidar_preset takes.
const std::vector<std::string>& lidar_preset_names();

/// A further camera of a synthetic rig (`calibformer synth --rig-camera
/// NAME:MODEL:YAW_DEG[:BASELINE_M]`): camera 2 turned by `yaw_rad` about its own vertical (y)
/// axis, its centre `baseline_m` along camera 2's x axis (a stereo partner: 0.54 m, KITTI's),
/// with camera 2's size and the lens synth_camera() gives `lens`. Its images go to image_NAME/.
struct RigCameraConfig {
  std::string name;  ///< [a-z0-9_], not "front"
  camera::LensModel lens = camera::LensModel::kPinhole;
  double yaw_rad = 0.0;     ///< positive turns it to the right (camera x), in [-pi, pi]
  double baseline_m = 0.0;  ///< positive: to the right of camera 2 [m], |baseline| <= 10 m
};

/// Domain randomisation (`calibformer synth --randomise`, docs/synth.md "Domain randomisation"):
/// each sequence draws its own rig and scene style from these ranges, keyed on (seed, sequence).
/// Off by default, so that a seed gives the bytes it always gave.
struct RandomiseConfig {
  bool enabled = false;
  // Cameras: a pinhole of a drawn size, horizontal field of view and principal point.
  std::vector<std::array<int64_t, 2>> sizes = {{640, 480},  {1241, 376}, {1280, 720},
                                               {1408, 376}, {1600, 900}, {1920, 1080}};
  double min_hfov_rad = 40.0 * M_PI / 180.0;
  double max_hfov_rad = 110.0 * M_PI / 180.0;
  double principal_point_spread = 0.15;  ///< cx, cy within +-this x (width, height) of the centre
  /// Lens models drawn from (uniformly). A model other than pinhole keeps synth_camera()'s lens
  /// of that model (its own field of view) and writes camchain.yaml, which the training loader
  /// does not read: the default is pinhole only.
  std::vector<camera::LensModel> lenses = {camera::LensModel::kPinhole};
  // Mounts: the camera looks forwards, left, right or backwards (equally likely), turned by up to
  // view_jitter_rad more, pitched and rolled; its centre lies in the LiDAR frame inside
  // [-max_offset, max_offset] on x and y and [min_offset_z, max_offset_z] on z, within
  // max_offset_m of the LiDAR.
  double view_jitter_rad = 20.0 * M_PI / 180.0;
  double max_pitch_rad = 10.0 * M_PI / 180.0;
  double max_roll_rad = 5.0 * M_PI / 180.0;
  double max_offset_m = 1.5;
  double min_offset_z_m = -1.0;  ///< the camera stays above 0.73 m (LiDAR at 1.73 m)
  double max_offset_z_m = 0.3;
  // LiDARs: one of lidar_preset()'s sensors (beams and vertical field of view).
  std::vector<std::string> lidars = {"vlp16", "hdl32", "hdl64", "os128"};
  // Scenes and image formation: each drawn uniformly in [lo, hi].
  std::array<double, 2> exposure_gain = {0.6, 1.6};     ///< on top of the street's own exposure
  std::array<double, 2> sun_gain = {0.5, 1.5};          ///< direct sunlight
  std::array<double, 2> sky_gain = {0.6, 1.4};          ///< sky colour and ambient light
  std::array<double, 2> albedo_gain = {0.7, 1.3};       ///< per colour channel, every surface
  std::array<double, 2> reflectance_gain = {0.5, 1.5};  ///< LiDAR reflectance, clamped to 1
  std::array<double, 2> read_noise_dn = {0.5, 4.0};
  std::array<double, 2> shot_noise = {0.05, 0.3};
  std::array<double, 2> blur = {0.0, 1.0};
  std::array<double, 2> vignetting = {0.0, 0.45};
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// The whole dataset. The true T_cam_lidar of sequence s is dT_s * T_base with dT_s drawn by
/// geometry::sample_perturbation (Euler, per-axis bounds) from KeyedRng(seed, {tag, s}), unless
/// `mount` fixes it for every sequence.
struct SynthConfig {
  int64_t num_sequences = 2;
  int64_t num_frames = 20;  ///< frames per sequence
  uint64_t seed = 0;
  double frame_rate_hz = 10.0;
  CameraConfig camera;
  LidarConfig lidar;
  double mount_spread_m = 0.05;  ///< per-axis translation bound of the mount deviation [m]
  double mount_spread_rad = 2.0 * M_PI / 180.0;  ///< per-axis Euler bound [rad]
  std::optional<geometry::Pose> mount;  ///< explicit T_cam_lidar (LiDAR -> rectified camera 2)
  int threads = 1;                      ///< worker threads; never changes the output bytes
  /// Further cameras of a rig; each sequence then holds rig.yaml (camera 2 is "front").
  std::vector<RigCameraConfig> rig_cameras;
  /// Per-sequence rigs and scene styles (replaces camera, lidar and the mount sampling).
  RandomiseConfig randomise;
  /// @throws ConfigError e.g. "synth.num_frames = 0, expected >= 1".
  void validate() const;
};

}  // namespace calibformer::synth
