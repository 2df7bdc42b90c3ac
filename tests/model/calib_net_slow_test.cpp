/// Paper-size shape checks for every shipped config and the tiny overfit run (label slow).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>
#include <torch/optim.h>

#include "calibformer/config/config_io.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/train/losses.h"

#include "testutil/temp_files.h"

namespace calibformer::model {
namespace {

class ShippedConfigTest : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedConfigTest, ForwardShapesAtConfigInputSize) {
  const auto cfg = config::load_config(testutil::source_dir() / "configs" / GetParam());
  torch::manual_seed(0);
  CalibNet net(cfg.model);
  net->eval();
  torch::NoGradGuard no_grad;
  const auto out = net(torch::randn({1, 3, cfg.input.net_height, cfg.input.net_width}),
                       torch::randn({1, 2, cfg.input.net_height, cfg.input.net_width}));
  EXPECT_EQ(out.translation.sizes(), (std::vector<int64_t>{1, 3}));
  EXPECT_EQ(out.rotation.sizes(), (std::vector<int64_t>{1, 4}));
  EXPECT_TRUE(torch::isfinite(out.translation).all().item<bool>());
}

INSTANTIATE_TEST_SUITE_P(Configs,
                         ShippedConfigTest,
                         ::testing::Values("paper.yaml",
                                           "cpu.yaml",
                                           "ablation/wo_multi_head.yaml",
                                           "ablation/wo_swin.yaml",
                                           "ablation/wo_transformer.yaml",
                                           "ablation/rate1.yaml",
                                           "ablation/rate2.yaml",
                                           "ablation/rate8.yaml"));

TEST(CalibNetOverfitTest, TinyNetworkOverfitsOneBatch) {
  const auto cfg = config::load_config(testutil::source_dir() / "configs/tiny.yaml");
  torch::manual_seed(0);
  CalibNet net(cfg.model);
  const int64_t B = 2, H = cfg.input.net_height, W = cfg.input.net_width;
  const auto camera = torch::randn({B, 3, H, W}), lidar = torch::randn({B, 2, H, W});
  const auto t_gt = torch::tensor({{0.2f, -0.1f, 0.05f}, {-0.15f, 0.1f, -0.2f}});
  const auto q_gt = torch::tensor({{0.999f, 0.02f, -0.03f, 0.01f}, {0.998f, -0.04f, 0.02f, 0.03f}});
  const auto points = torch::randn({B, 256, 3}) * 5.0 + torch::tensor({0.0f, 0.0f, 15.0f});
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 300; ++step) {
    opt.zero_grad();
    const auto out = net(camera, lidar);
    const auto loss =
        train::calib_loss(cfg.loss, out.translation, out.rotation, t_gt, q_gt, points);
    loss.total.backward();
    opt.step();
    if (step == 0) first = loss.total.item<double>();
    last = loss.total.item<double>();
    if (last < first / 100) break;
  }
  EXPECT_LT(last, first / 100) << "first " << first << " last " << last;
}

}  // namespace
}  // namespace calibformer::model
