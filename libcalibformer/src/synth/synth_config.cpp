#include "calibformer/synth/synth_config.h"

#include <string>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"

namespace calibformer::synth {
namespace {

template <typename T>
void require(bool ok, const std::string& field, T value, const std::string& constraint) {
  if (!ok) throw ConfigError(str(field, " = ", value, ", expected ", constraint));
}

}  // namespace

void CameraConfig::validate() const {
  require(width >= 16 && width <= 8192, "synth.camera.width", width, "in [16, 8192]");
  require(height >= 16 && height <= 8192, "synth.camera.height", height, "in [16, 8192]");
  require(std::isfinite(read_noise_dn) && read_noise_dn >= 0, "synth.camera.read_noise_dn",
          read_noise_dn, ">= 0");
  require(std::isfinite(shot_noise) && shot_noise >= 0, "synth.camera.shot_noise", shot_noise,
          ">= 0");
  require(vignetting >= 0 && vignetting < 1, "synth.camera.vignetting", vignetting, "in [0, 1)");
  require(blur >= 0 && blur <= 1, "synth.camera.blur", blur, "in [0, 1]");
  if (K) {
    const Eigen::Matrix3d& k = *K;
    require(k.allFinite() && k(0, 0) > 0 && k(1, 1) > 0 && k(2, 2) == 1.0 && k(1, 0) == 0 &&
                k(2, 0) == 0 && k(2, 1) == 0,
            "synth.camera.K", "(not a pinhole matrix)",
            "finite, fx, fy > 0, [0 0 1] as its last row and 0 below the diagonal");
  }
}

namespace {

void require_range(const std::array<double, 2>& r, const std::string& field, double lo, double hi) {
  require(std::isfinite(r[0]) && std::isfinite(r[1]) && r[0] >= lo && r[0] <= r[1] && r[1] <= hi,
          field, str("[", r[0], ", ", r[1], "]"), str("lo <= hi within [", lo, ", ", hi, "]"));
}

}  // namespace

void RandomiseConfig::validate() const {
  const std::string f = "synth.randomise.";
  require(!sizes.empty(), f + "sizes", "(empty)", "at least one size");
  for (const auto& s : sizes) {
    require(s[0] >= 16 && s[0] <= 8192 && s[1] >= 16 && s[1] <= 8192, f + "sizes",
            str(s[0], "x", s[1]), "sizes in [16, 8192]");
  }
  require(min_hfov_rad >= 0.1 && min_hfov_rad <= max_hfov_rad && max_hfov_rad < 3.0, f + "hfov_rad",
          str("[", min_hfov_rad, ", ", max_hfov_rad, "]"),
          "0.1 <= min <= max < 3.0 (a pinhole's field of view)");
  require(principal_point_spread >= 0 && principal_point_spread < 0.5, f + "principal_point_spread",
          principal_point_spread, "in [0, 0.5)");
  require(!lenses.empty(), f + "lenses", "(empty)", "at least one lens model");
  require(view_jitter_rad >= 0 && view_jitter_rad <= M_PI / 4, f + "view_jitter_rad",
          view_jitter_rad, "in [0, pi/4]");
  require(max_pitch_rad >= 0 && max_pitch_rad <= 0.5, f + "max_pitch_rad", max_pitch_rad,
          "in [0, 0.5]");
  require(max_roll_rad >= 0 && max_roll_rad <= 0.5, f + "max_roll_rad", max_roll_rad,
          "in [0, 0.5]");
  require(max_offset_m >= 0 && max_offset_m <= 5, f + "max_offset_m", max_offset_m, "in [0, 5]");
  require(min_offset_z_m <= 0 && max_offset_z_m >= 0 && min_offset_z_m > -1.7 &&
              max_offset_z_m <= max_offset_m,
          f + "offset_z_m", str("[", min_offset_z_m, ", ", max_offset_z_m, "]"),
          "min in (-1.7, 0] (above the ground), max in [0, max_offset_m]");
  require(!lidars.empty(), f + "lidars", "(empty)", "at least one lidar_preset name");
  for (const auto& name : lidars) lidar_preset(name);  // throws naming --lidar
  require_range(exposure_gain, f + "exposure_gain", 0.05, 20.0);
  require_range(sun_gain, f + "sun_gain", 0.0, 20.0);
  require_range(sky_gain, f + "sky_gain", 0.0, 20.0);
  require_range(albedo_gain, f + "albedo_gain", 0.0, 5.0);
  require_range(reflectance_gain, f + "reflectance_gain", 0.0, 10.0);
  require_range(read_noise_dn, f + "read_noise_dn", 0.0, 50.0);
  require_range(shot_noise, f + "shot_noise", 0.0, 5.0);
  require_range(blur, f + "blur", 0.0, 1.0);
  require_range(vignetting, f + "vignetting", 0.0, 0.99);
}

PointOrder parse_point_order(const std::string& name) {
  if (name == "ring") return PointOrder::kRing;
  if (name == "azimuth") return PointOrder::kAzimuth;
  if (name == "shuffled") return PointOrder::kShuffled;
  throw ConfigError("--point-order " + name + ": expected ring, azimuth or shuffled");
}

std::string to_string(PointOrder order) {
  switch (order) {
    case PointOrder::kAzimuth:
      return "azimuth";
    case PointOrder::kShuffled:
      return "shuffled";
    case PointOrder::kRing:
      break;
  }
  return "ring";
}

namespace {

/// `beams` evenly spaced from max_deg down to min_deg, as the two blocks of LidarConfig.
LidarConfig uniform_lidar(int64_t beams, double max_deg, double min_deg, int64_t columns) {
  LidarConfig c;
  c.beams = beams;
  c.columns = columns;
  const double step = (max_deg - min_deg) / static_cast<double>(beams - 1);
  c.max_elevation_rad = max_deg * kDegToRad;
  c.min_elevation_rad = min_deg * kDegToRad;
  c.block_split_rad = (max_deg - step * static_cast<double>(beams / 2 - 1)) * kDegToRad;
  return c;
}

}  // namespace

const std::vector<std::string>& lidar_preset_names() {
  static const std::vector<std::string> names{"vlp16", "hdl32", "hdl64", "os128"};
  return names;
}

LidarConfig lidar_preset(const std::string& name) {
  if (name == "vlp16") return uniform_lidar(16, 15.0, -15.0, 1800);
  if (name == "hdl32") return uniform_lidar(32, 10.67, -30.67, 2250);
  if (name == "hdl64") return LidarConfig{};
  if (name == "os128") return uniform_lidar(128, 22.5, -22.5, 2048);
  throw ConfigError("--lidar " + name + ": expected vlp16, hdl32, hdl64 or os128");
}

void LidarConfig::validate() const {
  require(beams >= 2 && beams <= 1024 && beams % 2 == 0, "synth.lidar.beams", beams,
          "an even number in [2, 1024]");
  require(max_elevation_rad < M_PI / 2 && max_elevation_rad > block_split_rad,
          "synth.lidar.max_elevation_rad", max_elevation_rad, "in (block_split_rad, pi/2)");
  require(min_elevation_rad > -M_PI / 2 && min_elevation_rad < block_split_rad,
          "synth.lidar.min_elevation_rad", min_elevation_rad, "in (-pi/2, block_split_rad)");
  require(columns >= 8 && columns <= 100000, "synth.lidar.columns", columns, "in [8, 100000]");
  require(min_range_m >= 0 && min_range_m < max_range_m, "synth.lidar.min_range_m", min_range_m,
          "in [0, max_range_m)");
  require(std::isfinite(max_range_m) && max_range_m <= 1000, "synth.lidar.max_range_m", max_range_m,
          "in (min_range_m, 1000]");
  require(range_noise_m >= 0 && range_noise_m < 1, "synth.lidar.range_noise_m", range_noise_m,
          "in [0, 1)");
  require(dropout >= 0 && dropout < 1, "synth.lidar.dropout", dropout, "in [0, 1)");
  require(detection_energy >= 0 && std::isfinite(detection_energy), "synth.lidar.detection_energy",
          detection_energy, ">= 0");
  require(beam_divergence_rad >= 0 && beam_divergence_rad < 0.1, "synth.lidar.beam_divergence_rad",
          beam_divergence_rad, "in [0, 0.1)");
}

void SynthConfig::validate() const {
  require(num_sequences >= 1 && num_sequences <= 100, "synth.num_sequences", num_sequences,
          "in [1, 100] (sequence folders are named 00..99)");
  require(num_frames >= 1 && num_frames <= 1000000, "synth.num_frames", num_frames,
          "in [1, 1000000] (frame files are named 000000..999999)");
  require(std::isfinite(frame_rate_hz) && frame_rate_hz > 0 && frame_rate_hz <= 1000,
          "synth.frame_rate_hz", frame_rate_hz, "in (0, 1000]");
  require(std::isfinite(mount_spread_m) && mount_spread_m >= 0 && mount_spread_m <= 1,
          "synth.mount_spread_m", mount_spread_m, "in [0, 1]");
  require(std::isfinite(mount_spread_rad) && mount_spread_rad >= 0 && mount_spread_rad <= 0.5,
          "synth.mount_spread_rad", mount_spread_rad, "in [0, 0.5] (about 28.6 deg)");
  require(threads >= 1 && threads <= 1024, "synth.threads", threads, "in [1, 1024]");
  if (mount) {
    const Eigen::Matrix4d m = mount->matrix();
    require(m.allFinite(), "synth.mount", "(non-finite)", "a finite rigid transform");
    require(geometry::orthonormality_error(m.topLeftCorner<3, 3>()) < 1e-6 &&
                m.topLeftCorner<3, 3>().determinant() > 0,
            "synth.mount", "(not a rotation)", "a rotation with |R R^T - I| < 1e-6, det R = +1");
  }
  for (size_t i = 0; i < rig_cameras.size(); ++i) {
    const auto& r = rig_cameras[i];
    const std::string field = str("synth.rig_cameras[", i, "]");
    require(
        !r.name.empty() && r.name != "front" &&
            r.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") == std::string::npos,
        field + ".name", r.name, "a name of [a-z0-9_], not \"front\"");
    require(std::isfinite(r.yaw_rad) && std::fabs(r.yaw_rad) <= M_PI, field + ".yaw_rad", r.yaw_rad,
            "in [-pi, pi]");
    require(std::isfinite(r.baseline_m) && std::fabs(r.baseline_m) <= 10.0, field + ".baseline_m",
            r.baseline_m, "in [-10, 10] m");
    for (size_t j = 0; j < i; ++j) {
      require(rig_cameras[j].name != r.name, field + ".name", r.name, "a name of its own");
    }
  }
  camera.validate();
  lidar.validate();
  if (randomise.enabled) {
    randomise.validate();
    require(!mount && rig_cameras.empty(), "synth.randomise", "with --mount or --rig-camera",
            "either randomised rigs or an explicit mount / rig, not both");
  }
}

}  // namespace calibformer::synth
