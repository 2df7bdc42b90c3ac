// table.md in the layout of the paper's Table I, with the paper's rows for the matching setting.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "calibformer/eval/report.h"

#include "paper_rows_impl.h"

namespace calibformer::eval {
namespace {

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

std::string paper_row(const paper::Row& r) {
  return std::string("| ") + r.method + paper::cells_markdown(r) + " |\n";
}

/// The paper's rows for the run's deviation setting, and where they come from (none: nullptr).
const std::vector<paper::Row>* paper_rows(const RunInfo& run, std::string* source) {
  const bool dev05 = near(run.max_translation_m, 0.5) && near(run.max_rotation_deg, 5.0);
  const bool dev025 = near(run.max_translation_m, 0.25) && near(run.max_rotation_deg, 10.0);
  if (dev05 && run.preset == "raw") {
    *source = "Table IV of the paper (KITTI raw 2011_09_26, trained on odometry)";
    return &paper::kTable4Raw;
  }
  if (dev05) {
    *source = "Table I of the paper, lower half (KITTI odometry)";
    return &paper::kTable1Dev05;
  }
  if (dev025) {
    *source = "Table I of the paper, upper half (KITTI odometry)";
    return &paper::kTable1Dev025;
  }
  return nullptr;
}

/// The sentences on how the estimates were made: matching, flow solve, hypotheses.
std::string method_notes(const RunInfo& run, const Metrics& model) {
  std::string out;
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
  if (run.hypotheses > 1) {
    char hyp[320];  // ~160 characters of text and four numbers
    std::snprintf(hyp, sizeof(hyp),
                  "Each estimate is the mean of %lld hypotheses (starting points within +-%g cm, "
                  "+-%g deg of it; docs/evaluation.md \"Hypotheses\"), so the latency is %lld "
                  "forward passes. ",
                  static_cast<long long>(run.hypotheses), run.hypothesis_t_cm, run.hypothesis_r_deg,
                  static_cast<long long>(run.hypotheses));
    out += hyp;
  }
  return out;
}

/// The camera-use check's warning that its rows are not accuracy ("" for an accuracy run).
std::string camera_use_note(const RunInfo& run) {
  if (run.image_sequence_offset > 0) {
    return "Camera-use check: each scan was paired with an image of the sequence " +
           std::to_string(run.image_sequence_offset) + " place(s) later in the split (" +
           std::to_string(run.image_offset) + " frames on), so these rows are not accuracy. ";
  }
  if (run.image_offset > 0) {
    return "Camera-use check: each scan was paired with the image " +
           std::to_string(run.image_offset) + " frames later, so these rows are not accuracy. ";
  }
  return "";
}
}  // namespace

std::string table_markdown(const std::vector<FrameResult>& frames,
                           const RunInfo& run,
                           const std::string& model_name) {
  std::string paper_source;
  const std::vector<paper::Row>* rows = paper_rows(run, &paper_source);
  char dev[96];
  std::snprintf(dev, sizeof(dev), "(+-%g m, +-%g deg)", run.max_translation_m,
                run.max_rotation_deg);
  std::string out = "Deviation " + std::string(dev) + ". Our rows were measured on " +
                    run.dataset_description + " (" + std::to_string(frames.size()) +
                    " frames, preset " + run.preset + ", split " + run.split + ", " +
                    std::to_string(run.iterations) + " iteration(s), checkpoint " + run.checkpoint +
                    "). ";
  const Metrics model = compute_metrics(frames, false);
  out += method_notes(run, model) + camera_use_note(run);
  out += rows ? "Rows marked (paper) are copied from " + paper_source +
                    " and were not measured here.\n\n"
              : "The paper reports no results for this deviation setting.\n\n";
  out += paper::table_head(std::string("| Method | ") + paper::kErrorHeader + " |");
  out += our_row("Initial deviation", compute_metrics(frames, true).summary);
  if (rows) {
    for (const auto& r : *rows) out += paper_row(r);
  }
  out += our_row(model_name, model.summary);
  return out;
}

}  // namespace calibformer::eval
