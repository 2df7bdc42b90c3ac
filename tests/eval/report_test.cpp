// Report aggregation against hand-computed values, table.md rows, tables.md (the paper's Tables
// I-IV from metrics.json files), and the deviation lookup.
#include "calibformer/eval/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/units.h"
#include "calibformer/dataset/raw_drives.h"
#include "calibformer/eval/evaluator.h"
#include "calibformer/eval/figures.h"
#include "calibformer/eval/paper_tables.h"

#include "io/thrown_message.h"
#include "testutil/temp_files.h"

namespace calibformer::eval {
namespace {
using ::testing::HasSubstr;
using ::testing::Not;

geometry::Pose residual(double roll_deg,
                        double pitch_deg,
                        double yaw_deg,
                        const Eigen::Vector3d& t) {
  return geometry::pose_from_rt(
      geometry::rotation_from_euler(
          {roll_deg * kDegToRad, pitch_deg * kDegToRad, yaw_deg * kDegToRad}),
      t);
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
  const double ca = std::cos(6 * kDegToRad), cc = std::cos(8 * kDegToRad);
  const double g = std::acos((cc + cc * ca + ca - 1) / 2) / kDegToRad;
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
  std::vector<io::Deviation> rows(3);
  for (int i = 0; i < 3; ++i) rows[static_cast<size_t>(i)].frame = i;
  try {
    io::deviations_for_frames(rows, 5, "configs/perturbations/x.csv");
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("configs/perturbations/x.csv"));
    EXPECT_THAT(e.what(), HasSubstr("3 deviation rows"));
    EXPECT_THAT(e.what(), HasSubstr("5 frames"));
  }
  rows[2].dT.translation() = Eigen::Vector3d(0.1, 0, 0);
  const auto dT = io::deviations_for_frames(rows, 3, "x.csv");  // exact count is fine
  EXPECT_DOUBLE_EQ(dT[2].translation().x(), 0.1);
  EXPECT_EQ(io::deviations_for_frames(rows, 2, "x.csv").size(), 2u);  // extra rows are ignored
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
  EXPECT_EQ(dataset::raw_generalisation_drives(root),
            (std::vector<std::string>{"2011_09_26_drive_0001", "2011_09_26_drive_0005"}));
  EXPECT_THROW(dataset::list_raw_drives(root, "2011_10_03"), IoError);
}

namespace {
namespace fs = std::filesystem;

/// Writes NAME/metrics.json under `dir` from known_frames(), its network latency set to
/// `network_ms` so that each table row can be traced to its file.
void write_eval(const fs::path& dir,
                const std::string& name,
                const RunInfo& run,
                double network_ms) {
  auto j = nlohmann::json::parse(metrics_json(known_frames(), run));
  j["latency_ms"]["network"] = network_ms;
  core::write_file_atomic(dir / name / "metrics.json", j.dump(2));
}

/// A fresh eval folder with every evaluation of the reproduction; names[i] has latency 100 + i.
fs::path full_eval_dir(const std::string& leaf) {
  const fs::path dir = testutil::temp_dir() / leaf;
  const auto& names = paper_table_eval_names();
  for (size_t i = 0; i < names.size(); ++i) {
    const RunInfo run = names[i] == "table1_dev025" ? run_info(0.25, 10)
                        : names[i] == "table4_raw"  ? run_info(0.5, 5, "raw")
                                                    : run_info(0.5, 5);
    write_eval(dir, names[i], run, 100.0 + static_cast<double>(i));
  }
  return dir;
}

/// Every markdown table in `md` has the same number of cells in each of its lines.
void expect_rectangular_tables(const std::string& md) {
  std::istringstream in(md);
  std::string line;
  long expected = -1;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '|') {
      expected = -1;
      continue;
    }
    const long pipes = std::count(line.begin(), line.end(), '|');
    if (expected < 0) expected = pipes;
    EXPECT_EQ(pipes, expected) << line;
  }
}
}  // namespace

