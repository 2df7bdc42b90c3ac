// The training loop: exact resume mid-epoch with a non-constant lr, NaN stop, outputs.
#include "calibformer/train/trainer.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <ATen/Parallel.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn/module.h>
#include <torch/serialize/output-archive.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/model/weights.h"
#include "calibformer/train/checkpoint.h"
#include "calibformer/train/schedule.h"

#include "io/thrown_message.h"
#include "testutil/kitti_tree.h"
#include "testutil/temp_files.h"

namespace calibformer::train {
namespace {
namespace fs = std::filesystem;

config::CalibConfig tiny_config() {
  auto cfg = config::load_config(testutil::source_dir() / "configs" / "tiny.yaml");
  for (const char* s :
       {"input.pad_width=128", "input.pad_height=64", "train.batch_size=2", "train.epochs=2",
        "train.num_workers=1", "train.checkpoint_every_steps=0", "train.schedule=cosine",
        "train.lr=1e-3", "loss.num_points=64", "data.max_val_frames=2"}) {
    config::apply_override(cfg, s);
  }
  return cfg;
}

TrainRunOptions options(const fs::path& root, const std::string& out) {
  TrainRunOptions o;
  o.data_root = root;
  o.out_dir = testutil::temp_dir() / out;
  o.progress = false;
  return o;
}

std::vector<torch::Tensor> weights(const fs::path& checkpoint) {
  auto loaded = load_model(checkpoint, torch::kCPU);
  std::vector<torch::Tensor> out;
  for (const auto& p : loaded.net->parameters()) out.push_back(p.detach().clone());
  for (const auto& b : loaded.net->buffers()) out.push_back(b.detach().clone());
  return out;
}
}  // namespace

TEST(ScheduleTest, WarmupCosineAndStep) {
  config::TrainConfig c;
  c.lr = 1.0;
  c.warmup_steps = 10;
  c.min_lr_ratio = 0.1;
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 0, 110, 10), 0.1);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 10, 110, 10), 1.0);
  EXPECT_NEAR(learning_rate_at(c, 60, 110, 10), 0.55, 1e-12);
  EXPECT_NEAR(learning_rate_at(c, 110, 110, 10), 0.1, 1e-12);
  c.schedule = config::LrSchedule::kStep;
  c.warmup_steps = 0;
  c.step_epochs = 2;
  c.step_gamma = 0.5;
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 39, 1000, 10), 0.5);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 40, 1000, 10), 0.25);
}

TEST(LossScalerTest, SkipsInfiniteStepsAndGrows) {
  LossScaler s(8.0, 2);
  auto p = torch::ones({2}, torch::requires_grad());
  (p * 8.0).sum().backward();
  EXPECT_TRUE(s.unscale_and_check({p}));
  EXPECT_TRUE(torch::allclose(p.grad(), torch::ones({2})));
  s.update(true);
  s.update(true);
  EXPECT_DOUBLE_EQ(s.scale(), 16.0);
  p.grad().fill_(std::numeric_limits<float>::infinity());
  EXPECT_FALSE(s.unscale_and_check({p}));
  s.update(false);
  EXPECT_DOUBLE_EQ(s.scale(), 8.0);
}

TEST(TrainerTest, ResumeMidEpochEqualsUninterruptedRun) {
  at::set_num_threads(1);
  const auto root = testutil::make_kitti_tree("resume", 3, 4, 128, 64);
  const auto cfg = tiny_config();
  // Uninterrupted: 2 epochs x 2 batches = 4 steps.
  auto full = options(root, "full");
  const auto a = run_training(cfg, full);
  EXPECT_EQ(a.steps, 4);
  // Interrupted after step 3 (mid-epoch 1), then resumed.
  auto part = options(root, "part");
  part.max_steps = 3;
  const auto b = run_training(cfg, part);
  EXPECT_EQ(b.steps, 3);
  const auto state = load_model(part.out_dir / "last.pt", torch::kCPU).state;
  EXPECT_EQ(state.epoch, 1);
  EXPECT_EQ(state.batch_in_epoch, 1);
  // Resumed at its step budget, a run trains nothing and leaves its checkpoint as it was.
  const std::string saved = core::read_file(part.out_dir / "last.pt");
  part.resume = true;
  EXPECT_EQ(run_training(cfg, part).steps, 3);
  EXPECT_EQ(core::read_file(part.out_dir / "last.pt"), saved);
  part.max_steps.reset();
  const auto c = run_training(cfg, part);
  EXPECT_EQ(c.steps, 4);
  const auto wa = weights(full.out_dir / "last.pt"), wc = weights(part.out_dir / "last.pt");
  ASSERT_EQ(wa.size(), wc.size());
  for (size_t i = 0; i < wa.size(); ++i) EXPECT_TRUE(torch::equal(wa[i], wc[i])) << "tensor " << i;
  // The run folder has its outputs, and the log has one row per step plus validations.
  for (const char* f : {"last.pt", "best.pt", "log.csv", "curves.png", "config.yaml"}) {
    EXPECT_TRUE(fs::exists(part.out_dir / f)) << f;
  }
}

