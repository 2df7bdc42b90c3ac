// Test-only worker for distributed_test.cpp: one rank of a data-parallel run of a tiny
// BatchNorm-free model. Trains --steps Adam steps on its shard of a fixed dataset with the
// trainer's arithmetic (global batch B, rank r's part of step k = samples
// [k*B + r*B/w, k*B + (r+1)*B/w)), then sets rank-dependent buffers and reconciles them.
// Writes [initial parameters..., final parameters..., stat, count] with torch::save to --out.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <ATen/Parallel.h>
#include <c10/util/Exception.h>
#include <torch/nn/functional/loss.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/optim/adam.h>
#include <torch/serialize.h>

#include "calibformer/train/distributed.h"

namespace {
using namespace calibformer;

struct WorkerArgs {
  train::DistributedOptions dist;
  std::string out;
  int64_t steps = 5;
  int64_t batch = 8;  ///< global batch
};

class TinyNetImpl : public torch::nn::Module {
 public:
  TinyNetImpl()
      : conv(register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(1, 4, 3)))),
        fc(register_module("fc", torch::nn::Linear(4 * 4 * 4, 3))),
        unused(register_module("unused", torch::nn::Linear(2, 2))),
        stat(register_buffer("stat", torch::zeros({3}))),
        count(register_buffer("count", torch::zeros({1}, torch::kInt64))) {}
  /// x: [B, 1, 6, 6] -> [B, 3]
  torch::Tensor forward(const torch::Tensor& x) { return fc(torch::tanh(conv(x)).flatten(1)); }

  torch::nn::Conv2d conv;
  torch::nn::Linear fc;
  torch::nn::Linear unused;  // never in the graph: its gradients stay undefined on every rank
  torch::Tensor stat, count;
};
TORCH_MODULE(TinyNet);

WorkerArgs parse(int argc, char** argv) {
  WorkerArgs a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--world-size")
      a.dist.world_size = std::stoi(v);
    else if (k == "--rank")
      a.dist.rank = std::stoi(v);
    else if (k == "--master")
      a.dist.master = v;
    else if (k == "--timeout-s")
      a.dist.timeout_s = a.dist.rendezvous_timeout_s = std::stod(v);
    else if (k == "--steps")
      a.steps = std::stoll(v);
    else if (k == "--out")
      a.out = v;
    else
      throw std::invalid_argument("unknown flag " + k);
  }
  return a;
}

std::vector<torch::Tensor> snapshot(TinyNet& net) {
  std::vector<torch::Tensor> out;
  for (const auto& p : net->parameters()) out.push_back(p.detach().clone());
  return out;
}

void run(const WorkerArgs& a) {
  at::set_num_threads(1);
  const int w = a.dist.world_size, r = a.dist.rank;
  auto comm = train::Communicator::create(a.dist, torch::kCPU);
  torch::manual_seed(7 + static_cast<uint64_t>(r));  // rank-dependent init: the broadcast fixes it
  TinyNet net;
  train::broadcast_module_(*net, *comm);
  auto saved = snapshot(net);
  torch::manual_seed(1234);  // the same dataset on every rank
  const auto x = torch::randn({a.steps * a.batch, 1, 6, 6});
  const auto y = torch::randn({a.steps * a.batch, 3});
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-2));
  const int64_t b = a.batch / w;
  for (int64_t k = 0; k < a.steps; ++k) {
    const int64_t begin = k * a.batch + r * b;
    adam.zero_grad();
    torch::nn::functional::mse_loss(net->forward(x.narrow(0, begin, b)), y.narrow(0, begin, b))
        .backward();
    train::average_gradients_(net->parameters(), *comm);
    if (net->unused->weight.grad().defined()) throw std::runtime_error("unused.weight got a grad");
    adam.step();
  }
  for (auto& t : snapshot(net)) saved.push_back(t);
  {
    torch::NoGradGuard no_grad;
    net->stat.fill_(static_cast<double>(r + 1));  // like BatchNorm running stats that drifted
    net->count.fill_(10 + r);
  }
  train::average_buffers_(*net, *comm);
  saved.push_back(net->stat.clone());
  saved.push_back(net->count.clone());
  comm->barrier();
  torch::save(saved, a.out);
}
}  // namespace

int main(int argc, char** argv) {
  try {
    run(parse(argc, argv));
  } catch (const c10::Error& e) {
    std::fprintf(stderr, "distributed_worker: %s\n", e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "distributed_worker: %s\n", e.what());
    return 1;
  }
  return 0;
}
