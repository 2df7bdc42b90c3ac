#include "calibformer/model/correlation.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>

#include "testutil/tensor_matchers.h"

namespace calibformer::model {
namespace {

using testutil::IsCloseTensor;

/// Every head, every displacement, every cell, with explicit bounds checks.
torch::Tensor naive_correlation(const torch::Tensor& q,
                                const torch::Tensor& k,
                                int64_t heads,
                                int64_t d) {
  const auto qa64 = q.to(torch::kFloat64), ka64 = k.to(torch::kFloat64);
  auto qa = qa64.accessor<double, 4>(), ka = ka64.accessor<double, 4>();
  const int64_t B = q.size(0), C = q.size(1), H = q.size(2), W = q.size(3), D = 2 * d + 1;
  const int64_t dh = C / heads;
  auto out = torch::zeros({B, heads * D * D, H, W}, torch::kFloat64);
  auto oa = out.accessor<double, 4>();
  for (int64_t b = 0; b < B; ++b)
    for (int64_t h = 0; h < heads; ++h)
      for (int64_t dy = -d; dy <= d; ++dy)
        for (int64_t dx = -d; dx <= d; ++dx)
          for (int64_t y = 0; y < H; ++y)
            for (int64_t x = 0; x < W; ++x) {
              if (y + dy < 0 || y + dy >= H || x + dx < 0 || x + dx >= W) continue;
              double acc = 0;
              for (int64_t c = h * dh; c < (h + 1) * dh; ++c)
                acc += qa[b][c][y][x] * ka[b][c][y + dy][x + dx];
              oa[b][h * D * D + (dy + d) * D + (dx + d)][y][x] =
                  acc / std::sqrt(static_cast<double>(dh));
            }
  return out;
}

TEST(CorrelationTest, WindowedCorrelationMatchesNaiveReference) {
  torch::manual_seed(0);
  const auto q = torch::randn({2, 6, 5, 7});
  const auto k = torch::randn({2, 6, 5, 7});
  for (int64_t heads : {1, 3}) {
    for (int64_t d : {1, 3}) {  // d = 3 reaches past the 5-row map: whole rows are zero
      SCOPED_TRACE(testing::Message() << "heads " << heads << " d " << d);
      EXPECT_THAT(windowed_correlation(q, k, heads, d),
                  IsCloseTensor(naive_correlation(q, k, heads, d), 1e-5, 1e-5));
    }
  }
}

TEST(CorrelationTest, MultiHeadProjectsLidarAsQueriesAndCameraAsKeys) {
  torch::manual_seed(1);
  config::CorrelationConfig cfg;
  cfg.num_heads = 2;
  cfg.head_dim = 4;
  cfg.max_displacement = 2;
  Correlation corr(cfg, 5);
  const auto lidar = torch::randn({1, 5, 6, 8}), camera = torch::randn({1, 5, 6, 8});
  const auto params = corr->named_parameters();
  const auto q = torch::nn::functional::conv2d(lidar, params["query_proj.weight"]);
  const auto k = torch::nn::functional::conv2d(camera, params["key_proj.weight"]);
  const auto y = corr(lidar, camera);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{1, 2 * 25, 6, 8}));
  EXPECT_THAT(y, IsCloseTensor(naive_correlation(q, k, 2, 2), 1e-5, 1e-5));
}

TEST(CorrelationTest, DotProductModeHasNoParameters) {
  config::CorrelationConfig cfg;
  cfg.mode = config::CorrelationMode::kDotProduct;
  cfg.max_displacement = 1;
  Correlation corr(cfg, 4);
  EXPECT_TRUE(corr->parameters().empty());
  const auto lidar = torch::randn({1, 4, 3, 3}), camera = torch::randn({1, 4, 3, 3});
  EXPECT_THAT(corr(lidar, camera),
              IsCloseTensor(naive_correlation(lidar, camera, 1, 1), 1e-5, 1e-5));
}

