// Processes that really die: `calibformer train` and `calibformer synth` killed with SIGKILL
// (between a temporary write and its rename, through the test hook of core::write_atomic_with,
// and at seeded random moments), and writes that fail as on a full disk (RLIMIT_FSIZE, EFBIG).
// docs/reliability.md lists what each test checks.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <ATen/Parallel.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/file_util.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/train/checkpoint.h"

#include "testutil/kitti_tree.h"
#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kBinary = testutil::calibformer_binary();
constexpr double kRunTimeoutS = 300.0;

/// Every file under `root` (relative path -> bytes).
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) out[fs::relative(e.path(), root).string()] = core::read_file(e.path());
  }
  return out;
}

/// Names of the files under `root` that a killed writer left half-written.
std::vector<std::string> temporaries(const fs::path& root) {
  std::vector<std::string> out;
  if (!fs::exists(root)) return out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.path().filename().string().find(".tmp.") != std::string::npos) {
      out.push_back(e.path().string());
    }
  }
  return out;
}

// --- train ---------------------------------------------------------------------------------

struct TrainSetup {
  fs::path data, deviations;
};

/// Three tiny KITTI-layout sequences and fixed training deviations (one per frame).
const TrainSetup& train_setup() {
  static const TrainSetup s = [] {
    TrainSetup out;
    out.data = testutil::make_kitti_tree("reliability", 3, 4, 128, 64);
    out.deviations = testutil::temp_dir() / "reliability_deviations.csv";
    io::write_deviations(out.deviations,
                         io::generate_deviations(16, geometry::PerturbationRange{0.1, 0.05}, 7));
    return out;
  }();
  return s;
}

std::vector<std::string> train_args(const fs::path& out, bool resume) {
  std::vector<std::string> a = {
      kBinary,           "train",
      "--config",        (testutil::source_dir() / "configs" / "tiny.yaml").string(),
      "--data",          train_setup().data.string(),
      "--out",           out.string(),
      "--threads",       "1",
      "--perturbations", train_setup().deviations.string()};
  for (const char* s :
       {"input.pad_width=128", "input.pad_height=64", "train.batch_size=2", "train.epochs=40",
        "train.num_workers=1", "train.checkpoint_every_steps=1", "train.schedule=cosine",
        "train.lr=1e-3", "loss.num_points=64", "data.max_val_frames=2"}) {
    a.push_back("--set");
    a.push_back(s);
  }
  if (resume) a.push_back("--resume");
  return a;
}

std::vector<torch::Tensor> weights(const fs::path& checkpoint) {
  auto loaded = train::load_model(checkpoint, torch::kCPU);
  std::vector<torch::Tensor> out;
  for (const auto& p : loaded.net->parameters()) out.push_back(p.detach().clone());
  for (const auto& b : loaded.net->buffers()) out.push_back(b.detach().clone());
  return out;
}

/// The largest step in log.csv (0 when there is none).
int64_t last_logged_step(const fs::path& csv) {
  if (!fs::exists(csv)) return 0;
  std::istringstream in(core::read_file(csv));
  std::string line;
  std::getline(in, line);
  int64_t last = 0;
  while (std::getline(in, line)) last = std::max<int64_t>(last, std::stoll(line));
  return last;
}

/// After a kill: last.pt loads, and the log has no row past its step.
void expect_consistent_run(const fs::path& out, const std::string& when) {
  SCOPED_TRACE(when);
  ASSERT_TRUE(fs::exists(out / "last.pt"));
  train::TrainState state;
  ASSERT_NO_THROW(state = train::load_model(out / "last.pt", torch::kCPU).state);
  EXPECT_LE(last_logged_step(out / "log.csv"), state.step);
}

