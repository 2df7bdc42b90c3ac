/// Domain randomisation (synth/randomise.h): every drawn quantity stays inside its documented
/// range over many sequences, a seed gives the same bytes, and images of every size and field of
/// view come out at that size with a K that the rendered geometry agrees with.
#include "calibformer/synth/randomise.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/units.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/synth/dataset_writer.h"
#include "calibformer/synth/kitti_rig.h"
#include "calibformer/synth/synth_sequence.h"

#include "testutil/temp_files.h"

namespace calibformer::synth {
namespace {

namespace fs = std::filesystem;

SynthConfig randomised(uint64_t seed) {
  SynthConfig cfg;
  cfg.seed = seed;
  cfg.randomise.enabled = true;
  return cfg;
}

bool within(double x, const std::array<double, 2>& r) { return x >= r[0] && x <= r[1]; }

/// Angle of a heading from the nearest of forwards, left, backwards and right.
double from_nearest_heading(double heading) {
  const double q = std::remainder(heading, 0.5 * M_PI);
  return std::fabs(q);
}

void expect_camera_within(const RandomiseConfig& r, const RigDraw& d) {
  const auto size = std::array<int64_t, 2>{d.camera.width, d.camera.height};
  EXPECT_NE(std::find(r.sizes.begin(), r.sizes.end(), size), r.sizes.end());
  ASSERT_TRUE(d.camera.K.has_value());
  const Eigen::Matrix3d& K = *d.camera.K;
  const double w = static_cast<double>(d.camera.width), h = static_cast<double>(d.camera.height);
  const double hfov = 2.0 * std::atan(0.5 * w / K(0, 0));
  EXPECT_GE(hfov, r.min_hfov_rad - 1e-9);
  EXPECT_LE(hfov, r.max_hfov_rad + 1e-9);
  EXPECT_NEAR(hfov, d.hfov_rad, 1e-9);
  EXPECT_EQ(K(0, 0), K(1, 1));
  EXPECT_LE(std::fabs(K(0, 2) - 0.5 * (w - 1)), r.principal_point_spread * w + 1e-9);
  EXPECT_LE(std::fabs(K(1, 2) - 0.5 * (h - 1)), r.principal_point_spread * h + 1e-9);
  EXPECT_TRUE(within(d.camera.read_noise_dn, r.read_noise_dn));
  EXPECT_TRUE(within(d.camera.shot_noise, r.shot_noise));
  EXPECT_TRUE(within(d.camera.blur, r.blur));
  EXPECT_TRUE(within(d.camera.vignetting, r.vignetting));
}

/// The optical axis in the LiDAR frame: heading near one of the four directions, elevation
/// within the pitch bound (plus KITTI's base tilt, under 1 deg); the centre within the offsets.
void expect_mount_within(const RandomiseConfig& r, const RigDraw& d) {
  const Eigen::Matrix3d R_lidar_cam = d.T_cam_lidar.linear().transpose();
  const Eigen::Vector3d axis = R_lidar_cam.col(2);
  const double heading = std::atan2(axis.y(), axis.x());
  EXPECT_LE(from_nearest_heading(heading), r.view_jitter_rad + 1.0 * kDegToRad);
  EXPECT_LE(std::fabs(std::asin(axis.z())), r.max_pitch_rad + 1.0 * kDegToRad);
  const Eigen::Vector3d centre = -(R_lidar_cam * d.T_cam_lidar.translation());
  EXPECT_LE(centre.norm(), r.max_offset_m + 1e-9);
  EXPECT_LE(std::fabs(centre.x()), r.max_offset_m + 1e-9);
  EXPECT_GE(centre.z(), r.min_offset_z_m - 1e-9);
  EXPECT_LE(centre.z(), r.max_offset_z_m + 1e-9);
}

TEST(RandomiseTest, EveryDrawStaysWithinItsRange) {
  const SynthConfig cfg = randomised(3);
  const RandomiseConfig& r = cfg.randomise;
  std::set<std::string> lidars;
  std::set<int64_t> widths, headings;
  for (int64_t s = 0; s < 400; ++s) {
    const RigDraw d = draw_rig(cfg, s);
    expect_camera_within(r, d);
    expect_mount_within(r, d);
    EXPECT_NE(std::find(r.lidars.begin(), r.lidars.end(), d.lidar_name), r.lidars.end());
    EXPECT_EQ(d.lidar.beams, lidar_preset(d.lidar_name).beams);
    EXPECT_TRUE(within(d.exposure_gain, r.exposure_gain));
    EXPECT_TRUE(within(d.sun_gain, r.sun_gain));
    EXPECT_TRUE(within(d.sky_gain, r.sky_gain));
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(within(d.style.albedo_gain[c], r.albedo_gain));
    EXPECT_TRUE(within(d.style.reflectance_gain, r.reflectance_gain));
    lidars.insert(d.lidar_name);
    widths.insert(d.camera.width);
    headings.insert(std::lround(d.heading_rad / (0.5 * M_PI)) & 3);
  }
  EXPECT_EQ(lidars.size(), r.lidars.size());  // every choice is drawn
  EXPECT_EQ(widths.size(), r.sizes.size());   // every size (each has its own width)
  EXPECT_EQ(headings.size(), 4u);
}

TEST(RandomiseTest, DrawsAreKeyedOnSeedAndSequenceOnly) {
  const RigDraw a = draw_rig(randomised(3), 7), b = draw_rig(randomised(3), 7);
  EXPECT_EQ(a.T_cam_lidar.matrix(), b.T_cam_lidar.matrix());
  EXPECT_EQ(*a.camera.K, *b.camera.K);
  EXPECT_NE(draw_rig(randomised(4), 7).T_cam_lidar.matrix(), a.T_cam_lidar.matrix());
  EXPECT_NE(draw_rig(randomised(3), 8).T_cam_lidar.matrix(), a.T_cam_lidar.matrix());
}

TEST(RandomiseTest, LensModelsAreDrawnWhenListed) {
  SynthConfig cfg = randomised(5);
  cfg.randomise.lenses = {camera::LensModel::kPinhole, camera::LensModel::kEquidistant};
  std::set<camera::LensModel> seen;
  for (int64_t s = 0; s < 40; ++s) {
    const RigDraw d = draw_rig(cfg, s);
    seen.insert(d.camera.lens);
    EXPECT_EQ(d.camera.K.has_value(), d.camera.lens == camera::LensModel::kPinhole);
    EXPECT_EQ(synth_camera(d.camera).model(), d.camera.lens);
  }
  EXPECT_EQ(seen.size(), 2u);
}

TEST(RandomiseTest, InvalidRangesAndCombinationsNameTheField) {
  SynthConfig cfg = randomised(1);
  cfg.randomise.min_hfov_rad = 2.0;
  cfg.randomise.max_hfov_rad = 1.0;
  EXPECT_THROW(
      {
        try {
          cfg.validate();
        } catch (const ConfigError& e) {
          EXPECT_NE(std::string(e.what()).find("synth.randomise.hfov_rad"), std::string::npos);
          throw;
        }
      },
      ConfigError);
  cfg = randomised(1);
  cfg.randomise.blur = {0.8, 0.2};
  EXPECT_THROW(cfg.validate(), ConfigError);
  cfg = randomised(1);
  cfg.randomise.lidars = {"hdl65"};
  EXPECT_THROW(cfg.validate(), ConfigError);
  cfg = randomised(1);
  cfg.mount = geometry::Pose::Identity();
  EXPECT_THROW(cfg.validate(), ConfigError);
}

/// Small randomised sets: two sizes that keep the test fast, thinned scans.
SynthConfig small_randomised(uint64_t seed) {
  SynthConfig cfg = randomised(seed);
  cfg.num_sequences = 3;
  cfg.num_frames = 2;
  cfg.threads = 2;
  cfg.randomise.sizes = {{160, 120}, {256, 72}};
  return cfg;
}

std::string tree_bytes(const fs::path& root) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::string all;
  for (const auto& f : files) all += fs::relative(f, root).string() + "\n" + core::read_file(f);
  return all;
}

TEST(RandomiseTest, TheSameSeedGivesTheSameBytes) {
  const fs::path a = testutil::temp_dir() / "rnd_a", b = testutil::temp_dir() / "rnd_b",
                 c = testutil::temp_dir() / "rnd_c";
  write_synth_dataset(small_randomised(9), a, false);
  SynthConfig one_thread = small_randomised(9);
  one_thread.threads = 1;
  write_synth_dataset(one_thread, b, false);
  write_synth_dataset(small_randomised(10), c, false);
  EXPECT_TRUE(tree_bytes(a) == tree_bytes(b));
  EXPECT_FALSE(tree_bytes(a) == tree_bytes(c));
  for (int64_t s = 0; s < 3; ++s) {  // each sequence at its drawn size, with its drawn K
    const RigDraw d = draw_rig(small_randomised(9), s);
    const fs::path seq = a / "sequences" / sequence_name(s);
    const cv::Mat img = io::read_image_rgb(seq / "image_2" / "000000.png");
    EXPECT_EQ(img.cols, d.camera.width);
    EXPECT_EQ(img.rows, d.camera.height);
    EXPECT_LT((io::read_kitti_calib(seq / "calib.txt").K - *d.camera.K).cwiseAbs().maxCoeff(),
              1e-6);
  }
}

}  // namespace
}  // namespace calibformer::synth
