// End-to-end: a tiny CalibNet checkpoint evaluated on a tiny KITTI tree, writing every report file.
#include "calibformer/eval/evaluator.h"

#include <cmath>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/sample.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/eval/report.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/train/checkpoint.h"

#include "testutil/temp_files.h"

namespace calibformer::eval {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

/// One odometry sequence `seq` of `frames` 128x64 images (frame f: colour (20 f + red, 100, 200))
/// and random scans in front of the camera, with the real 2011_09_26 calib.txt fixture.
fs::path make_tree(const std::string& name,
                   int frames,
                   const std::string& seq = "00",
                   int red = 0) {
  const fs::path dir = testutil::temp_dir() / name / "sequences" / seq;
  core::write_file_atomic(dir / "calib.txt",
                          core::read_file(testutil::source_dir() / "tests/fixtures" /
                                          "kitti_odometry_2011_09_26" / "calib.txt"));
  for (int f = 0; f < frames; ++f) {
    char stem[16];
    std::snprintf(stem, sizeof(stem), "%06d", f);
    cv::Mat img(64, 128, CV_8UC3, cv::Scalar(20 * f + red, 100, 200));
    io::write_image_rgb(dir / "image_2" / (std::string(stem) + ".png"), img);
    auto pts = torch::rand({500, 4});
    pts.select(1, 0).mul_(30).add_(5);
    pts.select(1, 1).mul_(10).add_(-5);
    io::write_velodyne_bin(dir / "velodyne" / (std::string(stem) + ".bin"),
                           dataset::point_cloud(pts));
  }
  return testutil::temp_dir() / name;
}

/// Replaces the scans of `root`'s sequence `seq` with points that the camera sees: pixels all
/// over the 128x64 image at depths of 4-30 m (the real calibration's K has its principal point
/// far outside such a small image, so make_tree's scans mostly miss it).
void put_scans_in_view(const fs::path& root, const std::string& seq, int frames) {
  const auto ds = dataset::KittiDataset::odometry(root, {seq});
  const auto& calib = ds.sequence_of(0).calib;
  const geometry::Pose lidar_from_camera = calib.T_cam_lidar.inverse();
  const Eigen::Matrix3d K_inv = calib.K.inverse();
  torch::manual_seed(3);
  for (int f = 0; f < frames; ++f) {
    const auto uvz = torch::rand({3000, 3}, torch::kFloat64);
    auto pts = torch::empty({3000, 4}, torch::kFloat32);
    for (int64_t i = 0; i < 3000; ++i) {
      const double z = 4.0 + 26.0 * uvz[i][2].item<double>();
      const Eigen::Vector3d ray =
          K_inv * Eigen::Vector3d(128.0 * uvz[i][0].item<double>() - 0.5,
                                  64.0 * uvz[i][1].item<double>() - 0.5, 1.0);
      const Eigen::Vector3d p = lidar_from_camera * (z * ray);
      for (int c = 0; c < 3; ++c) pts[i][c] = static_cast<float>(p[c]);
      pts[i][3] = static_cast<float>(i % 7) / 7.0f;
    }
    char stem[16];
    std::snprintf(stem, sizeof(stem), "%06d", f);
    io::write_velodyne_bin(root / "sequences" / seq / "velodyne" / (std::string(stem) + ".bin"),
                           dataset::point_cloud(pts));
  }
}

/// Evaluates `loaded` on `dataset` with the default options, changed by `set(options)`.
template <typename Set>
std::vector<FrameResult> evaluate(const train::LoadedModel& loaded,
                                  const dataset::KittiDataset& dataset,
                                  const std::vector<geometry::Pose>& dT,
                                  const Set& set) {
  EvalOptions options;
  options.input = dataset::input_geometry(loaded.config.input);
  set(options);
  return Evaluator(loaded.net, options).run(dataset, dT);
}

fs::path make_checkpoint() {
  auto cfg = config::load_config(testutil::source_dir() / "configs/tiny.yaml");
  cfg.input.pad_width = 128;  // the tiny tree's images are 128x64
  cfg.input.pad_height = 64;
  cfg.validate();
  torch::manual_seed(0);
  model::CalibNet net(cfg.model);
  const fs::path path = testutil::temp_dir() / "tiny.ckpt";
  train::save_checkpoint(path, net, nullptr, train::TrainState{}, cfg);
  return path;
}
}  // namespace

