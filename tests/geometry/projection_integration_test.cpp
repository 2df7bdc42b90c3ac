// Projection on real KITTI frames: agreement with P2 * R0_rect * Tr, point counts, and the
// network input geometry (pad + resize) keeping projected points on their image content.
#include <cmath>
#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/tensor/lidar_image.h"

#include "testutil/temp_files.h"

namespace calibformer::tensor {
using namespace calibformer::geometry;  // NOLINT(google-build-using-namespace): the tests name both
namespace {

struct Frame {
  io::KittiCalib calib;
  torch::Tensor points;
};

Frame load_object_000001() {
  const auto dir = testutil::realdata("kitti_object_000001");
  return {io::read_kitti_calib(dir / "000001.txt"),
          dataset::points_tensor(io::read_velodyne_bin(dir / "000001.bin"))};
}

/// Reference z-buffer straight from the KITTI formula, u ~ P2 * R0_rect * Tr * X (std::map).
std::map<int64_t, double> reference_zbuffer(const Frame& f, int64_t w, int64_t h) {
  Eigen::Matrix4d r0 = Eigen::Matrix4d::Identity();
  r0.topLeftCorner<3, 3>() = f.calib.R0_rect;
  const Eigen::Matrix<double, 3, 4> m = f.calib.P[2] * r0 * f.calib.Tr_velo_to_cam.matrix();
  std::map<int64_t, double> depth;
  const auto a = f.points.accessor<float, 2>();
  for (int64_t i = 0; i < f.points.size(0); ++i) {
    const Eigen::Vector4d x(a[i][0], a[i][1], a[i][2], 1.0);
    const Eigen::Vector3d uvw = m * x;
    if (!(uvw.z() > 0 && uvw.z() <= 80.0)) continue;
    const double u = std::floor(uvw.x() / uvw.z() + 0.5), v = std::floor(uvw.y() / uvw.z() + 0.5);
    if (u < 0 || u >= w || v < 0 || v >= h) continue;
    const int64_t key = static_cast<int64_t>(v) * w + static_cast<int64_t>(u);
    auto it = depth.find(key);
    if (it == depth.end() || uvw.z() < it->second) depth[key] = uvw.z();
  }
  return depth;
}
}  // namespace

TEST(ProjectionIntegrationTest, PixelsAgreeWithKittiProjectionFormula) {
  const Frame f = load_object_000001();
  const int64_t w = 1242, h = 375;
  const auto img =
      project_lidar_image(f.points, f.calib.T_cam_lidar, full_image_spec(f.calib.K, w, h));
  const auto ref = reference_zbuffer(f, w, h);
  const auto depth = img[0].contiguous();
  const auto* d = depth.data_ptr<float>();
  int64_t ours = 0, mismatched = 0;
  for (int64_t i = 0; i < w * h; ++i) {
    if (d[i] == 0.0f) continue;
    ++ours;
    auto it = ref.find(i);
    if (it == ref.end() || std::abs(d[i] * 80.0 - it->second) > 1e-4) ++mismatched;
  }
  EXPECT_EQ(ours, static_cast<int64_t>(ref.size()));
  EXPECT_EQ(mismatched, 0);
  EXPECT_GT(ours, 15000);
}

TEST(ProjectionIntegrationTest, PointCountsOnObject000001) {
  const Frame f = load_object_000001();
  EXPECT_EQ(f.points.size(0), 120268);
  const auto spec = full_image_spec(f.calib.K, 1242, 375);
  // Pixel-centre convention: the image covers u in [-0.5, 1241.5). The naive count over the
  // rectangle [0, 1242) x [0, 375) is 18,630 (SOURCES.md); 22 border points differ.
  EXPECT_EQ(count_points_in_image(f.points.data_ptr<float>(), f.points.size(0), f.calib.T_cam_lidar,
                                  spec),
            18608);
}

TEST(ProjectionIntegrationTest, NetworkInputKeepsPointsOnTheirImageContent) {
  // Points constructed to project onto exact pixel centres of the full image; the image gets a
  // bright 5x5 block there. After pad + resize, the block's centroid must sit where the same point
  // projects with the scaled intrinsics (c' = s (c + 0.5) - 0.5). The naive c' = s c is 0.3 px off.
  const Frame f = load_object_000001();
  const InputGeometry g;
  const int64_t w = 1242, h = 375;
  const auto spec = network_lidar_spec(g, f.calib.K, w, h);
  const Pose T = f.calib.T_cam_lidar;
  for (const auto& [pu, pv] : std::vector<std::pair<int, int>>{
           {100, 50}, {621, 201}, {1200, 349}, {8, 9}, {873, 123}}) {  // none on a .5 boundary
    cv::Mat img(static_cast<int>(h), static_cast<int>(w), CV_8UC3, cv::Scalar(0, 0, 0));
    img(cv::Rect(pu - 2, pv - 2, 5, 5)).setTo(cv::Scalar(255, 255, 255));
    const cv::Mat net = dataset::pad_and_resize(img, g);
    double sx = 0, sy = 0, sw = 0;
    for (int y = 0; y < net.rows; ++y)
      for (int x = 0; x < net.cols; ++x) {
        const double wgt = net.at<cv::Vec3b>(y, x)[0];
        sx += wgt * x;
        sy += wgt * y;
        sw += wgt;
      }
    const double cu = sx / sw, cv_ = sy / sw;
    // The LiDAR point at depth 10 m on the ray through pixel centre (pu, pv).
    const Eigen::Vector3d ray = f.calib.K.inverse() * Eigen::Vector3d(pu, pv, 1.0);
    const Eigen::Vector3d p_lidar = T.inverse() * (ray * 10.0);
    const Eigen::Vector3d uvw = spec.K * (T * p_lidar);
    const double u = uvw.x() / uvw.z(), v = uvw.y() / uvw.z();
    // INTER_AREA averages boxes, which keeps the centroid up to a small redistribution error.
    EXPECT_NEAR(u, cu, 0.1) << pu << "," << pv;
    EXPECT_NEAR(v, cv_, 0.1) << pu << "," << pv;
    const double naive_u =
        0.4 * f.calib.K(0, 0) * (T * p_lidar).x() / (T * p_lidar).z() + 0.4 * f.calib.K(0, 2);
    EXPECT_GT(std::abs(naive_u - cu), 0.25);
    // And the LiDAR image marks exactly the pixel that holds the block's centre.
    const float pts[4] = {static_cast<float>(p_lidar.x()), static_cast<float>(p_lidar.y()),
                          static_cast<float>(p_lidar.z()), 1.0f};
    const auto limg =
        project_lidar_image(torch::from_blob(const_cast<float*>(pts), {1, 4}), T, spec);
    const auto hit = limg[0].nonzero();
    ASSERT_EQ(hit.size(0), 1);
    EXPECT_EQ(hit[0][0].item<int64_t>(), static_cast<int64_t>(std::floor(v + 0.5)));
    EXPECT_EQ(hit[0][1].item<int64_t>(), static_cast<int64_t>(std::floor(u + 0.5)));
    EXPECT_LE(std::abs(hit[0][1].item<double>() - cu), 0.6);
    EXPECT_LE(std::abs(hit[0][0].item<double>() - cv_), 0.6);
  }
}

TEST(ProjectionIntegrationTest, PaddingDropsPointsBeyondTheImage) {
  const Frame f = load_object_000001();
  const InputGeometry g;
  const auto spec = network_lidar_spec(g, f.calib.K, 1242, 375);
  const int64_t in_net = count_points_in_image(f.points.data_ptr<float>(), f.points.size(0),
                                               f.calib.T_cam_lidar, spec);
  const int64_t in_full =
      count_points_in_image(f.points.data_ptr<float>(), f.points.size(0), f.calib.T_cam_lidar,
                            full_image_spec(f.calib.K, 1242, 375));
  EXPECT_EQ(in_net, in_full);  // the padding gains no points
  const auto img = project_lidar_image(f.points, f.calib.T_cam_lidar, spec);
  // Nothing lands in the padded columns (u >= 0.4 * 1242 = 496.8) or rows (v >= 250).
  EXPECT_EQ(img.narrow(2, 497, 512 - 497).abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(img.narrow(1, 250, 6).abs().sum().item<float>(), 0.0f);
  EXPECT_GT((img[0] > 0).sum().item<int64_t>(), 8000);
}

}  // namespace calibformer::tensor
