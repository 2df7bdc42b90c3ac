// Data parallel over processes (c10d): option validation, the world_size-1 no-op, and real
// 2-process runs over loopback TCP and a FileStore compared with a one-process run.
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/serialize.h>

#include "calibformer/core/error.h"
#include "calibformer/train/distributed.h"
#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer::train {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr double kTimeoutS = 120.0;  // the whole multi-process test; workers time out at 60 s

std::vector<std::string> worker(
    int world, int rank, const std::string& master, const fs::path& out, double timeout_s = 60.0) {
  return {CALIBFORMER_DISTRIBUTED_WORKER,
          "--world-size",
          std::to_string(world),
          "--rank",
          std::to_string(rank),
          "--master",
          master,
          "--timeout-s",
          std::to_string(timeout_s),
          "--out",
          out.string()};
}

/// Worker output: [initial parameters (P)..., final parameters (P)..., stat, count].
struct WorkerOutput {
  std::vector<torch::Tensor> initial, final;
  torch::Tensor stat, count;
};

WorkerOutput load_output(const fs::path& path) {
  std::vector<torch::Tensor> t;
  torch::load(t, path.string());
  const size_t p = (t.size() - 2) / 2;
  return {{t.begin(), t.begin() + static_cast<std::ptrdiff_t>(p)},
          {t.begin() + static_cast<std::ptrdiff_t>(p), t.end() - 2},
          t[t.size() - 2],
          t.back()};
}

void expect_success(const std::vector<testutil::ProcessResult>& results) {
  for (size_t i = 0; i < results.size(); ++i) {
    ASSERT_FALSE(results[i].timed_out) << "process " << i << " hung:\n" << results[i].output;
    ASSERT_EQ(results[i].exit_code, 0) << "process " << i << ":\n" << results[i].output;
  }
}

void expect_bitwise_equal(const std::vector<torch::Tensor>& a,
                          const std::vector<torch::Tensor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i], b[i])) << "tensor " << i;
}

DistributedOptions options(int world, int rank, const std::string& master) {
  DistributedOptions o;
  o.world_size = world;
  o.rank = rank;
  o.master = master;
  return o;
}

