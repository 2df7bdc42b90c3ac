// Flag checks of the commands that have no end-to-end test file of their own (perturbations,
// eval): out-of-range values exit 2 naming the flag, before any work, and write nothing.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using Cases = std::vector<std::pair<std::string, std::string>>;  // arguments, message

TEST(PerturbationsCliTest, BadRangesAndRowCountsExitTwoAndWriteNothing) {
  const fs::path out = testutil::temp_dir() / "never.csv";
  for (const auto& [args, message] :
       Cases{{"--frames 3 --max-t-cm -1", "max_translation_m = -0.01"},
             {"--frames 3 --max-t-cm 5000", "expected a value in [0, 10] m"},
             {"--frames 3 --max-r-deg nan", "max_rotation = nan"},
             {"--frames 100000000000", "--frames 100000000000: expected 1 to 1000000"},
             {"--frames 0", "--frames"},
             {"--frames 3 --seed -1", "--seed"}}) {
    const auto r = testutil::run_calibformer("perturbations " + args + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(message)) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
  const auto ok = testutil::run_calibformer(
      "perturbations --frames 3 --max-t-cm 10 --max-r-deg 1 --out " + out.string());
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(out));
}

TEST(EvalCliTest, NegativeCountsExitTwoBeforeTheCheckpointIsRead) {
  const fs::path out = testutil::temp_dir() / "never_eval";
  const std::string common =
      "eval --checkpoint /nonexistent/model.pt --data /nonexistent --out " + out.string();
  for (const auto& [args, message] :
       Cases{{"--frames -1", "--frames"}, {"--overlays -2", "--overlays"}}) {
    const auto r = testutil::run_calibformer(common + " " + args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(message)) << args;
    EXPECT_THAT(r.output, ::testing::Not(HasSubstr("/nonexistent/model.pt"))) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

}  // namespace
}  // namespace calibformer
