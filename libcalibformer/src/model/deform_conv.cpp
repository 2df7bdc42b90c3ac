#include "calibformer/model/deform_conv.h"

#include <algorithm>
#include <cmath>

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/nn/init.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {
namespace {

/// Bilinear corner (yc, xc) with weight w: flat row index into [B*G*H*W, Cg] and weight,
/// zeroed outside the image. All tensors [B, L, K, G].
void add_corner(const torch::Tensor& yc,
                const torch::Tensor& xc,
                const torch::Tensor& w,
                const torch::Tensor& slab,
                int64_t height,
                int64_t width,
                std::vector<torch::Tensor>& rows,
                std::vector<torch::Tensor>& weights) {
  const auto valid = (yc >= 0) & (yc <= height - 1) & (xc >= 0) & (xc <= width - 1);
  const auto pos = yc.clamp(0, height - 1) * width + xc.clamp(0, width - 1);
  rows.push_back(slab + pos.to(torch::kLong));
  weights.push_back(w * valid.to(w.scalar_type()));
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

/// Sampling geometry shared by both paths.
struct SampleGeometry {
  int64_t B, C, H, W, Ho, Wo, kh, kw, G;
  int64_t sh, sw, ph, pw, dh, dw;
  int64_t K() const { return kh * kw; }
  int64_t L() const { return Ho * Wo; }
  int64_t Cg() const { return C / G; }
};

/// ATen path (any device, autograd through index_select): columns [B, L, K*C], order (k, g, cg).
torch::Tensor sample_columns_aten(const torch::Tensor& input,
                                  const torch::Tensor& offset,
                                  const torch::Tensor& mask,
                                  const SampleGeometry& s) {
  const int64_t B = s.B, G = s.G, K = s.K(), L = s.L(), H = s.H, W = s.W, Ho = s.Ho, Wo = s.Wo;
  const auto opts = offset.options();
  // Regular sampling grid p_k(y, x) as [L, K].
  const auto oy = torch::arange(Ho, opts).mul(s.sh).sub(s.ph);
  const auto ox = torch::arange(Wo, opts).mul(s.sw).sub(s.pw);
  const auto ky = torch::arange(s.kh, opts).mul(s.dh).repeat_interleave(s.kw);
  const auto kx = torch::arange(s.kw, opts).mul(s.dw).repeat({s.kh});
  const auto base_y =
      (oy.view({Ho, 1, 1}) + ky.view({1, 1, K})).expand({Ho, Wo, K}).reshape({L, K});
  const auto base_x =
      (ox.view({1, Wo, 1}) + kx.view({1, 1, K})).expand({Ho, Wo, K}).reshape({L, K});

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
  const auto table = input.view({B, G, s.Cg(), H * W}).permute({0, 1, 3, 2}).reshape({-1, s.Cg()});
  if (mask.defined()) {
    const auto mask_lkg = mask.view({B, G, K, L}).permute({0, 3, 2, 1});  // [B, L, K, G]
    for (auto& w : weights) w = w * mask_lkg;
  }
  return sample_columns_autograd(table, rows, weights).view({B, L, K * s.C});
}

/// One sampling point: the four corner offsets into a channels-last row table and their bilinear
/// weights (zero for corners outside the map), plus the fractional parts for the gradient.
template <typename T>
struct Taps {
  int64_t row[4];
  T w[4];
  bool inside[4];
  T ly, lx;
  bool any;
};

template <typename T>
Taps<T> taps_at(T py, T px, int64_t H, int64_t W) {
  Taps<T> t{};
  // Also false for NaN: such a point samples nothing (a diverged model must not index garbage).
  t.any = py > T(-1) && py < T(H) && px > T(-1) && px < T(W);
  if (!t.any) return t;
  const T fy = std::floor(py), fx = std::floor(px);
  const auto y0 = static_cast<int64_t>(fy), x0 = static_cast<int64_t>(fx);
  t.ly = py - fy;
  t.lx = px - fx;
  const T hy = 1 - t.ly, hx = 1 - t.lx;
  const T wy[2] = {hy, t.ly}, wx[2] = {hx, t.lx};
  for (int c = 0; c < 4; ++c) {
    const int64_t yc = y0 + c / 2, xc = x0 + c % 2;
    const bool inside = yc >= 0 && yc < H && xc >= 0 && xc < W;
    t.inside[c] = inside;
    t.row[c] = inside ? yc * W + xc : 0;
    t.w[c] = inside ? wy[c / 2] * wx[c % 2] : T(0);
  }
  return t;
}

/// The sampling point of output position l, tap k, group g.
template <typename T>
void point_of(const SampleGeometry& s,
              const T* off,
              int64_t b,
              int64_t g,
              int64_t k,
              int64_t l,
              T* py,
              T* px) {
  const int64_t K = s.K(), L = s.L();
  const int64_t y = l / s.Wo, x = l % s.Wo, ky = k / s.kw, kx = k % s.kw;
  const T* o = off + (((b * s.G + g) * K + k) * 2) * L + l;
  *py = static_cast<T>(y * s.sh - s.ph + ky * s.dh) + o[0];
  *px = static_cast<T>(x * s.sw - s.pw + kx * s.dw) + o[L];
}

/// cols[b, l, k, g*Cg + cg] = mask * bilinear(table[b, :, g*Cg + cg], point).
template <typename T>
void sample_forward_cpu(
    const SampleGeometry& s, const T* table, const T* off, const T* mask, T* cols) {
  const int64_t K = s.K(), L = s.L(), C = s.C, Cg = s.Cg(), HW = s.H * s.W;
  at::parallel_for(0, s.B * L, 16, [&](int64_t begin, int64_t end) {
    for (int64_t bl = begin; bl < end; ++bl) {
      const int64_t b = bl / L, l = bl % L;
      for (int64_t k = 0; k < K; ++k) {
        for (int64_t g = 0; g < s.G; ++g) {
          T* dst = cols + (bl * K + k) * C + g * Cg;
          T py, px;
          point_of(s, off, b, g, k, l, &py, &px);
          const auto t = taps_at(py, px, s.H, s.W);
          if (!t.any) {
            std::fill(dst, dst + Cg, T(0));
            continue;
          }
          const T m = mask[((b * s.G + g) * K + k) * L + l];
          const T* base = table + b * HW * C + g * Cg;
          const T* s0 = base + t.row[0] * C;
          const T* s1 = base + t.row[1] * C;
          const T* s2 = base + t.row[2] * C;
          const T* s3 = base + t.row[3] * C;
          const T w0 = m * t.w[0], w1 = m * t.w[1], w2 = m * t.w[2], w3 = m * t.w[3];
          for (int64_t c = 0; c < Cg; ++c)
            dst[c] = w0 * s0[c] + w1 * s1[c] + w2 * s2[c] + w3 * s3[c];
        }
      }
    }
  });
}

/// Gradients of sample_forward_cpu: grad_table [B, HW, C] (scatter, one private copy per thread),
/// grad_off [B, G, K, 2, L], grad_mask [B, G, K, L].
template <typename T>
void sample_backward_cpu(const SampleGeometry& s,
                         const T* table,
                         const T* off,
                         const T* mask,
                         const T* grad_cols,
                         T* grad_table_per_thread,
                         int64_t table_numel,
                         T* grad_off,
                         T* grad_mask) {
  const int64_t K = s.K(), L = s.L(), C = s.C, Cg = s.Cg(), HW = s.H * s.W;
  at::parallel_for(0, s.B * L, 16, [&](int64_t begin, int64_t end) {
    T* grad_table = grad_table_per_thread + at::get_thread_num() * table_numel;
    for (int64_t bl = begin; bl < end; ++bl) {
      const int64_t b = bl / L, l = bl % L;
      for (int64_t k = 0; k < K; ++k) {
        for (int64_t g = 0; g < s.G; ++g) {
          const int64_t mk = ((b * s.G + g) * K + k) * L + l;
          const int64_t ok = (((b * s.G + g) * K + k) * 2) * L + l;
          T py, px;
          point_of(s, off, b, g, k, l, &py, &px);
          const auto t = taps_at(py, px, s.H, s.W);
          if (!t.any) {
            grad_off[ok] = grad_off[ok + L] = grad_mask[mk] = T(0);
            continue;
          }
          const T m = mask[mk];
          const T* gc = grad_cols + (bl * K + k) * C + g * Cg;
          const int64_t base = b * HW * C + g * Cg;
          T dot[4];  // grad_col . corner value; corners outside the map hold zero
          for (int c4 = 0; c4 < 4; ++c4) {
            dot[c4] = T(0);
            if (!t.inside[c4]) continue;
            const T* src = table + base + t.row[c4] * C;
            T* dst = grad_table + base + t.row[c4] * C;
            const T wm = m * t.w[c4];
            T acc = 0;
            for (int64_t c = 0; c < Cg; ++c) {
              acc += gc[c] * src[c];
              dst[c] += wm * gc[c];
            }
            dot[c4] = acc;
          }
          const T hy = 1 - t.ly, hx = 1 - t.lx;
          grad_mask[mk] =
              hy * hx * dot[0] + hy * t.lx * dot[1] + t.ly * hx * dot[2] + t.ly * t.lx * dot[3];
          grad_off[ok] = m * (hx * (dot[2] - dot[0]) + t.lx * (dot[3] - dot[1]));
          grad_off[ok + L] = m * (hy * (dot[1] - dot[0]) + t.ly * (dot[3] - dot[2]));
        }
      }
    }
  });
}

/// Autograd Function around the CPU kernels: (input, offset, mask) -> columns [B, L, K*C].
struct DeformSampleCpu : public torch::autograd::Function<DeformSampleCpu> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx,
                               const torch::Tensor& input,
                               const torch::Tensor& offset,
                               const torch::Tensor& mask,
                               std::vector<int64_t> geometry) {
    const SampleGeometry s = unpack(geometry);
    const auto table = input.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, C]
    const auto off = offset.contiguous(), msk = mask.contiguous();
    auto cols = torch::empty({s.B, s.L(), s.K() * s.C}, input.options());
    AT_DISPATCH_FLOATING_TYPES(input.scalar_type(), "deform_sample_forward", [&] {
      sample_forward_cpu<scalar_t>(s, table.data_ptr<scalar_t>(), off.data_ptr<scalar_t>(),
                                   msk.data_ptr<scalar_t>(), cols.data_ptr<scalar_t>());
    });
    ctx->save_for_backward({table, off, msk});
    ctx->saved_data["geometry"] = geometry;
    return cols;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const auto &table = saved[0], &off = saved[1], &msk = saved[2];
    const SampleGeometry s = unpack(ctx->saved_data["geometry"].toIntVector());
    const auto grad_cols = grad_outputs[0].contiguous();
    const int64_t threads = at::get_num_threads();
    auto grad_tables = torch::zeros({threads, s.B, s.H, s.W, s.C}, table.options());
    auto grad_off = torch::empty_like(off), grad_mask = torch::empty_like(msk);
    AT_DISPATCH_FLOATING_TYPES(table.scalar_type(), "deform_sample_backward", [&] {
      sample_backward_cpu<scalar_t>(s, table.data_ptr<scalar_t>(), off.data_ptr<scalar_t>(),
                                    msk.data_ptr<scalar_t>(), grad_cols.data_ptr<scalar_t>(),
                                    grad_tables.data_ptr<scalar_t>(), table.numel(),
                                    grad_off.data_ptr<scalar_t>(), grad_mask.data_ptr<scalar_t>());
    });
    const auto grad_input =
        (threads == 1 ? grad_tables[0] : grad_tables.sum(0)).permute({0, 3, 1, 2});
    return {grad_input.contiguous(), grad_off, grad_mask, torch::Tensor()};
  }

  static std::vector<int64_t> pack(const SampleGeometry& s) {
    return {s.B, s.C, s.H, s.W, s.Ho, s.Wo, s.kh, s.kw, s.G, s.sh, s.sw, s.ph, s.pw, s.dh, s.dw};
  }
  static SampleGeometry unpack(const std::vector<int64_t>& v) {
    return {v[0], v[1], v[2],  v[3],  v[4],  v[5],  v[6], v[7],
            v[8], v[9], v[10], v[11], v[12], v[13], v[14]};
  }
};

}  // namespace

