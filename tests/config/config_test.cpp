#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"

#include "testutil/temp_files.h"

namespace calibformer::config {
namespace {

using ::testing::HasSubstr;

/// Expects cfg.validate() to throw ConfigError whose message contains `needle`.
void expect_invalid(const CalibConfig& cfg, const std::string& needle) {
  try {
    cfg.validate();
    FAIL() << "expected ConfigError containing '" << needle << "'";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(needle));
  }
}

TEST(ConfigTest, DefaultsArePaperSettingsAndValid) {
  CalibConfig cfg;
  EXPECT_NO_THROW(cfg.validate());
  EXPECT_EQ(cfg.input.net_width, 512);
  EXPECT_EQ(cfg.model.dla.upsampling_rate, 4);
  EXPECT_EQ(cfg.model.feature_stride(), 8);
  EXPECT_EQ(cfg.model.correlation_channels(), 4 * 81);
}

TEST(ConfigTest, RejectsValueBelowMinimum) {
  CalibConfig cfg;
  cfg.model.correlation.max_displacement = 0;
  expect_invalid(cfg, "model.correlation.max_displacement = 0, expected in [1, 32]");
  cfg = CalibConfig{};
  cfg.loss.lambda_match = -0.5;
  expect_invalid(cfg, "loss.lambda_match = -0.5");
}

TEST(ConfigTest, RejectsUpsamplingRateOutsideSet) {
  CalibConfig cfg;
  cfg.model.dla.upsampling_rate = 3;
  expect_invalid(cfg, "model.dla.upsampling_rate = 3, expected 1, 2, 4 or 8");
}

TEST(ConfigTest, RejectsInputNotDivisibleBy32) {
  CalibConfig cfg;
  cfg.input.net_width = 500;
  expect_invalid(cfg, "input.net_width = 500, expected a multiple of");
}

TEST(ConfigTest, RejectsWindowThatDoesNotTileTheFeatureMap) {
  CalibConfig cfg;
  cfg.model.swin.window_size = 6;
  expect_invalid(cfg, "model.swin.window_size = 6 does not divide the 64x32 feature map");
}

TEST(ConfigTest, RejectsHeadsThatDoNotDivideDModel) {
  CalibConfig cfg;
  cfg.model.decoder.num_heads = 7;
  expect_invalid(cfg, "model.d_model = 256, expected a multiple of model.decoder.num_heads");
}

TEST(ConfigTest, RejectsInconsistentSwitches) {
  CalibConfig cfg;
  cfg.model.regressor = RegressorType::kMlp;
  expect_invalid(cfg, "model.regressor = mlp requires model.encoder = none");
}

TEST(ConfigTest, RejectsWrongListLength) {
  CalibConfig cfg;
  cfg.model.backbone.widths = {64, 128};
  expect_invalid(cfg, "model.backbone.widths has 2 entries, expected 4");
}

TEST(ConfigTest, RejectsNonPositiveReal) {
  CalibConfig cfg;
  cfg.input.max_depth_m = 0.0;
  expect_invalid(cfg, "input.max_depth_m = 0, expected > 0");
}

TEST(ConfigTest, RejectsNonFiniteReals) {
  // YAML reads `.inf` and `.nan` as doubles; every real field must refuse them.
  for (const char* text : {"train:\n  grad_clip_norm: .inf\n", "loss:\n  lambda_t: .inf\n",
                           "data:\n  max_translation_m: .inf\n", "train:\n  lr: .inf\n",
                           "input:\n  max_depth_m: .inf\n", "train:\n  weight_decay: .nan\n",
                           "model:\n  swin:\n    mlp_ratio: .nan\n"}) {
    SCOPED_TRACE(text);
    const auto path = testutil::write_temp_file("nonfinite.yaml", text);
    try {
      load_config(path);
      FAIL() << "expected ConfigError";
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr(path.string()));
      EXPECT_THAT(e.what(), ::testing::AnyOf(HasSubstr("expected a finite number"),
                                             HasSubstr("expected in [0, 16]")));
    }
  }
}

TEST(ConfigIoTest, UnknownKeyNamesDottedKeyAndFile) {
  const auto path = testutil::write_temp_file("bad.yaml", "model:\n  swin:\n    depht: 3\n");
  try {
    load_config(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("model.swin.depht"));
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
  }
}

TEST(ConfigIoTest, BadEnumValueListsOptions) {
  try {
    config_from_yaml("model:\n  encoder: vit\n", "x.yaml");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("model.encoder = vit, expected none | swin"));
  }
}

TEST(ConfigIoTest, BadScalarNamesKey) {
  EXPECT_THROW(config_from_yaml("model:\n  d_model: wide\n"), ConfigError);
}

