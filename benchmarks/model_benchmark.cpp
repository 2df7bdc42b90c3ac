/// Forward latency of a CalibFormer config at batch 1, per stage, with FLOPs and GFLOP/s next to
/// the sgemm peak measured in the same run; plus DCN vs plain conv of the same shape.
/// Usage: model_benchmark [--config configs/paper.yaml] [--threads N] [--iters N] [--device
/// cpu|cuda]
///                        [--onednn auto|on|off]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <torch/cuda.h>
#include <torch/nn.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/threads.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/model/deform_conv.h"
#include "calibformer/model/flops.h"
#include "calibformer/model/model_info.h"
#include "calibformer/tensor/device.h"

namespace {
using namespace calibformer;
using Clock = std::chrono::steady_clock;

void sync(const torch::Tensor& t) {
  if (t.is_cuda()) t.sum().item<float>();  // blocks until the queued kernels are done
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Median seconds of fn over iters runs after 2 warm-up runs.
template <typename Fn>
double time_median(int iters, Fn fn) {
  for (int i = 0; i < 2; ++i) fn();
  std::vector<double> t;
  for (int i = 0; i < iters; ++i) {
    const auto start = Clock::now();
    fn();
    t.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  return median_of(std::move(t));
}

double sgemm_peak(const torch::Device& device, int iters) {
  const int64_t n = 1024;
  const auto a = torch::randn({n, n}, device), b = torch::randn({n, n}, device);
  const double s = time_median(iters, [&] { sync(torch::matmul(a, b)); });
  return 2.0 * n * n * n / s / 1e9;
}

/// Records the time at which each stage's last intermediate is ready.
struct StageClock : model::ForwardObserver {
  std::vector<std::pair<std::string, Clock::time_point>> marks;
  void on_feature(const std::string& stage, const std::string&, const torch::Tensor& t) override {
    sync(t);
    if (!marks.empty() && marks.back().first == stage) {
      marks.back().second = Clock::now();
    } else {
      marks.emplace_back(stage, Clock::now());
    }
  }
};

void bench_dcn(const torch::Device& device, int iters, double peak) {
  const int64_t B = 1, C = 128, H = 32, W = 64;
  const auto x = torch::randn({B, C, H, W}, device), w = torch::randn({C, C, 3, 3}, device);
  const auto offset = torch::randn({B, 18, H, W}, device), mask = torch::rand({B, 9, H, W}, device);
  const double flops = 2.0 * B * C * C * 9 * H * W;
  namespace F = torch::nn::functional;
  const auto conv = [&] { return F::conv2d(x, w, F::Conv2dFuncOptions().padding(1)); };
  const auto dcn = [&] { return model::deform_conv2d(x, offset, w, {}, mask, 1, 1, 1); };
  double t_conv = 0, t_dcn = 0;
  {
    torch::NoGradGuard no_grad;
    t_conv = time_median(iters, [&] { sync(conv()); });
    t_dcn = time_median(iters, [&] { sync(dcn()); });
  }
  std::printf(
      "DCN B1_C128_H32_W64 3x3 forward: conv %.2f ms (%.1f GFLOP/s), dcn %.2f ms "
      "(%.1f GFLOP/s, %.0f%% of sgemm peak), dcn/conv %.2f\n",
      t_conv * 1e3, flops / t_conv / 1e9, t_dcn * 1e3, flops / t_dcn / 1e9,
      100.0 * flops / t_dcn / 1e9 / peak, t_dcn / t_conv);
  // Training: forward + backward with gradients for input, weight, offsets and mask.
  const auto xg = x.clone().requires_grad_(), wg = w.clone().requires_grad_();
  const auto og = offset.clone().requires_grad_(), mg = mask.clone().requires_grad_();
  const double tb_conv = time_median(iters, [&] {
    F::conv2d(xg, wg, F::Conv2dFuncOptions().padding(1)).sum().backward();
    sync(wg.grad());
  });
  const double tb_dcn = time_median(iters, [&] {
    model::deform_conv2d(xg, og, wg, {}, mg, 1, 1, 1).sum().backward();
    sync(wg.grad());
  });
  std::printf(
      "DCN B1_C128_H32_W64 3x3 forward+backward: conv %.2f ms, dcn %.2f ms, dcn/conv %.2f\n",
      tb_conv * 1e3, tb_dcn * 1e3, tb_dcn / tb_conv);
}

/// The command line (see the file comment).
struct Args {
  std::string config_path = "configs/paper.yaml", device_name = "cpu", onednn = "auto";
  int threads = 0, iters = 5;
};

/// False after naming an unknown option on stderr.
bool parse_args(int argc, char** argv, Args* a) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i], value = argv[i + 1];
    if (key == "--config")
      a->config_path = value;
    else if (key == "--threads")
      a->threads = std::stoi(value);
    else if (key == "--iters")
      a->iters = std::stoi(value);
    else if (key == "--device")
      a->device_name = value;
    else if (key == "--onednn")
      a->onednn = value;
    else {
      std::fprintf(stderr, "unknown option %s\n", key.c_str());
      return false;
    }
  }
  return true;
}

