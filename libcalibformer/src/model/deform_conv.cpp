#include "calibformer/model/deform_conv.h"

#include <cmath>

#include <torch/nn/init.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {
namespace {

/// Bilinear corner (yc, xc) with weight w: flat row index into [B*G*H*W, Cg] and weight,
/// zeroed outside the image. All tensors [B, L, K, G].
void add_corner(const torch::Tensor& yc, const torch::Tensor& xc, const torch::Tensor& w,
                const torch::Tensor& slab, int64_t height, int64_t width,
                std::vector<torch::Tensor>& rows, std::vector<torch::Tensor>& weights) {
  const auto valid = (yc >= 0) & (yc <= height - 1) & (xc >= 0) & (xc <= width - 1);
  const auto pos = yc.clamp(0, height - 1) * width + xc.clamp(0, width - 1);
  rows.push_back(slab + pos.to(torch::kLong));
  weights.push_back(w * valid.to(w.scalar_type()));
}

bool needs_grad(const torch::Tensor& input, const torch::Tensor& offset, const torch::Tensor& mask) {
  return torch::GradMode::is_enabled() &&
         (input.requires_grad() || offset.requires_grad() ||
          (mask.defined() && mask.requires_grad()));
}

/// Differentiable path: one corner at a time, each gathered tensor the size of the column
/// matrix (stacking the four corners first makes 4x larger temporaries).
torch::Tensor sample_columns_autograd(const torch::Tensor& table,
                                      const std::vector<torch::Tensor>& rows,
                                      const std::vector<torch::Tensor>& weights) {
  torch::Tensor cols;
  for (size_t c = 0; c < rows.size(); ++c) {
    const auto taps = table.index_select(0, rows[c].reshape({-1})) *
                      weights[c].reshape({-1, 1}).to(table.scalar_type());
    cols = c == 0 ? taps : cols + taps;
  }
  return cols;
}

/// Inference path: the bilinear sampling as one sparse [rows, H*W] x dense [H*W, Cg] product
/// (CSR, 4 entries per row), which avoids ATen's slow row-by-row index_select.
torch::Tensor sample_columns_sparse(const torch::Tensor& table,
                                    const std::vector<torch::Tensor>& rows,
                                    const std::vector<torch::Tensor>& weights) {
  const auto cols = torch::stack(rows, -1).reshape({-1});
  const auto values = torch::stack(weights, -1).reshape({-1}).to(table.scalar_type());
  const int64_t n = cols.numel() / 4;
  const auto crow = torch::arange(0, 4 * n + 1, 4, cols.options());
  // Unchecked constructor: clamped border corners repeat a column (with weight 0).
  const auto s = at::_sparse_csr_tensor_unsafe(crow, cols, values, {n, table.size(0)},
                                               values.options().layout(torch::kSparseCsr));
  return s.matmul(table);
}

}  // namespace

