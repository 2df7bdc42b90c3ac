// Shipped models: export from a training checkpoint, verified loading (hash, size, config), and
// float16 weights loading as float32.
#include "calibformer/model/shipped.h"

#include <filesystem>
#include <fstream>

#include <ATen/Parallel.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/serialize/output-archive.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/sha256.h"
#include "calibformer/train/checkpoint.h"
#include "calibformer/train/export_model.h"

#include "io/thrown_message.h"
#include "testutil/temp_files.h"

namespace calibformer::model {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

config::CalibConfig tiny_config() {
  return config::load_config(testutil::source_dir() / "configs" / "tiny.yaml");
}

/// A training checkpoint of a seeded tiny network (with Adam state, as train writes it).
fs::path training_checkpoint(const fs::path& dir, CalibNet* net_out = nullptr) {
  at::set_num_threads(2);
  const auto cfg = tiny_config();
  torch::manual_seed(11);
  CalibNet net(cfg.model);
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(1e-3));
  train::TrainState state;
  state.step = 7;
  const fs::path path = dir / "run" / "best.pt";
  train::save_checkpoint(path, net, &optimizer, state, cfg);
  if (net_out) *net_out = net;
  return path;
}

/// A copy of a shipped model's three files in `dir`.
fs::path copy_shipped(const fs::path& model, const fs::path& dir) {
  fs::create_directories(dir);
  for (const auto& f : {model, shipped_config_path(model), shipped_manifest_path(model)}) {
    fs::copy_file(f, dir / f.filename(), fs::copy_options::overwrite_existing);
  }
  return dir / model.filename();
}

PoseOutput run_net(CalibNet& net) {
  torch::manual_seed(5);
  const auto camera = torch::randn({2, 3, 64, 128});
  const auto lidar = torch::rand({2, 2, 64, 128});
  torch::NoGradGuard no_grad;
  net->eval();
  return net->forward(camera, lidar);
}

TEST(ShippedModelTest, AnExportedHalfModelLoadsBackAsFloat32WithItsConfigAndManifest) {
  const testutil::ScratchDir dir;
  CalibNet original{nullptr};
  const fs::path checkpoint = training_checkpoint(dir.path(), &original);
  train::ExportModelOptions options;
  options.command = "calibformer train --config configs/tiny.yaml";
  options.figures = dir.write("figures.json", R"({"translation_mean_cm": 1.5})");
  const fs::path out = dir / "models" / "tiny.pt";
  const auto done = train::export_model(checkpoint, out, options);

  const auto manifest = nlohmann::json::parse(std::ifstream(dir / "models" / "tiny.json"));
  EXPECT_EQ(manifest["sha256"], core::sha256_file_hex(out));
  EXPECT_EQ(manifest["bytes"].get<std::uint64_t>(), fs::file_size(out));
  EXPECT_EQ(manifest["dtype"], "float16");
  EXPECT_EQ(manifest["step"], 7);
  EXPECT_EQ(manifest["source_checkpoint"], checkpoint.string());
  EXPECT_EQ(manifest["command"], options.command);
  EXPECT_DOUBLE_EQ(manifest["figures"]["translation_mean_cm"].get<double>(), 1.5);
  EXPECT_EQ(core::read_file(done.config), config::config_to_yaml(tiny_config()));

  auto archive = open_checkpoint(out);
  torch::serialize::InputArchive optimizer;
  EXPECT_FALSE(archive.try_read("optimizer", optimizer));  // weights and config only

  const ShippedModel shipped = load_shipped_model(out, torch::kCPU);
  EXPECT_EQ(shipped.model.config_text, core::read_file(done.config));
  EXPECT_EQ(shipped.manifest.sha256, manifest["sha256"]);
  const auto loaded = shipped.model.net->named_parameters();
  for (const auto& p : original->named_parameters()) {
    const torch::Tensor& q = loaded[p.key()];
    ASSERT_EQ(q.scalar_type(), torch::kFloat) << p.key();
    // The float16 copy of each weight, exactly.
    EXPECT_TRUE(torch::equal(q, p.value().to(torch::kHalf).to(torch::kFloat))) << p.key();
  }
  auto net = shipped.model.net;
  const PoseOutput a = run_net(original), b = run_net(net);
  EXPECT_TRUE(torch::allclose(a.translation, b.translation, 2e-2, 2e-3))
      << a.translation << b.translation;
  EXPECT_TRUE(torch::allclose(a.rotation, b.rotation, 2e-2, 2e-3)) << a.rotation << b.rotation;
}

