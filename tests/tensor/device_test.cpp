// Run-time settings of every computing command: device names, threads, oneDNN.
#include "calibformer/tensor/device.h"

#include <ATen/Context.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/version.h>

#include "calibformer/core/error.h"

namespace calibformer::tensor {
namespace {
using ::testing::HasSubstr;

TEST(DeviceTest, ParsesDeviceNamesAndRejectsOthersNamingTheFlag) {
  EXPECT_EQ(parse_device("cpu"), torch::Device(torch::kCPU));
  try {
    parse_device("tpu");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--device tpu: expected cpu, cuda or cuda:N"));
  }
  EXPECT_THROW(set_num_threads(0), ConfigError);
  try {
    set_num_threads(100000);  // thousands of threads would stall LibTorch's pool creation
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--threads 100000: expected 1 to"));
    EXPECT_THAT(e.what(), HasSubstr("hardware threads"));
  }
  EXPECT_EQ(set_num_threads(1), 1);
}

TEST(DeviceTest, OneDnnAutoIsOnWithLibTorch1AndOffWith2) {
  EXPECT_EQ(parse_onednn("auto"), OneDnn::kAuto);
  EXPECT_EQ(parse_onednn("on"), OneDnn::kOn);
  EXPECT_EQ(parse_onednn("off"), OneDnn::kOff);
  try {
    parse_onednn("yes");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--onednn yes: expected auto, on or off"));
  }
  EXPECT_TRUE(set_onednn(OneDnn::kOn));
  EXPECT_TRUE(at::globalContext().userEnabledMkldnn());
  EXPECT_FALSE(set_onednn(OneDnn::kOff));
  EXPECT_FALSE(at::globalContext().userEnabledMkldnn());
  const bool expected = TORCH_VERSION_MAJOR < 2;
  EXPECT_EQ(set_onednn(OneDnn::kAuto), expected);
  EXPECT_EQ(at::globalContext().userEnabledMkldnn(), expected);
}

}  // namespace
}  // namespace calibformer::tensor
