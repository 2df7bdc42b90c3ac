#include "calibformer/model/resnet.h"

#include <fstream>
#include <iterator>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/nn.h>
#include <torch/serialize.h>

#include "calibformer/core/error.h"
#include "calibformer/model/flops.h"

#include "testutil/temp_files.h"
#include "testutil/tensor_matchers.h"

namespace calibformer::model {
namespace {

using testutil::IsCloseTensor;

std::filesystem::path fixture(const std::string& name) {
  return testutil::source_dir() / "tests" / "fixtures" / "model" / name;
}

c10::Dict<c10::IValue, c10::IValue> load_dict(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  return torch::pickle_load(bytes).toGenericDict();
}

TEST(ResNetTest, ParameterNamesMirrorTorchvision) {
  ResNet18 net;
  std::set<std::string> ours;
  for (const auto& p : net->named_parameters()) ours.insert(p.key());
  for (const auto& b : net->named_buffers()) ours.insert(b.key());
  std::set<std::string> torchvision;
  for (const auto& kv : load_dict(fixture("resnet18_random.pt"))) {
    const auto& key = kv.key().toStringRef();
    if (key.rfind("fc.", 0) != 0) torchvision.insert(key);
  }
  EXPECT_EQ(ours, torchvision);
  EXPECT_EQ(ours.size(), 120u);
}

TEST(ResNetTest, LoadsTorchvisionStateDictAndReproducesItsOutputs) {
  ResNet18 net;
  load_resnet18_weights(net, fixture("resnet18_random.pt"));
  net->eval();
  const auto ref = load_dict(fixture("resnet18_outputs.pt"));
  torch::NoGradGuard no_grad;
  const auto features = net(ref.at("input").toTensor());
  for (int i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    const auto expected = ref.at("layer" + std::to_string(i + 1)).toTensor();
    const double scale = expected.abs().max().item<double>();
    EXPECT_THAT(features.stages[i], IsCloseTensor(expected, 1e-4, 1e-4 * scale));
  }
}

TEST(ResNetTest, LoadRejectsMissingFileAndShapeMismatch) {
  ResNet18 net;
  EXPECT_THROW(load_resnet18_weights(net, testutil::temp_dir() / "missing.pt"), IoError);
  ResNet18 narrow(ResNet18Options(3).widths({32, 64, 128, 256}));
  try {
    load_resnet18_weights(narrow, fixture("resnet18_random.pt"));
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("conv1.weight"));
  }
  ResNet18 lidar(ResNet18Options(2));
  EXPECT_THROW(load_resnet18_weights(lidar, fixture("resnet18_random.pt")), FormatError);
}

TEST(ResNetTest, FlopsAt224MatchTorchvision) {
  ResNet18 net;
  torch::NoGradGuard no_grad;
  FlopCounter counter;
  net(torch::zeros({1, 3, 224, 224}));
  // torchvision: 1.82 GMAC (including fc, 0.5 MMAC, which our backbone has not).
  EXPECT_NEAR(static_cast<double>(counter.total()), 2 * 1.82e9, 0.01 * 2 * 1.82e9);
}

TEST(ResNetTest, StageShapesForLidarInput) {
  ResNet18 net(ResNet18Options(2));
  const auto f = net(torch::randn({2, 2, 64, 128}));
  ASSERT_EQ(f.stages.size(), 4u);
  EXPECT_EQ(f.stages[0].sizes(), (std::vector<int64_t>{2, 64, 16, 32}));
  EXPECT_EQ(f.stages[3].sizes(), (std::vector<int64_t>{2, 512, 2, 4}));
  EXPECT_THROW(net(torch::randn({1, 3, 64, 64})), c10::Error);
}

}  // namespace
}  // namespace calibformer::model
