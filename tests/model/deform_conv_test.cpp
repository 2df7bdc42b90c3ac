#include "calibformer/model/deform_conv.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>

#include "testutil/tensor_matchers.h"

namespace calibformer::model {
namespace {

using testutil::IsCloseTensor;
namespace F = torch::nn::functional;

struct Geometry {
  int64_t stride, padding, dilation;
};

double bilinear(
    const torch::TensorAccessor<double, 2>& img, int64_t H, int64_t W, double y, double x) {
  const double y0 = std::floor(y), x0 = std::floor(x);
  double v = 0;
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      const auto yi = static_cast<int64_t>(y0) + dy, xi = static_cast<int64_t>(x0) + dx;
      if (yi < 0 || yi >= H || xi < 0 || xi >= W) continue;
      const double wy = dy == 0 ? 1 - (y - y0) : y - y0;
      const double wx = dx == 0 ? 1 - (x - x0) : x - x0;
      v += wy * wx * img[yi][xi];
    }
  }
  return v;
}

/// Naive loops of the DCNv2 definition, float64.
torch::Tensor naive_deform_conv(const torch::Tensor& input,
                                const torch::Tensor& offset,
                                const torch::Tensor& weight,
                                const torch::Tensor& bias,
                                const torch::Tensor& mask,
                                Geometry g) {
  const auto in = input.to(torch::kFloat64), off = offset.to(torch::kFloat64);
  const auto w = weight.to(torch::kFloat64), m = mask.to(torch::kFloat64);
  const int64_t B = in.size(0), C = in.size(1), H = in.size(2), W = in.size(3);
  const int64_t Co = w.size(0), kh = w.size(2), kw = w.size(3), K = kh * kw;
  const int64_t Ho = off.size(2), Wo = off.size(3), G = off.size(1) / (2 * K), Cg = C / G;
  auto out = torch::zeros({B, Co, Ho, Wo}, torch::kFloat64);
  auto ia = in.accessor<double, 4>(), oa = off.accessor<double, 4>(), wa = w.accessor<double, 4>();
  auto ma = m.accessor<double, 4>(), ra = out.accessor<double, 4>();
  for (int64_t b = 0; b < B; ++b)
    for (int64_t o = 0; o < Co; ++o)
      for (int64_t i = 0; i < Ho; ++i)
        for (int64_t j = 0; j < Wo; ++j) {
          double acc = bias.defined() ? bias[o].item<double>() : 0.0;
          for (int64_t c = 0; c < C; ++c) {
            const int64_t grp = c / Cg;
            for (int64_t k = 0; k < K; ++k) {
              const int64_t ky = k / kw, kx = k % kw;
              const double y = static_cast<double>(i * g.stride - g.padding + ky * g.dilation) +
                               oa[b][2 * (grp * K + k)][i][j];
              const double x = static_cast<double>(j * g.stride - g.padding + kx * g.dilation) +
                               oa[b][2 * (grp * K + k) + 1][i][j];
              acc += wa[o][c][ky][kx] * ma[b][grp * K + k][i][j] * bilinear(ia[b][c], H, W, y, x);
            }
          }
          ra[b][o][i][j] = acc;
        }
  return out;
}

int64_t out_size(int64_t n, int64_t k, Geometry g) {
  return (n + 2 * g.padding - g.dilation * (k - 1) - 1) / g.stride + 1;
}

class DeformConvGeometryTest : public ::testing::TestWithParam<Geometry> {};

TEST_P(DeformConvGeometryTest, ZeroOffsetUnitMaskEqualsConv) {
  torch::manual_seed(0);
  const auto g = GetParam();
  const auto x = torch::randn({2, 6, 9, 11});
  const auto w = torch::randn({5, 6, 3, 3});
  const auto b = torch::randn({5});
  const int64_t Ho = out_size(9, 3, g), Wo = out_size(11, 3, g);
  const auto offset = torch::zeros({2, 2 * 9, Ho, Wo});
  const auto mask = torch::ones({2, 9, Ho, Wo});
  const auto y = deform_conv2d(x, offset, w, b, mask, g.stride, g.padding, g.dilation);
  const auto ref = F::conv2d(
      x, w,
      F::Conv2dFuncOptions().bias(b).stride(g.stride).padding(g.padding).dilation(g.dilation));
  EXPECT_THAT(y, IsCloseTensor(ref, 1e-4, 1e-4));
}

