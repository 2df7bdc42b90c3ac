// Replays the fuzzers' regression inputs (fuzz/regressions/<target>/, every crash or hang that
// was found and fixed) and a few real seeds through the same target functions the libFuzzer
// executables run (fuzz/targets/), without the fuzzer: an exception that is not a
// calibformer::Error fails the test, naming the input.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "fuzz_targets.h"
#include "target_util.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using Target = void (*)(const uint8_t*, size_t);

/// Every file under fuzz/regressions/<target>/, sorted.
std::vector<fs::path> regression_inputs(const std::string& target) {
  const fs::path dir = testutil::source_dir() / "fuzz" / "regressions" / target;
  std::vector<fs::path> inputs;
  if (!fs::is_directory(dir)) return inputs;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) inputs.push_back(entry.path());
  }
  std::sort(inputs.begin(), inputs.end());
  return inputs;
}

/// Runs the regression inputs of `name` and the `seeds` (relative to the repository, or
/// absolute) through `target`.
void replay(const std::string& name, Target target, const std::vector<fs::path>& seeds) {
  auto inputs = regression_inputs(name);
  for (const auto& seed : seeds) {
    const fs::path path = seed.is_absolute() ? seed : testutil::source_dir() / seed;
    ASSERT_TRUE(fs::is_regular_file(path)) << path;
    inputs.push_back(path);
  }
  for (const auto& path : inputs) {
    const std::string bytes = core::read_file(path);
    try {
      target(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    } catch (const fuzz::UnexpectedException& e) {
      ADD_FAILURE() << path << ": " << e.what();
    }
  }
  ::testing::Test::RecordProperty("inputs", static_cast<int>(inputs.size()));
}

/// The real-data file `name`, or nothing when the shared data is absent.
std::vector<fs::path> optional_realdata(const std::string& name) {
  const fs::path path = testutil::realdata(name);
  if (fs::is_regular_file(path)) return {path};
  return {};
}

const fs::path kOdometryCalib = "tests/fixtures/kitti_odometry_2011_09_26/calib.txt";

TEST(FuzzReplayTest, HarnessAcceptsCalibformerErrorsOnly) {
  EXPECT_TRUE(fuzz::expect_calibformer_errors("ok", [] {}));
  EXPECT_FALSE(fuzz::expect_calibformer_errors("format", [] { throw FormatError("bad"); }));
  EXPECT_FALSE(fuzz::expect_calibformer_errors("io", [] { throw IoError("missing"); }));
  EXPECT_THROW(fuzz::expect_calibformer_errors("range", [] { throw std::out_of_range("x"); }),
               fuzz::UnexpectedException);
  EXPECT_THROW(fuzz::expect_calibformer_errors("int", [] { throw 1; }), fuzz::UnexpectedException);
}

TEST(FuzzReplayTest, HarnessSplitsFilesAtTheSeparator) {
  const auto parts = fuzz::split_files("a\n====\nb\n====\nc\n====\nd", 3);
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0], "a");
  EXPECT_EQ(parts[1], "b");
  EXPECT_EQ(parts[2], "c\n====\nd");
  EXPECT_EQ(fuzz::split_files("no separator", 2).size(), 1u);
}

TEST(FuzzReplayTest, OdometryCalib) {
  replay("odometry_calib", &fuzz::odometry_calib, {kOdometryCalib});
}

TEST(FuzzReplayTest, ObjectCalib) {
  replay("object_calib", &fuzz::object_calib, optional_realdata("kitti_object_000000/000000.txt"));
}

TEST(FuzzReplayTest, RawCalib) { replay("raw_calib", &fuzz::raw_calib, {kOdometryCalib}); }

TEST(FuzzReplayTest, Velodyne) {
  replay("velodyne", &fuzz::velodyne, optional_realdata("kitti_object_000008_reduced/000008.bin"));
}

TEST(FuzzReplayTest, PosesTimes) {
  replay("poses_times", &fuzz::poses_times,
         optional_realdata("kitti360_seq_3030-3049/sequences/00/times.txt"));
}

TEST(FuzzReplayTest, Perturbations) {
  replay("perturbations", &fuzz::perturbations,
         {"configs/perturbations/synthetic_t50cm_r5deg.csv"});
}

TEST(FuzzReplayTest, PoseJson) {
  replay("pose_json", &fuzz::pose_json, {"configs/mounts/held_out_high_pitched.json"});
}

TEST(FuzzReplayTest, Config) {
  replay("config", &fuzz::config, {"configs/tiny.yaml", "configs/cascade/stage2_t10cm_r1deg.yaml"});
}

TEST(FuzzReplayTest, ImageHeader) {
  replay("image_header", &fuzz::image_header,
         optional_realdata("kitti_raw_2011_09_26_000000/000000.png"));
}

TEST(FuzzReplayTest, Checkpoint) {
  replay("checkpoint", &fuzz::checkpoint, {"tests/fixtures/model/resnet18_outputs.pt"});
}

}  // namespace
}  // namespace calibformer