torch::Tensor deform_conv2d(const torch::Tensor& input,
                            const torch::Tensor& offset,
                            const torch::Tensor& weight,
                            const torch::Tensor& bias,
                            const torch::Tensor& mask,
                            torch::ExpandingArray<2> stride,
                            torch::ExpandingArray<2> padding,
                            torch::ExpandingArray<2> dilation,
                            DeformBackend backend) {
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
  TORCH_CHECK(offset.scalar_type() == input.scalar_type() &&
                  (!mask.defined() || mask.scalar_type() == input.scalar_type()),
              "deform_conv2d: input, offset and mask must share a dtype");
  const SampleGeometry s{B,
                         C,
                         H,
                         W,
                         Ho,
                         Wo,
                         kh,
                         kw,
                         G,
                         (*stride)[0],
                         (*stride)[1],
                         (*padding)[0],
                         (*padding)[1],
                         (*dilation)[0],
                         (*dilation)[1]};
  // The kernel is dispatched with AT_DISPATCH_FLOATING_TYPES: float and double.
  const bool kernel =
      input.device().is_cpu() && offset.device().is_cpu() &&
      (input.scalar_type() == torch::kFloat || input.scalar_type() == torch::kDouble);
  const bool use_kernel =
      backend == DeformBackend::kCpuKernel || (backend == DeformBackend::kAuto && kernel);
  TORCH_CHECK(!(backend == DeformBackend::kCpuKernel && !kernel),
              "deform_conv2d: the CPU kernel needs float/double CPU tensors");
  const auto cols =
      use_kernel ? DeformSampleCpu::apply(
                       input, offset,
                       mask.defined() ? mask : torch::ones({B, G * K, Ho, Wo}, offset.options()),
                       DeformSampleCpu::pack(s))
                 : sample_columns_aten(input, offset, mask, s);  // [B, L, K*C]
  // weight [Co, C, kh, kw] -> [K*C, Co] in the column order (k, g, cg).
  const auto wmat = weight.view({Co, C, K}).permute({2, 1, 0}).reshape({K * C, Co});
  auto out = torch::matmul(cols, wmat);  // [B, L, Co]
  count_flops(2 * B * s.L() * K * C * Co);
  if (bias.defined()) out = out + bias;
  return out.permute({0, 2, 1}).contiguous().view({B, Co, Ho, Wo});
}

DeformConv2dImpl::DeformConv2dImpl(const DeformConv2dOptions& o) : options_(o) {
  const int64_t k = o.kernel_size();
  weight = register_parameter("weight", torch::empty({o.out_channels(), o.in_channels(), k, k}));
  bias = register_parameter("bias", torch::zeros({o.out_channels()}));
  conv_offset_mask_ =
      register_module("conv_offset_mask",
                      torch::nn::Conv2d(torch::nn::Conv2dOptions(
                                            o.in_channels(), 3 * o.deformable_groups() * k * k, k)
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