torch::Tensor deform_conv2d(const torch::Tensor& input, const torch::Tensor& offset,
                            const torch::Tensor& weight, const torch::Tensor& bias,
                            const torch::Tensor& mask, torch::ExpandingArray<2> stride,
                            torch::ExpandingArray<2> padding, torch::ExpandingArray<2> dilation) {
  TORCH_CHECK(input.dim() == 4, "deform_conv2d: input must be [B, C, H, W], got ", input.sizes());
  TORCH_CHECK(weight.dim() == 4 && weight.size(1) == input.size(1),
              "deform_conv2d: weight must be [Cout, ", input.size(1), ", kh, kw], got ",
              weight.sizes());
  const int64_t B = input.size(0), C = input.size(1), H = input.size(2), W = input.size(3);
  const int64_t Co = weight.size(0), kh = weight.size(2), kw = weight.size(3), K = kh * kw;
  const int64_t Ho = (H + 2 * (*padding)[0] - (*dilation)[0] * (kh - 1) - 1) / (*stride)[0] + 1;
  const int64_t Wo = (W + 2 * (*padding)[1] - (*dilation)[1] * (kw - 1) - 1) / (*stride)[1] + 1;
  TORCH_CHECK(offset.dim() == 4 && offset.size(0) == B && offset.size(1) % (2 * K) == 0 &&
                  offset.size(2) == Ho && offset.size(3) == Wo,
              "deform_conv2d: offset must be [", B, ", 2*G*", K, ", ", Ho, ", ", Wo, "], got ",
              offset.sizes());
  const int64_t G = offset.size(1) / (2 * K);
  TORCH_CHECK(C % G == 0, "deform_conv2d: ", G, " offset groups do not divide ", C, " channels");
  TORCH_CHECK(!mask.defined() || mask.sizes() == torch::IntArrayRef({B, G * K, Ho, Wo}),
              "deform_conv2d: mask must be [", B, ", ", G * K, ", ", Ho, ", ", Wo, "], got ",
              mask.sizes());
  TORCH_CHECK(!bias.defined() || bias.sizes() == torch::IntArrayRef({Co}),
              "deform_conv2d: bias must be [", Co, "], got ", bias.sizes());
  const int64_t Cg = C / G, L = Ho * Wo;
  const auto opts = offset.options();

  // Regular sampling grid p_k(y, x) as [L, K].
  const auto oy = torch::arange(Ho, opts).mul((*stride)[0]).sub((*padding)[0]);
  const auto ox = torch::arange(Wo, opts).mul((*stride)[1]).sub((*padding)[1]);
  const auto ky = torch::arange(kh, opts).mul((*dilation)[0]).repeat_interleave(kw);
  const auto kx = torch::arange(kw, opts).mul((*dilation)[1]).repeat({kh});
  const auto base_y = (oy.view({Ho, 1, 1}) + ky.view({1, 1, K})).expand({Ho, Wo, K}).reshape({L, K});
  const auto base_x = (ox.view({1, Wo, 1}) + kx.view({1, 1, K})).expand({Ho, Wo, K}).reshape({L, K});

  // Offsets [B, G, K, 2, L] -> [B, L, K, G, 2].
  const auto off = offset.view({B, G, K, 2, L}).permute({0, 4, 2, 1, 3});
  // NaN offsets (a diverged model) would turn into garbage indices: map them outside the map,
  // where the corner weights are zero. Infinite ones are clamped by add_corner already.
  const auto py = torch::nan_to_num(base_y.view({1, L, K, 1}) + off.select(4, 0), -2.0);
  const auto px = torch::nan_to_num(base_x.view({1, L, K, 1}) + off.select(4, 1), -2.0);
  const auto y0 = py.floor(), x0 = px.floor();
  const auto ly = py - y0, lx = px - x0, hy = 1 - ly, hx = 1 - lx;

  // Row of (b, g, pixel) in the channels-last slab [B*G*H*W, Cg].
  const auto slab = ((torch::arange(B, opts.dtype(torch::kLong)).view({B, 1, 1, 1}) * G +
                      torch::arange(G, opts.dtype(torch::kLong)).view({1, 1, 1, G})) *
                     (H * W));
  std::vector<torch::Tensor> rows, weights;  // per corner, [B, L, K, G]
  add_corner(y0, x0, hy * hx, slab, H, W, rows, weights);
  add_corner(y0, x0 + 1, hy * lx, slab, H, W, rows, weights);
  add_corner(y0 + 1, x0, ly * hx, slab, H, W, rows, weights);
  add_corner(y0 + 1, x0 + 1, ly * lx, slab, H, W, rows, weights);
  const auto table = input.view({B, G, Cg, H * W}).permute({0, 1, 3, 2}).reshape({-1, Cg});
  const auto mask_lkg = mask.defined() ? mask.view({B, G, K, L}).permute({0, 3, 2, 1})
                                        : torch::Tensor();  // [B, L, K, G]
  for (auto& w : weights) {
    if (mask.defined()) w = w * mask_lkg;
  }
  const auto cols = needs_grad(input, offset, mask)
                        ? sample_columns_autograd(table, rows, weights)
                        : sample_columns_sparse(table, rows, weights);  // [B*L*K*G, Cg]
  // weight [Co, C, kh, kw] -> [K*C, Co] in the column order (k, g, cg).
  const auto wmat = weight.view({Co, C, K}).permute({2, 1, 0}).reshape({K * C, Co});
  auto out = torch::matmul(cols.reshape({B, L, K * C}), wmat);  // [B, L, Co]
  count_flops(2 * B * L * K * C * Co);
  if (bias.defined()) out = out + bias;
  return out.permute({0, 2, 1}).contiguous().view({B, Co, Ho, Wo});
}

DeformConv2dImpl::DeformConv2dImpl(const DeformConv2dOptions& o) : options_(o) {
  const int64_t k = o.kernel_size();
  weight = register_parameter("weight", torch::empty({o.out_channels(), o.in_channels(), k, k}));
  bias = register_parameter("bias", torch::zeros({o.out_channels()}));
  conv_offset_mask_ = register_module(
      "conv_offset_mask",
      torch::nn::Conv2d(torch::nn::Conv2dOptions(o.in_channels(), 3 * o.deformable_groups() * k * k, k)
                            .stride(o.stride())
                            .padding(o.padding())
                            .dilation(o.dilation())));
  torch::NoGradGuard no_grad;
  // DCNv2 init: weight ~ U(-1/sqrt(n), 1/sqrt(n)), n = in_channels * k * k; offsets/masks zero.
  const double stdv = 1.0 / std::sqrt(static_cast<double>(o.in_channels() * k * k));
  weight.uniform_(-stdv, stdv);
  conv_offset_mask_->weight.zero_();
  conv_offset_mask_->bias.zero_();
}

torch::Tensor DeformConv2dImpl::forward(const torch::Tensor& x) {
  const auto om = counted_conv(conv_offset_mask_, x);
  const int64_t n = om.size(1) / 3;
  const auto offset = om.narrow(1, 0, 2 * n);
  const auto mask = om.narrow(1, 2 * n, n).sigmoid();
  return deform_conv2d(x, offset, weight, bias, mask, options_.stride(), options_.padding(),
                       options_.dilation());
}

}  // namespace calibformer::model
