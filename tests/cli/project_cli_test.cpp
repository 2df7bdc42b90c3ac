// End-to-end tests of `calibformer project`: output, JSON counts, exit codes and messages.
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct Result {
  int exit_code;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& args) {
  const auto r = testutil::run_calibformer(args);
  return {r.exit_code, r.output};
}

std::string frame_args(const std::string& calib = "") {
  const auto d = testutil::realdata("kitti_object_000001");
  return "--image " + (d / "000001.png").string() + " --cloud " + (d / "000001.bin").string() +
         " --calib " + (calib.empty() ? (d / "000001.txt").string() : calib);
}
}  // namespace

TEST(ProjectCliTest, WritesOverlayAndCountsPointsInImage) {
  const fs::path out = testutil::temp_dir() / "overlay.png";
  const Result r =
      run("project " + frame_args() + " --out " + out.string() + " --json --threads 1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j["points_total"].get<int64_t>(), 120268);
  EXPECT_EQ(j["points_in_image"].get<int64_t>(), 18608);
  EXPECT_EQ(j["points_in_image_rectangle"].get<int64_t>(), 18630);
  EXPECT_TRUE(fs::exists(out));
  EXPECT_GT(fs::file_size(out), 100000u);
}

TEST(ProjectCliTest, PerturbationMovesPointsAndIsSeeded) {
  const fs::path out = testutil::temp_dir() / "p.png";
  const std::string args = "project " + frame_args() + " --out " + out.string() +
                           " --json --perturb-t-cm 50 --perturb-r-deg 5 --seed 3";
  const Result a = run(args), b = run(args);
  ASSERT_EQ(a.exit_code, 0) << a.out;
  const auto ja = nlohmann::json::parse(a.out.substr(a.out.find('{')));
  const auto jb = nlohmann::json::parse(b.out.substr(b.out.find('{')));
  EXPECT_EQ(ja["T_cam_lidar"], jb["T_cam_lidar"]);
  EXPECT_EQ(ja["extrinsic_source"], "perturbed calibration");
  EXPECT_NE(ja["points_in_image"].get<int64_t>(), 18608);
}

TEST(ProjectCliTest, MissingFileExitsNonZeroNamingIt) {
  const fs::path out = testutil::temp_dir() / "never.png";
  const Result r =
      run("project " + frame_args("/nonexistent/calib.txt") + " --out " + out.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("/nonexistent/calib.txt"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(ProjectCliTest, BadFlagValueIsAConfigError) {
  const fs::path out = testutil::temp_dir() / "never2.png";
  const Result r = run("project " + frame_args() + " --out " + out.string() + " --threads 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.out, HasSubstr("--threads 0"));
  const Result r2 =
      run("project " + frame_args() + " --out " + out.string() + " --perturb-r-deg 400");
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_THAT(r2.out, HasSubstr("--perturb-r-deg 400: expected a value in [0, 180]"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(ProjectCliTest, HelpListsSubcommands) {
  const Result r = run("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("project"));
}

}  // namespace calibformer