TEST(ShippedModelTest, AFloat32ExportIsAboutTwiceTheSizeAndLoadsTheSameWeights) {
  const testutil::ScratchDir dir;
  CalibNet original{nullptr};
  const fs::path checkpoint = training_checkpoint(dir.path(), &original);
  const auto half = train::export_model(checkpoint, dir / "half.pt", {});
  train::ExportModelOptions full_options;
  full_options.half = false;
  const auto full = train::export_model(checkpoint, dir / "full.pt", full_options);
  EXPECT_EQ(full.info.dtype, "float32");
  EXPECT_LT(static_cast<double>(half.info.bytes), 0.6 * static_cast<double>(full.info.bytes));
  const auto loaded = load_shipped_model(full.model, torch::kCPU).model.net->named_parameters();
  for (const auto& p : original->named_parameters()) {
    EXPECT_TRUE(torch::equal(loaded[p.key()], p.value())) << p.key();
  }
}

TEST(ShippedModelTest, ADamagedCopyIsRefusedNamingTheFileAndBothHashes) {
  const testutil::ScratchDir dir;
  const auto done = train::export_model(training_checkpoint(dir.path()), dir / "tiny.pt", {});
  const fs::path copy = copy_shipped(done.model, dir / "damaged");
  {
    std::fstream f(copy, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(fs::file_size(copy) / 2));
    char c = 0;
    f.read(&c, 1);
    f.seekp(static_cast<std::streamoff>(fs::file_size(copy) / 2));
    c = static_cast<char>(c ^ 0x5a);
    f.write(&c, 1);
  }
  const std::string msg =
      testutil::thrown_message<FormatError>([&] { load_shipped_model(copy, torch::kCPU); });
  EXPECT_THAT(msg, HasSubstr(copy.string()));
  EXPECT_THAT(msg, HasSubstr("expected " + done.info.sha256));
  EXPECT_THAT(msg, HasSubstr("sha256 is " + core::sha256_file_hex(copy)));

  // A truncated copy is refused by its size, before the hash.
  const fs::path cut = copy_shipped(done.model, dir / "cut");
  fs::resize_file(cut, fs::file_size(cut) - 1);
  EXPECT_THAT(testutil::thrown_message<FormatError>([&] { load_shipped_model(cut, torch::kCPU); }),
              HasSubstr("bytes, expected " + std::to_string(done.info.bytes)));
}

/// The committed models/generalist.pt: it verifies (size, sha256, config equal to the
/// generalist.yaml beside it), loads as float32, runs, and a damaged copy of it is refused.
TEST(ShippedModelTest, TheShippedGeneralistVerifiesLoadsAndRuns) {
  const fs::path model = testutil::source_dir() / "models" / "generalist.pt";
  ShippedModel shipped = load_shipped_model(model, torch::kCPU);
  EXPECT_EQ(shipped.manifest.dtype, "float16");
  EXPECT_LE(shipped.manifest.bytes, 30u * 1000 * 1000);  // the size the project ships at most
  const auto& input = shipped.model.config.input;
  torch::NoGradGuard no_grad;
  const auto out =
      shipped.model.net->forward(torch::zeros({1, 3, input.net_height, input.net_width}),
                                 torch::zeros({1, 2, input.net_height, input.net_width}));
  EXPECT_TRUE(torch::isfinite(out.translation).all().item<bool>());
  for (const auto& p : shipped.model.net->parameters()) EXPECT_EQ(p.dtype(), torch::kFloat32);

  const testutil::ScratchDir dir;
  const fs::path copy = copy_shipped(model, dir / "damaged");
  {
    std::fstream f(copy, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(copy) / 3));
    f.put('\x5a');
  }
  EXPECT_THAT(testutil::thrown_message<FormatError>([&] { load_shipped_model(copy, torch::kCPU); }),
              HasSubstr("expected " + shipped.manifest.sha256));
}

