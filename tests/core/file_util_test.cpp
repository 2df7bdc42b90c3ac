#include "calibformer/core/file_util.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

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
  write_file_atomic(out / "result.json", "{}");  // an earlier output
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

TEST(OutputFolderTest, ForceReplacesOnlyAnEmptyFolderOrAnEarlierOutput) {
  const fs::path root = testutil::temp_dir() / "force";
  const auto refused = [](const fs::path& p, const std::string& why) {
    try {
      OutputFolder folder(p, true);
      ADD_FAILURE() << "expected ConfigError for " << p;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr("'" + p.string() + "' " + why));
    }
  };
  // A folder of inputs (no result.json), a file, a symbolic link: refused, left as they were.
  write_file_atomic(root / "inputs" / "calib.txt", "P0: 1");
  refused(root / "inputs", "is a folder without result.json");
  refused(root / "inputs" / "calib.txt", "exists and is not a folder");
  fs::create_symlink(root / "inputs", root / "link");
  refused(root / "link", "is a symbolic link");
  fs::create_symlink(root / "nowhere", root / "dangling");
  refused(root / "dangling", "is a symbolic link");
  EXPECT_EQ(read_file(root / "inputs" / "calib.txt"), "P0: 1");
  // An empty folder is replaced.
  fs::create_directories(root / "empty");
  OutputFolder folder(root / "empty", true);
  write_file_atomic(folder.staging() / "result.json", "{}");
  folder.commit();
  EXPECT_TRUE(fs::exists(root / "empty" / "result.json"));
}

TEST(OutputFolderTest, TheStagingFoldersOfKilledWritersAreRemoved) {
  // `run.tmp.<pid>.<n>` of a process that has ended goes; a live process's and other names
  // stay.
  const fs::path root = testutil::temp_dir() / "abandoned";
  const fs::path dead = root / "run.tmp.999999999.12";  // beyond any pid
  const fs::path live = root / ("run.tmp." + std::to_string(::getpid()) + ".34");
  const fs::path other = root / "run.tmp.notapid";
  for (const auto& p : {dead, live, other}) write_file_atomic(p / "a.txt", "x");
  { OutputFolder folder(root / "run", false); }
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live / "a.txt"));
  EXPECT_TRUE(fs::exists(other / "a.txt"));
}

TEST(OutputFolderTest, ATrailingSeparatorNamesTheSameFolder) {
  // "out/" stages beside "out", not inside it, with and without an old folder to replace.
  const fs::path out = testutil::temp_dir() / "slash";
  for (const bool force : {false, true}) {
    OutputFolder folder(out.string() + "/", force);
    EXPECT_EQ(folder.staging().parent_path(), out.parent_path());
    write_file_atomic(folder.staging() / "result.json", force ? "second" : "first");
    folder.commit();
    EXPECT_EQ(read_file(out / "result.json"), force ? "second" : "first");
  }
}

TEST(OutputFolderTest, TheWorkingFolderAndTheFoldersAboveItAreRefused) {
  for (const fs::path& p : {fs::path("."), fs::path("./"), fs::path(".."), fs::path("a/.."),
                            fs::current_path(), fs::current_path().root_path()}) {
    try {
      OutputFolder refused(p, true);
      ADD_FAILURE() << "expected ConfigError for " << p;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr("'" + p.string() + "' is the working folder"));
    }
  }
  try {
    OutputFolder refused("", true);
    ADD_FAILURE() << "expected ConfigError for an empty --out";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("expected a folder path"));
  }
}

TEST(FileUtilTest, PeakResidentMemoryIsReported) { EXPECT_GT(peak_rss_mb(), 1.0); }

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
