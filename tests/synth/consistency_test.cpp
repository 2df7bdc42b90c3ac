/// Geometry consistency of the written dataset: LiDAR points read from velodyne/*.bin and
/// projected with the calibration read back from calib.txt land where the camera's own depth
/// buffer has the same depth.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/rig.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/synth/dataset_writer.h"
#include "calibformer/synth/synth_sequence.h"

#include "testutil/temp_files.h"

namespace calibformer::synth {
namespace {

namespace fs = std::filesystem;

constexpr double kTolerance_m = 0.03;

struct Consistency {
  int64_t in_image = 0;  ///< points that project into the image
  int64_t occluded = 0;  ///< the camera's ray to the point hits something > 3 cm before it
  int64_t on_edge = 0;   ///< the 2x2 pixels around the projection show different surfaces
  int64_t checked = 0;
  int64_t agree = 0;  ///< |interpolated depth - point depth| <= 3 cm
};

/// Depth at a continuous pixel position from the 2x2 pixel centres around it. Inverse depth is
/// affine in the image on a plane, so interpolating it is exact on planar faces.
double interpolated_depth(const CameraImage& img, double u, double v, bool* same_surface) {
  const auto u0 = static_cast<int64_t>(std::floor(u)), v0 = static_cast<int64_t>(std::floor(v));
  const double a = u - static_cast<double>(u0), b = v - static_cast<double>(v0);
  const size_t i00 = static_cast<size_t>(v0 * img.width + u0);
  const size_t idx[4] = {i00, i00 + 1, i00 + static_cast<size_t>(img.width),
                         i00 + static_cast<size_t>(img.width) + 1};
  const double w[4] = {(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b};
  *same_surface = true;
  double inv = 0.0;
  for (int k = 0; k < 4; ++k) {
    *same_surface = *same_surface && img.surface[idx[k]] == img.surface[idx[0]] &&
                    img.surface[idx[k]] != CameraImage::kSkySurface;
    inv += w[k] / std::max(1e-6, static_cast<double>(img.depth[idx[k]]));
  }
  return 1.0 / inv;
}

/// A pinhole camera's written calibration and its rendered view of one frame.
struct View {
  Eigen::Matrix3d K;
  geometry::Pose T_cam_lidar;     ///< as written
  geometry::Pose T_world_camera;  ///< as rendered
  const CameraImage* image = nullptr;
};

Consistency check_view(const SynthSequence& seq,
                       const fs::path& seq_dir,
                       int64_t frame,
                       const View& view) {
  const auto points = io::read_velodyne_bin(seq_dir / "velodyne" / (frame_name(frame) + ".bin"));
  const SceneSnapshot snap(seq.world().scene, seq.time(frame));
  const CameraImage& img = *view.image;
  const geometry::Pose& T_world_camera = view.T_world_camera;
  const geometry::Pose T_world_lidar = seq.T_world_lidar(frame);
  const Eigen::Vector3d centre = T_world_camera.translation();
  const float* acc = points.data();
  Consistency c;
  for (int64_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p_lidar(acc[4 * i], acc[4 * i + 1], acc[4 * i + 2]);
    const Eigen::Vector3d p_cam = view.T_cam_lidar * p_lidar;
    if (p_cam.z() < 1.0) continue;
    const Eigen::Vector3d uvw = view.K * p_cam;
    const double u = uvw.x() / uvw.z(), v = uvw.y() / uvw.z();
    if (u < 0 || v < 0 || u >= static_cast<double>(img.width - 1) ||
        v >= static_cast<double>(img.height - 1)) {
      continue;
    }
    ++c.in_image;
    // Visible: the camera's ray to the point meets nothing until within 3 cm of it.
    const Eigen::Vector3d to_point = T_world_lidar * p_lidar - centre;
    const double dist = to_point.norm();
    const Ray ray{centre.cast<float>(), to_point.normalized().cast<float>()};
    Hit hit;
    if (snap.intersect(ray, static_cast<float>(dist - kTolerance_m), &hit)) {
      ++c.occluded;
      continue;
    }
    bool same_surface = false;
    const double depth = interpolated_depth(img, u, v, &same_surface);
    if (!same_surface) {
      ++c.on_edge;
      continue;
    }
    ++c.checked;
    c.agree += std::abs(depth - p_cam.z()) <= kTolerance_m;
  }
  return c;
}

/// Camera 2 through the written calib.txt.
Consistency check_frame(const SynthSequence& seq, const fs::path& seq_dir, int64_t frame) {
  const io::KittiCalib calib = io::read_kitti_calib(seq_dir / "calib.txt");
  const SceneSnapshot snap(seq.world().scene, seq.time(frame));
  const geometry::Pose T_world_camera = seq.T_world_camera(frame);
  const CameraImage img = render_camera(snap, T_world_camera, seq.camera(), seq.camera_config(),
                                        seq.key(frame), false, 2);
  return check_view(seq, seq_dir, frame, {calib.K, calib.T_cam_lidar, T_world_camera, &img});
}

TEST(ConsistencyTest, LidarLandsOnTheCameraDepthThroughTheWrittenCalibration) {
  SynthConfig cfg;  // full KITTI size and scan, perturbed mounts
  cfg.num_sequences = 2;
  cfg.num_frames = 2;
  cfg.seed = 5;
  cfg.threads = 2;
  const fs::path out = testutil::temp_dir() / "consistency";
  write_synth_dataset(cfg, out, false);
  for (int64_t s = 0; s < cfg.num_sequences; ++s) {
    const SynthSequence seq(cfg, s);
    for (int64_t f = 0; f < cfg.num_frames; ++f) {
      const Consistency c = check_frame(seq, out / "sequences" / sequence_name(s), f);
      const double visible = static_cast<double>(c.in_image - c.occluded);
      const double fraction = static_cast<double>(c.agree) / static_cast<double>(c.checked);
      std::printf(
          "sequence %ld frame %ld: %ld in image, %ld occluded, %ld on edges, "
          "%ld checked, %.4f within 3 cm\n",
          static_cast<long>(s), static_cast<long>(f), static_cast<long>(c.in_image),
          static_cast<long>(c.occluded), static_cast<long>(c.on_edge), static_cast<long>(c.checked),
          fraction);
      EXPECT_GT(c.checked, 10000);
      EXPECT_GE(fraction, 0.95);
      EXPECT_LT(static_cast<double>(c.on_edge) / visible, 0.15);  // the exclusion stays small
    }
  }
  fs::remove_all(out);  // 4 full-size frames, about 10 MB
}

/// Randomised rigs at every size of the randomisation and both ends of its field of view, each
/// turned and offset as drawn: the written calib.txt (its K and T_cam_lidar) agrees with the
/// rendered depth.
TEST(ConsistencyTest, RandomisedRigsOfEverySizeAndFieldOfViewAgreeWithTheirCalibration) {
  const RandomiseConfig defaults;
  for (const auto& size : defaults.sizes) {
    for (const double hfov : {defaults.min_hfov_rad, defaults.max_hfov_rad}) {
      SynthConfig cfg;
      cfg.num_sequences = 1;
      cfg.num_frames = 1;
      cfg.seed = static_cast<uint64_t>(size[0] + size[1]);
      cfg.threads = 2;
      cfg.randomise.enabled = true;
      cfg.randomise.sizes = {size};
      cfg.randomise.min_hfov_rad = cfg.randomise.max_hfov_rad = hfov;
      cfg.randomise.lidars = {"os128"};  // the densest fan: points on every view
      const fs::path out = testutil::temp_dir() / "consistency_randomised";
      fs::remove_all(out);
      write_synth_dataset(cfg, out, false);
      const SynthSequence seq(cfg, 0);
      const Consistency c = check_frame(seq, out / "sequences" / "00", 0);
      const double fraction = static_cast<double>(c.agree) / static_cast<double>(c.checked);
      std::printf("%ldx%ld hfov %.0f deg heading %.0f deg: %ld checked, %.4f within 3 cm\n",
                  static_cast<long>(size[0]), static_cast<long>(size[1]), hfov / M_PI * 180.0,
                  seq.draw()->heading_rad / M_PI * 180.0, static_cast<long>(c.checked), fraction);
      EXPECT_GT(c.checked, 1000);
      EXPECT_GE(fraction, 0.95);
      const cv::Mat img = io::read_image_rgb(out / "sequences" / "00" / "image_2" / "000000.png");
      EXPECT_EQ(img.cols, size[0]);
      EXPECT_EQ(img.rows, size[1]);
      fs::remove_all(out);
    }
  }
}

/// A stereo partner (`--rig-camera right:pinhole:0:0.54`): its centre lies 0.54 m to the right
/// of camera 2's, and the LiDAR lands on its rendered depth through the written rig.yaml.
TEST(ConsistencyTest, AStereoPartnerSitsToTheRightAndAgreesWithItsWrittenCalibration) {
  SynthConfig cfg;
  cfg.num_sequences = 1;
  cfg.num_frames = 1;
  cfg.seed = 5;
  cfg.threads = 2;
  cfg.rig_cameras = {{"right", camera::LensModel::kPinhole, 0.0, 0.54}};
  const fs::path out = testutil::temp_dir() / "consistency_stereo";
  fs::remove_all(out);
  write_synth_dataset(cfg, out, false);
  const fs::path seq_dir = out / "sequences" / "00";
  const io::Rig rig = io::read_rig(seq_dir / "rig.yaml");
  ASSERT_EQ(rig.cameras.size(), 2U);
  ASSERT_EQ(rig.pairs.size(), 1U);
  const Eigen::Vector3d centre = rig.pairs[0].T_to_from.inverse().translation();
  EXPECT_LT((centre - Eigen::Vector3d(0.54, 0.0, 0.0)).norm(), 1e-12);
  const SynthSequence seq(cfg, 0);
  const SynthFrame frame = seq.render(0, false);
  const io::CameraCalib& right = rig.cameras[1].calib;
  ASSERT_TRUE(right.T_cam_lidar.has_value());
  const View view{right.camera.K(), *right.T_cam_lidar,
                  seq.T_world_camera(0) * rig.pairs[0].T_to_from.inverse(), &frame.rig_images[0]};
  const Consistency c = check_view(seq, seq_dir, 0, view);
  const double fraction = static_cast<double>(c.agree) / static_cast<double>(c.checked);
  EXPECT_GT(c.checked, 10000);
  EXPECT_GE(fraction, 0.95);
  fs::remove_all(out);
}

}  // namespace
}  // namespace calibformer::synth
