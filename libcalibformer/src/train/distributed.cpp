// The one file that includes c10d: its headers and types differ between LibTorch 1.13 (Debian)
// and 2.x (official builds), so every version guard for it lives here.
#include "calibformer/train/distributed.h"

#include <chrono>
#include <cstdint>
#include <exception>
#include <map>
#include <optional>
#include <tuple>

#include <c10/util/StringUtil.h>

// c10d guards its backend headers with macros of PyTorch's own build, which LibTorch's CMake
// config does not export. Gloo is in every LibTorch build (Debian's and the official ones);
// NCCL needs nccl.h, which official LibTorch does not ship, hence the opt-in CMake option.
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO
#endif
#if defined(CALIBFORMER_USE_NCCL) && !defined(USE_C10D_NCCL)
#define USE_C10D_NCCL
#endif

#include <c10/util/Exception.h>
#include <torch/csrc/distributed/c10d/FileStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/nn/module.h>
#include <torch/version.h>
#ifdef CALIBFORMER_USE_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

#include "calibformer/core/error.h"

namespace calibformer::train {
namespace {

// 2.0 split the backends off ProcessGroup: ProcessGroupGloo / NCCL derive from c10d::Backend.
#if TORCH_VERSION_MAJOR >= 2
using BackendBase = c10d::Backend;
#else
using BackendBase = c10d::ProcessGroup;
#endif

struct Endpoint {
  std::string host;  ///< TCP store host (empty for a file store)
  int port = 0;
  std::string file;  ///< FileStore path (empty for a TCP store)
};

constexpr const char* kFilePrefix = "file:";

std::optional<Endpoint> parse_master(const std::string& master) {
  Endpoint e;
  if (master.rfind(kFilePrefix, 0) == 0) {
    e.file = master.substr(std::string(kFilePrefix).size());
    if (e.file.empty()) return std::nullopt;
    return e;
  }
  const auto colon = master.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == master.size()) return std::nullopt;
  e.host = master.substr(0, colon);
  if (e.host.size() > 2 && e.host.front() == '[' && e.host.back() == ']') {
    e.host = e.host.substr(1, e.host.size() - 2);  // [::1]:29500
  }
  const std::string port = master.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  e.port = std::stoi(port);
  if (e.port < 1 || e.port > 65535) return std::nullopt;
  return e;
}

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::chrono::milliseconds timeout_of(const DistributedOptions& o) {
  return std::chrono::milliseconds(static_cast<int64_t>(o.timeout_s * 1000.0));
}

std::chrono::milliseconds rendezvous_timeout_of(const DistributedOptions& o) {
  return std::chrono::milliseconds(static_cast<int64_t>(o.rendezvous_timeout_s * 1000.0));
}

std::string rank_key(int rank) { return "calibformer/rank/" + std::to_string(rank); }

std::vector<uint8_t> to_bytes(const std::string& s) { return {s.begin(), s.end()}; }

/// Every rank announces its --world-size under its rank's key, and checks what the others
/// announced, so a wrong world size or a duplicate rank ends with an error naming both sides
/// instead of a silent wait in the process group.
void check_peers(c10d::Store& store, const DistributedOptions& o) {
  const std::string mine = rank_key(o.rank);
  if (store.add(mine + "/claims", 1) > 1) {
    throw Error(c10::str("rank ", o.rank, " of ", o.world_size, " (--master ", o.master,
                         "): another process already joined as rank ", o.rank,
                         "; every process needs its own --rank in [0, ", o.world_size, ")"));
  }
  store.set(mine, to_bytes(std::to_string(o.world_size)));
  // Rank 0 serves the TCP store: a rank that has read rank 0's world size says so under
  // "<its key>/read_rank0", and rank 0, finding a mismatch, waits for that before it ends (and
  // takes the store with it), so that the other rank can name both sizes too.
  const auto compare = [&](int peer, const std::vector<uint8_t>& got) {
    const std::string theirs(got.begin(), got.end());
    if (theirs == std::to_string(o.world_size)) return;
    if (o.rank == 0 && peer != 0) {
      try {
        store.wait({rank_key(peer) + "/read_rank0"}, std::chrono::milliseconds(5000));
      } catch (const c10::Error&) {
        // the peer is gone or slow: end anyway
      }
    }
    throw Error(c10::str("rank ", o.rank, " of ", o.world_size, " (--master ", o.master, "): rank ",
                         peer, " was started with --world-size ", theirs, ", this rank with ",
                         o.world_size, "; every rank needs the same --world-size"));
  };
  const auto check = [&](int peer) { compare(peer, store.get(rank_key(peer))); };
  if (o.rank != 0) {
    const auto got = store.get(rank_key(0));
    store.set(mine + "/read_rank0", to_bytes("1"));
    compare(0, got);
  }
  std::vector<std::string> keys;
  for (int r = 0; r < o.world_size; ++r) keys.push_back(rank_key(r));
  try {
    store.wait(keys, rendezvous_timeout_of(o));
  } catch (const c10::Error&) {
    std::string missing;
    for (int r = 0; r < o.world_size; ++r) {
      if (!store.check({rank_key(r)})) missing += (missing.empty() ? "" : ", ") + std::to_string(r);
    }
    throw Error(c10::str("rank ", o.rank, " of ", o.world_size, " (--master ", o.master,
                         "): rank(s) ", missing, " did not join within --dist-timeout-s ",
                         o.rendezvous_timeout_s, " s"));
  }
  for (int r = 0; r < o.world_size; ++r) check(r);
}

c10::intrusive_ptr<c10d::Store> make_store(const Endpoint& e, const DistributedOptions& o) {
  if (!e.file.empty()) {
    auto store = c10::make_intrusive<c10d::FileStore>(e.file, o.world_size);
    store->setTimeout(rendezvous_timeout_of(o));
    return store;
  }
  // Only fields that 1.13 and 2.x share (2.x adds e.g. useLibUV, masterListenFd).
  c10d::TCPStoreOptions so;
  so.port = static_cast<std::uint16_t>(e.port);
  so.isServer = o.rank == 0;
  so.numWorkers = static_cast<std::size_t>(o.world_size);
  so.waitWorkers = true;
  so.timeout = rendezvous_timeout_of(o);
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 1)
  // useLibUV exists since 2.1, and 2.4 made libuv the default: a build without libuv (Debian's
  // 2.6) then refuses every store ("use_libuv was requested but PyTorch was build without libuv
  // support"). The classic backend is in every build and serves a few ranks as well.
  so.useLibUV = false;
#endif
  return c10::make_intrusive<c10d::TCPStore>(e.host, so);
}

