#include "calibformer/synth/synth_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

namespace calibformer::synth {
namespace {

using ::testing::HasSubstr;

std::string validate_message(const SynthConfig& cfg) {
  try {
    cfg.validate();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SynthConfigTest, DefaultsAreValid) {
  const SynthConfig cfg;
  EXPECT_NO_THROW(cfg.validate());
  EXPECT_EQ(cfg.camera.width, 1241);
  EXPECT_EQ(cfg.camera.height, 376);
  EXPECT_EQ(cfg.lidar.beams, 64);
}

TEST(SynthConfigTest, EachConstraintNamesItsField) {
  const std::vector<std::pair<std::function<void(SynthConfig&)>, std::string>> cases = {
      {[](SynthConfig& c) { c.num_frames = 0; }, "synth.num_frames = 0"},
      {[](SynthConfig& c) { c.num_sequences = 101; }, "synth.num_sequences = 101"},
      {[](SynthConfig& c) { c.frame_rate_hz = -1; }, "synth.frame_rate_hz"},
      {[](SynthConfig& c) { c.mount_spread_m = -0.1; }, "synth.mount_spread_m"},
      {[](SynthConfig& c) { c.mount_spread_rad = 1.0; }, "synth.mount_spread_rad"},
      {[](SynthConfig& c) { c.threads = 0; }, "synth.threads = 0"},
      {[](SynthConfig& c) { c.camera.width = 4; }, "synth.camera.width = 4"},
      {[](SynthConfig& c) { c.camera.height = 0; }, "synth.camera.height = 0"},
      {[](SynthConfig& c) { c.camera.vignetting = 1.0; }, "synth.camera.vignetting"},
      {[](SynthConfig& c) { c.lidar.beams = 63; }, "synth.lidar.beams = 63"},
      {[](SynthConfig& c) { c.lidar.columns = 2; }, "synth.lidar.columns = 2"},
      {[](SynthConfig& c) { c.lidar.max_range_m = 0.5; }, "synth.lidar.min_range_m"},
      {[](SynthConfig& c) { c.lidar.dropout = 1.0; }, "synth.lidar.dropout"},
      {[](SynthConfig& c) { c.lidar.min_elevation_rad = 0.0; }, "synth.lidar.min_elevation_rad"},
      {[](SynthConfig& c) {
         c.rig_cameras = {{"right", camera::LensModel::kPinhole, 0.0, 20.0}};
       },
       "synth.rig_cameras[0].baseline_m = 20"},
  };
  for (const auto& [mutate, expected] : cases) {
    SynthConfig cfg;
    mutate(cfg);
    EXPECT_THAT(validate_message(cfg), HasSubstr(expected));
  }
}

TEST(SynthConfigTest, RejectsANonRigidMount) {
  SynthConfig cfg;
  geometry::Pose m = geometry::Pose::Identity();
  m.linear()(0, 0) = 1.5;
  cfg.mount = m;
  EXPECT_THAT(validate_message(cfg), HasSubstr("synth.mount"));
}

}  // namespace
}  // namespace calibformer::synth
