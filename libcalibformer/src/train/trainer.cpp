#include "calibformer/train/trainer.h"

#include <chrono>
#include <cmath>

#include <c10/util/StringUtil.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/version.h>

#include "autocast_guard.h"
#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/progress.h"
#include "calibformer/data/loader.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/geometry/se3.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/train/checkpoint.h"
#include "calibformer/train/losses.h"
#include "calibformer/train/schedule.h"
#include "training_log.h"

namespace calibformer::train {
namespace fs = std::filesystem;
namespace {
using Clock = std::chrono::steady_clock;
constexpr uint64_t kValidationEpochKey = 0xFA11DA7Eull;  // fixed: same val deviations every time

data::SampleOptions sample_options(const config::CalibConfig& cfg, bool training) {
  data::SampleOptions o;
  o.input = data::input_geometry(cfg.input);
  o.deviation.max_translation_m = cfg.data.max_translation_m;
  o.deviation.max_rotation_rad = cfg.data.max_rotation_deg * M_PI / 180.0;
  o.deviation.kind = cfg.data.sampler == "axis_angle" ? geometry::PerturbationKind::kAxisAngle
                                                      : geometry::PerturbationKind::kEulerUniform;
  o.photometric.enabled = training && cfg.data.photometric;
  o.photometric.brightness = cfg.data.brightness;
  o.photometric.contrast = cfg.data.contrast;
  o.photometric.saturation = cfg.data.saturation;
  o.num_loss_points = cfg.loss.num_points;
  o.seed = static_cast<uint64_t>(cfg.train.seed);
  return o;
}

struct Datasets {
  data::KittiDataset train, val;
};

Datasets build_datasets(const config::CalibConfig& cfg, const TrainRunOptions& o) {
  const auto split = data::split_preset(o.preset, o.data_root);
  if (split.train.empty()) {
    throw ConfigError(c10::str("--preset ", o.preset, ": no training sequences under '",
                               o.data_root.string(), "'"));
  }
  Datasets d{data::KittiDataset::odometry(o.data_root, split.train), {}};
  if (split.val_is_slice) {
    const double cut = 1.0 - cfg.data.val_fraction;
    d.val = d.train.slice_fraction(cut, 1.0);
    d.train = d.train.slice_fraction(0.0, cut);
  } else if (!split.val.empty()) {
    d.val = data::KittiDataset::odometry(o.data_root, split.val);
  }
  return d;
}

/// Mean translation L2 [cm] and geodesic [deg] of the model on (at most max_frames) val frames.
std::pair<double, double> validate(model::CalibNet& net, const data::SampleMaker& maker,
                                   int64_t max_frames, int64_t batch_size,
                                   const torch::Device& device) {
  const auto n = static_cast<int64_t>(maker.dataset().size());
  if (n == 0) return {-1.0, -1.0};
  const int64_t count = std::min(n, max_frames);
  torch::NoGradGuard no_grad;
  net->eval();
  std::vector<geometry::PoseError> errors;
  for (int64_t begin = 0; begin < count; begin += batch_size) {
    std::vector<data::Sample> samples;
    for (int64_t k = begin; k < std::min(count, begin + batch_size); ++k) {
      samples.push_back(maker.make(static_cast<size_t>(k * n / count), kValidationEpochKey));
    }
    const auto batch = data::collate(samples).to(device);
    const auto out = net->forward(batch.camera, batch.lidar);
    const auto T_est = model::correct_extrinsic(model::prediction_to_pose(out).to(torch::kFloat64),
                                                batch.T_init).cpu();
    for (int64_t b = 0; b < T_est.size(0); ++b) {
      errors.push_back(geometry::pose_error(geometry::pose_from_tensor(T_est[b]),
                                            geometry::pose_from_tensor(batch.T_cam_lidar[b].cpu())));
    }
  }
  net->train();
  const auto s = geometry::summarize_errors(errors);
  return {s.translation_l2_mean_cm, s.geodesic_mean_deg};
}

void set_lr(torch::optim::Adam& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  }
}
}  // namespace

double validation_score(double translation_l2_cm, double geodesic_deg) {
  return translation_l2_cm + 10.0 * geodesic_deg;
}