/// The Gloo transport: loopback when the master is (one machine), else this host's address.
std::shared_ptr<::gloo::transport::Device> make_gloo_device(const Endpoint& e) {
  if (is_loopback(e.host)) return c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1");
  return c10d::ProcessGroupGloo::createDefaultDevice();
}

/// Runs `fn`, rethrowing c10d / Gloo failures as Error with the rank and --master.
template <typename Fn>
void with_context(const DistributedOptions& o, const char* what, Fn&& fn) {
  const auto fail = [&](const char* detail) {
    return Error(c10::str("rank ", o.rank, " of ", o.world_size, " (--master ", o.master,
                          "): ", what, " failed: ", detail));
  };
  try {
    fn();
  } catch (const Error&) {
    throw;
  } catch (const c10::Error& e) {
    throw fail(e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw fail(e.what());
  }
}

/// Flattens `tensors` into one buffer per (dtype, device), runs `collective` on each buffer and
/// copies the results back. `to_host`: communicate CUDA tensors through CPU copies (Gloo).
template <typename Fn>
void flat_collective(std::vector<torch::Tensor>& tensors, bool to_host, Fn&& collective) {
  torch::NoGradGuard no_grad;
  std::map<std::tuple<int, int, int>, std::vector<size_t>> groups;  // same order on every rank
  for (size_t i = 0; i < tensors.size(); ++i) {
    const auto& t = tensors[i];
    groups[{static_cast<int>(t.scalar_type()), static_cast<int>(t.device().type()),
            static_cast<int>(t.device().index())}]
        .push_back(i);
  }
  for (const auto& [key, indices] : groups) {
    std::vector<torch::Tensor> parts;
    for (size_t i : indices) parts.push_back(tensors[i].detach().reshape({-1}));
    std::vector<torch::Tensor> flat{torch::cat(parts)};
    if (to_host) flat[0] = flat[0].cpu();
    collective(flat);
    int64_t offset = 0;
    for (size_t i : indices) {
      auto& t = tensors[i];
      t.detach().copy_(flat[0].narrow(0, offset, t.numel()).view(t.sizes()));
      offset += t.numel();
    }
  }
}
}  // namespace

void DistributedOptions::validate() const {
  if (world_size < 1) {
    throw ConfigError(c10::str("--world-size ", world_size, ", expected >= 1"));
  }
  if (rank < 0 || rank >= world_size) {
    throw ConfigError(c10::str("--rank ", rank, ", expected in [0, --world-size ", world_size,
                               ") (rank 0 hosts the rendezvous and writes the outputs)"));
  }
  if (!parse_master(master)) {
    throw ConfigError(c10::str("--master '", master,
                               "', expected HOST:PORT with PORT in [1, 65535] (e.g. "
                               "127.0.0.1:29500) or file:PATH"));
  }
  if (!(timeout_s > 0)) {
    throw ConfigError(c10::str("distributed timeout_s = ", timeout_s, ", expected > 0"));
  }
  if (!(rendezvous_timeout_s > 0) || rendezvous_timeout_s > 86400) {
    throw ConfigError(
        c10::str("--dist-timeout-s ", rendezvous_timeout_s, ", expected in (0, 86400]"));
  }
}

struct Communicator::Impl {
  DistributedOptions options;
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<BackendBase> group;
  bool to_host = false;  // Gloo with CUDA tensors: stage through host memory
};

Communicator::Communicator(const DistributedOptions& options, std::unique_ptr<Impl> impl)
    : rank_(options.rank), world_size_(options.world_size), impl_(std::move(impl)) {}

Communicator::~Communicator() = default;

