// End-to-end tests of `calibformer synth --randomise`: the manifest's per-sequence rigs, the
// contact sheet, and a refused combination (exit code, message, nothing written).
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/io/image_io.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

testutil::ProcessResult synth_cli(const std::string& args) {
  return testutil::run_calibformer(args + " --threads 2");
}

TEST(SynthCliTest, RandomisedSetListsEachRigAndDrawsAContactSheet) {
  const fs::path out = testutil::temp_dir() / "randomised";
  const fs::path sheet = testutil::temp_dir() / "sheet.png";
  const auto r = synth_cli("synth --randomise --sequences 2 --frames 1 --seed 4 --quiet --out " +
                           out.string() + " --contact-sheet " + sheet.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto manifest = nlohmann::json::parse(std::ifstream(out / "synth.json"));
  ASSERT_TRUE(manifest.contains("randomise"));
  ASSERT_EQ(manifest["sequences"].size(), 2u);
  for (const auto& seq : manifest["sequences"]) {
    const auto& rig = seq["rig"];
    const fs::path image =
        out / "sequences" / seq["sequence"].get<std::string>() / "image_2" / "000000.png";
    const cv::Mat img = io::read_image_rgb(image);
    EXPECT_EQ(img.cols, rig["width"].get<int>());
    EXPECT_EQ(img.rows, rig["height"].get<int>());
  }
  const cv::Mat tiles = io::read_image_rgb(sheet);
  EXPECT_EQ(tiles.cols, 2 * 320);  // two tiles side by side
  EXPECT_EQ(tiles.rows, 180);
}

TEST(SynthCliTest, RandomisedRigsRefuseAnExplicitMount) {
  const fs::path mount = testutil::temp_dir() / "mount.json";
  std::ofstream(mount) << R"({"T_cam_lidar": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})";
  const fs::path out = testutil::temp_dir() / "refused";
  const auto r = synth_cli("synth --randomise --sequences 1 --frames 1 --quiet --mount " +
                           mount.string() + " --out " + out.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("synth.randomise"));
  EXPECT_FALSE(fs::exists(out / "synth.json"));
}

}  // namespace
}  // namespace calibformer
