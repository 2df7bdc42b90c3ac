// Backend parity (label gpu): the tensor projection on CUDA equals the CPU loop.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/cuda.h>

#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/tensor/lidar_image.h"

#include "testutil/tensor_matchers.h"

namespace calibformer::tensor {
using namespace calibformer::geometry;  // NOLINT(google-build-using-namespace): the tests name both

TEST(LidarImageGpuTest, CudaTensorPathEqualsCpuLoop) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  torch::manual_seed(0);
  auto pts = torch::rand({120000, 4});
  pts.select(1, 0).mul_(80).add_(-10);
  pts.select(1, 1).mul_(60).add_(-30);
  pts.select(1, 2).mul_(6).add_(-3);
  Eigen::Matrix3d K;
  K << 721.5377, 0, 609.5593, 0, 721.5377, 172.854, 0, 0, 1;
  Pose T = Pose::Identity();
  T.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  const auto spec = network_lidar_spec(InputGeometry{}, K, 1242, 375);
  const auto cpu = project_lidar_image(pts, T, spec);
  const auto gpu = project_lidar_image(pts.to(torch::kCUDA), T, spec);
  EXPECT_TRUE(gpu.device().is_cuda());
  EXPECT_THAT(gpu.cpu(), testutil::IsCloseTensor(cpu, 0.0, 1e-6));
}

}  // namespace calibformer::tensor
