// End to end: `calibformer export-model` of a tiny checkpoint, and `calibformer calibrate`
// without --checkpoint finding, verifying and naming the shipped model (docs/models.md).
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kBinary = testutil::calibformer_binary();

testutil::ProcessResult run(const std::string& args, const std::string& models_dir = "") {
  const std::string env = models_dir.empty() ? "" : "CALIBFORMER_MODELS_DIR=" + models_dir + " ";
  return testutil::run_shell(env + kBinary + " " + args + " 2>&1");
}

/// A tiny synthetic drive, a tiny checkpoint trained on it for two steps, and its export as
/// MODELS/generalist.pt.
struct Setup {
  fs::path drive, checkpoint, models;
};

const Setup& setup() {
  static const Setup s = [] {
    Setup out;
    const fs::path data = testutil::temp_dir() / "shipped_data";
    auto r = run("synth --out " + data.string() +
                 " --sequences 1 --frames 3 --width 416 "
                 "--height 128 --seed 7 --quiet --threads 2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    out.drive = data / "sequences" / "00";
    const fs::path runs = testutil::temp_dir() / "shipped_run";
    r = run("train --config " + (testutil::source_dir() / "configs/tiny.yaml").string() +
            " --data " + data.string() + " --out " + runs.string() +
            " --preset adapt --max-steps 2 --threads 2 --set train.batch_size=2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    out.checkpoint = runs / "last.pt";
    out.models = testutil::temp_dir() / "models";
    r = run("export-model --checkpoint " + out.checkpoint.string() + " --out " +
            (out.models / "generalist.pt").string() + " --command 'train tiny' --threads 2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return out;
  }();
  return s;
}

nlohmann::json read_json(const fs::path& path) {
  return nlohmann::json::parse(std::ifstream(path));
}

std::string calibrate_args(const fs::path& out) {
  return "calibrate --sequence " + setup().drive.string() +
         " --refine off --objective edges --deskew off --threads 2 --out " + out.string();
}

TEST(ShippedModelCliTest, ExportWritesTheModelItsConfigAndAManifestWithItsHash) {
  const fs::path models = setup().models;
  const auto manifest = read_json(models / "generalist.json");
  EXPECT_EQ(manifest["bytes"].get<std::uintmax_t>(), fs::file_size(models / "generalist.pt"));
  EXPECT_EQ(manifest["dtype"], "float16");
  EXPECT_EQ(manifest["step"], 2);
  EXPECT_EQ(manifest["source_checkpoint"], setup().checkpoint.string());
  EXPECT_EQ(manifest["command"], "train tiny");
  EXPECT_TRUE(manifest["figures"].is_null());
  const auto r = testutil::run_shell("sha256sum " + (models / "generalist.pt").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.substr(0, 64), manifest["sha256"].get<std::string>());
  EXPECT_TRUE(fs::exists(models / "generalist.yaml"));
  EXPECT_LT(fs::file_size(models / "generalist.pt"), fs::file_size(setup().checkpoint) / 3);
}

TEST(ShippedModelCliTest, CalibrateWithoutCheckpointUsesTheShippedModelAndSaysSo) {
  const fs::path out = testutil::temp_dir() / "calibrated_shipped";
  const auto r = run(calibrate_args(out), setup().models.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path model = setup().models / "generalist.pt";
  EXPECT_THAT(r.output, HasSubstr("shipped model " + model.string()));
  const auto manifest = read_json(setup().models / "generalist.json");
  const auto j = read_json(out / "result.json");
  EXPECT_TRUE(j["network"]["shipped"].get<bool>());
  EXPECT_EQ(j["network"]["checkpoint"], model.string());
  EXPECT_EQ(j["network"]["sha256"], manifest["sha256"]);
  EXPECT_EQ(j["stages"][1]["name"], "network 1");
}

TEST(ShippedModelCliTest, AnExplicitCheckpointIsUsedAsBeforeAndNotShipped) {
  const fs::path out = testutil::temp_dir() / "calibrated_explicit";
  const auto r = run(calibrate_args(out) + " --checkpoint " + setup().checkpoint.string(),
                     setup().models.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, ::testing::Not(HasSubstr("shipped model")));
  const auto j = read_json(out / "result.json");
  EXPECT_FALSE(j["network"]["shipped"].get<bool>());
  EXPECT_TRUE(j["network"]["sha256"].is_null());
  EXPECT_EQ(j["checkpoints"][0], setup().checkpoint.string());
}

TEST(ShippedModelCliTest, NoShippedModelExitsTwoSayingWhatToPass) {
  const fs::path empty = testutil::temp_dir() / "no_models";
  fs::create_directories(empty);
  const fs::path out = testutil::temp_dir() / "calibrated_no_model";
  const auto r = run(calibrate_args(out), empty.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr((empty / "generalist.pt").string()));
  EXPECT_THAT(r.output, HasSubstr("CALIBFORMER_MODELS_DIR"));
  EXPECT_THAT(r.output, HasSubstr("pass --checkpoint"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(ShippedModelCliTest, ADamagedShippedModelIsRefusedNamingBothHashes) {
  const fs::path damaged = testutil::temp_dir() / "damaged_models";
  fs::create_directories(damaged);
  for (const char* f : {"generalist.pt", "generalist.yaml", "generalist.json"}) {
    fs::copy_file(setup().models / f, damaged / f);
  }
  {
    std::fstream f(damaged / "generalist.pt", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(1000);
    f.put('\x7f');
  }
  const fs::path out = testutil::temp_dir() / "calibrated_damaged";
  const auto r = run(calibrate_args(out), damaged.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr((damaged / "generalist.pt").string()));
  EXPECT_THAT(r.output,
              HasSubstr(read_json(damaged / "generalist.json")["sha256"].get<std::string>()));
  EXPECT_THAT(r.output, HasSubstr("sha256 is"));
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace calibformer
