#include "calibformer/train/trainer.h"

#include <c10/util/StringUtil.h>
#include <chrono>
#include <cmath>
#include <optional>

#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/version.h>

#include "autocast_guard.h"
#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/dataset/loader.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/model/weights.h"
#include "calibformer/tensor/se3.h"
#include "calibformer/train/checkpoint.h"
#include "calibformer/train/distributed.h"
#include "calibformer/train/losses.h"
#include "calibformer/train/schedule.h"
#include "training_log.h"

namespace calibformer::train {
namespace fs = std::filesystem;
namespace {
using Clock = std::chrono::steady_clock;
constexpr uint64_t kValidationEpochKey = 0xFA11DA7Eull;  // fixed: same val deviations every time

dataset::SampleOptions sample_options(const config::CalibConfig& cfg, bool training) {
  dataset::SampleOptions o;
  o.input = dataset::input_geometry(cfg.input);
  o.deviation.max_translation_m = cfg.data.max_translation_m;
  o.deviation.max_rotation_rad = cfg.data.max_rotation_deg * M_PI / 180.0;
  o.deviation.kind = cfg.data.sampler == "axis_angle" ? geometry::PerturbationKind::kAxisAngle
                                                      : geometry::PerturbationKind::kEulerUniform;
  o.photometric.enabled = training && cfg.data.photometric;
  o.photometric.brightness = cfg.data.brightness;
  o.photometric.contrast = cfg.data.contrast;
  o.photometric.saturation = cfg.data.saturation;
  o.num_loss_points = cfg.loss.num_points;
  o.match_stride = training && cfg.loss.lambda_match > 0 ? cfg.model.feature_stride() : 0;
  o.seed = static_cast<uint64_t>(cfg.train.seed);
  return o;
}

struct Datasets {
  dataset::KittiDataset train, val;
};

Datasets build_datasets(const config::CalibConfig& cfg, const TrainRunOptions& o) {
  const auto split = dataset::split_preset(o.preset, o.data_root);
  if (split.train.empty()) {
    throw ConfigError(c10::str("--preset ", o.preset, ": no training sequences under '",
                               o.data_root.string(), "'"));
  }
  const double vf = cfg.data.val_fraction;
  Datasets d{dataset::open_split(o.data_root, o.preset, "train", vf), {}};
  if (split.val_is_slice || !split.val.empty()) {
    d.val = dataset::open_split(o.data_root, o.preset, "val", vf);
  }
  return d;
}

/// Starts `net` from the weights of checkpoint `path` (TrainRunOptions::init_weights).
/// @throws IoError, FormatError naming the checkpoint.
void load_init_weights(model::CalibNet& net, const fs::path& path) {
  auto archive = model::open_checkpoint(path);
  torch::serialize::InputArchive model_archive;
  if (!archive.try_read(model::kCheckpointModelKey, model_archive)) {
    throw FormatError(c10::str(path.string(), ": checkpoint has no model (init_weights)"));
  }
  model::load_checkpoint_weights(net, model_archive, path);
}

/// Mean translation L2 [cm] and geodesic [deg] of the model on (at most max_frames) val frames.
std::pair<double, double> validate(model::CalibNet& net, const dataset::SampleMaker& maker,
                                   int64_t max_frames, int64_t batch_size,
                                   const torch::Device& device) {
  const auto n = static_cast<int64_t>(maker.dataset().size());
  if (n == 0) return {-1.0, -1.0};
  const int64_t count = std::min(n, max_frames);
  torch::NoGradGuard no_grad;
  net->eval();
  std::vector<geometry::PoseError> errors;
  for (int64_t begin = 0; begin < count; begin += batch_size) {
    std::vector<dataset::Sample> samples;
    for (int64_t k = begin; k < std::min(count, begin + batch_size); ++k) {
      samples.push_back(maker.make(static_cast<size_t>(k * n / count), kValidationEpochKey));
    }
    const auto batch = dataset::collate(samples).to(device);
    const auto out = net->forward(batch.camera, batch.lidar);
    const auto T_est = model::correct_extrinsic(model::prediction_to_pose(out).to(torch::kFloat64),
                                                batch.T_init).cpu();
    for (int64_t b = 0; b < T_est.size(0); ++b) {
      errors.push_back(geometry::pose_error(tensor::pose_from_tensor(T_est[b]),
                                            tensor::pose_from_tensor(batch.T_cam_lidar[b].cpu())));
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

/// The loss terms of a step, averaged over ranks (one small all-reduce), so every rank logs the
/// global mean and all stop together on a non-finite loss.
struct StepLoss {
  double total = 0, translation = 0, rotation = 0, points = 0, match = 0;
  bool finite = true;
};

StepLoss global_loss(const LossTerms& loss, Communicator& comm) {
  const auto local = torch::stack({loss.total.detach(), loss.translation.detach(),
                                   loss.rotation.detach(), loss.points.detach(),
                                   loss.match.detach()})
                         .to(torch::kCPU, torch::kFloat64);
  const bool finite = std::isfinite(local[0].item<double>());
  const auto nonfinite = torch::full({1}, finite ? 0.0 : 1.0, local.options());
  std::vector<torch::Tensor> t{torch::cat({local, nonfinite})};
  comm.all_reduce_sum_(t);
  const auto v = t[0].contiguous();
  const double* p = v.data_ptr<double>();
  const double w = comm.world_size();
  return {p[0] / w, p[1] / w, p[2] / w, p[3] / w, p[4] / w, p[5] == 0.0};
}

/// True on every rank when `flag` is true on any rank.
bool any_rank(bool flag, Communicator& comm) {
  std::vector<torch::Tensor> t{torch::full({1}, flag ? 1.0 : 0.0, torch::kFloat64)};
  comm.all_reduce_sum_(t);
  return t[0].item<double>() > 0.0;
}

/// Every rank must start from the same step: each reads out_dir/last.pt on resume, so the run
/// folder must be on storage all ranks see.
void check_same_start(const TrainState& s, Communicator& comm, const fs::path& last) {
  if (comm.world_size() == 1) return;
  const auto mine = torch::tensor({s.step, s.epoch, s.batch_in_epoch}, torch::kInt64);
  std::vector<torch::Tensor> root{mine.clone()};
  comm.broadcast_(root, 0);
  if (any_rank(!torch::equal(mine, root[0]), comm)) {
    throw Error(c10::str("the ranks start from different checkpoints (rank ", comm.rank(),
                         " at step ", s.step, ", rank 0 at step ", root[0][0].item<int64_t>(),
                         "): every rank resumes from '", last.string(),
                         "', so --out must be the same folder on storage that all ranks see"));
  }
}
/// The forward pass and the loss of one batch (under autocast when train.amp is on).
LossTerms forward_loss(model::CalibNet& net, const config::CalibConfig& cfg,
                       const dataset::Batch& batch) {
  const auto t_gt = batch.target.narrow(1, 0, 3).select(2, 3);
  const auto q_gt = tensor::matrix_to_quaternion(batch.target.narrow(1, 0, 3).narrow(2, 0, 3));
  detail::AutocastGuard autocast(cfg.train.amp);
  const auto out = net->forward(batch.camera, batch.lidar);
  LossTerms loss = calib_loss(cfg.loss, out.translation.to(torch::kFloat32),
                              out.rotation.to(torch::kFloat32), t_gt, q_gt, batch.points);
  if (cfg.loss.lambda_match > 0) {
    loss.match = correlation_match_loss(out.correlation, cfg.model.correlation_heads(),
                                        cfg.model.correlation.max_displacement, batch.flow);
    loss.total = loss.total + cfg.loss.lambda_match * loss.match;
  }
  return loss;
}

/// Backward, the ranks' gradient average, and the optimiser step (skipped on every rank when a
/// scaled mixed-precision gradient overflowed on any).
void backward_and_step(const LossTerms& loss, const config::TrainConfig& train,
                       const std::vector<torch::Tensor>& params, LossScaler& scaler,
                       Communicator& comm, torch::optim::Adam& optimizer) {
  bool step_ok = true;
  if (train.amp) {
    (loss.total * scaler.scale()).backward();
    step_ok = scaler.unscale_and_check(params);
  } else {
    loss.total.backward();
  }
  average_gradients_(params, comm);
  if (train.amp) {
    step_ok = !any_rank(!step_ok, comm);  // skip the step on every rank or on none
    scaler.update(step_ok);
  }
  if (step_ok) {
    if (train.grad_clip_norm > 0) torch::nn::utils::clip_grad_norm_(params, train.grad_clip_norm);
    optimizer.step();
  }
}

/// Logs a validation and keeps the best checkpoint (`save_best`) when it scores best so far.
template <typename SaveBest>
void record_validation(double t_cm, double r_deg, TrainState& state, TrainSummary& summary,
                       detail::TrainingLog& log, const SaveBest& save_best) {
  summary.val_translation_cm = t_cm;
  summary.val_rotation_deg = r_deg;
  log.add({state.step, state.epoch, state.lr, summary.last_loss, 0, 0, 0, summary.samples_per_s,
           t_cm, r_deg});
  const double score = validation_score(t_cm, r_deg);
  if (t_cm >= 0 && score < state.best_score) {
    state.best_score = score;
    save_best();
  }
}
}  // namespace

double validation_score(double translation_l2_cm, double geodesic_deg) {
  return translation_l2_cm + 10.0 * geodesic_deg;
}

TrainSummary run_training(const config::CalibConfig& cfg_in, const TrainRunOptions& o) {
  config::CalibConfig cfg = cfg_in;
  cfg.validate();
  o.distributed.validate();
  if (!std::isfinite(o.max_minutes) || o.max_minutes < 0) {
    throw ConfigError(c10::str("--max-minutes ", o.max_minutes,
                               ": expected a finite value >= 0 (0: no limit)"));
  }
  if (o.max_steps && *o.max_steps < 0) {
    throw ConfigError(c10::str("--max-steps ", *o.max_steps, ": expected >= 0"));
  }
  if (cfg.train.amp && !o.device.is_cuda()) {
    throw ConfigError("train.amp = true needs --device cuda (mixed precision is CUDA only)");
  }
  const int world = o.distributed.world_size;
  if (cfg.train.batch_size % world != 0) {
    throw ConfigError(c10::str("train.batch_size = ", cfg.train.batch_size,
                               " (the global batch) is not divisible by --world-size ", world));
  }
  const Datasets ds = build_datasets(cfg, o);
  auto train_options = sample_options(cfg, true);
  if (!o.train_perturbations.empty()) {
    train_options.fixed_deviations = std::make_shared<const std::vector<geometry::Pose>>(
        io::deviations_for_frames(io::read_deviations(o.train_perturbations), ds.train.size(),
                                    o.train_perturbations.string()));
  }
  const dataset::SampleMaker train_maker(&ds.train, train_options);
  const dataset::SampleMaker val_maker(&ds.val, sample_options(cfg, false));
  dataset::LoaderOptions lo;
  lo.batch_size = cfg.train.batch_size / world;  // the ranks' batches of a step = one global batch
  lo.num_workers = static_cast<int>(cfg.train.num_workers);
  lo.prefetch = cfg.train.prefetch;
  lo.rank = o.distributed.rank;
  lo.world_size = world;
  dataset::BatchLoader loader(&train_maker, lo);
  const int64_t per_epoch = loader.batches_per_epoch();
  if (per_epoch == 0) {
    throw ConfigError(c10::str("train.batch_size = ", cfg.train.batch_size, " exceeds the ",
                               ds.train.size(), " training frames"));
  }
  const int64_t total_steps = per_epoch * cfg.train.epochs;
  const auto comm = Communicator::create(o.distributed, o.device);
  const bool writer = comm->rank() == 0;  // rank 0 writes every output file

  torch::manual_seed(static_cast<uint64_t>(cfg.train.seed));
  model::CalibNet net(cfg.model);
  net->to(o.device);
  net->train();
  torch::optim::Adam optimizer(net->parameters(),
                               torch::optim::AdamOptions(cfg.train.lr).weight_decay(cfg.train.weight_decay));
  TrainState state;
  state.lr = learning_rate_at(cfg.train, 0, total_steps, per_epoch);
  const fs::path last = o.out_dir / "last.pt", best = o.out_dir / "best.pt";
  if (writer) {
    fs::create_directories(o.out_dir);
    core::remove_stale_temporaries(o.out_dir);  // a killed run's half-written files
  }
  if (o.resume && fs::exists(last)) {
    load_training_state(last, net, optimizer, &state);
    net->to(o.device);
  } else if (!o.init_weights.empty()) {
    load_init_weights(net, o.init_weights);
  }
  check_same_start(state, *comm, last);
  broadcast_module_(*net, *comm);
  if (world > 1) {  // per-rank randomness (dropout); one process keeps the resumed RNG state
    torch::manual_seed(static_cast<uint64_t>(cfg.train.seed + comm->rank() + world * state.step));
  }
  if (writer) config::save_config(cfg, o.out_dir / "config.yaml");
  std::optional<detail::TrainingLog> log;
  if (writer) log.emplace(o.out_dir, state.step, o.resume);
  LossScaler scaler(state.loss_scale);

  TrainSummary summary;
  const auto start = Clock::now();
  const double elapsed_before = state.elapsed_s;
  const auto elapsed = [&] { return elapsed_before + std::chrono::duration<double>(Clock::now() - start).count(); };
  const auto save = [&](const fs::path& path) {
    state.loss_scale = scaler.scale();
    state.elapsed_s = elapsed();
    if (writer) save_checkpoint(path, net, &optimizer, state, cfg, o.checkpoint_metadata);
  };
  const bool show_progress = o.progress && writer;
  core::ProgressBar bar("train", total_steps, "step", state.step);
  if (o.max_minutes > 0) bar.set_time_limit(60.0 * o.max_minutes - elapsed_before);
  const auto params = net->parameters();
  int64_t samples_done = 0;
  const auto t_rate = Clock::now();
  // A run resumed at (or past) its step budget trains nothing and rewrites nothing.
  bool stop = o.max_steps && state.step >= *o.max_steps;
  while (state.epoch < cfg.train.epochs && !stop) {
    loader.start_epoch(static_cast<uint64_t>(state.epoch), state.batch_in_epoch);
    dataset::Batch cpu_batch;
    while (!stop && loader.next(&cpu_batch)) {
      const auto batch = cpu_batch.to(o.device);
      state.lr = learning_rate_at(cfg.train, state.step, total_steps, per_epoch);
      set_lr(optimizer, state.lr);
      optimizer.zero_grad();
      const LossTerms loss = forward_loss(net, cfg, batch);
      const StepLoss step_loss = global_loss(loss, *comm);
      if (!step_loss.finite) {
        throw Error(c10::str("training stopped: the loss is ", step_loss.total, " at step ",
                             state.step, " (epoch ", state.epoch,
                             "); the last good checkpoint is '", last.string(),
                             "'. Lower train.lr or enable gradient clipping."));
      }
      backward_and_step(loss, cfg.train, params, scaler, *comm, optimizer);
      ++state.step;
      ++state.batch_in_epoch;
      samples_done += batch.camera.size(0) * world;
      summary.samples_per_s = static_cast<double>(samples_done) /
                              std::max(1e-9, std::chrono::duration<double>(Clock::now() - t_rate).count());
      summary.last_loss = step_loss.total;
      if (log) {
        log->add({state.step, state.epoch, state.lr, step_loss.total, step_loss.translation,
                  step_loss.rotation, step_loss.points, summary.samples_per_s, -1, -1,
                  step_loss.match});
      }
      if (show_progress) {
        bar.update(state.step, c10::str("epoch ", state.epoch, " loss ", step_loss.total, " ",
                                        static_cast<int>(summary.samples_per_s * 10) / 10.0, " samples/s"));
      }
      // Rank 0's clock decides, so every rank stops at the same step.
      const bool out_of_time =
          any_rank(writer && o.max_minutes > 0 && elapsed() > 60.0 * o.max_minutes, *comm);
      const bool out_of_steps = o.max_steps && state.step >= *o.max_steps;
      stop = out_of_time || out_of_steps;
      summary.stopped_by_time = out_of_time;
      if (stop || (cfg.train.checkpoint_every_steps > 0 &&
                   state.step % cfg.train.checkpoint_every_steps == 0)) {
        average_buffers_(*net, *comm);
        save(last);
        if (log) log->flush();
      }
    }
    if (stop) break;
    ++state.epoch;
    state.batch_in_epoch = 0;
    average_buffers_(*net, *comm);  // validation and checkpoints see the reconciled statistics
    if (state.epoch % cfg.train.val_every_epochs == 0 || state.epoch == cfg.train.epochs) {
      if (writer) {  // rank 0 validates; the others wait at the barrier
        const auto [t_cm, r_deg] = validate(net, val_maker, cfg.data.max_val_frames,
                                            cfg.train.batch_size, o.device);
        record_validation(t_cm, r_deg, state, summary, *log, [&] { save(best); });
      }
      comm->barrier();
    }
    save(last);
    if (log) log->flush();
  }
  if (show_progress) bar.finish(c10::str("loss ", summary.last_loss));
  summary.steps = state.step;
  summary.epochs_done = state.epoch;
  summary.best_score = state.best_score;
  return summary;
}

}  // namespace calibformer::train
