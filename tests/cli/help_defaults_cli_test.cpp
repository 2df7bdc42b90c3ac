// The defaults a command's --help shows are those of the options structs the command fills: one
// source of each default.
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/refine/frames.h"
#include "calibformer/refine/pairing.h"
#include "calibformer/refine/refiner.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {

std::string help_of(const std::string& command) {
  const auto r = testutil::run_shell(testutil::calibformer_binary() + " " + command + " --help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.output;
}

/// The help line of `flag` shows "TYPE=value", the value printed as CLI11 prints it.
template <typename T>
void expect_default(const std::string& help, const std::string& flag, T value) {
  std::ostringstream text;
  text << value;
  const std::string line = testutil::help_line(help, flag);
  ASSERT_FALSE(line.empty()) << flag << " is not in\n" << help;
  EXPECT_THAT(line, ::testing::HasSubstr("=" + text.str() + " ")) << flag;
}

TEST(HelpDefaultsCliTest, RefineShowsTheDefaultsOfItsOptionsStructs) {
  const std::string help = help_of("refine");
  const refine::SolveOptions solve;
  expect_default(help, "--bound-t-cm", solve.bound_translation_m * 100.0);
  expect_default(help, "--bound-r-deg", solve.bound_rotation_rad * 180.0 / M_PI);
  expect_default(help, "--max-frames", refine::SequenceSelection{}.max_frames);
  expect_default(help, "--max-pair-gap-ms", refine::PairingOptions{}.max_pair_gap_ms);
}

TEST(HelpDefaultsCliTest, ADefaultIsNotAlsoWrittenInTheHelpText) {
  const std::string help = help_of("refine");
  EXPECT_THAT(help, ::testing::Not(::testing::HasSubstr("(default 30")));
  EXPECT_THAT(help, ::testing::Not(::testing::HasSubstr("(default 40")));
}

}  // namespace
}  // namespace calibformer
