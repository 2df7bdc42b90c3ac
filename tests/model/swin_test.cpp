#include "calibformer/model/swin.h"

#include <cstdlib>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>

namespace calibformer::model {
namespace {

/// Tokens of the rolled map at rolled positions p, q may attend to each other iff they share a
/// window and were neighbours in the original map (no wrap-around): |d_orig| < w in both axes.
bool allowed(int64_t H, int64_t W, int64_t w, int64_t s, int64_t p, int64_t q) {
  const int64_t py = p / W, px = p % W, qy = q / W, qx = q % W;
  if (py / w != qy / w || px / w != qx / w) return false;
  const int64_t oy_p = (py + s) % H, ox_p = (px + s) % W, oy_q = (qy + s) % H, ox_q = (qx + s) % W;
  return std::abs(oy_p - oy_q) < w && std::abs(ox_p - ox_q) < w;
}

TEST(SwinTest, ShiftedWindowMaskBlocksExactlyTheCrossRegionPairs) {
  const int64_t H = 8, W = 12, w = 4, s = 2;
  const auto mask = shifted_window_mask(H, W, w, s, s);
  ASSERT_EQ(mask.sizes(), (std::vector<int64_t>{6, 16, 16}));
  // Token ids of the rolled map in window order.
  const auto ids = window_partition(torch::arange(H * W).view({1, H, W, 1}), w).squeeze(-1);
  int64_t blocked = 0;
  for (int64_t win = 0; win < 6; ++win)
    for (int64_t i = 0; i < 16; ++i)
      for (int64_t j = 0; j < 16; ++j) {
        const bool ok =
            allowed(H, W, w, s, ids[win][i].item<int64_t>(), ids[win][j].item<int64_t>());
        const double m = mask[win][i][j].item<double>();
        EXPECT_EQ(ok, m == 0.0) << "window " << win << " pair " << i << "," << j;
        if (!ok) {
          EXPECT_TRUE(std::isinf(m) && m < 0);
        }
        blocked += ok ? 0 : 1;
      }
  EXPECT_GT(blocked, 0);
  EXPECT_EQ(shifted_window_mask(H, W, w, 0, 0).abs().sum().item<double>(), 0.0);
}

TEST(SwinTest, ShiftedBlockOnlyMixesTokensOfTheSameShiftedRegion) {
  torch::manual_seed(0);
  const int64_t H = 8, W = 8, w = 4, s = 2, C = 8;
  config::SwinConfig cfg;
  cfg.window_size = w;
  cfg.num_heads = 2;
  SwinBlock block(C, cfg, s);
  for (int64_t oy : {0, 1, 5, 7}) {
    for (int64_t ox : {0, 6, 7}) {
      const auto x = torch::randn({1, H, W, C}, torch::requires_grad());
      block(x)[0][oy][ox].sum().backward();
      const auto g = x.grad().abs().sum(-1)[0];  // [H, W] influence on token (oy, ox)
      const int64_t p = ((oy - s + H) % H) * W + (ox - s + W) % W;  // its rolled position
      for (int64_t y = 0; y < H; ++y)
        for (int64_t xx = 0; xx < W; ++xx) {
          const int64_t q = ((y - s + H) % H) * W + (xx - s + W) % W;
          EXPECT_EQ(g[y][xx].item<double>() > 0, allowed(H, W, w, s, p, q))
              << "token (" << oy << "," << ox << ") from (" << y << "," << xx << ")";
        }
    }
  }
}

TEST(SwinTest, EncoderShapesNamesAndRelativeIndex) {
  config::SwinConfig cfg;
  cfg.window_size = 4;
  cfg.num_heads = 2;
  SwinEncoder enc(cfg, 16);
  const auto y = enc(torch::randn({2, 16, 8, 12}));
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 96, 16}));
  const auto params = enc->named_parameters();
  for (const auto* name : {"layers.0.norm1.weight", "layers.0.attn.qkv.weight",
                           "layers.1.attn.proj.bias", "layers.1.attn.relative_position_bias_table",
                           "layers.1.mlp.0.weight", "layers.1.mlp.3.weight", "norm.weight"}) {
    EXPECT_TRUE(params.contains(name)) << name;
  }
  const auto index = enc->named_buffers()["layers.0.attn.relative_position_index"];
  EXPECT_EQ(index.numel(), 16 * 16);
  EXPECT_EQ(index.max().item<int64_t>(), 7 * 7 - 1);
  EXPECT_EQ(index.min().item<int64_t>(), 0);
  EXPECT_THROW(enc(torch::randn({1, 16, 6, 8})), c10::Error);
}

}  // namespace
}  // namespace calibformer::model
