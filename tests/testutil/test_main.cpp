// main() of every test executable: the process-wide settings of the calibformer command
// (apps/cli/main.cpp, --onednn auto), then the tests.
#include <gtest/gtest.h>

#include "calibformer/core/device.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  calibformer::core::set_onednn(calibformer::core::OneDnn::kAuto);
  return RUN_ALL_TESTS();
}