TEST_P(DeformConvGeometryTest, RandomFractionalOffsetsAndMasksMatchNaiveReference) {
  torch::manual_seed(1);
  const auto g = GetParam();
  const int64_t G = 2;
  const auto x = torch::randn({2, 4, 7, 8});
  const auto w = torch::randn({3, 4, 3, 3});
  const auto b = torch::randn({3});
  const int64_t Ho = out_size(7, 3, g), Wo = out_size(8, 3, g);
  // Offsets up to +-3 cells: many samples leave the image on every border.
  const auto offset = (torch::rand({2, 2 * G * 9, Ho, Wo}) - 0.5) * 6.0;
  const auto mask = torch::rand({2, G * 9, Ho, Wo});
  const auto y = deform_conv2d(x, offset, w, b, mask, g.stride, g.padding, g.dilation);
  EXPECT_THAT(y, IsCloseTensor(naive_deform_conv(x, offset, w, b, mask, g), 1e-4, 1e-4));
}

// The CPU kernel (a hand-written backward) against the ATen path (autograd of index ops), with
// several threads so the per-thread scatter buffers are summed.
TEST_P(DeformConvGeometryTest, CpuKernelMatchesAtenPathInValueAndEveryGradient) {
  torch::manual_seed(5);
  const int threads = torch::get_num_threads();
  torch::set_num_threads(2);
  const auto g = GetParam();
  const int64_t G = 2;
  const auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  const int64_t Ho = out_size(7, 3, g), Wo = out_size(9, 3, g);
  const auto x0 = torch::randn({2, 4, 7, 9}, opts), w0 = torch::randn({3, 4, 3, 3}, opts);
  const auto off0 = (torch::rand({2, 2 * G * 9, Ho, Wo}, opts) - 0.5) * 6.0;
  const auto m0 = torch::rand({2, G * 9, Ho, Wo}, opts);
  const auto proj = torch::randn({2, 3, Ho, Wo}, opts);
  std::vector<std::vector<torch::Tensor>> results;
  for (const auto backend : {DeformBackend::kAten, DeformBackend::kCpuKernel}) {
    auto x = x0.clone().requires_grad_(), w = w0.clone().requires_grad_();
    auto off = off0.clone().requires_grad_(), m = m0.clone().requires_grad_();
    const auto y = deform_conv2d(x, off, w, {}, m, g.stride, g.padding, g.dilation, backend);
    (y * proj).sum().backward();
    results.push_back({y.detach(), x.grad(), w.grad(), off.grad(), m.grad()});
  }
  torch::set_num_threads(threads);
  const char* names[] = {"output", "grad input", "grad weight", "grad offset", "grad mask"};
  for (size_t i = 0; i < results[0].size(); ++i) {
    EXPECT_GT(results[1][i].abs().sum().item<double>(), 0.0) << names[i];
    EXPECT_THAT(results[1][i], IsCloseTensor(results[0][i], 1e-9, 1e-9)) << names[i];
  }
}

INSTANTIATE_TEST_SUITE_P(
    Geometries,
    DeformConvGeometryTest,
    ::testing::Values(Geometry{1, 1, 1}, Geometry{2, 1, 1}, Geometry{1, 0, 1}, Geometry{1, 2, 2}));

TEST(DeformConvTest, IntegerOffsetsEqualShiftedConv) {
  torch::manual_seed(2);
  const auto x = torch::randn({1, 3, 8, 10});
  const auto w = torch::randn({4, 3, 3, 3});
  const int64_t dy = 1, dx = -2;
  auto offset = torch::zeros({1, 18, 8, 10});
  offset.slice(1, 0, 18, 2).fill_(dy);
  offset.slice(1, 1, 18, 2).fill_(dx);
  const auto y = deform_conv2d(x, offset, w, {}, {}, 1, 1, 1);
  // out(i, j) = sum w(ky, kx) x(i - 1 + ky + dy, j - 1 + kx + dx): a conv over x zero-padded by
  // p = 3, read at (i + p - 1 + dy, j + p - 1 + dx).
  const int64_t p = 3;
  const auto ref = F::conv2d(F::pad(x, F::PadFuncOptions({p, p, p, p})), w)
                       .slice(2, p - 1 + dy, p - 1 + dy + 8)
                       .slice(3, p - 1 + dx, p - 1 + dx + 10);
  EXPECT_THAT(y, IsCloseTensor(ref, 1e-4, 1e-4));
}

