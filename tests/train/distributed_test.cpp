// Data parallel over processes (c10d): option validation, the world_size-1 no-op, and real
// 2-process runs over loopback TCP and a FileStore compared with a one-process run.
#include "calibformer/train/distributed.h"

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/serialize.h>

#include "calibformer/core/error.h"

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

// --- peers that are missing, mismatched or foreign: an error within --dist-timeout-s -------

TEST(DistributedTest, AWrongWorldSizeEndsBothRanksNamingBothSizes) {
  const std::string master = "127.0.0.1:" + std::to_string(testutil::free_tcp_port());
  const auto dir = testutil::temp_dir() / "wrong_world";
  const auto results = testutil::run_processes(
      {worker(2, 0, master, dir / "r0.pt", 10.0), worker(3, 1, master, dir / "r1.pt", 10.0)},
      kTimeoutS, 30.0);
  for (const auto& r : results) {
    ASSERT_FALSE(r.timed_out) << r.output;
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_THAT(r.output, HasSubstr("every rank needs the same --world-size"));
  }
  EXPECT_THAT(results[1].output,
              HasSubstr("rank 0 was started with --world-size 2, this rank with 3"));
  EXPECT_THAT(results[0].output,
              HasSubstr("rank 1 was started with --world-size 3, this rank with 2"));
}

TEST(DistributedTest, ADuplicateRankIsNamed) {
  // World 3 with ranks 0, 1 and 1: the second process to claim rank 1 fails at once, naming it;
  // rank 0 waits for the missing rank 2 until the rendezvous timeout and names it.
  const std::string master = "127.0.0.1:" + std::to_string(testutil::free_tcp_port());
  const auto dir = testutil::temp_dir() / "duplicate_rank";
  const auto results = testutil::run_processes(
      {worker(3, 0, master, dir / "r0.pt", 15.0), worker(3, 1, master, dir / "a.pt", 15.0),
       worker(3, 1, master, dir / "b.pt", 15.0)},
      kTimeoutS, 60.0);
  int duplicates = 0;
  for (const auto& r : results) {
    ASSERT_FALSE(r.timed_out) << r.output;
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_THAT(r.output, HasSubstr("(--master " + master + ")"));
    if (r.output.find("another process already joined as rank 1") != std::string::npos) {
      ++duplicates;
    }
  }
  EXPECT_EQ(duplicates, 1);
  // Rank 0 names the missing rank; the other rank 1 either does too or, when rank 0 gave up
  // first, reports the store's connection closing.
  EXPECT_THAT(results[0].output, HasSubstr("rank(s) 2 did not join within --dist-timeout-s"));
}

TEST(DistributedTest, GarbageSentToTheRendezvousPortEndsInATimeoutNotACrash) {
  const int port = testutil::free_tcp_port();
  const std::string master = "127.0.0.1:" + std::to_string(port);
  const auto out = testutil::temp_dir() / "garbage.pt";
  testutil::ChildProcess rank0(worker(2, 0, master, out, 5.0), {});
  // Bytes that are no store query: a stray HTTP request, 0xFF bytes, seeded noise.
  std::string noise(4096, '\0');
  uint32_t x = 12345;
  for (auto& c : noise) c = static_cast<char>((x = x * 1664525u + 1013904223u) >> 24);
  noise[0] = '\xEE';
  const std::vector<std::string> garbage = {"GET / HTTP/1.1\r\nHost: x\r\n\r\n",
                                            std::string(512, '\xFF'), noise};
  int sent = 0;
  const auto start = std::chrono::steady_clock::now();
  while (sent < static_cast<int>(garbage.size()) &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(4)) {
    if (testutil::send_tcp(port, garbage[static_cast<size_t>(sent)])) ++sent;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(sent, 3) << "rank 0 never listened";
  const auto r = rank0.wait(60.0);
  ASSERT_FALSE(r.timed_out) << r.output;
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("rank 0 of 2 (--master " + master));
  EXPECT_THAT(r.output, HasSubstr("--dist-timeout-s"));
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace calibformer::train
