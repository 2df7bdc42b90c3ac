#include "calibformer/model/calib_net.h"

#include <regex>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>
#include <torch/serialize.h>

#include "calibformer/config/config_io.h"
#include "calibformer/model/flops.h"
#include "calibformer/model/model_info.h"

#include "testutil/temp_files.h"
#include "testutil/tensor_matchers.h"

namespace calibformer::model {
namespace {

using testutil::IsCloseTensor;

config::CalibConfig tiny() {
  return config::load_config(testutil::source_dir() / "configs/tiny.yaml");
}

PoseOutput run(CalibNet& net, const config::CalibConfig& cfg, int64_t batch) {
  return net(torch::randn({batch, 3, cfg.input.net_height, cfg.input.net_width}),
             torch::randn({batch, 2, cfg.input.net_height, cfg.input.net_width}));
}

struct Variant {
  const char* name;
  std::vector<std::string> overrides;
};

class CalibNetVariantTest : public ::testing::TestWithParam<Variant> {};

TEST_P(CalibNetVariantTest, OutputShapesAndUnitQuaternions) {
  auto cfg = tiny();
  for (const auto& o : GetParam().overrides) config::apply_override(cfg, o);
  cfg.validate();
  torch::manual_seed(0);
  CalibNet net(cfg.model);
  const auto out = run(net, cfg, 2);
  EXPECT_EQ(out.translation.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(out.rotation.sizes(), (std::vector<int64_t>{2, 4}));
  EXPECT_THAT(out.rotation.norm(2, -1), IsCloseTensor(torch::ones({2}), 1e-5, 1e-5));
  EXPECT_TRUE((out.rotation.select(1, 0) >= 0).all().item<bool>());
}

INSTANTIATE_TEST_SUITE_P(
    Switches,
    CalibNetVariantTest,
    ::testing::Values(Variant{"all", {}},
                      Variant{"dot_product", {"model.correlation.mode=dot_product"}},
                      Variant{"no_swin", {"model.encoder=none"}},
                      Variant{"mlp", {"model.encoder=none", "model.regressor=mlp"}},
                      Variant{"rate1", {"model.dla.upsampling_rate=1", "model.swin.window_size=2"}},
                      Variant{"rate2", {"model.dla.upsampling_rate=2"}},
                      Variant{"rate8", {"model.dla.upsampling_rate=8"}},
                      Variant{"queries3", {"model.decoder.num_queries=3"}},
                      Variant{"geometry", {"model.correlation.geometry_features=true"}},
                      Variant{"geometry_dot",
                              {"model.correlation.geometry_features=true",
                               "model.correlation.mode=dot_product"}}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(CalibNetTest, SwitchedOffModulesAreNotBuilt) {
  auto cfg = tiny();
  config::apply_override(cfg, "model.encoder=none");
  config::apply_override(cfg, "model.regressor=mlp");
  config::apply_override(cfg, "model.correlation.mode=dot_product");
  CalibNet net(cfg.model);
  for (const auto& child : net->named_children()) {
    EXPECT_THAT(child.key(), ::testing::Not(::testing::AnyOf("encoder", "decoder", "query_backbone",
                                                             "query_proj")));
  }
  for (const auto& p : net->named_parameters()) {
    EXPECT_THAT(p.key(), ::testing::Not(::testing::StartsWith("correlation.")));
  }
}

TEST(CalibNetTest, ObserverSeesEveryStageWithExpectedShapes) {
  struct Recorder : ForwardObserver {
    std::map<std::string, std::vector<int64_t>> shapes;
    void on_feature(const std::string&, const std::string& name, const torch::Tensor& t) override {
      shapes[name] = t.sizes().vec();
    }
  } rec;
  const auto cfg = tiny();
  CalibNet net(cfg.model);
  net->forward_observed(torch::randn({1, 3, 64, 128}), torch::randn({1, 2, 64, 128}), &rec);
  EXPECT_EQ(rec.shapes["camera_backbone.layer1"], (std::vector<int64_t>{1, 8, 16, 32}));
  EXPECT_EQ(rec.shapes["F_lidar"], (std::vector<int64_t>{1, 16, 8, 16}));
  EXPECT_EQ(rec.shapes["F_corr"], (std::vector<int64_t>{1, 2 * 25, 8, 16}));
  EXPECT_EQ(rec.shapes["dense"], (std::vector<int64_t>{1, 32, 8, 16}));
  EXPECT_EQ(rec.shapes["memory"], (std::vector<int64_t>{1, 128, 32}));
  EXPECT_EQ(rec.shapes["pose_query"], (std::vector<int64_t>{1, 1, 32}));
  EXPECT_EQ(rec.shapes["translation"], (std::vector<int64_t>{1, 3}));
}

TEST(CalibNetTest, GeometryFeaturesWidenTheDenseInput) {
  struct Recorder : ForwardObserver {
    std::map<std::string, torch::Tensor> features;
    void on_feature(const std::string&, const std::string& name, const torch::Tensor& t) override {
      features[name] = t;
    }
  } rec;
  auto cfg = tiny();
  config::apply_override(cfg, "model.correlation.geometry_features=true");
  // tiny: 2 heads, d = 2 -> 50 correlation channels, + 3 per head + 3 LiDAR cell channels
  ASSERT_EQ(cfg.model.dense_input_channels(), 50 + 6 + 3);
  CalibNet net(cfg.model);
  auto lidar = torch::zeros({1, 2, 64, 128});
  lidar.select(1, 0).narrow(1, 0, 8).narrow(2, 0, 8).fill_(0.25);  // one full cell at depth 20 m
  net->forward_observed(torch::randn({1, 3, 64, 128}), lidar, &rec);
  const auto& geometry = rec.features.at("F_geometry");
  ASSERT_EQ(geometry.sizes().vec(), (std::vector<int64_t>{1, 9, 8, 16}));
  EXPECT_NEAR(geometry[0][6][0][0].item<double>(), 1.0, 1e-6);   // occupancy
  EXPECT_NEAR(geometry[0][7][0][0].item<double>(), 0.25, 1e-6);  // mean depth / max_depth
  EXPECT_EQ(geometry[0][6][0][1].item<double>(), 0.0);
  bool widened = false;
  for (const auto& p : net->named_parameters()) {
    if (p.key().rfind("dense.", 0) == 0 && p.value().dim() == 4 && p.value().size(1) == 59)
      widened = true;
  }
  EXPECT_TRUE(widened);
}

TEST(CalibNetTest, StartsNearIdentity) {
  const auto cfg = tiny();
  CalibNet net(cfg.model);
  net->eval();
  torch::NoGradGuard no_grad;
  const auto out = run(net, cfg, 2);
  EXPECT_LT(out.translation.abs().max().item<double>(), 5e-2);
  EXPECT_LT((out.rotation - torch::tensor({1.0f, 0.0f, 0.0f, 0.0f})).abs().max().item<double>(),
            5e-2);
}

/// Parameters whose gradient is exactly zero by construction.
bool allow_zero_grad(const std::string& name, int64_t num_queries) {
  // Softmax is invariant to a per-query constant, which is what a key bias adds.
  if (std::regex_search(name, std::regex(R"(attn\.k_proj\.bias$)"))) return true;
  // One query token: self-attention's softmax over one key is 1 whatever q and k are.
  return num_queries == 1 &&
         std::regex_search(name, std::regex(R"(self_attn\.(q|k)_proj\.(weight|bias)$)"));
}

TEST(CalibNetTest, EveryParameterGetsANonzeroGradient) {
  for (const char* encoder : {"swin", "none"}) {
    SCOPED_TRACE(encoder);
    auto cfg = tiny();
    config::apply_override(cfg, std::string("model.encoder=") + encoder);
    torch::manual_seed(0);
    CalibNet net(cfg.model);
    const auto out = run(net, cfg, 2);
    (out.translation * torch::randn({2, 3}))
        .sum()
        .add((out.rotation * torch::randn({2, 4})).sum())
        .backward();
    int64_t allowed = 0;
    for (const auto& p : net->named_parameters()) {
      if (allow_zero_grad(p.key(), cfg.model.decoder.num_queries)) {
        ++allowed;
        continue;
      }
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().max().item<double>(), 0.0) << p.key();
    }
    // 2 decoder layers x (self-attn q/k weight and bias + cross-attn k bias)
    EXPECT_EQ(allowed, 2 * 5);
  }
}

TEST(CalibNetTest, SaveLoadReproducesBuffersAndEvalOutputs) {
  const auto cfg = tiny();
  torch::manual_seed(0);
  CalibNet a(cfg.model);
  run(a, cfg, 2);  // train-mode pass updates BN running statistics
  const auto path = testutil::temp_dir() / "net.pt";
  torch::save(a, path.string());
  torch::manual_seed(1);
  CalibNet b(cfg.model);
  torch::load(b, path.string());
  const auto pa = a->named_parameters(), pb = b->named_parameters();
  for (const auto& p : pa) EXPECT_TRUE(torch::equal(p.value(), pb[p.key()])) << p.key();
  const auto ba = a->named_buffers(), bb = b->named_buffers();
  for (const auto& t : ba) EXPECT_TRUE(torch::equal(t.value(), bb[t.key()])) << t.key();
  a->eval();
  b->eval();
  torch::NoGradGuard no_grad;
  const auto cam = torch::randn({1, 3, 64, 128}), lid = torch::randn({1, 2, 64, 128});
  EXPECT_TRUE(torch::equal(a(cam, lid).translation, b(cam, lid).translation));
  EXPECT_TRUE(torch::equal(a(cam, lid).rotation, b(cam, lid).rotation));
}

TEST(CalibNetTest, FlopsAreCountedPerStage) {
  const auto cfg = tiny();
  CalibNet net(cfg.model);
  torch::NoGradGuard no_grad;
  FlopCounter counter;
  run(net, cfg, 1);
  for (const auto* stage :
       {"backbones", "dla", "correlation", "dense", "encoder", "decoder", "head"}) {
    EXPECT_GT(counter.by_stage().count(stage), 0u) << stage;
  }
  EXPECT_EQ(counter.by_stage().count("other"), 0u);
}

TEST(CalibNetTest, SummaryReportsParametersFlopsAndShapes) {
  const auto cfg = tiny();
  CalibNet net(cfg.model);
  const auto summary = summarize_model(net, cfg, 1);
  EXPECT_EQ(summary.parameters, count_parameters(*net));
  EXPECT_GT(summary.flops, 0);
  const auto json = summary_to_json(summary);
  EXPECT_THAT(json, ::testing::HasSubstr("\"parameters\": " + std::to_string(summary.parameters)));
  EXPECT_THAT(json, ::testing::HasSubstr("\"F_corr\": [1, 50, 8, 16]"));
  EXPECT_THAT(summary.tree, ::testing::HasSubstr("camera_dla"));
  EXPECT_TRUE(net->is_training());  // restored after the eval pass
}

TEST(CalibNetTest, RejectsMismatchedInputs) {
  const auto cfg = tiny();
  CalibNet net(cfg.model);
  EXPECT_THROW(net(torch::randn({1, 3, 64, 128}), torch::randn({1, 3, 64, 128})), c10::Error);
  EXPECT_THROW(net(torch::randn({1, 3, 60, 128}), torch::randn({1, 2, 60, 128})), c10::Error);
}

}  // namespace
}  // namespace calibformer::model
