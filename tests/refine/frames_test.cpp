// Listing a sequence folder's frames: which scan is each frame's neighbour, and how far apart
// in time (the de-skewing's input).
#include "calibformer/refine/frames.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"

#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;

/// A sequence folder with (empty) image and scan files of the given names and, unless
/// `times` is empty, a times.txt of those times: listing reads neither file.
fs::path sequence_of(const std::string& tag,
                     const std::vector<std::string>& names,
                     const std::vector<double>& times) {
  const fs::path root = testutil::temp_dir() / tag;
  for (const auto& n : names) {
    core::write_file_atomic(root / "image_2" / (n + ".png"), "");
    core::write_file_atomic(root / "velodyne" / (n + ".bin"), "");
  }
  std::string text;
  for (const double t : times) text += std::to_string(t) + "\n";
  if (!times.empty()) core::write_file_atomic(root / "times.txt", text);
  return root;
}

std::vector<double> every(double step, int count) {
  std::vector<double> t;
  for (int k = 0; k < count; ++k) t.push_back(step * k);
  return t;
}

std::vector<double> neighbour_gaps(const fs::path& sequence) {
  std::vector<refine::RejectedFrame> rejected;
  std::vector<double> gaps;
  for (const auto& s : refine::list_sequence_frames(sequence, {}, 0.1, &rejected)) {
    gaps.push_back(s.neighbour_cloud.empty() ? -1.0 : s.neighbour_dt_s);
  }
  EXPECT_TRUE(rejected.empty());
  return gaps;
}

TEST(SequenceFramesTest, ATimesFileOfTheWholeSequenceTimesTheFramesByTheirNumbers) {
  // Every 4th frame of a sequence 0.05 s a frame, with the sequence's times.txt: 0.2 s apart.
  const auto gaps =
      neighbour_gaps(sequence_of("subset", {"000000", "000004", "000008"}, every(0.05, 12)));
  ASSERT_EQ(gaps.size(), 3u);
  EXPECT_NEAR(gaps[0], 0.2, 1e-9);
  EXPECT_NEAR(gaps[1], 0.2, 1e-9);
  EXPECT_NEAR(gaps[2], -0.2, 1e-9);  // the last frame's neighbour is the one before it
  // Without times.txt the frame numbers count period_s each: 0.4 s.
  EXPECT_NEAR(neighbour_gaps(sequence_of("untimed", {"000000", "000004"}, {}))[0], 0.4, 1e-9);
  // One line a frame: in order, whatever the names.
  EXPECT_NEAR(neighbour_gaps(sequence_of("ordered", {"a", "b"}, {5.0, 5.07}))[0], 0.07, 1e-9);
}

TEST(SequenceFramesTest, ATimesFileThatFitsNeitherWayIsRefusedNamingIt) {
  const auto short_times = sequence_of("short", {"000000", "000004", "000009"}, every(0.1, 5));
  std::vector<refine::RejectedFrame> rejected;
  try {
    refine::list_sequence_frames(short_times, {}, 0.1, &rejected);
    ADD_FAILURE() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr((short_times / "times.txt").string() +
                                               ": 5 times for 3 frames numbered up to 000009"));
  }
  const auto named = sequence_of("named", {"a", "b", "c"}, every(0.1, 5));
  EXPECT_THROW(refine::list_sequence_frames(named, {}, 0.1, &rejected), ConfigError);
}

TEST(SequenceFramesTest, ALinkThatLoopsLeavesItsFrameWithoutThatFile) {
  const fs::path seq = sequence_of("loop", {"000000", "000001"}, {});
  fs::remove(seq / "image_2" / "000001.png");
  fs::create_symlink(seq / "image_2" / "000001.png", seq / "image_2" / "000001.png");
  std::vector<refine::RejectedFrame> rejected;
  const auto sources = refine::list_sequence_frames(seq, {}, 0.1, &rejected);
  ASSERT_EQ(sources.size(), 1u);
  EXPECT_EQ(sources[0].name, "000000");
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_THAT(rejected[0].reason,
              ::testing::HasSubstr("missing " + (seq / "image_2" / "000001.png").string()));
}

}  // namespace
}  // namespace calibformer