TEST(PaperTablesTest, EveryRowComesFromItsEvaluationBesideThePapersRow) {
  const fs::path dir = full_eval_dir("tables_full");
  const PaperTables t = paper_tables_markdown(dir);
  EXPECT_EQ(t.measured.size(), 9u);
  EXPECT_TRUE(t.missing.empty());
  const std::string& md = t.markdown;
  expect_rectangular_tables(md);
  // Table I: hand values of known_frames() (model Mean 23/9 cm, 14/9 deg; initial x 50 cm,
  // pitch 10 deg) in both halves, next to the paper's rows of each half.
  const std::string model = "2.5556 | 1.0000 | 1.3333 | 5.3333 | 1.5556 | 2.0000 | 0.0000 | 2.6667";
  EXPECT_THAT(md, HasSubstr("| (+-0.5 m, +-5 deg) | This reproduction | " + model + " |"));
  EXPECT_THAT(md, HasSubstr("| (+-0.5 m, +-5 deg) | Initial deviation | 16.6667 | 50.0000 | "
                            "0.0000 | 0.0000 | 3.3333 | 0.0000 | 10.0000 | 0.0000 |"));
  EXPECT_THAT(md, HasSubstr("| (+-0.25 m, +-10 deg) | This reproduction | 2.5556 |"));
  EXPECT_THAT(md, HasSubstr("| (+-0.25 m, +-10 deg) | PSNet (paper) | 3.1 | 3.8 |"));
  EXPECT_THAT(md, HasSubstr("| (+-0.5 m, +-5 deg) | LCCNet (paper) | 1.6737 |"));
  // Tables II and III: latencies trace each row to its file (names[i] has 100 + i ms).
  EXPECT_THAT(md, HasSubstr("| w/ all modules (paper) | 0.8751 | 0.7594 | 0.6027 | 1.2633 | "
                            "0.0562 | 0.0249 | 0.1041 | 0.0395 | 27.79 |"));
  EXPECT_THAT(md, HasSubstr("| w/ all modules, this reproduction | " + model + " | 101.00 |"));
  EXPECT_THAT(md, HasSubstr("| w/o multi-head correlation, this reproduction | 2.5556 |"));
  EXPECT_THAT(md, HasSubstr("| 2.6667 | 102.00 |\n| w/o swin transformer encoder (paper)"));
  EXPECT_THAT(md, HasSubstr("| w/o swin transformer encoder (paper) | 1.0809 |"));
  EXPECT_THAT(md, HasSubstr("| 2.6667 | 103.00 |\n| w/o transformer architecture (paper)"));
  EXPECT_THAT(md, HasSubstr("| 2.6667 | 104.00 |\n| w/o upsampling (paper)"));
  EXPECT_THAT(md, HasSubstr("| w/o upsampling, this reproduction |"));
  EXPECT_THAT(md, HasSubstr("| 1x, this reproduction | " + model + " | 105.00 |"));
  EXPECT_THAT(md, HasSubstr("| 2.6667 | 106.00 |\n| 4x (paper)"));
  EXPECT_THAT(md, HasSubstr("| 4x, this reproduction | " + model + " | 101.00 |"));
  EXPECT_THAT(md, HasSubstr("| 8x (paper) | 0.8409 |"));
  EXPECT_THAT(md, HasSubstr("| 2.6667 | 107.00 |\n\nMeasured rows:"));
  // Table IV and the sources.
  EXPECT_THAT(md, HasSubstr("| CalibFormer (paper) | 1.1037 |"));
  EXPECT_THAT(md, HasSubstr("| CalibFormer (paper) | 1.1037 | 1.0382 | 0.7043 | 1.5685 | 0.0805 | "
                            "0.0380 | 0.1556 | 0.0479 |\n| This reproduction | 2.5556 |"));
  EXPECT_THAT(md, HasSubstr("- w/o swin transformer encoder: ablation_wo_swin/metrics.json (3 "
                            "frames of KITTI odometry sequence 00, preset paper, split test"));
  EXPECT_THAT(md, HasSubstr("- KITTI raw 2011_09_26: table4_raw/metrics.json (3 frames"));
  EXPECT_THAT(md, HasSubstr("## Table IV."));
  EXPECT_THAT(md, Not(HasSubstr("not measured")));
}

