// Frames from plain image and scan folders: timestamps in the names, times.txt, sorted index.
#include "calibformer/refine/pairing.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

void touch(const fs::path& p) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "x";
}

TEST(PairingTest, TimesAreReadFromTheEndOfTheNames) {
  EXPECT_DOUBLE_EQ(*refine::stem_time_s("1532402927.612460"), 1532402927.61246);
  EXPECT_NEAR(*refine::stem_time_s("1532402927612460"), 1532402927.61246, 1e-6);     // us
  EXPECT_NEAR(*refine::stem_time_s("1532402927612"), 1532402927.612, 1e-6);          // ms
  EXPECT_NEAR(*refine::stem_time_s("1532402927612460123"), 1532402927.61246, 1e-6);  // ns
  EXPECT_NEAR(*refine::stem_time_s("n015-2018-07-24-11-22-45+0800__CAM_FRONT__1532402927612460"),
              1532402927.61246, 1e-6);
  EXPECT_FALSE(refine::stem_time_s("000012").has_value());  // a frame index
  EXPECT_FALSE(refine::stem_time_s("frame").has_value());
  EXPECT_EQ(refine::frame_stem("a/1532402927647951.pcd.bin"), "1532402927647951");
}

TEST(PairingTest, TimestampsPairNearestSkippingMissingAndDuplicateFrames) {
  testutil::ScratchDir dir;
  const fs::path images = dir.path() / "images", scans = dir.path() / "scans";
  // Images every 100 ms; scans 10 ms after each, except none near 1.300.
  for (const char* t : {"1000000001.000", "1000000001.100", "1000000001.200", "1000000001.300"}) {
    touch(images / (std::string(t) + ".png"));
  }
  touch(images / "1000000001.100.jpg");  // a duplicate of 1.100
  for (const char* t : {"1000000001010000", "1000000001110000", "1000000001210000"}) {
    touch(scans / (std::string(t) + ".pcd"));  // microseconds
  }
  const auto p = refine::pair_folder_frames(images, scans, {}, {});
  EXPECT_EQ(p.method, refine::PairingMethod::kTimestamps);
  ASSERT_EQ(p.sources.size(), 3u);
  EXPECT_EQ(p.sources[1].cloud.filename(), "1000000001110000.pcd");
  EXPECT_EQ(p.sources[1].neighbour_cloud.filename(), "1000000001210000.pcd");
  EXPECT_NEAR(p.sources[1].neighbour_dt_s, 0.1, 1e-6);
  EXPECT_NEAR(p.largest_gap_s, 0.010, 1e-6);
  ASSERT_EQ(p.skipped.size(), 2u);
  std::string reasons = p.skipped[0].reason + "\n" + p.skipped[1].reason;
  EXPECT_THAT(reasons, HasSubstr("1000000001.100.png: the same time as"));
  EXPECT_THAT(reasons, HasSubstr("1000000001.300.png: the nearest scan"));
  EXPECT_THAT(reasons, HasSubstr("more than --max-pair-gap-ms 50"));
}

TEST(PairingTest, AScanNearestToTwoImagesGoesToTheNearer) {
  testutil::ScratchDir dir;
  touch(dir.path() / "i" / "1000000001.000.png");
  touch(dir.path() / "i" / "1000000001.030.png");
  touch(dir.path() / "s" / "1000000001.025.bin");
  const auto p = refine::pair_folder_frames(dir.path() / "i", dir.path() / "s", {}, {});
  ASSERT_EQ(p.sources.size(), 1u);
  EXPECT_EQ(p.sources[0].image.filename(), "1000000001.030.png");
  ASSERT_EQ(p.skipped.size(), 1u);
  EXPECT_THAT(p.skipped[0].reason, HasSubstr("is nearer to"));
}

TEST(PairingTest, TimesFilesAndSortedIndex) {
  testutil::ScratchDir dir;
  for (const char* n : {"a", "b"}) {
    touch(dir.path() / "i" / (std::string(n) + ".png"));
    touch(dir.path() / "s" / (std::string(n) + "x.bin"));
  }
  const auto by_index = refine::pair_folder_frames(dir.path() / "i", dir.path() / "s", {}, {});
  EXPECT_EQ(by_index.method, refine::PairingMethod::kIndex);
  ASSERT_EQ(by_index.sources.size(), 2u);
  EXPECT_EQ(by_index.sources[1].cloud.filename(), "bx.bin");
  std::ofstream(dir.path() / "i" / "times.txt") << "0.0\n0.1\n";
  std::ofstream(dir.path() / "s" / "times.txt") << "0.11\n0.2\n";
  const auto by_times = refine::pair_folder_frames(dir.path() / "i", dir.path() / "s", {}, {});
  EXPECT_EQ(by_times.method, refine::PairingMethod::kTimesFiles);
  ASSERT_EQ(by_times.sources.size(), 1u);  // 0.0 has no scan within 50 ms
  EXPECT_EQ(by_times.sources[0].cloud.filename(), "ax.bin");
  fs::remove(dir.path() / "i" / "times.txt");
  touch(dir.path() / "s" / "c.bin");
  fs::remove(dir.path() / "s" / "times.txt");
  EXPECT_THAT([&] { refine::pair_folder_frames(dir.path() / "i", dir.path() / "s", {}, {}); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("holds 2 images and --scans")));
}

TEST(PairingTest, NoPairWithinTheGapIsAnError) {
  testutil::ScratchDir dir;
  touch(dir.path() / "i" / "1000000001.000.png");
  touch(dir.path() / "s" / "1000000002.000.bin");
  EXPECT_THAT([&] { refine::pair_folder_frames(dir.path() / "i", dir.path() / "s", {}, {}); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("1000 ms away")));
}

}  // namespace
}  // namespace calibformer