/// Median milliseconds of each stage of the forward pass over `iters` runs after 2 warm-up
/// runs, the stages in their order, and the whole pass's under "total".
struct StageTimes {
  std::vector<std::string> order;
  std::map<std::string, double> ms;
};

StageTimes time_stages(model::CalibNet& net,
                       const torch::Tensor& cam,
                       const torch::Tensor& lidar,
                       int iters) {
  std::map<std::string, std::vector<double>> stage_ms;
  StageTimes out;
  std::vector<double> total_ms;
  for (int i = 0; i < iters + 2; ++i) {
    StageClock clock;
    const auto start = Clock::now();
    net->forward_observed(cam, lidar, &clock);
    if (i < 2) continue;  // warm-up
    auto prev = start;
    out.order.clear();
    for (const auto& m : clock.marks) {
      stage_ms[m.first].push_back(
          std::chrono::duration<double, std::milli>(m.second - prev).count());
      out.order.push_back(m.first);
      prev = m.second;
    }
    total_ms.push_back(std::chrono::duration<double, std::milli>(prev - start).count());
  }
  for (const auto& [stage, ms] : stage_ms) out.ms[stage] = median_of(ms);
  out.ms["total"] = median_of(total_ms);
  return out;
}

void print_stages(const StageTimes& times,
                  const std::map<std::string, int64_t>& flops,
                  double peak) {
  std::printf("%-12s %10s %10s %10s %8s\n", "stage", "ms", "GFLOP", "GFLOP/s", "% peak");
  const auto line = [&](const std::string& stage, double ms, double gf) {
    std::printf("%-12s %10.2f %10.3f %10.1f %7.0f%%\n", stage.c_str(), ms, gf, gf / ms * 1e3,
                100.0 * gf / ms * 1e3 / peak);
  };
  double total_flops = 0;
  for (const auto& stage : times.order) {
    const auto it = flops.find(stage);
    const double gf = it == flops.end() ? 0.0 : static_cast<double>(it->second) / 1e9;
    total_flops += gf;
    line(stage, times.ms.at(stage), gf);
  }
  line("total", times.ms.at("total"), total_flops);
}

/// The network's FLOPs per stage and its per-stage latency on random inputs.
void bench_network(const config::CalibConfig& cfg,
                   const torch::Device& device,
                   int iters,
                   double peak) {
  torch::manual_seed(0);
  model::CalibNet net(cfg.model);
  net->to(device);
  net->eval();
  std::printf("parameters: %lld\n", static_cast<long long>(model::count_parameters(*net)));
  torch::NoGradGuard no_grad;
  const auto cam = torch::randn({1, 3, cfg.input.net_height, cfg.input.net_width}, device);
  const auto lidar = torch::randn({1, 2, cfg.input.net_height, cfg.input.net_width}, device);
  std::map<std::string, int64_t> flops;
  {
    model::FlopCounter counter;
    net(cam, lidar);
    flops = counter.by_stage();
  }
  print_stages(time_stages(net, cam, lidar, iters), flops, peak);
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse_args(argc, argv, &a)) return 2;
  core::tune_allocator();
  const bool onednn_on = tensor::set_onednn(tensor::parse_onednn(a.onednn));
  tensor::set_num_threads(a.threads > 0 ? std::optional<int>(a.threads) : std::nullopt);
  if (a.device_name == "cuda" && !torch::cuda::is_available()) {
    std::fprintf(stderr, "CUDA not available\n");
    return 1;
  }
  const torch::Device device(a.device_name);
  const auto cfg = config::load_config(a.config_path);
  std::printf("device %s, %d threads, oneDNN %s, config %s (%lldx%lld)\n", a.device_name.c_str(),
              torch::get_num_threads(), onednn_on ? "on" : "off", a.config_path.c_str(),
              static_cast<long long>(cfg.input.net_width),
              static_cast<long long>(cfg.input.net_height));
  const double peak = sgemm_peak(device, a.iters);
  std::printf("sgemm 1024^3 peak: %.1f GFLOP/s\n", peak);
  bench_dcn(device, a.iters, peak);
  bench_network(cfg, device, a.iters, peak);
  return 0;
}
