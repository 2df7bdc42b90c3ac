// End to end: `calibformer train --world-size 2` as two processes over loopback; only rank 0
// writes the run folder. Bad distributed flags are configuration errors (exit code 2).
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testutil/kitti_tree.h"
#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::vector<std::string> train_command(const fs::path& data,
                                       const fs::path& out,
                                       int rank,
                                       const std::string& master) {
  std::vector<std::string> c = {testutil::calibformer_binary(),
                                "train",
                                "--config",
                                (testutil::source_dir() / "configs" / "tiny.yaml").string(),
                                "--data",
                                data.string(),
                                "--out",
                                out.string(),
                                "--threads",
                                "1",
                                "--max-steps",
                                "2",
                                "--world-size",
                                "2",
                                "--rank",
                                std::to_string(rank),
                                "--master",
                                master};
  for (const char* s : {"input.pad_width=128", "input.pad_height=64", "train.batch_size=2",
                        "train.num_workers=0", "loss.num_points=64", "data.max_val_frames=2"}) {
    c.insert(c.end(), {"--set", s});
  }
  return c;
}
}  // namespace

TEST(TrainDistributedCliTest, TwoRanksTrainAndOnlyRankZeroWrites) {
  const auto data = testutil::make_kitti_tree("dp_cli", 3, 4, 128, 64);
  const std::string master = "127.0.0.1:" + std::to_string(testutil::free_tcp_port());
  const fs::path out0 = testutil::temp_dir() / "dp_rank0", out1 = testutil::temp_dir() / "dp_rank1";
  const auto r = testutil::run_processes(
      {train_command(data, out0, 0, master), train_command(data, out1, 1, master)}, 180.0);
  for (size_t i = 0; i < r.size(); ++i) {
    ASSERT_FALSE(r[i].timed_out) << "rank " << i << " hung:\n" << r[i].output;
    ASSERT_EQ(r[i].exit_code, 0) << "rank " << i << ":\n" << r[i].output;
  }
  const auto j = nlohmann::json::parse(r[0].output.substr(r[0].output.find('{')));
  EXPECT_EQ(j["steps"].get<int64_t>(), 2);
  EXPECT_EQ(j["rank"].get<int>(), 0);
  EXPECT_EQ(j["world_size"].get<int>(), 2);
  for (const char* f : {"last.pt", "log.csv", "config.yaml"}) {
    EXPECT_TRUE(fs::exists(out0 / f)) << f;
  }
  EXPECT_FALSE(fs::exists(out1)) << "rank 1 must not write its --out";
}

TEST(TrainDistributedCliTest, BadDistributedFlagsExitWithCode2) {
  const auto data = testutil::make_kitti_tree("dp_cli_bad", 3, 4, 128, 64);
  const fs::path out = testutil::temp_dir() / "dp_bad";
  auto rank = train_command(data, out, 2, "127.0.0.1:29500");
  auto master = train_command(data, out, 0, "127.0.0.1");
  auto batch = train_command(data, out, 0, "127.0.0.1:29500");
  batch.insert(batch.end(), {"--set", "train.batch_size=3"});
  auto timeout = train_command(data, out, 0, "127.0.0.1:29500");
  timeout.insert(timeout.end(), {"--dist-timeout-s", "0"});
  const auto r = testutil::run_processes({rank, master, batch, timeout}, 120.0);
  EXPECT_EQ(r[0].exit_code, 2) << r[0].output;
  EXPECT_THAT(r[0].output, HasSubstr("--rank 2"));
  EXPECT_EQ(r[1].exit_code, 2) << r[1].output;
  EXPECT_THAT(r[1].output, HasSubstr("--master '127.0.0.1'"));
  EXPECT_EQ(r[2].exit_code, 2) << r[2].output;
  EXPECT_THAT(r[2].output, HasSubstr("not divisible by --world-size 2"));
  EXPECT_EQ(r[3].exit_code, 2) << r[3].output;
  EXPECT_THAT(r[3].output, HasSubstr("--dist-timeout-s 0, expected in (0, 86400]"));
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace calibformer