std::string validation_message(const DistributedOptions& o) {
  try {
    o.validate();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DistributedOptionsTest, RejectsBadValuesNamingTheFlag) {
  EXPECT_THAT(validation_message(options(0, 0, "127.0.0.1:29500")), HasSubstr("--world-size 0"));
  const auto rank = validation_message(options(2, 3, "127.0.0.1:29500"));
  EXPECT_THAT(rank, HasSubstr("--rank 3"));
  EXPECT_THAT(rank, HasSubstr("--world-size 2"));
  EXPECT_THAT(validation_message(options(2, -1, "127.0.0.1:29500")), HasSubstr("--rank -1"));
  for (const char* bad :
       {"127.0.0.1", "127.0.0.1:", ":29500", "host:0", "host:65536", "host:29x00", "file:"}) {
    const auto m = validation_message(options(2, 0, bad));
    EXPECT_THAT(m, HasSubstr(std::string("--master '") + bad + "'")) << bad;
    EXPECT_THAT(m, HasSubstr("HOST:PORT")) << bad;
  }
  auto timeout = options(2, 0, "127.0.0.1:29500");
  timeout.timeout_s = 0;
  EXPECT_THAT(validation_message(timeout), HasSubstr("timeout_s = 0"));
  for (const char* good : {"127.0.0.1:29500", "localhost:1", "[::1]:29500", "file:/tmp/store"}) {
    EXPECT_EQ(validation_message(options(2, 1, good)), "") << good;
  }
}

TEST(CommunicatorTest, WorldSizeOneIsANoOp) {
  const auto comm = Communicator::create(DistributedOptions{}, torch::kCPU);
  EXPECT_EQ(comm->rank(), 0);
  EXPECT_EQ(comm->world_size(), 1);
  std::vector<torch::Tensor> t{torch::arange(4.0), torch::ones({2}, torch::kInt64)};
  comm->all_reduce_sum_(t);
  comm->broadcast_(t, 0);
  comm->barrier();
  EXPECT_TRUE(torch::equal(t[0], torch::arange(4.0)));
  auto p = torch::ones({3}, torch::requires_grad());
  (p * 2).sum().backward();
  average_gradients_({p}, *comm);
  EXPECT_TRUE(torch::equal(p.grad(), torch::full({3}, 2.0)));
}

TEST(DistributedTest, TwoRanksOverTcpEqualOneProcessOnTheCombinedBatch) {
  const std::string master = "127.0.0.1:" + std::to_string(testutil::free_tcp_port());
  const fs::path dir = testutil::temp_dir();
  const auto results = testutil::run_processes(
      {worker(2, 0, master, dir / "r0.pt"), worker(2, 1, master, dir / "r1.pt"),
       worker(1, 0, master, dir / "single.pt")},
      kTimeoutS);
  expect_success(results);
  const auto r0 = load_output(dir / "r0.pt"), r1 = load_output(dir / "r1.pt");
  const auto single = load_output(dir / "single.pt");
  // Same start (rank 1 was initialised differently and got rank 0's weights) and same end.
  expect_bitwise_equal(r0.initial, r1.initial);
  expect_bitwise_equal(r0.initial, single.initial);
  expect_bitwise_equal(r0.final, r1.final);
  ASSERT_EQ(r0.final.size(), single.final.size());
  ASSERT_EQ(r0.final.size(), 6u);  // conv, fc, unused (weight, bias)
  for (size_t i = 0; i < r0.final.size(); ++i) {
    const double scale = single.final[i].abs().max().item<double>();
    const double diff = (r0.final[i] - single.final[i]).abs().max().item<double>();
    EXPECT_LE(diff, 1e-6 * std::max(1.0, scale)) << "tensor " << i;
    const bool trained = i < 4;  // the unused layer has no gradient, so Adam leaves it alone
    EXPECT_EQ(!torch::equal(r0.final[i], r0.initial[i]), trained) << "tensor " << i;
  }
  // Buffers: floating ones averaged over ranks ((1 + 2) / 2), integer ones from rank 0.
  for (const auto* out : {&r0, &r1}) {
    EXPECT_TRUE(torch::equal(out->stat, torch::full({3}, 1.5)));
    EXPECT_EQ(out->count.item<int64_t>(), 10);
  }
  EXPECT_TRUE(torch::equal(single.stat, torch::full({3}, 1.0)));
}

TEST(DistributedTest, FileStoreRendezvous) {
  const fs::path dir = testutil::temp_dir();
  const std::string master = "file:" + (dir / "store").string();
  const auto results = testutil::run_processes(
      {worker(2, 0, master, dir / "f0.pt"), worker(2, 1, master, dir / "f1.pt")}, kTimeoutS);
  expect_success(results);
  const auto r0 = load_output(dir / "f0.pt"), r1 = load_output(dir / "f1.pt");
  expect_bitwise_equal(r0.final, r1.final);
  EXPECT_FALSE(torch::equal(r0.final[0], r0.initial[0]));
}

TEST(DistributedTest, MissingRankZeroFailsNamingMasterAndRank) {
  const std::string master = "127.0.0.1:" + std::to_string(testutil::free_tcp_port());
  const auto results = testutil::run_processes(
      {worker(2, 1, master, testutil::temp_dir() / "never.pt", 2.0)}, kTimeoutS);
  ASSERT_FALSE(results[0].timed_out) << results[0].output;
  EXPECT_EQ(results[0].exit_code, 1) << results[0].output;
  EXPECT_THAT(results[0].output, HasSubstr("rank 1 of 2"));
  EXPECT_THAT(results[0].output, HasSubstr("--master " + master));
  EXPECT_FALSE(fs::exists(testutil::temp_dir() / "never.pt"));
}

}  // namespace calibformer::train
