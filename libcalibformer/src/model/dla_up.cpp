#include "calibformer/model/dla_up.h"

#include <cmath>

#include <c10/util/StringUtil.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/batchnorm.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {
namespace {

/// CenterTrack's fill_up_weights: a bilinear kernel in every depthwise channel.
void fill_up_weights(torch::nn::ConvTranspose2d& up) {
  torch::NoGradGuard no_grad;
  auto w = up->weight;  // [C, 1, k, k]
  const int64_t k = w.size(2);
  const double f = std::ceil(static_cast<double>(k) / 2.0);
  const double c = (2 * f - 1 - std::fmod(f, 2.0)) / (2.0 * f);
  auto kernel = torch::empty({k, k}, torch::kFloat64);
  auto acc = kernel.accessor<double, 2>();
  for (int64_t i = 0; i < k; ++i) {
    for (int64_t j = 0; j < k; ++j) {
      acc[i][j] = (1 - std::fabs(static_cast<double>(i) / f - c)) *
                  (1 - std::fabs(static_cast<double>(j) / f - c));
    }
  }
  w.copy_(kernel.to(w.scalar_type()).expand_as(w));
}

}  // namespace

torch::Tensor upsample_depthwise(const torch::Tensor& x, const torch::Tensor& weight, int64_t f) {
  const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), h = f / 2;
  TORCH_CHECK(f >= 2 && f % 2 == 0 && weight.sizes() == torch::IntArrayRef({C, 1, 2 * f, 2 * f}),
              "upsample_depthwise: expected an even factor and weight [", C, ", 1, ", 2 * f, ", ",
              2 * f, "], got f = ", f, " and ", weight.sizes());
  // out[f m + a] = w[a + h] x[m] + w[a + h + f] x[m - 1]  (a < h)
  //                           + w[a + h - f] x[m + 1]  (a >= h)       per axis, h = padding.
  const auto xp = torch::constant_pad_nd(x, {1, 1, 1, 1}, 0.0);
  const auto shifted = [&](int64_t dy, int64_t dx) {
    return xp.narrow(2, 1 + dy, H).narrow(3, 1 + dx, W);
  };
  const auto halves = [&](const torch::Tensor& lo, const torch::Tensor& hi, int64_t dim) {
    auto sizes = lo.sizes().vec();
    sizes[static_cast<size_t>(dim)] = h;
    return torch::cat({lo.expand(sizes), hi.expand(sizes)}, dim);
  };
  const auto v = [&](int64_t dy, int64_t dx) {
    return shifted(dy, dx).reshape({B, C, H, 1, W, 1});
  };
  const auto t_main = x.reshape({B, C, H, 1, W, 1});
  const auto t_rows = halves(v(-1, 0), v(1, 0), 3);  // [B, C, H, f, W, 1]
  const auto t_cols = halves(v(0, -1), v(0, 1), 5);  // [B, C, H, 1, W, f]
  const auto t_diag = halves(halves(v(-1, -1), v(-1, 1), 5), halves(v(1, -1), v(1, 1), 5), 3);
  const auto a = torch::arange(f, torch::TensorOptions().dtype(torch::kLong).device(x.device()));
  const auto main_tap = a + h, side_tap = torch::where(a < h, a + h + f, a + h - f);
  const auto w = [&](const torch::Tensor& ty, const torch::Tensor& tx) {
    return weight.index_select(2, ty).index_select(3, tx).view({1, C, 1, f, 1, f});
  };
  const auto out = t_main * w(main_tap, main_tap) + t_rows * w(side_tap, main_tap) +
                   t_cols * w(main_tap, side_tap) + t_diag * w(side_tap, side_tap);
  count_flops(2 * x.numel() * 4 * f * f);  // as the transposed conv it replaces
  return out.view({B, C, H * f, W * f});
}

DeformConvBlockImpl::DeformConvBlockImpl(int64_t in_channels,
                                         int64_t out_channels,
                                         int64_t deformable_groups) {
  conv_ = register_module("conv", DeformConv2d(DeformConv2dOptions(in_channels, out_channels, 3)
                                                   .padding(1)
                                                   .deformable_groups(deformable_groups)));
  actf_ = register_module(
      "actf", torch::nn::Sequential(
                  torch::nn::BatchNorm2d(torch::nn::BatchNorm2dOptions(out_channels).momentum(0.1)),
                  torch::nn::ReLU()));
}

torch::Tensor DeformConvBlockImpl::forward(const torch::Tensor& x) {
  return actf_->forward(conv_(x));
}