TEST(EvaluatorTest, TinyModelWritesEveryReportFile) {
  const auto root = make_tree("kitti", 3);
  const auto dataset = dataset::KittiDataset::odometry(root, {"00"});
  auto loaded = train::load_model(make_checkpoint(), torch::kCPU);

  geometry::PerturbationRange range;                       // (+-0.5 m, +-5 deg)
  const auto rows = io::generate_deviations(5, range, 1);  // extra rows are ignored
  EvalOptions options;
  options.input = dataset::input_geometry(loaded.config.input);
  options.batch_size = 2;  // 3 frames: one full and one partial batch
  options.network.iterations = 2;
  Evaluator evaluator(loaded.net, options);
  const auto frames =
      evaluator.run(dataset, io::deviations_for_frames(rows, dataset.size(), "rows"));
  ASSERT_EQ(frames.size(), 3u);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].index, static_cast<int64_t>(i));
    EXPECT_TRUE(frames[i].T_init.isApprox(rows[i].dT * frames[i].T_gt, 1e-12));
    EXPECT_GT(frames[i].initial.translation_l2_cm, 0.0);
    EXPECT_GT(frames[i].network_ms, 0.0);
    EXPECT_GE(frames[i].total_ms, frames[i].network_ms);
  }

  RunInfo run;
  run.checkpoint = "tiny.ckpt";
  run.preset = "paper";
  run.split = "test";
  run.dataset_description = "a tiny synthetic tree";
  run.config_yaml = config::config_to_yaml(loaded.config);
  const fs::path out = testutil::temp_dir() / "report";
  ReportOptions report;
  report.num_overlays = 2;
  write_report(out, frames, run, dataset, report);
  for (const char* f :
       {"metrics.json", "per_frame.csv", "table.md", "histogram_translation.png",
        "histogram_rotation.png", "overlay_00_000000.png", "overlay_00_000002.png"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const auto j = nlohmann::json::parse(core::read_file(out / "metrics.json"));
  EXPECT_EQ(j["frames"].get<int>(), 3);
  EXPECT_GT(j["initial"]["translation_cm"]["mean"].get<double>(), 0.0);
  EXPECT_THAT(core::read_file(out / "table.md"), HasSubstr("CalibFormer (paper)"));
  const cv::Mat strip = io::read_image_rgb(out / "overlay_00_000000.png");
  EXPECT_EQ(strip.cols, 3 * 128);
}

TEST(EvaluatorTest, ImageOffsetPairsEachScanWithALaterImage) {
  const auto root = make_tree("offset", 3);  // frame f's image has colour (20 f, 100, 200)
  const auto dataset = dataset::KittiDataset::odometry(root, {"00"});
  auto loaded = train::load_model(make_checkpoint(), torch::kCPU);
  const auto rows = io::generate_deviations(3, geometry::PerturbationRange{}, 2);
  const auto dT = io::deviations_for_frames(rows, dataset.size(), "rows");
  const auto run_with = [&](int64_t offset) {
    return evaluate(loaded, dataset, dT, [&](EvalOptions& o) { o.image_offset = offset; });
  };
  const auto same = run_with(0), wrapped = run_with(3), shifted = run_with(1);
  double moved = 0;
  for (size_t i = 0; i < same.size(); ++i) {
    EXPECT_TRUE(wrapped[i].T_est.isApprox(same[i].T_est, 1e-12)) << i;  // 3 frames: wraps home
    EXPECT_TRUE(shifted[i].T_init.isApprox(same[i].T_init, 1e-12)) << i;
    moved += (shifted[i].T_est.matrix() - same[i].T_est.matrix()).norm();
  }
  EXPECT_GT(moved, 1e-7);  // the camera input changed, and the model reads it
}

TEST(EvaluatorTest, ImageSequenceOffsetPairsEachScanWithAnotherSequencesImage) {
  // "00" and "01" have the same images, "02" others; every sequence has its own scans.
  for (const auto& [seq, red] : {std::pair{"00", 0}, {"01", 0}, {"02", 7}}) {
    make_tree("seq_offset", 2, seq, red);
  }
  const auto root = testutil::temp_dir() / "seq_offset";
  auto loaded = train::load_model(make_checkpoint(), torch::kCPU);
  const auto rows = io::generate_deviations(4, geometry::PerturbationRange{}, 3);
  const auto run_with = [&](const std::vector<std::string>& seqs, int64_t seq_offset) {
    const auto dataset = dataset::KittiDataset::odometry(root, seqs);
    return evaluate(loaded, dataset, io::deviations_for_frames(rows, dataset.size(), "rows"),
                    [&](EvalOptions& o) { o.image_sequence_offset = seq_offset; });
  };
  // 00 <-> 01 swap identical images: nothing may change.
  const auto same = run_with({"00", "01"}, 0), swapped = run_with({"00", "01"}, 1);
  ASSERT_EQ(swapped.size(), 4u);
  for (size_t i = 0; i < same.size(); ++i) {
    EXPECT_TRUE(swapped[i].T_init.isApprox(same[i].T_init, 1e-12)) << i;
    EXPECT_TRUE(swapped[i].T_est.isApprox(same[i].T_est, 1e-12)) << i;
  }
  // 00 <-> 02 swap different images: the scans keep T_init, the estimates move.
  const auto own = run_with({"00", "02"}, 0), other = run_with({"00", "02"}, 3);
  double moved = 0;
  for (size_t i = 0; i < own.size(); ++i) {
    EXPECT_TRUE(other[i].T_init.isApprox(own[i].T_init, 1e-12)) << i;
    moved += (other[i].T_est.matrix() - own[i].T_est.matrix()).norm();
  }
  EXPECT_GT(moved, 1e-7);
  // An offset that returns every scan to its own sequence is a mistake, not a check.
  EXPECT_THROW(run_with({"00", "02"}, 2), ConfigError);
  EXPECT_THROW(run_with({"00"}, 1), ConfigError);
}

TEST(EvaluatorTest, FlowSolveCorrectsTheNetworksEstimateAndIsTimed) {
  const auto root = make_tree("flow_solve", 2);
  put_scans_in_view(root, "00", 2);
  const auto dataset = dataset::KittiDataset::odometry(root, {"00"});
  auto loaded = train::load_model(make_checkpoint(), torch::kCPU);
  // Small deviations: the tiny model's window (d = 2 cells of 8 px) must hold the true flow.
  geometry::PerturbationRange range;
  range.max_translation_m = 0.05;
  range.max_rotation_rad = 0.5 * M_PI / 180.0;
  const auto rows = io::generate_deviations(2, range, 4);
  const auto dT = io::deviations_for_frames(rows, dataset.size(), "rows");
  const auto run_with = [&](FlowSolve mode) {
    return evaluate(loaded, dataset, dT, [&](EvalOptions& o) { o.network.flow_solve = mode; });
  };
  const auto off = run_with(FlowSolve::kOff), pose = run_with(FlowSolve::kPose),
             translation = run_with(FlowSolve::kTranslation);
  for (size_t i = 0; i < off.size(); ++i) {
    EXPECT_EQ(off[i].solve_ms, 0.0);
    EXPECT_GT(pose[i].solve_ms, 0.0);
    // The untrained model's correlation says something, so the solve moves the estimate...
    EXPECT_GT((pose[i].T_est.matrix() - off[i].T_est.matrix()).norm(), 1e-6) << i;
    // ...and the translation-only solve keeps the network's rotation.
    EXPECT_TRUE(translation[i].T_est.linear().isApprox(off[i].T_est.linear(), 1e-9)) << i;
    EXPECT_GT((translation[i].T_est.translation() - off[i].T_est.translation()).norm(), 1e-9);
    // The matching diagnostic does not depend on the solve (it reads the first pass).
    EXPECT_GT(off[i].match.cells, 0);
    EXPECT_GT(off[i].match.truth_rms_cells, 0.0);
    EXPECT_EQ(pose[i].match.error_rms_cells, off[i].match.error_rms_cells);
  }
  EXPECT_EQ(parse_flow_solve("translation"), FlowSolve::kTranslation);
  EXPECT_EQ(to_string(parse_flow_solve("pose")), "pose");
  EXPECT_THROW(parse_flow_solve("icp"), ConfigError);
}

TEST(EvaluatorTest, HypothesesAverageTheEstimatesFromDeviatedStartingPoints) {
  const auto root = make_tree("hypotheses", 2);
  put_scans_in_view(root, "00", 2);
  const auto dataset = dataset::KittiDataset::odometry(root, {"00"});
  auto loaded = train::load_model(make_checkpoint(), torch::kCPU);
  const auto rows = io::generate_deviations(2, geometry::PerturbationRange{}, 5);
  const auto dT = io::deviations_for_frames(rows, dataset.size(), "rows");
  const int64_t K = 3;
  const auto several =
      evaluate(loaded, dataset, dT, [&](EvalOptions& o) { o.network.hypotheses = K; });
  // By hand: hypothesis k of frame i starts from delta_ik * T_init = (delta_ik * dT_i) * T_gt, so
  // a single-estimate run with the deviations delta_ik * dT_i gives its estimate.
  std::vector<std::vector<geometry::Pose>> estimates(dT.size());
  for (int64_t k = 0; k < K; ++k) {
    std::vector<geometry::Pose> dT_k = dT;
    for (size_t i = 0; i < dT.size(); ++i) {
      if (k > 0) {
        dT_k[i] = geometry::sample_perturbation(default_hypothesis_range(), kHypothesisSeed, i,
                                                static_cast<uint64_t>(k)) *
                  dT[i];
      }
    }
    const auto single = evaluate(loaded, dataset, dT_k, [](EvalOptions&) {});
    for (size_t i = 0; i < dT.size(); ++i) estimates[i].push_back(single[i].T_est);
    if (k == 0) {
      for (size_t i = 0; i < dT.size(); ++i) {
        // The matching diagnostic reads hypothesis 0, i.e. the frame's own T_init.
        EXPECT_NEAR(several[i].match.error_rms_cells, single[i].match.error_rms_cells, 1e-5);
        EXPECT_GT((several[i].T_est.matrix() - single[i].T_est.matrix()).norm(), 1e-7) << i;
      }
    }
  }
  for (size_t i = 0; i < dT.size(); ++i) {
    const geometry::Pose mean = geometry::average_poses(estimates[i]);
    EXPECT_LT((several[i].T_est.translation() - mean.translation()).norm(), 1e-5) << i;
    EXPECT_LT(geometry::geodesic_distance(several[i].T_est.linear(), mean.linear()), 1e-5) << i;
    EXPECT_TRUE(several[i].T_init.isApprox(dT[i] * several[i].T_gt, 1e-12)) << i;
    EXPECT_GT(several[i].projection_ms, 0.0);
  }
}

TEST(EvaluatorTest, ScoresExactlyWhatTheNetworkStageEstimates) {
  // Evaluation has no inference loop of its own: its T_est are inference::NetworkStage's, bit
  // for bit, for the frames and starts it builds.
  const auto root = make_tree("stage", 3);
  put_scans_in_view(root, "00", 3);
  const auto dataset = dataset::KittiDataset::odometry(root, {"00"});
  auto loaded = train::load_model(make_checkpoint(), torch::kCPU);
  const auto rows = io::generate_deviations(3, geometry::PerturbationRange{}, 9);
  const auto dT = io::deviations_for_frames(rows, dataset.size(), "rows");
  const auto evaluated = evaluate(loaded, dataset, dT, [](EvalOptions& o) {
    o.network.iterations = 2;
    o.network.hypotheses = 2;
  });
  inference::NetworkStageOptions so;
  so.iterations = 2;
  so.hypotheses = 2;
  inference::NetworkStage stage(loaded.net, so);
  std::vector<inference::NetworkFrame> frames;
  std::vector<geometry::Pose> starts;
  for (size_t i = 0; i < dataset.size(); ++i) {
    const auto& seq = dataset.sequence_of(i);
    const auto image = dataset::read_network_image(dataset.image_path(i), seq.calib.K,
                                                   dataset::input_geometry(loaded.config.input));
    frames.push_back(inference::load_network_frame(
        image, dataset::points_tensor(io::read_velodyne_bin(dataset.scan_path(i))), i,
        torch::kCPU));
    starts.push_back(dT[i] * seq.calib.T_cam_lidar);
  }
  const auto estimates = stage.run(frames, starts);
  ASSERT_EQ(estimates.size(), evaluated.size());
  for (size_t i = 0; i < estimates.size(); ++i) {
    EXPECT_EQ(estimates[i].T_est.matrix(), evaluated[i].T_est.matrix()) << i;
    EXPECT_EQ(estimates[i].passes, 2);
  }
}

TEST(EvaluatorTest, CompareFlowScoresTheCellsTheMatchingLossTrains) {
  auto truth = torch::zeros({3, 1, 4});
  auto measured = torch::zeros({3, 1, 4});
  // Cells: 0 = (3, 4) measured (0, 4); 1 = (1, 0) measured exactly; 2 = outside the window
  // (d = 4); 3 = no points.
  truth[0][0][0] = 3.0;
  truth[1][0][0] = 4.0;
  measured[1][0][0] = 4.0;
  truth[0][0][1] = 1.0;
  measured[0][0][1] = 1.0;
  truth[0][0][2] = 5.0;
  truth[2][0][0] = truth[2][0][1] = truth[2][0][2] = 7.0;
  truth[0][0][3] = 2.0;
  const auto m = compare_flow(measured, truth, 4);
  EXPECT_EQ(m.cells, 2);
  EXPECT_NEAR(m.error_rms_cells, std::sqrt(9.0 / 2), 1e-12);
  EXPECT_NEAR(m.truth_rms_cells, std::sqrt(26.0 / 2), 1e-12);
  EXPECT_EQ(compare_flow(measured, torch::zeros({3, 1, 4}), 4).cells, 0);
  EXPECT_THROW(compare_flow(measured, torch::zeros({3, 2, 4}), 4), c10::Error);
}

TEST(EvaluatorTest, RejectsBadOptions) {
  EvalOptions options;
  options.batch_size = 0;
  EXPECT_THROW(options.validate(), ConfigError);
  options.batch_size = 1;
  options.network.iterations = 0;
  EXPECT_THROW(options.validate(), ConfigError);
  options.network.iterations = 1000000;  // a typo, days of passes
  EXPECT_THROW(options.validate(), ConfigError);
  options.network.iterations = 1;
  options.image_offset = -1;
  EXPECT_THROW(options.validate(), ConfigError);
  options.image_offset = 0;
  options.image_sequence_offset = -1;
  EXPECT_THROW(options.validate(), ConfigError);
  options.image_sequence_offset = 0;
  options.network.flow_solve_options.iterations = 0;
  EXPECT_THROW(options.validate(), ConfigError);
  options.network.flow_solve_options.iterations = 1;
  options.network.hypotheses = 0;
  EXPECT_THROW(options.validate(), ConfigError);
  options.network.hypotheses = inference::NetworkStageOptions::kMaxHypotheses + 1;
  EXPECT_THROW(options.validate(), ConfigError);
  options.network.hypotheses = 2;
  options.network.hypothesis_range.max_translation_m = -0.1;
  EXPECT_THROW(options.validate(), ConfigError);
  options.network.hypothesis_range = default_hypothesis_range();
  options.validate();
  options.network.flow_solve = FlowSolve::kPose;  // the solve refines one estimate
  EXPECT_THROW(options.validate(), ConfigError);
}

}  // namespace calibformer::eval
