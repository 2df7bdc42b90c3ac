// main() of every test executable: the process-wide settings of the calibformer command
// (apps/cli/main.cpp, --onednn auto), then the tests. The process's temporary folder is removed
// at the end, unless a test failed or CALIBFORMER_KEEP_TEST_FILES is set and not 0 (then the
// folder is named on stderr).
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "calibformer/core/device.h"
#include "testutil/temp_files.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  calibformer::core::set_onednn(calibformer::core::OneDnn::kAuto);
  const int rc = RUN_ALL_TESTS();
  const char* keep = std::getenv("CALIBFORMER_KEEP_TEST_FILES");
  const bool asked = keep != nullptr && *keep != '\0' && std::string(keep) != "0";
  calibformer::testutil::finish_temp_dir(rc != 0 || asked);
  return rc;
}