TEST(KillTest, TrainingKilledTenTimesResumesToTheUninterruptedWeights) {
  at::set_num_threads(1);
  const fs::path full = testutil::temp_dir() / "kill_full", run = testutil::temp_dir() / "kill_run";
  const auto r = testutil::ChildProcess(train_args(full, false), {}).wait(kRunTimeoutS);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // A first checkpoint, so that every kill below has one to fall back on.
  auto first = train_args(run, false);
  first.insert(first.end(), {"--max-steps", "1"});
  ASSERT_EQ(testutil::ChildProcess(first, {}).wait(kRunTimeoutS).exit_code, 0);

  std::mt19937 rng(2026);
  int at_rename = 0, random = 0;
  for (int kill = 0; kill < 10; ++kill) {
    const std::string marker =
        (testutil::temp_dir() / ("kill_marker_" + std::to_string(kill))).string();
    testutil::ChildProcess::Options o;
    const bool hook = kill % 2 == 0;  // 5 kills between a checkpoint's write and its rename
    if (hook) {
      o.env = {
          {"CALIBFORMER_TEST_PAUSE_BEFORE_RENAME", std::to_string(1 + kill / 2 % 3) + ":" + marker},
          {"CALIBFORMER_TEST_PAUSE_SUFFIX", ".pt"}};
    }
    testutil::ChildProcess child(train_args(run, true), o);
    if (hook) {
      while (!testutil::wait_for_file(marker, 0.05) && !child.finished()) {
      }
      ASSERT_TRUE(fs::exists(marker)) << "the run ended before its pause: " << child.output();
      std::ifstream in(marker);
      std::string tmp, target;
      std::getline(in, tmp);
      std::getline(in, target);
      EXPECT_TRUE(fs::exists(tmp)) << "the paused temporary " << tmp;
      EXPECT_EQ(fs::path(target).extension(), ".pt");
      ++at_rename;
    } else {
      std::uniform_int_distribution<int> ms(300, 2500);
      std::this_thread::sleep_for(std::chrono::milliseconds(ms(rng)));
      ++random;
    }
    if (child.finished()) {  // a random kill that came too late: the run had ended
      ASSERT_EQ(child.wait(0).exit_code, 0) << child.output();
    }
    child.kill();
    expect_consistent_run(run, "after kill " + std::to_string(kill));
  }
  EXPECT_EQ(at_rename, 5);
  EXPECT_EQ(random, 5);
  const auto done = testutil::ChildProcess(train_args(run, true), {}).wait(kRunTimeoutS);
  ASSERT_EQ(done.exit_code, 0) << done.output;
  EXPECT_TRUE(temporaries(run).empty());
  const auto wa = weights(full / "last.pt"), wb = weights(run / "last.pt");
  ASSERT_EQ(wa.size(), wb.size());
  for (size_t i = 0; i < wa.size(); ++i) EXPECT_TRUE(torch::equal(wa[i], wb[i])) << "tensor " << i;
  EXPECT_EQ(train::load_model(full / "last.pt", torch::kCPU).state.step,
            train::load_model(run / "last.pt", torch::kCPU).state.step);
}

TEST(FullDiskTest, AFailedCheckpointWriteNamesTheFileAndKeepsThePreviousOne) {
  const fs::path run = testutil::temp_dir() / "full_disk_train";
  auto first = train_args(run, false);
  first.insert(first.end(), {"--max-steps", "1"});
  ASSERT_EQ(testutil::ChildProcess(first, {}).wait(kRunTimeoutS).exit_code, 0);
  const std::string before = core::read_file(run / "last.pt");
  testutil::ChildProcess::Options o;
  o.max_file_bytes = static_cast<long long>(before.size() / 2);
  const auto r = testutil::ChildProcess(train_args(run, true), o).wait(kRunTimeoutS);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr((run / "last.pt").string()));
  EXPECT_THAT(r.output, HasSubstr("File too large"));
  EXPECT_EQ(core::read_file(run / "last.pt"), before);
  EXPECT_NO_THROW(train::load_model(run / "last.pt", torch::kCPU));
  EXPECT_THAT(temporaries(run), ::testing::IsEmpty());
}

// --- synth ---------------------------------------------------------------------------------

std::vector<std::string> synth_args(const fs::path& out) {
  return {kBinary,   "synth",     "--out", out.string(), "--sequences", "2",      "--frames",
          "3",       "--width",   "160",   "--height",   "64",          "--seed", "5",
          "--quiet", "--threads", "1"};
}

