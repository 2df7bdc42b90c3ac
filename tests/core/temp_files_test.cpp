// The test processes' temporary folder: removed at the end of the process unless asked to keep
// it (testutil/test_main.cpp).
#include "testutil/temp_files.h"

#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "testutil/processes.h"

namespace calibformer::testutil {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

/// What the child process of the test below runs: one file in its temporary folder.
TEST(TempFilesTest, WritesOneFile) {
  const fs::path p = write_temp_file("one/file.txt", "x");
  EXPECT_TRUE(fs::exists(p));
}

std::vector<fs::path> entries(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path());
  return out;
}

TEST(TempFilesTest, TheFolderIsRemovedAtTheEndUnlessKept) {
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const std::vector<std::string> argv = {self, "--gtest_filter=TempFilesTest.WritesOneFile"};
  const fs::path removed = temp_dir() / "tmp_removed";
  fs::create_directories(removed);
  ChildProcess::Options options;
  options.env = {{"TMPDIR", removed.string()}, {"CALIBFORMER_KEEP_TEST_FILES", "0"}};
  const auto run = ChildProcess(argv, options).wait(60.0);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(entries(removed).empty()) << run.output;

  const fs::path kept = temp_dir() / "tmp_kept";
  fs::create_directories(kept);
  options.env = {{"TMPDIR", kept.string()}, {"CALIBFORMER_KEEP_TEST_FILES", "1"}};
  const auto keep = ChildProcess(argv, options).wait(60.0);
  ASSERT_EQ(keep.exit_code, 0) << keep.output;
  const auto left = entries(kept);
  ASSERT_EQ(left.size(), 1U) << keep.output;
  EXPECT_TRUE(fs::exists(left.front() / "one" / "file.txt"));
  EXPECT_THAT(keep.output, HasSubstr("test files kept in " + left.front().string()));
}

}  // namespace calibformer::testutil
