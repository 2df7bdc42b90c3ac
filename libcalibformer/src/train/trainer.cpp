#include "calibformer/train/trainer.h"

#include <chrono>
#include <cmath>
#include <optional>

#include <c10/util/StringUtil.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/version.h>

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

#include "autocast_guard.h"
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
std::pair<double, double> validate(model::CalibNet& net,
                                   const dataset::SampleMaker& maker,
                                   int64_t max_frames,
                                   int64_t batch_size,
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
    const auto T_est =
        model::correct_extrinsic(model::prediction_to_pose(out).to(torch::kFloat64), batch.T_init)
            .cpu();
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
  const auto local =
      torch::stack({loss.total.detach(), loss.translation.detach(), loss.rotation.detach(),
                    loss.points.detach(), loss.match.detach()})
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
LossTerms forward_loss(model::CalibNet& net,
                       const config::CalibConfig& cfg,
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
void backward_and_step(const LossTerms& loss,
                       const config::TrainConfig& train,
                       const std::vector<torch::Tensor>& params,
                       LossScaler& scaler,
                       Communicator& comm,
                       torch::optim::Adam& optimizer) {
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
void record_validation(double t_cm,
                       double r_deg,
                       TrainState& state,
                       TrainSummary& summary,
                       detail::TrainingLog& log,
                       const SaveBest& save_best) {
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

namespace {
/// The run options that the config's validate() cannot check. @throws ConfigError.
void check_run_options(const config::CalibConfig& cfg, const TrainRunOptions& o) {
  o.distributed.validate();
  if (!std::isfinite(o.max_minutes) || o.max_minutes < 0) {
    throw ConfigError(
        c10::str("--max-minutes ", o.max_minutes, ": expected a finite value >= 0 (0: no limit)"));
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
}

/// The training samples' options: random deviations, or the fixed ones of --perturbations.
dataset::SampleOptions train_sample_options(const config::CalibConfig& cfg,
                                            const TrainRunOptions& o,
                                            size_t frames) {
  auto options = sample_options(cfg, true);
  if (!o.train_perturbations.empty()) {
    options.fixed_deviations =
        std::make_shared<const std::vector<geometry::Pose>>(io::deviations_for_frames(
            io::read_deviations(o.train_perturbations), frames, o.train_perturbations.string()));
  }
  return options;
}

/// This rank's loader: its share of each global batch.
dataset::LoaderOptions loader_options(const config::CalibConfig& cfg, const TrainRunOptions& o) {
  dataset::LoaderOptions lo;
  lo.batch_size = cfg.train.batch_size / o.distributed.world_size;
  lo.num_workers = static_cast<int>(cfg.train.num_workers);
  lo.prefetch = cfg.train.prefetch;
  lo.rank = o.distributed.rank;
  lo.world_size = o.distributed.world_size;
  return lo;
}

/// The model at its seeded initialisation, on the device, in training mode.
model::CalibNet seeded_model(const config::CalibConfig& cfg, const torch::Device& device) {
  torch::manual_seed(static_cast<uint64_t>(cfg.train.seed));
  model::CalibNet net(cfg.model);
  net->to(device);
  net->train();
  return net;
}

/// One training run: the model, its optimiser and state, and the outputs rank 0 writes.
class TrainingRun {
 public:
  TrainingRun(const config::CalibConfig& cfg,
              const TrainRunOptions& o,
              std::shared_ptr<Communicator> comm,
              int64_t per_epoch);
  /// Trains until the epochs, the step budget or the time limit end it.
  TrainSummary run(dataset::BatchLoader& loader, const dataset::SampleMaker& val_maker);

 private:
  void start();
  void step(const dataset::Batch& batch);
  void end_epoch(const dataset::SampleMaker& val_maker);
  double elapsed() const {
    return elapsed_before_ + std::chrono::duration<double>(Clock::now() - start_time_).count();
  }
  void save(const fs::path& path);

  const config::CalibConfig& cfg_;
  const TrainRunOptions& o_;
  const std::shared_ptr<Communicator> comm_;
  const int world_;
  const bool writer_;  // rank 0 writes every output file
  const int64_t per_epoch_, total_steps_;
  const fs::path last_, best_;
  model::CalibNet net_;
  torch::optim::Adam optimizer_;
  TrainState state_;
  std::optional<detail::TrainingLog> log_;
  LossScaler scaler_;
  std::vector<torch::Tensor> params_;  // the model's parameters, as the run starts
  TrainSummary summary_;
  Clock::time_point start_time_, rate_start_;
  double elapsed_before_ = 0.0;
  int64_t samples_done_ = 0;
  bool stop_ = false;
};

TrainingRun::TrainingRun(const config::CalibConfig& cfg,
                         const TrainRunOptions& o,
                         std::shared_ptr<Communicator> comm,
                         int64_t per_epoch)
    : cfg_(cfg),
      o_(o),
      comm_(std::move(comm)),
      world_(o.distributed.world_size),
      writer_(comm_->rank() == 0),
      per_epoch_(per_epoch),
      total_steps_(per_epoch * cfg.train.epochs),
      last_(o.out_dir / "last.pt"),
      best_(o.out_dir / "best.pt"),
      net_(seeded_model(cfg, o.device)),
      optimizer_(net_->parameters(),
                 torch::optim::AdamOptions(cfg.train.lr).weight_decay(cfg.train.weight_decay)) {
  start();
}

/// The run's start: fresh, resumed from last.pt, or from other weights; the same on every rank.
void TrainingRun::start() {
  state_.lr = learning_rate_at(cfg_.train, 0, total_steps_, per_epoch_);
  if (writer_) {
    fs::create_directories(o_.out_dir);
    core::remove_stale_temporaries(o_.out_dir);  // a killed run's half-written files
  }
  if (o_.resume && fs::exists(last_)) {
    load_training_state(last_, net_, optimizer_, &state_);
    net_->to(o_.device);
  } else if (!o_.init_weights.empty()) {
    load_init_weights(net_, o_.init_weights);
  }
  check_same_start(state_, *comm_, last_);
  broadcast_module_(*net_, *comm_);
  if (world_ > 1) {  // per-rank randomness (dropout); one process keeps the resumed RNG state
    torch::manual_seed(
        static_cast<uint64_t>(cfg_.train.seed + comm_->rank() + world_ * state_.step));
  }
  if (writer_) config::save_config(cfg_, o_.out_dir / "config.yaml");
  if (writer_) log_.emplace(o_.out_dir, state_.step, o_.resume);
  scaler_ = LossScaler(state_.loss_scale);
  params_ = net_->parameters();
  elapsed_before_ = state_.elapsed_s;
}

void TrainingRun::save(const fs::path& path) {
  state_.loss_scale = scaler_.scale();
  state_.elapsed_s = elapsed();
  if (writer_) save_checkpoint(path, net_, &optimizer_, state_, cfg_, o_.checkpoint_metadata);
}

TrainSummary TrainingRun::run(dataset::BatchLoader& loader, const dataset::SampleMaker& val_maker) {
  start_time_ = Clock::now();
  const bool show_progress = o_.progress && writer_;
  core::ProgressBar bar("train", total_steps_, "step", state_.step);
  if (o_.max_minutes > 0) bar.set_time_limit(60.0 * o_.max_minutes - elapsed_before_);
  rate_start_ = Clock::now();
  // A run resumed at (or past) its step budget trains nothing and rewrites nothing.
  stop_ = o_.max_steps && state_.step >= *o_.max_steps;
  while (state_.epoch < cfg_.train.epochs && !stop_) {
    loader.start_epoch(static_cast<uint64_t>(state_.epoch), state_.batch_in_epoch);
    dataset::Batch cpu_batch;
    while (!stop_ && loader.next(&cpu_batch)) {
      step(cpu_batch.to(o_.device));
      if (show_progress) {
        bar.update(state_.step,
                   c10::str("epoch ", state_.epoch, " loss ", summary_.last_loss, " ",
                            static_cast<int>(summary_.samples_per_s * 10) / 10.0, " samples/s"));
      }
      if (stop_ || (cfg_.train.checkpoint_every_steps > 0 &&
                    state_.step % cfg_.train.checkpoint_every_steps == 0)) {
        average_buffers_(*net_, *comm_);
        save(last_);
        if (log_) log_->flush();
      }
    }
    if (stop_) break;
    end_epoch(val_maker);
  }
  if (show_progress) bar.finish(c10::str("loss ", summary_.last_loss));
  summary_.steps = state_.step;
  summary_.epochs_done = state_.epoch;
  summary_.best_score = state_.best_score;
  return summary_;
}

/// One optimiser step on `batch`, its log line, and whether the run stops after it.
void TrainingRun::step(const dataset::Batch& batch) {
  state_.lr = learning_rate_at(cfg_.train, state_.step, total_steps_, per_epoch_);
  set_lr(optimizer_, state_.lr);
  optimizer_.zero_grad();
  const LossTerms loss = forward_loss(net_, cfg_, batch);
  const StepLoss step_loss = global_loss(loss, *comm_);
  if (!step_loss.finite) {
    throw Error(c10::str("training stopped: the loss is ", step_loss.total, " at step ",
                         state_.step, " (epoch ", state_.epoch, "); the last good checkpoint is '",
                         last_.string(), "'. Lower train.lr or enable gradient clipping."));
  }
  backward_and_step(loss, cfg_.train, params_, scaler_, *comm_, optimizer_);
  ++state_.step;
  ++state_.batch_in_epoch;
  samples_done_ += batch.camera.size(0) * world_;
  summary_.samples_per_s =
      static_cast<double>(samples_done_) /
      std::max(1e-9, std::chrono::duration<double>(Clock::now() - rate_start_).count());
  summary_.last_loss = step_loss.total;
  if (log_) {
    log_->add({state_.step, state_.epoch, state_.lr, step_loss.total, step_loss.translation,
               step_loss.rotation, step_loss.points, summary_.samples_per_s, -1, -1,
               step_loss.match});
  }
  // Rank 0's clock decides, so every rank stops at the same step.
  const bool out_of_time =
      any_rank(writer_ && o_.max_minutes > 0 && elapsed() > 60.0 * o_.max_minutes, *comm_);
  const bool out_of_steps = o_.max_steps && state_.step >= *o_.max_steps;
  stop_ = out_of_time || out_of_steps;
  summary_.stopped_by_time = out_of_time;
}

/// The end of an epoch: reconciled statistics, validation when due, and last.pt.
void TrainingRun::end_epoch(const dataset::SampleMaker& val_maker) {
  ++state_.epoch;
  state_.batch_in_epoch = 0;
  average_buffers_(*net_, *comm_);  // validation and checkpoints see the reconciled statistics
  if (state_.epoch % cfg_.train.val_every_epochs == 0 || state_.epoch == cfg_.train.epochs) {
    if (writer_) {  // rank 0 validates; the others wait at the barrier
      const auto [t_cm, r_deg] =
          validate(net_, val_maker, cfg_.data.max_val_frames, cfg_.train.batch_size, o_.device);
      record_validation(t_cm, r_deg, state_, summary_, *log_, [&] { save(best_); });
    }
    comm_->barrier();
  }
  save(last_);
  if (log_) log_->flush();
}
}  // namespace

TrainSummary run_training(const config::CalibConfig& cfg_in, const TrainRunOptions& o) {
  config::CalibConfig cfg = cfg_in;
  cfg.validate();
  check_run_options(cfg, o);
  const Datasets ds = build_datasets(cfg, o);
  const dataset::SampleMaker train_maker(&ds.train, train_sample_options(cfg, o, ds.train.size()));
  const dataset::SampleMaker val_maker(&ds.val, sample_options(cfg, false));
  dataset::BatchLoader loader(&train_maker, loader_options(cfg, o));
  const int64_t per_epoch = loader.batches_per_epoch();
  if (per_epoch == 0) {
    throw ConfigError(c10::str("train.batch_size = ", cfg.train.batch_size, " exceeds the ",
                               ds.train.size(), " training frames"));
  }
  TrainingRun run(cfg, o, Communicator::create(o.distributed, o.device), per_epoch);
  return run.run(loader, val_maker);
}

}  // namespace calibformer::train