TEST(CorrelationTest, GradientsReachBothInputs) {
  const auto q = torch::randn({1, 4, 4, 4}, torch::requires_grad());
  const auto k = torch::randn({1, 4, 4, 4}, torch::requires_grad());
  windowed_correlation(q, k, 2, 1).pow(2).sum().backward();
  EXPECT_GT(q.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(k.grad().abs().sum().item<double>(), 0);
}

TEST(CorrelationTest, FlowFeaturesAreEachHeadsExpectedDisplacementAndPeak) {
  const int64_t heads = 2, d = 1, D = 3;
  auto f_corr = torch::zeros({1, heads * D * D, 1, 2});
  f_corr[0][0 * D * D + (1 + d) * D + (-1 + d)][0][0] = 50.0;  // head 0, cell 0: dy = +1, dx = -1
  f_corr[0][0 * D * D + (0 + d) * D + (1 + d)][0][1] = 50.0;   // head 0, cell 1: dy = 0, dx = +1
  // head 1, cell 1: two equal peaks at dx = +1 (dy = -1 and dy = +1)
  f_corr[0][1 * D * D + (-1 + d) * D + (1 + d)][0][1] = 50.0;
  f_corr[0][1 * D * D + (1 + d) * D + (1 + d)][0][1] = 50.0;
  const auto g = correlation_flow_features(f_corr, heads, d);
  ASSERT_EQ(g.sizes().vec(), (std::vector<int64_t>{1, 3 * heads, 1, 2}));
  // channels per head: E[dx] / d, E[dy] / d, peak
  EXPECT_THAT(g.select(3, 0).flatten(),
              IsCloseTensor(torch::tensor({-1.0f, 1.0f, 1.0f, 0.0f, 0.0f, 1.0f / 9}), 1e-5, 1e-5));
  EXPECT_THAT(g.select(3, 1).flatten(),
              IsCloseTensor(torch::tensor({1.0f, 0.0f, 1.0f, 1.0f, 0.0f, 0.5f}), 1e-5, 1e-5));
  EXPECT_THROW(correlation_flow_features(f_corr, 3, d), c10::Error);
}

TEST(CorrelationTest, CellFlowIsThePeakWeightedMeanOfTheHeadsDisplacements) {
  const int64_t heads = 2, d = 1, D = 3;
  auto f_corr = torch::zeros({1, heads * D * D, 1, 2});
  // Cell 0: both heads sharp at (dx, dy) = (+1, -1).
  f_corr[0][0 * D * D + (-1 + d) * D + (1 + d)][0][0] = 50.0;
  f_corr[0][1 * D * D + (-1 + d) * D + (1 + d)][0][0] = 50.0;
  // Cell 1: head 0 sharp at dx = -1 (peak 1), head 1 flat (peak 1/9, E = 0).
  f_corr[0][0 * D * D + (0 + d) * D + (-1 + d)][0][1] = 50.0;
  const auto f = correlation_cell_flow(f_corr, heads, d);
  ASSERT_EQ(f.sizes().vec(), (std::vector<int64_t>{1, 3, 1, 2}));
  EXPECT_THAT(f.select(3, 0).flatten(),
              IsCloseTensor(torch::tensor({1.0f, -1.0f, 1.0f}), 1e-5, 1e-5));
  // (1 * -1 + 1/9 * 0) / (1 + 1/9) = -0.9; confidence (1 + 1/9) / 2
  EXPECT_THAT(f.select(3, 1).flatten(),
              IsCloseTensor(torch::tensor({-0.9f, 0.0f, 5.0f / 9}), 1e-5, 1e-5));
}

TEST(CorrelationTest, LidarCellDepthAveragesOverPixelsWithPoints) {
  auto lidar = torch::zeros({1, 2, 2, 6});
  lidar[0][0][0][0] = 0.1;  // cell 0: two points
  lidar[0][0][1][1] = 0.3;
  lidar[0][0][1][2] = 0.01;  // cell 1: one near point, inverse depth clipped at 1
  lidar[0][1].fill_(0.7);    // intensity everywhere: ignored
  const auto c = lidar_cell_depth(lidar, 2);
  ASSERT_EQ(c.sizes().vec(), (std::vector<int64_t>{1, 3, 1, 3}));
  const float inv0 = (1.0f / 6.4f + 1.0f / 19.2f) / 2;
  EXPECT_THAT(c.flatten(), IsCloseTensor(torch::tensor({0.5f, 0.25f, 0.0f,   // occupancy
                                                        0.2f, 0.01f, 0.0f,   // mean depth
                                                        inv0, 1.0f, 0.0f}),  // mean inverse
                                         1e-5, 1e-6));
  EXPECT_THROW(lidar_cell_depth(lidar, 4), c10::Error);
}

}  // namespace
}  // namespace calibformer::model
