#pragma once
// Replay of fuzz inputs through the fuzz targets' bodies, shared by the replay tests.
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

namespace calibformer::testutil {
namespace fs = std::filesystem;  // NOLINT: test helper header
using Target = void (*)(const uint8_t*, size_t);

/// Every file under fuzz/regressions/<target>/, sorted.
inline std::vector<std::filesystem::path> regression_inputs(const std::string& target) {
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
/// absolute, e.g. testutil::realdata()) through `target`; fails when there is none.
inline void replay(const std::string& name,
                   Target target,
                   const std::vector<std::filesystem::path>& seeds) {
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
  // A replay of nothing checks nothing.
  EXPECT_FALSE(inputs.empty()) << name << ": no input to replay";
}

}  // namespace calibformer::testutil
