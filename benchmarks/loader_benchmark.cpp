// Loader samples/s next to training samples/s of a config, measured in the same run.
// Target: the loader at least 3x faster than training.
// Usage: loader_benchmark DATA_ROOT [CONFIG=configs/cpu.yaml] [BATCHES=6]
#include <chrono>
#include <cstdio>
#include <string>

#include <ATen/Parallel.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/threads.h"
#include "calibformer/dataset/loader.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/tensor/device.h"
#include "calibformer/tensor/se3.h"
#include "calibformer/train/losses.h"

namespace {

/// Seconds of `n` training steps (forward, backward, Adam) of a fresh network on batch `b`, after
/// one warm-up step.
double time_training_steps(const calibformer::config::CalibConfig& cfg,
                           const calibformer::dataset::Batch& b,
                           int n) {
  using namespace calibformer;
  model::CalibNet net(cfg.model);
  net->train();
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(cfg.train.lr));
  const auto t_gt = b.target.narrow(1, 0, 3).select(2, 3);
  const auto q_gt = tensor::matrix_to_quaternion(b.target.narrow(1, 0, 3).narrow(2, 0, 3));
  const auto step = [&] {
    opt.zero_grad();
    const auto out = net->forward(b.camera, b.lidar);
    train::calib_loss(cfg.loss, out.translation, out.rotation, t_gt, q_gt, b.points)
        .total.backward();
    opt.step();
  };
  step();  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) step();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calibformer;
  using Clock = std::chrono::steady_clock;
  if (argc < 2) {
    std::fprintf(stderr, "usage: loader_benchmark DATA_ROOT [CONFIG] [BATCHES]\n");
    return 2;
  }
  const std::string config_path = argc > 2 ? argv[2] : "configs/cpu.yaml";
  const int batches = argc > 3 ? std::stoi(argv[3]) : 6;
  auto cfg = config::load_config(config_path);
  config::apply_override(cfg, "train.batch_size=4");
  const auto split = dataset::split_preset("synthetic", argv[1]);
  const auto ds = dataset::KittiDataset::odometry(argv[1], split.train);
  dataset::SampleOptions so;
  so.input = dataset::input_geometry(cfg.input);
  so.num_loss_points = cfg.loss.num_points;
  const dataset::SampleMaker maker(&ds, so);
  dataset::LoaderOptions lo;
  lo.batch_size = cfg.train.batch_size;
  lo.num_workers = static_cast<int>(cfg.train.num_workers);
  dataset::BatchLoader loader(&maker, lo);
  const int n = static_cast<int>(std::min<int64_t>(batches, loader.batches_per_epoch()));
  if (n <= 0) {
    std::fprintf(stderr,
                 "loader_benchmark: %s: the synthetic preset's train split holds no batch of %d "
                 "(it takes every sequence but the last)\n",
                 argv[1], static_cast<int>(lo.batch_size));
    return 2;
  }

  core::tune_allocator();
  tensor::set_num_threads(std::nullopt);
  tensor::set_onednn(tensor::OneDnn::kAuto);  // as `calibformer train` does
  loader.start_epoch(0);
  dataset::Batch b;
  const auto t0 = Clock::now();
  for (int i = 0; i < n && loader.next(&b); ++i) {
  }
  const double load_s = std::chrono::duration<double>(Clock::now() - t0).count();

  const double train_s = time_training_steps(cfg, b, n);
  const double samples = static_cast<double>(n * lo.batch_size);
  std::printf("device: cpu, %d threads, config %s, batch %ld, %d batches\n", at::get_num_threads(),
              config_path.c_str(), static_cast<long>(lo.batch_size), n);
  std::printf("Loader (%d workers): %.2f samples/s\n", lo.num_workers, samples / load_s);
  std::printf("Training step (forward + backward + Adam): %.2f samples/s\n", samples / train_s);
  std::printf("Ratio loader / training = %.1f (target >= 3)\n", train_s / load_s);
  return 0;
}
