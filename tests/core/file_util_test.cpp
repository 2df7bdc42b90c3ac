#include "calibformer/core/file_util.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "testutil/temp_files.h"

namespace calibformer::core {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(FileUtilTest, AtomicWriteCreatesFoldersAndReplaces) {
  const fs::path p = testutil::temp_dir() / "a" / "b" / "out.txt";
  write_file_atomic(p, "first");
  EXPECT_EQ(read_file(p), "first");
  write_file_atomic(p, "second");
  EXPECT_EQ(read_file(p), "second");
  for (const auto& e : fs::directory_iterator(p.parent_path())) {
    EXPECT_EQ(e.path().filename(), "out.txt") << "temporary left behind: " << e.path();
  }
}

TEST(FileUtilTest, FailingWriterLeavesOldFileIntact) {
  const fs::path p = testutil::temp_dir() / "keep.txt";
  write_file_atomic(p, "old");
  EXPECT_THROW(write_atomic_with(p,
                                 [](const fs::path& tmp) {
                                   write_file_atomic(tmp, "half");
                                   throw IoError("disk full");
                                 }),
               IoError);
  EXPECT_EQ(read_file(p), "old");
}

TEST(OutputFolderTest, PublishesOnlyOnCommit) {
  const fs::path out = testutil::temp_dir() / "outputs" / "run";
  {
    OutputFolder folder(out, false);
    write_file_atomic(folder.staging() / "a.txt", "abandoned");
  }
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(out.parent_path())) {
    ADD_FAILURE() << "staging folder left behind: " << e.path();
  }
  OutputFolder folder(out, false);
  write_file_atomic(folder.staging() / "a.txt", "first");
  folder.commit();
  EXPECT_EQ(read_file(out / "a.txt"), "first");
}

TEST(OutputFolderTest, ReplacesAnExistingFolderOnlyWhenAllowed) {
  const fs::path out = testutil::temp_dir() / "replace";
  write_file_atomic(out / "old.txt", "old");
  try {
    OutputFolder refused(out, false);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(out.string()));
    EXPECT_THAT(e.what(), HasSubstr("--force"));
  }
  OutputFolder folder(out, true);
  write_file_atomic(folder.staging() / "new.txt", "new");
  EXPECT_TRUE(fs::exists(out / "old.txt"));  // untouched until the commit
  folder.commit();
  EXPECT_FALSE(fs::exists(out / "old.txt"));
  EXPECT_EQ(read_file(out / "new.txt"), "new");
}

TEST(FileUtilTest, PeakResidentMemoryIsReported) {
  EXPECT_GT(peak_rss_mb(), 1.0);
}

TEST(FileUtilTest, MissingFileNamesPath) {
  const fs::path p = testutil::temp_dir() / "nope.txt";
  try {
    read_file(p);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr(p.string()));
  }
}

TEST(FileUtilTest, RequireRegularFileSaysWhatThePathIsInstead) {
  const auto message = [](const fs::path& p) {
    try {
      require_regular_file(p, "open scan");
    } catch (const IoError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const fs::path missing = testutil::temp_dir() / "nope.bin";
  EXPECT_EQ(message(missing), "cannot open scan '" + missing.string() + "': no such file");
  EXPECT_THAT(message(testutil::temp_dir()), HasSubstr("': it is a folder"));
  EXPECT_THAT(message("/dev/null"), HasSubstr("cannot open scan '/dev/null': not a regular file"));
  EXPECT_EQ(message(testutil::write_temp_file("present.bin", "x")), "accepted");
}

}  // namespace calibformer::core