TEST(TrainerTest, MatchLossIsAddedWithItsWeightAndLogged) {
  at::set_num_threads(1);
  const auto root = testutil::make_kitti_tree("match", 2, 4, 128, 64);
  auto cfg = tiny_config();
  config::apply_override(cfg, "loss.lambda_match=0.5");
  // The fixture's KITTI intrinsics (f = 721 px) on 128x64 images: deviations this small keep the
  // flow inside the tiny model's +-2-cell window (stride 4).
  config::apply_override(cfg, "data.max_translation_m=0.02");
  config::apply_override(cfg, "data.max_rotation_deg=0.2");
  auto o = options(root, "match");
  o.max_steps = 2;
  run_training(cfg, o);
  std::istringstream log(core::read_file(o.out_dir / "log.csv"));
  std::string line;
  std::getline(log, line);
  EXPECT_THAT(line, ::testing::EndsWith(",loss_m"));
  int training_rows = 0;
  while (std::getline(log, line)) {
    double v[11];
    long step = 0, epoch = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%ld,%ld,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &step,
                          &epoch, &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8], &v[9], &v[10]),
              11)
        << line;
    if (v[8] >= 0) continue;  // a validation row
    ++training_rows;
    // A fresh correlation is nearly uniform over its D x D = 25 displacements: ~log(25) nats.
    EXPECT_GT(v[10], 1.0) << line;
    EXPECT_LT(v[10], 6.0) << line;
    EXPECT_NEAR(v[3], 2.0 * v[4] + 1.0 * v[5] + 0.5 * v[6] + 0.5 * v[10], 1e-4 * v[3]) << line;
  }
  EXPECT_EQ(training_rows, 2);
}

TEST(TrainerTest, NanLossStopsWithClearMessageAndKeepsCheckpoint) {
  at::set_num_threads(1);
  const auto root = testutil::make_kitti_tree("nan", 2, 4, 128, 64);
  auto cfg = tiny_config();
  config::apply_override(cfg, "train.lr=1e30");
  config::apply_override(cfg, "train.grad_clip_norm=0");
  config::apply_override(cfg, "train.checkpoint_every_steps=1");
  config::apply_override(cfg, "train.epochs=50");
  auto o = options(root, "nan");
  try {
    run_training(cfg, o);
    FAIL() << "expected the loss to diverge";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("the loss is"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("last.pt"));
  }
  EXPECT_NO_THROW(load_model(o.out_dir / "last.pt", torch::kCPU));
}

TEST(TrainerTest, DistributedFlagsAreCheckedBeforeAnyWork) {
  auto cfg = tiny_config();
  config::apply_override(cfg, "train.batch_size=3");
  auto o = options(testutil::temp_dir() / "no_data", "dist_bad");
  o.distributed.world_size = 2;
  try {
    run_training(cfg, o);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("train.batch_size = 3"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("--world-size 2"));
  }
  o.distributed.rank = 2;
  EXPECT_THROW(run_training(cfg, o), ConfigError);
  EXPECT_FALSE(fs::exists(o.out_dir));
}

