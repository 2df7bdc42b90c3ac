// Projection of a 120k-point scan into the 512x256 network LiDAR image on one core.
// Prints ms per scan, points/s, and the ratio to a memcpy of the scan measured in the same run.
// Target: <= 1 ms per scan. Usage: projection_benchmark [scan.bin calib.txt]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include <ATen/Parallel.h>

#include "calibformer/core/keyed_rng.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/tensor/lidar_image.h"

namespace {
using Clock = std::chrono::steady_clock;

template <typename F>
double best_ms(F&& f, int reps) {
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return best;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace calibformer;
  at::set_num_threads(1);
  torch::Tensor points;
  Eigen::Matrix3d K;
  K << 721.5377, 0, 609.5593, 0, 721.5377, 172.854, 0, 0, 1;
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  if (argc >= 3) {
    points = dataset::points_tensor(io::read_velodyne_bin(argv[1]));
    const auto calib = io::read_kitti_calib(argv[2]);
    K = calib.K;
    T = calib.T_cam_lidar;
  } else {  // a synthetic 360-degree scan with 120k points
    points = torch::empty({120000, 4});
    auto a = points.accessor<float, 2>();
    core::KeyedRng rng(1, {});
    for (int64_t i = 0; i < points.size(0); ++i) {
      const double az = rng.uniform(-M_PI, M_PI), el = rng.uniform(-0.43, 0.03);
      const double r = rng.uniform(3.0, 80.0);
      a[i][0] = static_cast<float>(r * std::cos(el) * std::cos(az));
      a[i][1] = static_cast<float>(r * std::cos(el) * std::sin(az));
      a[i][2] = static_cast<float>(r * std::sin(el));
      a[i][3] = static_cast<float>(rng.uniform());
    }
  }
  const int64_t n = points.size(0);
  const auto spec = geometry::network_lidar_spec(geometry::InputGeometry{}, K, 1242, 375);
  std::vector<float> out(static_cast<size_t>(2 * spec.width * spec.height));
  std::vector<float> copy(static_cast<size_t>(4 * n));
  const float* p = points.data_ptr<float>();
  const int reps = 50;
  const double proj_ms =
      best_ms([&] { geometry::project_lidar_image(p, n, T, spec, out.data()); }, reps);
  const double copy_ms =
      best_ms([&] { std::memcpy(copy.data(), p, copy.size() * sizeof(float)); }, reps);
  const double tensor_ms =
      best_ms([&] { tensor::project_lidar_image_tensor(points, T, spec); }, 10);
  std::printf("device: cpu, 1 thread\n");
  std::printf("Projection/N%ld_512x256: %.3f ms per scan, %.1f Mpoints/s (target <= 1 ms)\n",
              static_cast<long>(n), proj_ms, static_cast<double>(n) / proj_ms / 1e3);
  std::printf("Reference memcpy of the scan (%.1f MB): %.3f ms; ratio projection / memcpy = %.1f\n",
              static_cast<double>(copy.size() * sizeof(float)) / 1e6, copy_ms, proj_ms / copy_ms);
  std::printf("Tensor path (used on CUDA) on cpu: %.3f ms per scan; ratio to the loop = %.1f\n",
              tensor_ms, tensor_ms / proj_ms);
  return 0;
}