std::shared_ptr<Communicator> Communicator::create(const DistributedOptions& options,
                                                   const torch::Device& device) {
  options.validate();
  if (options.world_size == 1) {
    return std::shared_ptr<Communicator>(new Communicator(options, nullptr));
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  const Endpoint e = *parse_master(options.master);
  // Names what every rank must agree on, since a rendezvous failure only says "timeout".
  const std::string joining = c10::str(
      "joining the process group (every rank needs the same --world-size and --master, and "
      "rank 0 must be reachable there within --dist-timeout-s ",
      options.rendezvous_timeout_s, " s)");
  with_context(options, joining.c_str(), [&] {
    impl->store = make_store(e, options);
    check_peers(*impl->store, options);
#ifdef CALIBFORMER_USE_NCCL
    if (device.is_cuda()) {
      auto nccl = c10d::ProcessGroupNCCL::Options::create();
      nccl->timeout = timeout_of(options);
      impl->group = c10::make_intrusive<c10d::ProcessGroupNCCL>(impl->store, options.rank,
                                                                options.world_size, nccl);
      return;
    }
#endif
    impl->to_host = device.is_cuda();
    auto gloo = c10d::ProcessGroupGloo::Options::create(timeout_of(options));
    gloo->devices.push_back(make_gloo_device(e));
    impl->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl->store, options.rank,
                                                              options.world_size, gloo);
    impl->store->setTimeout(timeout_of(options));
  });
  return std::shared_ptr<Communicator>(new Communicator(options, std::move(impl)));
}

void Communicator::broadcast_(std::vector<torch::Tensor>& tensors, int root) {
  if (!impl_ || tensors.empty()) return;
  TORCH_CHECK(root >= 0 && root < world_size_, "broadcast_: root ", root, " not in [0, ",
              world_size_, ")");
  with_context(impl_->options, "broadcast", [&] {
    flat_collective(tensors, impl_->to_host, [&](std::vector<torch::Tensor>& flat) {
      c10d::BroadcastOptions bo;
      bo.rootRank = root;
      auto work = impl_->group->broadcast(flat, bo);  // c10d::Work (2.x) / ProcessGroup::Work
      work->wait();
    });
  });
}

void Communicator::all_reduce_sum_(std::vector<torch::Tensor>& tensors) {
  if (!impl_ || tensors.empty()) return;
  with_context(impl_->options, "all-reduce", [&] {
    flat_collective(tensors, impl_->to_host, [&](std::vector<torch::Tensor>& flat) {
      c10d::AllreduceOptions ao;
      ao.reduceOp = c10d::ReduceOp::SUM;
      auto work = impl_->group->allreduce(flat, ao);
      work->wait();
    });
  });
}

void Communicator::barrier() {
  if (!impl_) return;
  with_context(impl_->options, "barrier", [&] {
    auto work = impl_->group->barrier();
    work->wait();
  });
}

void broadcast_module_(torch::nn::Module& module, Communicator& comm) {
  if (comm.world_size() == 1) return;
  std::vector<torch::Tensor> tensors = module.parameters();
  for (const auto& b : module.buffers()) tensors.push_back(b);
  comm.broadcast_(tensors, 0);
}

void average_gradients_(const std::vector<torch::Tensor>& parameters, Communicator& comm) {
  if (comm.world_size() == 1) return;
  torch::NoGradGuard no_grad;
  std::vector<const torch::Tensor*> params;
  for (const auto& p : parameters) {
    if (p.requires_grad()) params.push_back(&p);
  }
  if (params.empty()) return;
  // grads[i] (zeros where undefined here) plus a mask: on how many ranks grad i is defined.
  std::vector<torch::Tensor> grads;
  std::vector<float> defined(params.size(), 0.0f);
  for (size_t i = 0; i < params.size(); ++i) {
    const auto& g = params[i]->grad();
    grads.push_back(g.defined() ? g : torch::zeros_like(*params[i]));
    defined[i] = g.defined() ? 1.0f : 0.0f;
  }
  // One tensor built from the host vector, not one fill op per parameter on every step.
  grads.push_back(torch::tensor(defined, torch::kFloat32).to(params[0]->device()));
  comm.all_reduce_sum_(grads);  // one all-reduce per dtype: the mask rides with float32 grads
  const auto count = grads.back().cpu();
  const auto* mask = count.data_ptr<float>();
  for (size_t i = 0; i < params.size(); ++i) {
    if (mask[i] == 0.0f) continue;  // undefined on every rank: stays undefined
    grads[i].div_(static_cast<double>(comm.world_size()));
    if (!params[i]->grad().defined()) params[i]->mutable_grad() = grads[i];
  }
}

void average_buffers_(torch::nn::Module& module, Communicator& comm) {
  if (comm.world_size() == 1) return;
  std::vector<torch::Tensor> floating, other;
  for (const auto& b : module.buffers()) (b.is_floating_point() ? floating : other).push_back(b);
  comm.all_reduce_sum_(floating);
  {
    torch::NoGradGuard no_grad;
    for (auto& b : floating) b.div_(static_cast<double>(comm.world_size()));
  }
  comm.broadcast_(other, 0);
}

}  // namespace calibformer::train
