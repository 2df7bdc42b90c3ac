// Report aggregation against hand-computed values, table.md rows, and the deviation lookup.
#include "calibformer/eval/report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/data/raw_drives.h"
#include "calibformer/eval/evaluator.h"
#include "calibformer/eval/figures.h"
#include "testutil/temp_files.h"

namespace calibformer::eval {
namespace {
using ::testing::HasSubstr;
using ::testing::Not;
constexpr double kDeg = M_PI / 180.0;

geometry::Pose residual(double roll_deg,
                        double pitch_deg,
                        double yaw_deg,
                        const Eigen::Vector3d& t) {
  return geometry::pose_from_rt(
      geometry::rotation_from_euler({roll_deg * kDeg, pitch_deg * kDeg, yaw_deg * kDeg}), t);
}

/// Three frames with residuals E = T_est * T_gt^-1 chosen by hand:
/// 1) roll 6 deg, yaw -8 deg, t = (3, -4, 12) cm; 2) t = (0, 0, -4) cm; 3) exact.
std::vector<FrameResult> known_frames() {
  const geometry::Pose T_gt = residual(-90, 0, -90, {0.06, -0.08, -0.27});
  const geometry::Pose E[3] = {residual(6, 0, -8, {0.03, -0.04, 0.12}),
                               residual(0, 0, 0, {0, 0, -0.04}), geometry::Pose::Identity()};
  std::vector<FrameResult> frames(3);
  for (int i = 0; i < 3; ++i) {
    auto& f = frames[static_cast<size_t>(i)];
    f.index = i;
    f.name = "00/00000" + std::to_string(i);
    f.T_gt = T_gt;
    f.T_init = residual(0, 10, 0, {0.5, 0, 0}) * T_gt;  // pitch 10 deg, x 50 cm
    f.T_est = E[i] * T_gt;
    f.initial = geometry::pose_error(f.T_init, f.T_gt);
    f.model = geometry::pose_error(f.T_est, f.T_gt);
    f.projection_ms = 1.0 + i;
    f.network_ms = 10.0 * (1 + i);
    f.solve_ms = 3.0;
    f.total_ms = 100.0;
    if (i < 2) f.match = {10, 0.5 * (i + 1), 2.0};  // frame 3 has no matched cells
  }
  return frames;
}

RunInfo run_info(double t_m, double r_deg, const std::string& preset = "paper") {
  RunInfo run;
  run.checkpoint = "ckpt.pt";
  run.preset = preset;
  run.split = "test";
  run.dataset_description = "KITTI odometry sequence 00";
  run.max_translation_m = t_m;
  run.max_rotation_deg = r_deg;
  return run;
}
}  // namespace

TEST(ReportTest, MetricsJsonMatchesHandComputedValues) {
  const auto j = nlohmann::json::parse(metrics_json(known_frames(), run_info(0.5, 5)));
  const double tol = 1e-9;
  // |t| per axis: (3, 4, 12), (0, 0, 4), 0 cm -> means 1, 4/3, 16/3; Mean = 23/9.
  EXPECT_NEAR(j["translation_cm"]["x"].get<double>(), 1.0, tol);
  EXPECT_NEAR(j["translation_cm"]["y"].get<double>(), 4.0 / 3, tol);
  EXPECT_NEAR(j["translation_cm"]["z"].get<double>(), 16.0 / 3, tol);
  EXPECT_NEAR(j["translation_cm"]["mean"].get<double>(), 23.0 / 9, tol);
  // ||t||: 13, 4, 0 -> mean 17/3, median 4, p95 (linear) 4 + 0.9 * 9.
  EXPECT_NEAR(j["translation_cm"]["l2_mean"].get<double>(), 17.0 / 3, tol);
  EXPECT_NEAR(j["translation_cm"]["median"].get<double>(), 4.0, tol);
  EXPECT_NEAR(j["translation_cm"]["p95"].get<double>(), 12.1, tol);
  // Euler |roll|, |pitch|, |yaw|: (6, 0, 8) -> means 2, 0, 8/3; Mean = 14/9.
  EXPECT_NEAR(j["rotation_deg"]["roll"].get<double>(), 2.0, tol);
  EXPECT_NEAR(j["rotation_deg"]["pitch"].get<double>(), 0.0, tol);
  EXPECT_NEAR(j["rotation_deg"]["yaw"].get<double>(), 8.0 / 3, tol);
  EXPECT_NEAR(j["rotation_deg"]["mean"].get<double>(), 14.0 / 9, tol);
  // Geodesic angle of Rz(c) Rx(a): trace = cos c + cos c cos a + cos a.
  const double ca = std::cos(6 * kDeg), cc = std::cos(8 * kDeg);
  const double g = std::acos((cc + cc * ca + ca - 1) / 2) / kDeg;
  EXPECT_NEAR(j["rotation_deg"]["geodesic_mean"].get<double>(), g / 3, 1e-7);
  EXPECT_NEAR(j["rotation_deg"]["median"].get<double>(), 0.0, 1e-7);
  EXPECT_NEAR(j["rotation_deg"]["p95"].get<double>(), 0.9 * g, 1e-7);
  EXPECT_NEAR(j["success_rate"]["1cm_0.1deg"].get<double>(), 1.0 / 3, tol);
  EXPECT_NEAR(j["success_rate"]["2cm_0.2deg"].get<double>(), 1.0 / 3, tol);
  EXPECT_NEAR(j["success_rate"]["5cm_0.5deg"].get<double>(), 2.0 / 3, tol);
  EXPECT_NEAR(j["latency_ms"]["projection"].get<double>(), 2.0, tol);
  EXPECT_NEAR(j["latency_ms"]["network"].get<double>(), 20.0, tol);
  EXPECT_NEAR(j["latency_ms"]["flow_solve"].get<double>(), 3.0, tol);
  EXPECT_NEAR(j["latency_ms"]["total"].get<double>(), 100.0, tol);
  // Matching: frames 1-2 (0.5 and 1.0 cells against 2.0).
  EXPECT_EQ(j["matching"]["frames"].get<int>(), 2);
  EXPECT_NEAR(j["matching"]["flow_error_rms_cells"].get<double>(), 0.75, tol);
  EXPECT_NEAR(j["matching"]["true_flow_rms_cells"].get<double>(), 2.0, tol);
  EXPECT_NEAR(j["matching"]["error_ratio"].get<double>(), 0.375, tol);
  EXPECT_FALSE(j["initial"].contains("matching"));
  EXPECT_EQ(j["run"]["flow_solve"].get<std::string>(), "off");
  EXPECT_EQ(j["frames"].get<int>(), 3);
  // Initial: pitch 10 deg, x 50 cm in every frame.
  EXPECT_NEAR(j["initial"]["translation_cm"]["x"].get<double>(), 50.0, 1e-7);
  EXPECT_NEAR(j["initial"]["rotation_deg"]["pitch"].get<double>(), 10.0, 1e-7);
  EXPECT_NEAR(j["initial"]["rotation_deg"]["mean"].get<double>(), 10.0 / 3, 1e-7);
  EXPECT_EQ(j["initial"]["success_rate"]["5cm_0.5deg"].get<double>(), 0.0);
  EXPECT_EQ(j["run"]["checkpoint"].get<std::string>(), "ckpt.pt");
}

TEST(ReportTest, PerFrameCsvHasOneRowPerFrame) {
  const auto csv = per_frame_csv(known_frames());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);
  EXPECT_THAT(csv, HasSubstr("frame,init_x_cm,"));
  EXPECT_THAT(csv, HasSubstr(",qw,qx,qy,qz,"));
  EXPECT_THAT(csv, HasSubstr("00/000000,"));
}