TEST(DeformConvTest, SamplesExactlyOnAndBeyondBordersAreZeroPadded) {
  const auto x = torch::ones({1, 1, 4, 4});
  const auto w = torch::ones({1, 1, 1, 1});
  auto offset = torch::zeros({1, 2, 4, 4});
  offset[0][0].fill_(-0.5);  // row -0.5 at the top: half of a zero-padded row
  offset[0][1].fill_(4.0);   // column >= W everywhere on the right half
  const auto y = deform_conv2d(x, offset, w, {}, {}, 1, 0, 1);
  const auto ref = naive_deform_conv(x, offset, w, {}, torch::ones({1, 1, 4, 4}), {1, 0, 1});
  EXPECT_THAT(y, IsCloseTensor(ref, 1e-6, 1e-6));
  EXPECT_NEAR(y[0][0][0][0].item<double>(), 0.0, 1e-7);  // x = 4 is outside
}

class DeformConvBackendTest : public ::testing::TestWithParam<DeformBackend> {};

TEST_P(DeformConvBackendTest, Float64GradientsMatchFiniteDifferences) {
  torch::manual_seed(3);
  const auto backend = GetParam();
  const auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  auto x = torch::randn({1, 2, 5, 5}, opts).requires_grad_();
  auto w = torch::randn({2, 2, 3, 3}, opts).requires_grad_();
  // Offsets away from integers, so that finite differences do not cross a bilinear kink.
  auto offset =
      (torch::randint(-2, 2, {1, 18, 5, 5}, opts) + 0.3 + 0.4 * torch::rand({1, 18, 5, 5}, opts))
          .requires_grad_();
  auto mask = torch::rand({1, 9, 5, 5}, opts).requires_grad_();
  const auto proj = torch::randn({1, 2, 5, 5}, opts);
  const auto f = [&] {
    return (deform_conv2d(x, offset, w, {}, mask, 1, 1, 1, backend) * proj).sum();
  };
  f().backward();
  const double eps = 1e-6;
  for (auto* t : {&x, &w, &offset, &mask}) {
    const auto grad = t->grad().clone();
    auto flat = t->data().view({-1});
    for (int64_t i = 0; i < flat.numel(); i += 7) {
      torch::NoGradGuard no_grad;
      const double v = flat[i].item<double>();
      flat[i] = v + eps;
      const double up = f().item<double>();
      flat[i] = v - eps;
      const double down = f().item<double>();
      flat[i] = v;
      EXPECT_NEAR(grad.view({-1})[i].item<double>(), (up - down) / (2 * eps), 1e-6);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Backends,
                         DeformConvBackendTest,
                         ::testing::Values(DeformBackend::kAten, DeformBackend::kCpuKernel));

TEST(DeformConvTest, ModuleStartsAsHalfMaskedConvAndHasDcnNames) {
  torch::manual_seed(4);
  DeformConv2d dcn(DeformConv2dOptions(3, 4, 3).padding(1));
  const auto params = dcn->named_parameters();
  for (const auto* name : {"weight", "bias", "conv_offset_mask.weight", "conv_offset_mask.bias"}) {
    EXPECT_TRUE(params.contains(name)) << name;
  }
  EXPECT_EQ(dcn->named_parameters()["conv_offset_mask.weight"].size(0), 27);
  const auto x = torch::randn({2, 3, 6, 7}, torch::requires_grad());
  const auto y = dcn(x);
  const auto ref = F::conv2d(x, 0.5 * dcn->weight, F::Conv2dFuncOptions().padding(1)) +
                   dcn->bias.view({1, -1, 1, 1});
  EXPECT_THAT(y, IsCloseTensor(ref, 1e-4, 1e-5));
  y.pow(2).sum().backward();
  EXPECT_GT(dcn->named_parameters()["conv_offset_mask.weight"].grad().abs().sum().item<double>(),
            0);
}

TEST(DeformConvTest, NanOffsetsSampleNothingOnEitherPath) {
  const auto x = torch::ones({1, 1, 4, 4}), w = torch::ones({1, 1, 1, 1});
  auto offset = torch::zeros({1, 2, 4, 4});
  offset[0][0][1][2] = std::nan("");
  for (const auto backend : {DeformBackend::kAten, DeformBackend::kCpuKernel}) {
    const auto y = deform_conv2d(x, offset, w, {}, {}, 1, 0, 1, backend);
    EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
    EXPECT_EQ(y[0][0][1][2].item<float>(), 0.0f);
    EXPECT_EQ(y[0][0][1][1].item<float>(), 1.0f);
  }
}

TEST(DeformConvTest, RejectsBadOffsetShape) {
  EXPECT_THROW(deform_conv2d(torch::zeros({1, 2, 5, 5}), torch::zeros({1, 17, 5, 5}),
                             torch::zeros({2, 2, 3, 3}), {}, {}, 1, 1, 1),
               c10::Error);
}

}  // namespace
}  // namespace calibformer::model