TrainSummary run_training(const config::CalibConfig& cfg_in, const TrainRunOptions& o) {
  config::CalibConfig cfg = cfg_in;
  cfg.validate();
  if (cfg.train.amp && !o.device.is_cuda()) {
    throw ConfigError("train.amp = true needs --device cuda (mixed precision is CUDA only)");
  }
  const Datasets ds = build_datasets(cfg, o);
  const data::SampleMaker train_maker(&ds.train, sample_options(cfg, true));
  const data::SampleMaker val_maker(&ds.val, sample_options(cfg, false));
  data::LoaderOptions lo;
  lo.batch_size = cfg.train.batch_size;
  lo.num_workers = static_cast<int>(cfg.train.num_workers);
  lo.prefetch = cfg.train.prefetch;
  data::BatchLoader loader(&train_maker, lo);
  const int64_t per_epoch = loader.batches_per_epoch();
  if (per_epoch == 0) {
    throw ConfigError(c10::str("train.batch_size = ", cfg.train.batch_size, " exceeds the ",
                               ds.train.size(), " training frames"));
  }
  const int64_t total_steps = per_epoch * cfg.train.epochs;

  torch::manual_seed(static_cast<uint64_t>(cfg.train.seed));
  model::CalibNet net(cfg.model);
  net->to(o.device);
  net->train();
  torch::optim::Adam optimizer(net->parameters(),
                               torch::optim::AdamOptions(cfg.train.lr).weight_decay(cfg.train.weight_decay));
  TrainState state;
  state.lr = learning_rate_at(cfg.train, 0, total_steps, per_epoch);
  const fs::path last = o.out_dir / "last.pt", best = o.out_dir / "best.pt";
  fs::create_directories(o.out_dir);
  if (o.resume && fs::exists(last)) {
    load_training_state(last, net, optimizer, &state);
    net->to(o.device);
  }
  config::save_config(cfg, o.out_dir / "config.yaml");
  detail::TrainingLog log(o.out_dir, state.step, o.resume);
  LossScaler scaler(state.loss_scale);

  TrainSummary summary;
  const auto start = Clock::now();
  const double elapsed_before = state.elapsed_s;
  const auto elapsed = [&] { return elapsed_before + std::chrono::duration<double>(Clock::now() - start).count(); };
  const auto save = [&](const fs::path& path) {
    state.loss_scale = scaler.scale();
    state.elapsed_s = elapsed();
    save_checkpoint(path, net, &optimizer, state, cfg);
  };
  core::ProgressBar bar("train", total_steps, "step");
  const auto params = net->parameters();
  int64_t samples_done = 0;
  const auto t_rate = Clock::now();
  bool stop = false;
  while (state.epoch < cfg.train.epochs && !stop) {
    loader.start_epoch(static_cast<uint64_t>(state.epoch), state.batch_in_epoch);
    data::Batch cpu_batch;
    while (!stop && loader.next(&cpu_batch)) {
      const auto batch = cpu_batch.to(o.device);
      state.lr = learning_rate_at(cfg.train, state.step, total_steps, per_epoch);
      set_lr(optimizer, state.lr);
      optimizer.zero_grad();
      const auto t_gt = batch.target.narrow(1, 0, 3).select(2, 3);
      const auto q_gt = geometry::matrix_to_quaternion(batch.target.narrow(1, 0, 3).narrow(2, 0, 3));
      LossTerms loss;
      {
        detail::AutocastGuard autocast(cfg.train.amp);
        const auto out = net->forward(batch.camera, batch.lidar);
        loss = calib_loss(cfg.loss, out.translation.to(torch::kFloat32),
                          out.rotation.to(torch::kFloat32), t_gt, q_gt, batch.points);
      }
      const double loss_value = loss.total.item<double>();
      if (!std::isfinite(loss_value)) {
        throw Error(c10::str("training stopped: the loss is ", loss_value, " at step ", state.step,
                             " (epoch ", state.epoch, "); the last good checkpoint is '",
                             last.string(), "'. Lower train.lr or enable gradient clipping."));
      }
      bool step_ok = true;
      if (cfg.train.amp) {
        (loss.total * scaler.scale()).backward();
        step_ok = scaler.unscale_and_check(params);
        scaler.update(step_ok);
      } else {
        loss.total.backward();
      }
      if (step_ok) {
        if (cfg.train.grad_clip_norm > 0) torch::nn::utils::clip_grad_norm_(params, cfg.train.grad_clip_norm);
        optimizer.step();
      }
      ++state.step;
      ++state.batch_in_epoch;
      samples_done += batch.camera.size(0);
      summary.samples_per_s = static_cast<double>(samples_done) /
                              std::max(1e-9, std::chrono::duration<double>(Clock::now() - t_rate).count());
      summary.last_loss = loss_value;
      log.add({state.step, state.epoch, state.lr, loss_value, loss.translation.item<double>(),
               loss.rotation.item<double>(), loss.points.item<double>(), summary.samples_per_s});
      if (o.progress) {
        bar.update(state.step, c10::str("epoch ", state.epoch, " loss ", loss_value, " ",
                                        static_cast<int>(summary.samples_per_s * 10) / 10.0, " samples/s"));
      }
      const bool out_of_time = o.max_minutes > 0 && elapsed() > 60.0 * o.max_minutes;
      const bool out_of_steps = o.max_steps && state.step >= *o.max_steps;
      stop = out_of_time || out_of_steps;
      summary.stopped_by_time = out_of_time;
      if (stop || (cfg.train.checkpoint_every_steps > 0 &&
                   state.step % cfg.train.checkpoint_every_steps == 0)) {
        save(last);
        log.flush();
      }
    }
    if (stop) break;
    ++state.epoch;
    state.batch_in_epoch = 0;
    if (state.epoch % cfg.train.val_every_epochs == 0 || state.epoch == cfg.train.epochs) {
      const auto [t_cm, r_deg] = validate(net, val_maker, cfg.data.max_val_frames,
                                          cfg.train.batch_size, o.device);
      summary.val_translation_cm = t_cm;
      summary.val_rotation_deg = r_deg;
      detail::LogRow row{state.step, state.epoch, state.lr, summary.last_loss, 0, 0, 0,
                         summary.samples_per_s, t_cm, r_deg};
      log.add(row);
      const double score = validation_score(t_cm, r_deg);
      if (t_cm >= 0 && score < state.best_score) {
        state.best_score = score;
        save(best);
      }
    }
    save(last);
    log.flush();
  }
  if (o.progress) bar.finish(c10::str("loss ", summary.last_loss));
  summary.steps = state.step;
  summary.epochs_done = state.epoch;
  summary.best_score = state.best_score;
  return summary;
}

}  // namespace calibformer::train