TEST(ReportTest, TableHasThePaperRowsOfTheMatchingDeviation) {
  const auto frames = known_frames();
  const auto t05 = table_markdown(frames, run_info(0.5, 5));
  EXPECT_THAT(t05, HasSubstr("| Method | Translation (cm) Mean | X | Y | Z | Rotation (deg) Mean"));
  EXPECT_THAT(t05, HasSubstr("| LCCNet (paper) | 1.6737 | 1.6695 | 1.3192 | 2.0325 | 0.1576"));
  EXPECT_THAT(t05, HasSubstr("| CalibDepth (paper) | 0.9188"));
  EXPECT_THAT(t05, HasSubstr("| CalibFormer (paper) | 0.8751 | 0.7594 | 0.6027 | 1.2633 | 0.0562"));
  EXPECT_THAT(t05, HasSubstr("flow error 0.750 cells rms against a true flow of 2.000 (ratio "
                             "0.38"));
  EXPECT_THAT(t05, HasSubstr("| This model | 2.5556 | 1.0000 | 1.3333 | 5.3333 | 1.5556"));
  EXPECT_THAT(t05, HasSubstr("KITTI odometry sequence 00"));
  EXPECT_THAT(t05, Not(HasSubstr("CalibRCNN")));
  const auto t025 = table_markdown(frames, run_info(0.25, 10));
  EXPECT_THAT(t025, HasSubstr("| CalibRCNN (paper) | 5.3 | 6.2 | 4.3 | 5.4 | 0.428"));
  EXPECT_THAT(t025, HasSubstr("| CALNet (paper) | 3.03"));
  EXPECT_THAT(t025, HasSubstr("| PSNet (paper) | 3.1"));
  EXPECT_THAT(t025, HasSubstr("| CalibFormer (paper) | 1.1877"));
  EXPECT_THAT(t025, Not(HasSubstr("LCCNet")));
  EXPECT_THAT(table_markdown(frames, run_info(0.5, 5, "raw")),
              HasSubstr("| LCCNet (paper) | 2.4896"));
  EXPECT_THAT(table_markdown(frames, run_info(0.1, 1)), HasSubstr("reports no results"));
}