TEST(KillTest, SynthKilledTenTimesResumesToTheSameBytes) {
  const fs::path full = testutil::temp_dir() / "synth_full",
                 run = testutil::temp_dir() / "synth_run";
  const auto r = testutil::ChildProcess(synth_args(full), {}).wait(kRunTimeoutS);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::mt19937 rng(17);
  for (int kill = 0; kill < 10; ++kill) {
    const std::string marker =
        (testutil::temp_dir() / ("synth_marker_" + std::to_string(kill))).string();
    testutil::ChildProcess::Options o;
    const bool hook = kill % 2 == 0;
    if (hook)
      o.env = {{"CALIBFORMER_TEST_PAUSE_BEFORE_RENAME", std::to_string(2 + kill) + ":" + marker}};
    testutil::ChildProcess child(synth_args(run), o);
    if (hook) {
      // A resumed run may have fewer writes left than the pause asks for: then it just ends.
      while (!testutil::wait_for_file(marker, 0.05) && !child.finished()) {
      }
    } else {
      std::uniform_int_distribution<int> ms(200, 3000);
      std::this_thread::sleep_for(std::chrono::milliseconds(ms(rng)));
    }
    if (child.finished()) {
      EXPECT_EQ(child.wait(0).exit_code, 0) << child.output();
    }
    child.kill();
  }
  const auto done = testutil::ChildProcess(synth_args(run), {}).wait(kRunTimeoutS);
  ASSERT_EQ(done.exit_code, 0) << done.output;
  EXPECT_TRUE(temporaries(run).empty());
  EXPECT_EQ(tree(run), tree(full));
}

TEST(FullDiskTest, SynthFailsNamingTheFileAndResumesToTheSameBytes) {
  const fs::path full = testutil::temp_dir() / "synth_disk_full",
                 run = testutil::temp_dir() / "synth_disk_run";
  ASSERT_EQ(testutil::ChildProcess(synth_args(full), {}).wait(kRunTimeoutS).exit_code, 0);
  testutil::ChildProcess::Options o;
  o.max_file_bytes = 8000;  // below a scan's size: the first scan fails
  const auto r = testutil::ChildProcess(synth_args(run), o).wait(kRunTimeoutS);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("File too large"));
  EXPECT_THAT(r.output, HasSubstr((run / "sequences" / "00").string()));
  EXPECT_THAT(temporaries(run), ::testing::IsEmpty());
  // What is there under a final name is complete: the same bytes as the full run's.
  const auto reference = tree(full);
  for (const auto& [name, bytes] : tree(run)) {
    ASSERT_TRUE(reference.count(name)) << name;
    EXPECT_EQ(bytes, reference.at(name)) << name;
  }
  ASSERT_EQ(testutil::ChildProcess(synth_args(run), {}).wait(kRunTimeoutS).exit_code, 0);
  EXPECT_EQ(tree(run), reference);
}

// --- eval ----------------------------------------------------------------------------------

TEST(FullDiskTest, EvalReportsFailNamingTheFileWithNothingHalfWritten) {
  const fs::path run = testutil::temp_dir() / "full_disk_eval_run";
  auto first = train_args(run, false);
  first.insert(first.end(), {"--max-steps", "1"});
  ASSERT_EQ(testutil::ChildProcess(first, {}).wait(kRunTimeoutS).exit_code, 0);
  const fs::path out = testutil::temp_dir() / "full_disk_eval";
  const std::vector<std::string> eval = {kBinary,        "eval",
                                         "--checkpoint", (run / "last.pt").string(),
                                         "--data",       train_setup().data.string(),
                                         "--preset",     "synthetic",
                                         "--out",        out.string(),
                                         "--threads",    "1",
                                         "--overlays",   "1"};
  testutil::ChildProcess::Options o;
  o.max_file_bytes = 600;  // the first report files fit, the larger ones do not
  const auto r = testutil::ChildProcess(eval, o).wait(kRunTimeoutS);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("File too large"));
  EXPECT_THAT(r.output, HasSubstr(out.string()));
  EXPECT_THAT(temporaries(out), ::testing::IsEmpty());
  // Unlimited, the same command writes every report; the files written before are complete.
  const auto partial = fs::exists(out) ? tree(out) : std::map<std::string, std::string>{};
  const auto ok = testutil::ChildProcess(eval, {}).wait(kRunTimeoutS);
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  const auto whole = tree(out);
  for (const auto& [name, bytes] : partial) {
    ASSERT_TRUE(whole.count(name)) << name;
    if (fs::path(name).extension() == ".png") {
      EXPECT_NO_THROW(io::read_image_rgb(out / name)) << name;
    } else {
      EXPECT_TRUE(!bytes.empty() && bytes.back() == '\n') << name << " is cut short";
    }
  }
}

}  // namespace
}  // namespace calibformer
