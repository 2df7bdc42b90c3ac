// Each deviation setting's config must let the correlation window see the image motion of its
// largest rotation (docs/model.md, "What the correlation window covers").
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "calibformer/config/config_io.h"

#include "testutil/temp_files.h"

namespace calibformer::config {
namespace {
constexpr double kKittiFocalPx = 721.5377;  // 2011_09_26 P2; other days differ by < 1%

/// Half-width of the window in original-image pixels: d cells x stride x (pad / net).
std::pair<double, double> coverage_px(const CalibConfig& c) {
  const double stride = static_cast<double>(c.model.feature_stride());
  const double d = static_cast<double>(c.model.correlation.max_displacement);
  return {
      d * stride * static_cast<double>(c.input.pad_width) / static_cast<double>(c.input.net_width),
      d * stride * static_cast<double>(c.input.pad_height) /
          static_cast<double>(c.input.net_height)};
}

double rotation_motion_px(const CalibConfig& c) {
  return kKittiFocalPx * std::tan(c.data.max_rotation_deg * M_PI / 180.0);
}
}  // namespace

TEST(CorrelationCoverageTest, DeviationConfigsCoverTheirRotationRange) {
  for (const std::string name :
       {"deviation_t50cm_r5deg.yaml", "deviation_t25cm_r10deg.yaml", "cpu.yaml"}) {
    const auto cfg = load_config(testutil::source_dir() / "configs" / name);
    const auto [h, v] = coverage_px(cfg);
    const double need = rotation_motion_px(cfg);
    EXPECT_GE(h, need) << name << ": horizontal window " << h << " px < " << need << " px";
    EXPECT_GE(v, need) << name << ": vertical window " << v << " px < " << need << " px";
  }
}

TEST(CorrelationCoverageTest, PaperWindowIsShortVerticallyAsDocumented) {
  // The paper's d = 4 at stride 8: +-80 x +-48 px, short of the 63 px of 5 deg pitch.
  const auto cfg = load_config(testutil::source_dir() / "configs" / "paper.yaml");
  const auto [h, v] = coverage_px(cfg);
  EXPECT_NEAR(h, 80.0, 1e-9);
  EXPECT_NEAR(v, 48.0, 1e-9);
  EXPECT_LT(v, rotation_motion_px(cfg));
}

}  // namespace calibformer::config
