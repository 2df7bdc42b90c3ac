// The whole chain on a tiny run: synthetic frames -> samples -> training -> checkpoint ->
// evaluator. The run trains on the fixed deviations that the evaluation then uses (a
// memorisation check, not generalisation): it catches any disagreement between how training
// builds T_init / the target and how the evaluator corrects T_init (a wrong side or a missing
// inverse makes the error grow instead of shrink), and a loss or optimiser that does not learn.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "calibformer/config/config_io.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/dataset/loader.h"
#include "calibformer/dataset/sample.h"
#include "calibformer/eval/evaluator.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/synth/dataset_writer.h"
#include "calibformer/synth/randomise.h"
#include "calibformer/train/checkpoint.h"
#include "calibformer/train/trainer.h"

#include "testutil/temp_files.h"

namespace calibformer::train {
namespace {
namespace fs = std::filesystem;

geometry::ErrorSummary summary_of(const std::vector<eval::FrameResult>& frames, bool model) {
  std::vector<geometry::PoseError> errors;
  for (const auto& f : frames) errors.push_back(model ? f.model : f.initial);
  return geometry::summarize_errors(errors);
}

TEST(EndToEndTest, TinyRunOnFixedDeviationsBeatsTheIdentityByAFifth) {
  const fs::path root = testutil::temp_dir() / "synth";
  synth::SynthConfig sc;
  sc.num_sequences = 2;  // preset "synthetic": sequence 00 trains, 01 is the test sequence
  sc.num_frames = 4;
  sc.seed = 5;
  sc.threads = 2;
  synth::write_synth_dataset(sc, root, false);

  const auto split = dataset::split_preset("synthetic", root);
  const auto train_set = dataset::KittiDataset::odometry(root, split.train);
  ASSERT_EQ(train_set.size(), 4u);
  geometry::PerturbationRange range;  // the paper's +-0.5 m / +-5 deg
  const fs::path csv = testutil::temp_dir() / "train_deviations.csv";
  io::write_deviations(csv, io::generate_deviations(4, range, 17));

  auto cfg = config::load_config(testutil::source_dir() / "configs" / "tiny.yaml");
  for (const char* s : {"train.batch_size=4", "train.epochs=40", "train.num_workers=2",
                        "train.schedule=constant", "train.warmup_steps=0", "train.lr=2e-3",
                        "train.checkpoint_every_steps=0", "train.val_every_epochs=1000",
                        "data.photometric=false", "loss.num_points=256", "train.seed=3"}) {
    config::apply_override(cfg, s);
  }
  TrainRunOptions o;
  o.data_root = root;
  o.out_dir = testutil::temp_dir() / "run";
  o.progress = false;
  o.train_perturbations = csv;
  const auto trained = run_training(cfg, o);
  ASSERT_EQ(trained.steps, 40);

  auto loaded = load_model(o.out_dir / "last.pt", torch::kCPU);
  eval::EvalOptions eo;
  eo.input = dataset::input_geometry(loaded.config.input);
  eo.batch_size = 4;
  eval::Evaluator evaluator(loaded.net, eo);
  const auto frames = evaluator.run(
      train_set,
      io::deviations_for_frames(io::read_deviations(csv), train_set.size(), csv.string()));
  const auto initial = summary_of(frames, false), model = summary_of(frames, true);
  EXPECT_LE(model.translation_l2_mean_cm, 0.8 * initial.translation_l2_mean_cm)
      << "initial " << initial.translation_l2_mean_cm << " cm";
  EXPECT_LE(model.geodesic_mean_deg, 0.8 * initial.geodesic_mean_deg)
      << "initial " << initial.geodesic_mean_deg << " deg";
  std::printf("tiny end-to-end: %.2f cm / %.3f deg (identity %.2f cm / %.3f deg)\n",
              model.translation_l2_mean_cm, model.geodesic_mean_deg, initial.translation_l2_mean_cm,
              initial.geodesic_mean_deg);
}

/// A randomised set of 4 sequences x 2 frames whose two training sequences (00, 01) differ in
/// image size: the first seed from 1 on that draws them so.
synth::SynthConfig mixed_size_config() {
  synth::SynthConfig sc;
  sc.num_sequences = 4;  // preset "synthetic": 00 and 01 train, 02 validates, 03 tests
  sc.num_frames = 2;
  sc.threads = 2;
  sc.randomise.enabled = true;
  sc.randomise.sizes = {{160, 120}, {256, 72}};
  for (sc.seed = 1; sc.seed < 100; ++sc.seed) {
    if (synth::draw_rig(sc, 0).camera.width != synth::draw_rig(sc, 1).camera.width) break;
  }
  return sc;
}

TEST(EndToEndTest, RandomisedRigsTrainInMixedSizeBatchesOfOneInputShape) {
  const synth::SynthConfig sc = mixed_size_config();
  const fs::path root = testutil::temp_dir() / "synth_randomised";
  synth::write_synth_dataset(sc, root, false);
  const auto split = dataset::split_preset("synthetic", root);
  const auto train_set = dataset::KittiDataset::odometry(root, split.train);
  ASSERT_EQ(train_set.size(), 4u);
  ASSERT_NE(train_set.sequences()[0].width, train_set.sequences()[1].width);

  auto cfg = config::load_config(testutil::source_dir() / "configs" / "tiny.yaml");
  for (const char* s : {"train.batch_size=4", "train.num_workers=2", "train.warmup_steps=0",
                        "train.checkpoint_every_steps=0", "train.val_every_epochs=1000",
                        "loss.num_points=256", "loss.lambda_match=1.0"}) {
    config::apply_override(cfg, s);
  }
  // One batch holds all four frames, two of each size, in the network's one input shape.
  dataset::SampleOptions so;
  so.input = dataset::input_geometry(cfg.input);
  so.num_loss_points = 256;
  const dataset::SampleMaker maker(&train_set, so);
  dataset::LoaderOptions lo;
  lo.batch_size = 4;
  lo.shuffle = false;
  dataset::BatchLoader loader(&maker, lo);
  loader.start_epoch(0);
  dataset::Batch batch;
  ASSERT_TRUE(loader.next(&batch));
  EXPECT_EQ(batch.camera.sizes(),
            (std::vector<int64_t>{4, 3, cfg.input.net_height, cfg.input.net_width}));
  EXPECT_EQ(batch.lidar.sizes(),
            (std::vector<int64_t>{4, 2, cfg.input.net_height, cfg.input.net_width}));
  EXPECT_TRUE(torch::isfinite(batch.camera).all().item<bool>());

  TrainRunOptions o;  // and the trainer takes them, with the matching loss on
  o.data_root = root;
  o.out_dir = testutil::temp_dir() / "run_randomised";
  o.progress = false;
  o.max_steps = 3;
  const auto trained = run_training(cfg, o);
  EXPECT_EQ(trained.steps, 3);
  EXPECT_TRUE(std::isfinite(trained.last_loss));
}

}  // namespace
}  // namespace calibformer::train