TEST(ConfigIoTest, BaseChainIsResolvedRelativeToEachFile) {
  const auto dir = testutil::temp_dir() / "chain";
  std::filesystem::create_directories(dir / "sub");
  testutil::write_temp_file("chain/root.yaml", "model:\n  d_model: 128\n  swin:\n    depth: 4\n");
  testutil::write_temp_file("chain/sub/mid.yaml",
                            "base: ../root.yaml\nmodel:\n  swin:\n    depth: 6\n");
  testutil::write_temp_file("chain/sub/leaf.yaml", "base: mid.yaml\nloss:\n  lambda_p: 0.25\n");
  const auto cfg = load_config(dir / "sub" / "leaf.yaml");
  EXPECT_EQ(cfg.model.d_model, 128);
  EXPECT_EQ(cfg.model.swin.depth, 6);
  EXPECT_DOUBLE_EQ(cfg.loss.lambda_p, 0.25);
}

TEST(ConfigIoTest, MissingFileIsIoError) {
  EXPECT_THROW(load_config(testutil::temp_dir() / "nope.yaml"), IoError);
}

TEST(ConfigIoTest, OverrideSetsValueAndRejectsUnknownKey) {
  CalibConfig cfg;
  apply_override(cfg, "model.swin.depth=4");
  apply_override(cfg, "model.correlation.mode=dot_product");
  apply_override(cfg, "model.backbone.widths=[32, 64, 128, 256]");
  EXPECT_EQ(cfg.model.swin.depth, 4);
  EXPECT_EQ(cfg.model.correlation.mode, CorrelationMode::kDotProduct);
  EXPECT_EQ(cfg.model.backbone.widths[3], 256);
  EXPECT_THROW(apply_override(cfg, "model.swin.dept=4"), ConfigError);
  EXPECT_THROW(apply_override(cfg, "model.swin.depth"), ConfigError);
}

TEST(ConfigIoTest, SaveLoadRoundTrip) {
  CalibConfig cfg;
  cfg.model.swin.mlp_ratio = 2.5;
  cfg.model.encoder = EncoderType::kNone;
  cfg.model.backbone.widths = {16, 32, 64, 128};
  const auto path = testutil::temp_dir() / "round.yaml";
  save_config(cfg, path);
  const auto back = load_config(path);
  EXPECT_EQ(config_to_yaml(back), config_to_yaml(cfg));
  EXPECT_DOUBLE_EQ(back.model.swin.mlp_ratio, 2.5);
  EXPECT_EQ(back.model.encoder, EncoderType::kNone);
}

TEST(ConfigIoTest, AnOverlayFileAppliesOverAConfigAndRefusesBase) {
  CalibConfig cfg;
  cfg.model.d_model = 32;
  apply_config_file(cfg, testutil::source_dir() / "configs" / "adapt.yaml");
  EXPECT_DOUBLE_EQ(cfg.train.lr, 5e-5);
  EXPECT_EQ(cfg.train.epochs, 10);
  EXPECT_EQ(cfg.model.d_model, 32);  // untouched
  EXPECT_NO_THROW(cfg.validate());
  const auto with_base = testutil::write_temp_file("overlay_base.yaml", "base: paper.yaml\n");
  try {
    apply_config_file(cfg, with_base);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(with_base.string()));
    EXPECT_THAT(e.what(), HasSubstr("base: is not allowed"));
  }
  EXPECT_THROW(
      apply_config_file(cfg, testutil::write_temp_file("overlay_bad.yaml", "train:\n  lrr: 1\n")),
      ConfigError);
}

TEST(ConfigIoTest, DifferingKeysNameEachChangedFieldInOrder) {
  CalibConfig a, b;
  EXPECT_TRUE(differing_keys(a, b).empty());
  b.model.d_model = 64;
  b.train.lr = 1e-4;
  b.model.backbone.widths = {8, 16, 32, 64};
  EXPECT_EQ(differing_keys(a, b),
            (std::vector<std::string>{"model.d_model", "model.backbone.widths", "train.lr"}));
}

TEST(ConfigIoTest, ShippedConfigsLoad) {
  const auto root = testutil::source_dir() / "configs";
  for (const auto* name :
       {"paper.yaml", "cpu.yaml", "tiny.yaml", "ablation/all_modules.yaml",
        "ablation/wo_multi_head.yaml", "ablation/wo_swin.yaml", "ablation/wo_transformer.yaml",
        "ablation/rate1.yaml", "ablation/rate2.yaml", "ablation/rate8.yaml"}) {
    SCOPED_TRACE(name);
    EXPECT_NO_THROW(load_config(root / name));
  }
  // The paper config spells out the defaults.
  EXPECT_EQ(config_to_yaml(load_config(root / "paper.yaml")), config_to_yaml(CalibConfig{}));
  EXPECT_EQ(load_config(root / "ablation/rate8.yaml").model.dla.upsampling_rate, 8);
  EXPECT_EQ(load_config(root / "ablation/wo_multi_head.yaml").model.correlation.mode,
            CorrelationMode::kDotProduct);
}

}  // namespace
}  // namespace calibformer::config