TEST(PaperTablesTest, AMissingEvaluationGivesNotMeasuredRowsAndIsListed) {
  const fs::path dir = testutil::temp_dir() / "tables_partial";
  write_eval(dir, "table1_dev05", run_info(0.5, 5), 27.0);
  const PaperTables t = paper_tables_markdown(dir);
  EXPECT_EQ(t.measured, (std::vector<std::string>{"table1_dev05"}));
  EXPECT_EQ(t.missing.size(), 8u);
  EXPECT_THAT(t.missing, ::testing::Contains("ablation_wo_swin"));
  expect_rectangular_tables(t.markdown);
  EXPECT_THAT(t.markdown, HasSubstr("| w/ all modules, this reproduction | 2.5556 |"));
  EXPECT_THAT(t.markdown, HasSubstr("| w/o swin transformer encoder, this reproduction | not "
                                    "measured |"));
  EXPECT_THAT(t.markdown, HasSubstr("| (+-0.25 m, +-10 deg) | This reproduction | not measured |"));
  EXPECT_THAT(t.markdown, HasSubstr("- KITTI raw 2011_09_26: not measured (no "
                                    "table4_raw/metrics.json)"));
}

TEST(PaperTablesTest, RejectsAnEvaluationOfTheWrongSettingOrFormNamingFileAndField) {
  using testutil::thrown_message;
  {  // Table I's upper half measured at the lower half's deviations.
    const fs::path dir = testutil::temp_dir() / "tables_wrong_dev";
    write_eval(dir, "table1_dev025", run_info(0.5, 5), 1.0);
    const auto msg = thrown_message<FormatError>([&] { paper_tables_markdown(dir); });
    EXPECT_THAT(msg, HasSubstr("table1_dev025/metrics.json"));
    EXPECT_THAT(msg, HasSubstr("are 0.5 / 5, expected 0.25 / 10"));
  }
  {  // Table IV from an odometry evaluation.
    const fs::path dir = testutil::temp_dir() / "tables_wrong_preset";
    write_eval(dir, "table4_raw", run_info(0.5, 5, "paper"), 1.0);
    const auto msg = thrown_message<FormatError>([&] { paper_tables_markdown(dir); });
    EXPECT_THAT(msg, HasSubstr("table4_raw/metrics.json: run.preset is 'paper', expected 'raw'"));
  }
  {  // A field the tables need is missing, or not a number.
    const fs::path dir = testutil::temp_dir() / "tables_missing_field";
    auto j = nlohmann::json::parse(metrics_json(known_frames(), run_info(0.5, 5)));
    j["latency_ms"].erase("network");
    core::write_file_atomic(dir / "ablation_rate2" / "metrics.json", j.dump());
    auto msg = thrown_message<FormatError>([&] { paper_tables_markdown(dir); });
    EXPECT_THAT(msg,
                HasSubstr("ablation_rate2/metrics.json: field 'latency_ms.network' is missing"));
    j["latency_ms"]["network"] = 1.0;
    j["initial"]["rotation_deg"]["yaw"] = "n/a";
    core::write_file_atomic(dir / "ablation_rate2" / "metrics.json", j.dump());
    msg = thrown_message<FormatError>([&] { paper_tables_markdown(dir); });
    EXPECT_THAT(msg, HasSubstr("field 'initial.rotation_deg.yaw' is \"n/a\", expected a number"));
  }
  {  // Not JSON at all (a truncated file).
    const fs::path dir = testutil::temp_dir() / "tables_truncated";
    core::write_file_atomic(dir / "ablation_wo_swin" / "metrics.json", "{\"translation_cm\": {");
    const auto msg = thrown_message<FormatError>([&] { paper_tables_markdown(dir); });
    EXPECT_THAT(msg, HasSubstr("ablation_wo_swin/metrics.json: not valid JSON"));
  }
}

}  // namespace calibformer::eval
