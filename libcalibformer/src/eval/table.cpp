// table.md in the layout of the paper's Table I, with the paper's rows for the matching setting.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "calibformer/eval/report.h"

namespace calibformer::eval {
namespace {

/// One row: Mean X Y Z [cm], Mean Roll Pitch Yaw [deg], as printed in the paper.
struct PaperRow {
  const char* method;
  const char* cells[8];
};

// Table I, upper half: deviation (+-0.25 m, +-10 deg), KITTI odometry.
const std::vector<PaperRow> kTable1Dev025 = {
    {"CalibRCNN (paper)", {"5.3", "6.2", "4.3", "5.4", "0.428", "0.199", "0.64", "0.446"}},
    {"CALNet (paper)", {"3.03", "3.65", "1.63", "3.80", "0.20", "0.10", "0.38", "0.12"}},
    {"PSNet (paper)", {"3.1", "3.8", "2.8", "2.6", "0.15", "0.06", "0.26", "0.12"}},
    {"CalibFormer (paper)",
     {"1.1877", "1.1006", "0.9015", "1.5611", "0.1406", "0.0764", "0.2588", "0.0865"}}};

// Table I, lower half: deviation (+-0.5 m, +-5 deg), KITTI odometry.
const std::vector<PaperRow> kTable1Dev05 = {
    {"LCCNet (paper)",
     {"1.6737", "1.6695", "1.3192", "2.0325", "0.1576", "0.0556", "0.3080", "0.1091"}},
    {"CalibDepth (paper)",
     {"0.9188", "0.9971", "0.5655", "1.1938", "0.1633", "0.0411", "0.0605", "0.3883"}},
    {"CalibFormer (paper)",
     {"0.8751", "0.7594", "0.6027", "1.2633", "0.0562", "0.0249", "0.1041", "0.0395"}}};

// Table IV: trained on odometry, tested on the KITTI raw 2011_09_26 drives, (+-0.5 m, +-5 deg).
const std::vector<PaperRow> kTable4Raw = {
    {"LCCNet (paper)",
     {"2.4896", "1.9233", "2.4894", "3.0561", "0.1937", "0.0868", "0.3647", "0.1297"}},
    {"CalibDepth (paper)",
     {"2.5413", "3.4261", "1.7634", "2.4345", "0.2818", "0.0689", "0.1546", "0.6220"}},
    {"CalibFormer (paper)",
     {"1.1037", "1.0382", "0.7043", "1.5685", "0.0805", "0.0380", "0.1556", "0.0479"}}};

bool near(double a, double b) { return std::abs(a - b) < 1e-6; }

std::string our_row(const std::string& method, const geometry::ErrorSummary& s) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "| %s | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f |\n", method.c_str(),
                s.translation_mean_cm, s.translation_cm.x(), s.translation_cm.y(),
                s.translation_cm.z(), s.rotation_mean_deg, s.rotation_deg.x(), s.rotation_deg.y(),
                s.rotation_deg.z());
  return buf;
}

std::string paper_row(const PaperRow& r) {
  std::string out = std::string("| ") + r.method;
  for (const char* c : r.cells) out += std::string(" | ") + c;
  return out + " |\n";
}
}  // namespace

std::string table_markdown(const std::vector<FrameResult>& frames,
                           const RunInfo& run,
                           const std::string& model_name) {
  const bool dev05 = near(run.max_translation_m, 0.5) && near(run.max_rotation_deg, 5.0);
  const bool dev025 = near(run.max_translation_m, 0.25) && near(run.max_rotation_deg, 10.0);
  const std::vector<PaperRow>* rows = nullptr;
  std::string paper_source;
  if (dev05 && run.preset == "raw") {
    rows = &kTable4Raw;
    paper_source = "Table IV of the paper (KITTI raw 2011_09_26, trained on odometry)";
  } else if (dev05) {
    rows = &kTable1Dev05;
    paper_source = "Table I of the paper, lower half (KITTI odometry)";
  } else if (dev025) {
    rows = &kTable1Dev025;
    paper_source = "Table I of the paper, upper half (KITTI odometry)";
  }
  char dev[96];
  std::snprintf(dev, sizeof(dev), "(+-%g m, +-%g deg)", run.max_translation_m,
                run.max_rotation_deg);
  std::string out = "Deviation " + std::string(dev) + ". Our rows were measured on " +
                    run.dataset_description + " (" + std::to_string(frames.size()) +
                    " frames, preset " + run.preset + ", split " + run.split + ", " +
                    std::to_string(run.iterations) + " iteration(s), checkpoint " + run.checkpoint +
                    "). ";
  const Metrics model = compute_metrics(frames, false);
  if (model.match_frames > 0) {
    char match[200];
    std::snprintf(match, sizeof(match),
                  "Correlation matching (first pass): flow error %.3f cells rms against a true "
                  "flow of %.3f (ratio %.2f; docs/evaluation.md). ",
                  model.match_error_rms_cells, model.match_truth_rms_cells,
                  model.match_error_ratio());
    out += match;
  }
  if (run.flow_solve != "off") {
    out += "The network's estimates were corrected by the flow solve (" + run.flow_solve +
           ", docs/evaluation.md). ";
  }
  if (run.image_sequence_offset > 0) {
    out += "Camera-use check: each scan was paired with an image of the sequence " +
           std::to_string(run.image_sequence_offset) + " place(s) later in the split (" +
           std::to_string(run.image_offset) +
           " frames on), so these rows are not accuracy. ";
  } else if (run.image_offset > 0) {
    out += "Camera-use check: each scan was paired with the image " +
           std::to_string(run.image_offset) + " frames later, so these rows are not accuracy. ";
  }
  out += rows ? "Rows marked (paper) are copied from " + paper_source +
                    " and were not measured here.\n\n"
              : "The paper reports no results for this deviation setting.\n\n";
  out +=
      "| Method | Translation (cm) Mean | X | Y | Z | Rotation (deg) Mean | Roll | Pitch | Yaw |\n";
  out += "|---|---|---|---|---|---|---|---|---|\n";
  out += our_row("Initial deviation", compute_metrics(frames, true).summary);
  if (rows) {
    for (const auto& r : *rows) out += paper_row(r);
  }
  out += our_row(model_name, model.summary);
  return out;
}

}  // namespace calibformer::eval
