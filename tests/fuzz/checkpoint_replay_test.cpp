// Replays the checkpoint reader's fuzz regressions (replay_test.cpp has the torch-free readers).
#include <gtest/gtest.h>

#include "replay.h"

namespace calibformer {
namespace {
using testutil::replay;

TEST(FuzzReplayTest, Checkpoint) {
  replay("checkpoint", &fuzz::checkpoint, {"tests/fixtures/model/resnet18_outputs.pt"});
}

}  // namespace
}  // namespace calibformer
