// End to end: `calibformer adapt` on a tiny synthetic drive, labelled with a result.json in
// refine's format, from a base network that errs systematically on that rig; the adapted
// network's error on held-out frames of the rig against the base network's, and the labels and
// configs that are refused.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/file_util.h"
#include "calibformer/io/json_rows.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/model/weights.h"
#include "calibformer/train/checkpoint.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

// A namespace of its own, not an anonymous one: its helpers (Setup, setup, run) share their
// names with another test file of this executable, and the unity build compiles them together.
namespace calibformer::adapt_cli_test {
namespace fs = std::filesystem;
using nlohmann::ordered_json;
using ::testing::HasSubstr;

const std::string kBinary = testutil::calibformer_binary();
const std::string kTiny = (testutil::source_dir() / "configs/tiny.yaml").string();

testutil::ProcessResult run(const std::string& args) {
  return testutil::run_shell(kBinary + " " + args + " 2>&1");
}

/// The base network: tiny, trained briefly on one synthetic drive, then with a systematic error
/// put into its output (its translation moved by 8 cm along camera x, its rotation by 2.3 deg
/// about camera x), as a network trained on another rig errs on a new one. A tiny network
/// trained for seconds learns nothing a new rig could contradict (its head starts at the
/// identity), so the error is set, not trained. Then two sequences of the rig to adapt to: 00 is
/// the drive, 01 holds its held-out frames.
struct Setup {
  fs::path base, rig_root, drive;
};

const Setup& setup() {
  static const Setup s = [] {
    Setup out;
    const fs::path base_data = testutil::temp_dir() / "adapt_base_data";
    auto r = run("synth --out " + base_data.string() +
                 " --sequences 1 --frames 6 --width 416 "
                 "--height 128 --seed 3 --quiet --threads 2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const fs::path base_run = testutil::temp_dir() / "adapt_base_run";
    r = run("train --config " + kTiny + " --data " + base_data.string() + " --out " +
            base_run.string() +
            " --preset adapt --max-steps 6 --threads 2 "
            "--set input.pad_width=416 --set input.pad_height=128 --set train.batch_size=2 "
            "--set data.max_translation_m=0.2 --set data.max_rotation_deg=2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    auto base = train::load_model(base_run / "last.pt", torch::kCPU);
    {
      torch::NoGradGuard no_grad;
      auto params = base.net->named_parameters();
      params["head.fc_t.2.bias"].add_(torch::tensor({0.08f, 0.0f, 0.0f}));
      params["head.fc_q.2.bias"].add_(torch::tensor({0.0f, 0.02f, 0.0f, 0.0f}));
    }
    out.base = testutil::temp_dir() / "adapt_base.pt";
    train::save_checkpoint(out.base, base.net, nullptr, base.state, base.config);

    out.rig_root = testutil::temp_dir() / "adapt_rig_data";
    r = run("synth --out " + out.rig_root.string() +
            " --sequences 2 --frames 6 --width 416 "
            "--height 128 --seed 9 --quiet --threads 2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    out.drive = out.rig_root / "sequences" / "00";
    return out;
  }();
  return s;
}

/// A label for the drive in the format refine writes, from its true calibration: determined,
/// taken, 1-sigma 0.5 cm / 0.02 deg.
ordered_json true_label(const fs::path& drive) {
  const auto calib = io::read_kitti_calib(drive / "calib.txt");
  ordered_json j;
  j["T_cam_lidar"] = io::json_rows(calib.T_cam_lidar.matrix());
  j["sigma_cm"] = {{"x", 0.5}, {"y", 0.5}, {"z", 0.5}};
  j["sigma_deg"] = {{"roll", 0.02}, {"pitch", 0.02}, {"yaw", 0.02}};
  j["score_before"] = 0.21;
  j["score_after"] = 0.27;
  j["kept_start"] = false;
  j["determined"] = true;
  j["determinacy"] = {{"tested", true}, {"determined", true}, {"reason", ""}};
  j["start_source"] = "calibration file";
  j["camera"] = {{"model", "pinhole"},
                 {"width", 416},
                 {"height", 128},
                 {"K", io::json_rows(calib.K)},
                 {"coeffs", ordered_json::array()}};
  j["lidar_elevation_offset_deg"] = 0.0;
  return j;
}

fs::path write_label(const std::string& name, const ordered_json& j) {
  return testutil::write_temp_file(name + "/result.json", j.dump(2));
}

std::string adapt_args(const fs::path& labels, const fs::path& out) {
  return "adapt --data " + setup().drive.string() + " --labels " + labels.string() +
         " --checkpoint " + setup().base.string() + " --out " + out.string() + " --threads 2";
}

/// Mean translation L2 [cm] and geodesic angle [deg] of `checkpoint` on sequence 01 of the rig,
/// from the same seeded deviations of +-5 cm / +-0.5 deg (inside the networks' training range of
/// +-20 cm / +-2 deg), where the base network's systematic error stands out.
std::pair<double, double> held_out_error(const fs::path& checkpoint, const std::string& name) {
  const fs::path out = testutil::temp_dir() / name;
  const auto r =
      run("eval --checkpoint " + checkpoint.string() + " --data " + setup().rig_root.string() +
          " --preset synthetic --split test "
          "--max-t-cm 5 --max-r-deg 0.5 --seed 4 --overlays 0 --threads 2 --out " +
          out.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto m = nlohmann::json::parse(std::ifstream(out / "metrics.json"));
  std::printf("%s: start %.2f cm / %.3f deg\n", name.c_str(),
              m["initial"]["translation_cm"]["l2_mean"].get<double>(),
              m["initial"]["rotation_deg"]["geodesic_mean"].get<double>());
  return {m["translation_cm"]["l2_mean"].get<double>(),
          m["rotation_deg"]["geodesic_mean"].get<double>()};
}

TEST(AdaptCliTest, AdaptingToTheRigLowersTheErrorOnItsHeldOutFrames) {
  const fs::path out = testutil::temp_dir() / "adapted";
  const fs::path labels = write_label("label_true", true_label(setup().drive));
  const auto r =
      run(adapt_args(labels, out) +
          " --max-steps 40 --set train.lr=2e-3 --set train.batch_size=2"
          " --set train.schedule=constant --set train.warmup_steps=0 --set train.epochs=14"
          " --set data.photometric=false");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"best.pt", "last.pt", "adapt.json", "log.csv", "config.yaml"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const auto j = nlohmann::json::parse(std::ifstream(out / "adapt.json"));
  EXPECT_EQ(j["labels"]["source"], "refine");
  EXPECT_EQ(j["base_checkpoint"]["path"], setup().base.string());
  EXPECT_DOUBLE_EQ(j["thresholds"]["max_sigma_cm"].get<double>(), 2.0);
  EXPECT_EQ(j["frames"], 6);
  auto archive = model::open_checkpoint(out / "last.pt");  // adapt.json travels with the weights
  EXPECT_EQ(model::tensor_to_text(model::read_checkpoint_tensor(
                archive, model::kCheckpointMetadataKey, out / "last.pt")),
            core::read_file(out / "adapt.json"));
  const auto view = io::read_kitti_calib(out / "label_view/sequences/00/calib.txt").T_cam_lidar;
  EXPECT_TRUE(view.isApprox(io::read_kitti_calib(setup().drive / "calib.txt").T_cam_lidar, 1e-9));

  const auto [base_t, base_r] = held_out_error(setup().base, "eval_base");
  const auto [adapted_t, adapted_r] = held_out_error(out / "last.pt", "eval_adapted");
  std::printf("held-out error: base %.2f cm / %.3f deg, adapted %.2f cm / %.3f deg\n", base_t,
              base_r, adapted_t, adapted_r);
  // Measured: base 8.60 cm / 2.19 deg, adapted 4.74 cm / 1.49 deg (the start: 4.66 / 0.44).
  EXPECT_LT(adapted_t, 0.8 * base_t);
  EXPECT_LT(adapted_r, 0.8 * base_r);
}

TEST(AdaptCliTest, ALabelWhoseSigmaOrScoreFailsItsBoundIsRefusedAndNothingIsWritten) {
  ordered_json wide = true_label(setup().drive);
  wide["sigma_cm"]["y"] = 3.5;
  ordered_json held = true_label(setup().drive);
  held["sigma_cm"]["z"] = nullptr;
  ordered_json kept = true_label(setup().drive);
  kept["kept_start"] = true;
  ordered_json undetermined = true_label(setup().drive);
  undetermined["determined"] = false;
  undetermined["determinacy"]["reason"] = "flat score";
  const fs::path out = testutil::temp_dir() / "adapted_refused";
  for (const auto& [name, label, flags, message] :
       {std::tuple<std::string, ordered_json, std::string, std::string>{
            "wide", wide, "", "field 'sigma_cm.y' is 3.5 cm, expected at most 2 cm"},
        {"held", held, "", "field 'sigma_cm.z' is null"},
        {"kept", kept, "", "field 'kept_start' is true"},
        {"undetermined", undetermined, "", "field 'determined' is false (flat score)"},
        {"score", true_label(setup().drive), "--min-score 0.5",
         "field 'score_after' is 0.27, expected at least 0.5 (--min-score)"},
        {"strict", true_label(setup().drive), "--max-sigma-deg 0.01",
         "field 'sigma_deg.roll' is 0.02 deg, expected at most 0.01 deg"}}) {
    const fs::path labels = write_label("label_" + name, label);
    const auto r = run(adapt_args(labels, out) + " " + flags);
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr(labels.string())) << name;
    EXPECT_THAT(r.output, HasSubstr(message)) << name;
    EXPECT_FALSE(fs::exists(out)) << name;
  }
}

TEST(AdaptCliTest, ALabelFromAnotherCameraIsRefused) {
  ordered_json other_k = true_label(setup().drive);
  other_k["camera"]["K"][0][0] = other_k["camera"]["K"][0][0].get<double>() * 1.1;
  ordered_json other_size = true_label(setup().drive);
  other_size["camera"]["width"] = 1241;
  const fs::path out = testutil::temp_dir() / "adapted_other_camera";
  for (const auto& [name, label, message] :
       {std::tuple<std::string, ordered_json, std::string>{"k", other_k, "camera fx = "},
        {"size", other_size, "image size 1241x128 px, expected 416x128 px"}}) {
    const fs::path labels = write_label("label_other_" + name, label);
    const auto r = run(adapt_args(labels, out));
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr(labels.string())) << name;
    EXPECT_THAT(r.output, HasSubstr(message)) << name;
    EXPECT_THAT(r.output, HasSubstr("the label is from another camera")) << name;
    EXPECT_FALSE(fs::exists(out)) << name;
  }
}

TEST(AdaptCliTest, AConfigThatChangesTheNetworkIsRefused) {
  const fs::path labels = write_label("label_config", true_label(setup().drive));
  const fs::path out = testutil::temp_dir() / "adapted_other_network";
  const auto r = run(adapt_args(labels, out) + " --set model.d_model=64");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("model.d_model differs from the base checkpoint's"));
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace calibformer::adapt_cli_test
