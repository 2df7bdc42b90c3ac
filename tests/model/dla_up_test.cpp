#include "calibformer/model/dla_up.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>

#include "testutil/tensor_matchers.h"

namespace calibformer::model {
namespace {

using testutil::IsCloseTensor;

TEST(DlaUpTest, DepthwiseUpsamplingEqualsTransposedConv) {
  torch::manual_seed(0);
  for (int64_t f : {2, 4, 8}) {
    SCOPED_TRACE(f);
    torch::nn::ConvTranspose2d up(torch::nn::ConvTranspose2dOptions(5, 5, 2 * f)
                                      .stride(f)
                                      .padding(f / 2)
                                      .groups(5)
                                      .bias(false));
    const auto x = torch::randn({2, 5, 3, 4});
    EXPECT_THAT(upsample_depthwise(x, up->weight, f), IsCloseTensor(up(x), 1e-5, 1e-5));
  }
}

TEST(DlaUpTest, NeckShapesPerRateAndCenterTrackNames) {
  const std::vector<int64_t> widths{8, 16, 32, 64};
  const std::vector<torch::Tensor> stages{torch::randn({1, 8, 16, 32}),
                                          torch::randn({1, 16, 8, 16}), torch::randn({1, 32, 4, 8}),
                                          torch::randn({1, 64, 2, 4})};
  for (int64_t rate : {1, 2, 4, 8}) {
    SCOPED_TRACE(rate);
    config::DlaConfig cfg;
    cfg.upsampling_rate = rate;
    cfg.out_channels = 8;
    DlaNeck neck(cfg, widths);
    const auto y = neck(stages);
    const int64_t s = 32 / rate;
    EXPECT_EQ(y.sizes(), (std::vector<int64_t>{1, 8, 64 / s, 128 / s}));
    y.sum().backward();
    const auto params = neck->named_parameters();
    if (rate == 8) {  // CenterTrack's DLASeg exactly: no proj_0 (finest width == out_channels)
      for (const auto* name :
           {"dla_up.ida_0.proj_1.conv.weight", "dla_up.ida_0.up_1.weight",
            "dla_up.ida_2.node_3.actf.0.weight", "dla_up.ida_1.node_2.conv.conv_offset_mask.weight",
            "ida_up.node_2.conv.bias"}) {
        EXPECT_TRUE(params.contains(name)) << name;
      }
      EXPECT_FALSE(params.contains("ida_up.proj_0.conv.weight"));
    } else {
      EXPECT_TRUE(params.contains("ida_up.proj_0.conv.weight"));
    }
  }
}

}  // namespace
}  // namespace calibformer::model