TEST(ShippedModelTest, AConfigFileThatDiffersFromTheEmbeddedConfigIsRefused) {
  const testutil::ScratchDir dir;
  const auto done = train::export_model(training_checkpoint(dir.path()), dir / "tiny.pt", {});
  const fs::path copy = copy_shipped(done.model, dir / "edited");
  std::string yaml = core::read_file(shipped_config_path(copy));
  const auto at = yaml.find("d_model: 32");
  ASSERT_NE(at, std::string::npos);
  yaml.replace(at, 11, "d_model: 64");
  core::write_file_atomic(shipped_config_path(copy), yaml);
  const std::string msg =
      testutil::thrown_message<FormatError>([&] { load_shipped_model(copy, torch::kCPU); });
  EXPECT_THAT(msg, HasSubstr(shipped_config_path(copy).string()));
  EXPECT_THAT(msg, HasSubstr("differs from the config embedded in " + copy.string()));
  EXPECT_THAT(msg, HasSubstr("d_model: 64"));
}

TEST(ShippedModelTest, AMissingManifestOrConfigIsNamed) {
  const testutil::ScratchDir dir;
  const auto done = train::export_model(training_checkpoint(dir.path()), dir / "tiny.pt", {});
  const fs::path no_yaml = copy_shipped(done.model, dir / "no_yaml");
  fs::remove(shipped_config_path(no_yaml));
  EXPECT_THAT(testutil::thrown_message<IoError>([&] { load_shipped_model(no_yaml, torch::kCPU); }),
              HasSubstr(shipped_config_path(no_yaml).string()));
  const fs::path no_json = copy_shipped(done.model, dir / "no_json");
  fs::remove(shipped_manifest_path(no_json));
  EXPECT_THAT(testutil::thrown_message<IoError>([&] { load_shipped_model(no_json, torch::kCPU); }),
              HasSubstr(shipped_manifest_path(no_json).string()));
}

TEST(ShippedModelTest, ExportRefusesAnOutputNotNamedPtAndFiguresThatAreNotJson) {
  const testutil::ScratchDir dir;
  const fs::path checkpoint = training_checkpoint(dir.path());
  EXPECT_THROW(train::export_model(checkpoint, dir / "tiny.bin", {}), ConfigError);
  train::ExportModelOptions options;
  options.figures = dir.write("bad.json", "{not json");
  EXPECT_THAT(testutil::thrown_message<FormatError>(
                  [&] { train::export_model(checkpoint, dir / "tiny.pt", options); }),
              HasSubstr(options.figures.string()));
  EXPECT_FALSE(fs::exists(dir / "tiny.pt"));  // nothing written
}

/// `net`'s floating-point weights and buffers as `dtype` (Module::to would convert the integer
/// batch-norm counters too).
void cast_floating(CalibNet& net, torch::Dtype dtype) {
  torch::NoGradGuard no_grad;
  for (auto& p : net->parameters()) p.set_data(p.to(dtype));
  for (auto& b : net->buffers()) {
    if (b.is_floating_point()) b.set_data(b.to(dtype));
  }
}

/// A checkpoint of `net`'s weights as they are (any dtype) with `cfg` embedded.
fs::path save_weights(CalibNet& net, const config::CalibConfig& cfg, const fs::path& path) {
  torch::serialize::OutputArchive archive, model_archive;
  net->save(model_archive);
  archive.write(kCheckpointModelKey, model_archive);
  archive.write(kCheckpointConfigKey, text_to_tensor(config::config_to_yaml(cfg)));
  archive.save_to(path.string());
  return path;
}

TEST(WeightsTest, Float16WeightsLoadAsFloat32AndAnyOtherDtypeIsRefused) {
  at::set_num_threads(2);
  const testutil::ScratchDir dir;
  const auto cfg = tiny_config();
  CalibNet net(cfg.model);
  cast_floating(net, torch::kHalf);
  const auto half = load_trained_model(save_weights(net, cfg, dir / "half.pt"), torch::kCPU);
  for (const auto& p : half.net->parameters()) EXPECT_EQ(p.scalar_type(), torch::kFloat);
  cast_floating(net, torch::kDouble);
  const fs::path doubles = save_weights(net, cfg, dir / "double.pt");
  const std::string msg =
      testutil::thrown_message<FormatError>([&] { load_trained_model(doubles, torch::kCPU); });
  EXPECT_THAT(msg, HasSubstr(doubles.string()));
  EXPECT_THAT(msg, HasSubstr("the weights do not fit the embedded config"));
  EXPECT_THAT(msg, HasSubstr("is Double"));
  EXPECT_THAT(msg, HasSubstr("expected Float"));
}

}  // namespace
}  // namespace calibformer::model
