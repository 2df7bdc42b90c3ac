#pragma once
/// @file Data parallelism over processes with PyTorch's c10d: a Communicator (Gloo on CPU; NCCL
/// on CUDA when built with CALIBFORMER_USE_NCCL=ON, else Gloo through host memory) and the
/// collectives training needs: parameters broadcast from rank 0, gradients averaged, buffers
/// reconciled. Only src/train/distributed.cpp includes c10d (its API differs between LibTorch
/// 1.13 and 2.x).
///
/// Example (every rank runs the same code; world_size 1 needs no c10d at all):
///   DistributedOptions d;
///   d.world_size = 2; d.rank = r; d.master = "127.0.0.1:29500";
///   d.validate();
///   auto comm = Communicator::create(d, torch::kCPU);
///   broadcast_module_(*net, *comm);
///   ... loss.backward(); average_gradients_(net->parameters(), *comm); optimizer.step();
#include <memory>
#include <string>
#include <vector>

#include <torch/types.h>

namespace torch::nn {
class Module;
}  // namespace torch::nn

namespace calibformer::train {

struct DistributedOptions {
  int world_size = 1;  ///< number of processes (--world-size)
  int rank = 0;        ///< this process, in [0, world_size) (--rank); rank 0 writes the outputs
  /// Rendezvous (--master): "HOST:PORT" (a TCP store; rank 0 hosts it, so HOST must be an
  /// address of rank 0's machine) or "file:PATH" (a FileStore; PATH on storage every rank sees,
  /// a fresh file per run).
  std::string master = "127.0.0.1:29500";
  /// How long joining may take (--dist-timeout-s) [s]: a missing rank, a rank with another
  /// --world-size or a duplicate rank ends the run with an error naming it after at most this.
  double rendezvous_timeout_s = 60.0;
  double timeout_s = 1800.0;  ///< collective timeout [s] (rank 0 validates while the others wait)
  /// @throws ConfigError naming the flag, e.g. "--rank 3, expected in [0, --world-size 2)".
  void validate() const;
};

/// The process group of one training run. Every rank must call the collectives in the same
/// order with tensors of the same shapes and dtypes. world_size 1 is a no-op communicator that
/// creates no c10d objects.
class Communicator {
 public:
  /// Joins the group (blocks until all world_size ranks arrive or timeout_s passes).
  /// `device` picks the backend: NCCL for CUDA when built with CALIBFORMER_USE_NCCL, else Gloo.
  /// @throws ConfigError (bad options), Error naming --master and the rank (no rendezvous).
  static std::shared_ptr<Communicator> create(const DistributedOptions& options,
                                              const torch::Device& device);
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;

  int rank() const { return rank_; }
  int world_size() const { return world_size_; }
  /// Overwrites every tensor with root's values (in place; one collective per dtype).
  /// @throws Error naming --master and the rank when the collective fails.
  void broadcast_(std::vector<torch::Tensor>& tensors, int root = 0);
  /// Replaces every tensor by the sum over ranks (in place; one collective per dtype).
  /// The result is bitwise identical on every rank.
  void all_reduce_sum_(std::vector<torch::Tensor>& tensors);
  /// Returns when every rank has reached it.
  void barrier();

 private:
  struct Impl;
  Communicator(const DistributedOptions& options, std::unique_ptr<Impl> impl);
  int rank_;
  int world_size_;
  std::unique_ptr<Impl> impl_;  // null for world_size 1
};

/// Copies all parameters and buffers of rank 0's `module` into every rank's (collective).
void broadcast_module_(torch::nn::Module& module, Communicator& comm);

/// Averages the gradients of `parameters` over ranks (collective; one all-reduce per dtype).
/// A gradient undefined on some ranks counts as zeros there; one undefined on every rank stays
/// undefined, so all ranks end with the same set of defined gradients.
void average_gradients_(const std::vector<torch::Tensor>& parameters, Communicator& comm);

/// Reconciles buffers before saving (collective): floating-point buffers (BatchNorm running
/// mean / var) become the mean over ranks; integer buffers (num_batches_tracked) take rank 0's.
void average_buffers_(torch::nn::Module& module, Communicator& comm);

}  // namespace calibformer::train