IDAUpImpl::IDAUpImpl(int64_t o,
                     const std::vector<int64_t>& channels,
                     const std::vector<int64_t>& up_factors,
                     int64_t groups) {
  TORCH_CHECK(channels.size() == up_factors.size() && !channels.empty(),
              "IDAUp: channels and up_factors must have the same, nonzero length");
  if (channels[0] != o) proj0_ = register_module("proj_0", DeformConvBlock(channels[0], o, groups));
  up_factors_ = up_factors;
  proj_.emplace_back(nullptr);
  node_.emplace_back(nullptr);
  up_.emplace_back(nullptr);
  for (size_t i = 1; i < channels.size(); ++i) {
    const int64_t f = up_factors[i];
    proj_.push_back(register_module(c10::str("proj_", i), DeformConvBlock(channels[i], o, groups)));
    auto up = torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(o, o, 2 * f)
                                             .stride(f)
                                             .padding(f / 2)
                                             .groups(o)
                                             .bias(false));
    fill_up_weights(up);
    up_.push_back(register_module(c10::str("up_", i), up));
    node_.push_back(register_module(c10::str("node_", i), DeformConvBlock(o, o, groups)));
  }
}

void IDAUpImpl::forward(std::vector<torch::Tensor>& layers, int64_t startp, int64_t endp) {
  if (proj0_) layers[startp] = proj0_(layers[startp]);
  for (int64_t i = startp + 1; i < endp; ++i) {
    const auto j = static_cast<size_t>(i - startp);
    layers[i] = upsample_depthwise(proj_[j](layers[i]), up_[j]->weight, up_factors_[j]);
    layers[i] = node_[j](layers[i] + layers[i - 1]);
  }
}

DLAUpImpl::DLAUpImpl(const std::vector<int64_t>& channels, int64_t groups) {
  const auto n = static_cast<int64_t>(channels.size());
  std::vector<int64_t> in_channels = channels;
  std::vector<int64_t> scales(channels.size());
  for (int64_t i = 0; i < n; ++i) scales[i] = int64_t{1} << i;
  for (int64_t i = 0; i + 1 < n; ++i) {
    const int64_t j = n - i - 2;  // Python's -i - 2
    std::vector<int64_t> ch(in_channels.begin() + j, in_channels.end());
    std::vector<int64_t> up(scales.begin() + j, scales.end());
    for (auto& u : up) u /= scales[j];
    ida_.push_back(register_module(c10::str("ida_", i), IDAUp(channels[j], ch, up, groups)));
    for (int64_t k = j + 1; k < n; ++k) {
      scales[k] = scales[j];
      in_channels[k] = channels[j];
    }
  }
}

std::vector<torch::Tensor> DLAUpImpl::forward(std::vector<torch::Tensor> layers) {
  const auto n = static_cast<int64_t>(layers.size());
  std::vector<torch::Tensor> out{layers.back()};
  for (int64_t i = 0; i + 1 < n; ++i) {
    ida_[static_cast<size_t>(i)]->forward(layers, n - i - 2, n);
    out.insert(out.begin(), layers.back());
  }
  return out;
}

DlaNeckImpl::DlaNeckImpl(const config::DlaConfig& cfg, const std::vector<int64_t>& widths) {
  cfg.validate();
  TORCH_CHECK(widths.size() == 4, "DlaNeck: expected 4 stage widths, got ", widths.size());
  num_levels_ = static_cast<int64_t>(std::lround(std::log2(cfg.upsampling_rate))) + 1;
  const std::vector<int64_t> channels(widths.end() - num_levels_, widths.end());
  dla_up_ = register_module("dla_up", DLAUp(channels, cfg.deformable_groups));
  const int64_t m = std::max<int64_t>(num_levels_ - 1, 1);
  std::vector<int64_t> up(static_cast<size_t>(m));
  for (int64_t i = 0; i < m; ++i) up[static_cast<size_t>(i)] = int64_t{1} << i;
  ida_up_ =
      register_module("ida_up", IDAUp(cfg.out_channels,
                                      std::vector<int64_t>(channels.begin(), channels.begin() + m),
                                      up, cfg.deformable_groups));
}

torch::Tensor DlaNeckImpl::forward(const std::vector<torch::Tensor>& stages) {
  TORCH_CHECK(stages.size() == 4, "DlaNeck: expected 4 backbone stages, got ", stages.size());
  auto out = dla_up_->forward(std::vector<torch::Tensor>(stages.end() - num_levels_, stages.end()));
  const int64_t m = std::max<int64_t>(num_levels_ - 1, 1);
  std::vector<torch::Tensor> y(out.begin(), out.begin() + m);
  ida_up_->forward(y, 0, m);
  return y.back();
}

}  // namespace calibformer::model