TEST(DeviationLookupTest, RejectsTooFewRowsNamingFileAndCounts) {
  std::vector<data::Deviation> rows(3);
  for (int i = 0; i < 3; ++i) rows[static_cast<size_t>(i)].frame = i;
  try {
    data::deviations_for_frames(rows, 5, "configs/perturbations/x.csv");
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("configs/perturbations/x.csv"));
    EXPECT_THAT(e.what(), HasSubstr("3 deviation rows"));
    EXPECT_THAT(e.what(), HasSubstr("5 frames"));
  }
  rows[2].dT.translation() = Eigen::Vector3d(0.1, 0, 0);
  const auto dT = data::deviations_for_frames(rows, 3, "x.csv");  // exact count is fine
  EXPECT_DOUBLE_EQ(dT[2].translation().x(), 0.1);
  EXPECT_EQ(data::deviations_for_frames(rows, 2, "x.csv").size(), 2u);  // extra rows are ignored
}

TEST(FiguresTest, EvenlySpacedAndHistogram) {
  EXPECT_EQ(evenly_spaced(10, 3), (std::vector<size_t>{0, 4, 9}));
  EXPECT_EQ(evenly_spaced(10, 1), (std::vector<size_t>{5}));
  EXPECT_EQ(evenly_spaced(2, 3), (std::vector<size_t>{0, 1}));
  HistogramStyle style;
  const cv::Mat h = draw_histogram({0.5, 1.0, 1.0, 7.0}, style);
  EXPECT_EQ(h.cols, style.width);
  EXPECT_EQ(h.type(), CV_8UC3);
}

TEST(RawDrivesTest, ListsDrivesOfTheDayWithoutExcluded) {
  const auto root = testutil::temp_dir() / "raw";
  for (const char* d : {"2011_09_26_drive_0067_sync", "2011_09_26_drive_0001_sync",
                        "2011_09_26_drive_0005_sync", "2011_09_26_drive_0005_extract"}) {
    std::filesystem::create_directories(root / "2011_09_26" / d);
  }
  core::write_file_atomic(root / "2011_09_26" / "calib_cam_to_cam.txt", "");
  EXPECT_EQ(data::raw_generalisation_drives(root),
            (std::vector<std::string>{"2011_09_26_drive_0001", "2011_09_26_drive_0005"}));
  EXPECT_THROW(data::list_raw_drives(root, "2011_10_03"), IoError);
}

}  // namespace calibformer::eval