TEST(TrainerTest, StopLimitsAreCheckedBeforeAnyWork) {
  const auto cfg = tiny_config();
  auto o = options(testutil::temp_dir() / "no_data", "limits_bad");
  const auto message = [&] {
    try {
      run_training(cfg, o);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no ConfigError");
  };
  o.max_minutes = -1.0;
  EXPECT_THAT(message(), ::testing::HasSubstr("--max-minutes -1: expected a finite value >= 0"));
  o.max_minutes = std::nan("");
  EXPECT_THAT(message(), ::testing::HasSubstr("--max-minutes nan"));
  o.max_minutes = 0.0;
  o.max_steps = -1;
  EXPECT_THAT(message(), ::testing::HasSubstr("--max-steps -1: expected >= 0"));
  EXPECT_FALSE(fs::exists(o.out_dir));
}

TEST(CheckpointCheckTest, ArchivesThatAreNotCheckpointsAreRefusedBeforeLibTorchReadsThem) {
  at::set_num_threads(1);
  const auto root = testutil::make_kitti_tree("ckcheck", 3, 4, 128, 64);
  auto o = options(root, "ckcheck");
  o.max_steps = 1;
  run_training(tiny_config(), o);
  const fs::path good = o.out_dir / "last.pt";
  EXPECT_NO_THROW(model::validate_checkpoint_file(good));
  const std::string bytes = core::read_file(good);
  const auto message = [](const fs::path& p) {
    try {
      load_model(p, torch::kCPU);
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("no FormatError");
  };
  // Cut anywhere, the archive loses its directory; a flipped directory offset points nowhere.
  for (const std::size_t keep :
       {std::size_t{0}, std::size_t{100}, bytes.size() / 2, bytes.size() - 1}) {
    const auto cut = testutil::write_temp_file("ckcheck/cut.pt", bytes.substr(0, keep));
    EXPECT_THAT(message(cut), ::testing::HasSubstr("not a valid checkpoint archive")) << keep;
  }
  // A text file, and a folder, named like a checkpoint.
  EXPECT_THAT(message(testutil::write_temp_file("ckcheck/text.pt", "model: resnet\n")),
              ::testing::HasSubstr("not a valid checkpoint archive"));
  fs::create_directories(testutil::temp_dir() / "ckcheck" / "dir.pt");
  EXPECT_THROW(load_model(testutil::temp_dir() / "ckcheck" / "dir.pt", torch::kCPU), IoError);
}

/// A checkpoint of `net`'s weights alone, with `cfg` embedded as its config (whether or not
/// they fit it).
void save_weights_with_config(model::CalibNet& net,
                              const config::CalibConfig& cfg,
                              const fs::path& path) {
  torch::serialize::OutputArchive archive, model_archive;
  net->save(model_archive);
  archive.write(model::kCheckpointModelKey, model_archive);
  archive.write(model::kCheckpointConfigKey, model::text_to_tensor(config::config_to_yaml(cfg)));
  archive.save_to(path.string());
}

TEST(CheckpointCheckTest, WeightsOfAnotherShapeThanTheEmbeddedConfigAreRefused) {
  at::set_num_threads(1);
  // Module::load would rebind each parameter to the file's tensor, whatever its shape.
  const auto cfg = tiny_config();
  auto other = cfg;
  other.model.head.hidden_dim = cfg.model.head.hidden_dim * 2;
  model::CalibNet net(other.model);
  const fs::path path = testutil::temp_dir() / "ckshape.pt";
  save_weights_with_config(net, cfg, path);
  const std::string msg =
      testutil::thrown_message<FormatError>([&] { model::load_trained_model(path, torch::kCPU); });
  EXPECT_THAT(msg, ::testing::HasSubstr(path.string()));
  EXPECT_THAT(msg, ::testing::HasSubstr("the weights do not fit the embedded config"));
  EXPECT_THAT(msg, ::testing::HasSubstr("head"));
}

TEST(CheckpointCheckTest, WeightsWithNaNAreRefusedNamingTheTensor) {
  at::set_num_threads(1);
  const auto cfg = tiny_config();
  model::CalibNet net(cfg.model);
  {
    torch::NoGradGuard no_grad;
    net->named_parameters()[net->named_parameters().keys().back()].fill_(NAN);
  }
  const fs::path path = testutil::temp_dir() / "cknan.pt";
  save_weights_with_config(net, cfg, path);
  EXPECT_THAT(
      testutil::thrown_message<FormatError>([&] { model::load_trained_model(path, torch::kCPU); }),
      ::testing::HasSubstr(path.string() + ": weight '" + net->named_parameters().keys().back() +
                           "' holds NaN or infinite values"));
}

TEST(CheckpointCheckTest, OptimizerStateOfAnotherShapeThanItsParameterIsRefusedOnResume) {
  at::set_num_threads(1);
  const auto cfg = tiny_config();
  torch::manual_seed(3);
  model::CalibNet net(cfg.model);
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(1e-3));
  for (auto& p : net->parameters()) p.mutable_grad() = torch::ones_like(p);
  optimizer.step();  // one step creates every parameter's moments
  const fs::path good = testutil::temp_dir() / "ckadam_good.pt";
  save_checkpoint(good, net, &optimizer, TrainState{}, cfg);
  model::CalibNet fresh(cfg.model);
  torch::optim::Adam fresh_optimizer(fresh->parameters(), torch::optim::AdamOptions(1e-3));
  TrainState state;
  EXPECT_NO_THROW(load_training_state(good, fresh, fresh_optimizer, &state));

  // The second parameter's first moment replaced by one of another shape.
  const torch::Tensor second = net->parameters()[1];
  for (auto& [key, s] : optimizer.state()) {
    auto& adam = static_cast<torch::optim::AdamParamState&>(*s);
    if (adam.exp_avg().sizes() == second.sizes() && adam.exp_avg().numel() > 1) {
      adam.exp_avg(torch::zeros({adam.exp_avg().numel() + 1}));
    }
  }
  const fs::path bad = testutil::temp_dir() / "ckadam_bad.pt";
  save_checkpoint(bad, net, &optimizer, TrainState{}, cfg);
  try {
    load_training_state(bad, fresh, fresh_optimizer, &state);
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(bad.string()));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("optimizer state of parameter"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("does not fit its model"));
  }
}

}  // namespace calibformer::train
