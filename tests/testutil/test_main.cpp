// main() of every test executable: the process-wide settings of the calibformer command
// (apps/cli/main.cpp, --onednn auto), then the tests. The process's temporary folder is removed
// at the end, unless a test failed or CALIBFORMER_KEEP_TEST_FILES is set and not 0 (then the
// folder is named on stderr).
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "testutil/temp_files.h"
#ifdef CALIBFORMER_TEST_WITH_TORCH
#include "calibformer/tensor/device.h"
#endif

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
#ifdef CALIBFORMER_TEST_WITH_TORCH
  calibformer::tensor::set_onednn(calibformer::tensor::OneDnn::kAuto);
#endif
  const int rc = RUN_ALL_TESTS();
  const char* keep = std::getenv("CALIBFORMER_KEEP_TEST_FILES");
  const bool asked = keep != nullptr && *keep != '\0' && std::string(keep) != "0";
  calibformer::testutil::finish_temp_dir(rc != 0 || asked);
  return rc;
}
