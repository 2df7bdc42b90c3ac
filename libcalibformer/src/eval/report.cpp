#include "calibformer/eval/report.h"

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/file_util.h"
#include "calibformer/eval/figures.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/json_rows.h"

namespace calibformer::eval {
namespace {
using nlohmann::ordered_json;

std::vector<geometry::PoseError> errors_of(const std::vector<FrameResult>& frames, bool initial) {
  std::vector<geometry::PoseError> out;
  out.reserve(frames.size());
  for (const auto& f : frames) out.push_back(initial ? f.initial : f.model);
  return out;
}

ordered_json metrics_block(const Metrics& m, const RunInfo* run) {
  const auto& s = m.summary;
  ordered_json j = io::error_summary_json(s);
  j["success_rate"] = {{"1cm_0.1deg", m.success_1cm_01deg},
                       {"2cm_0.2deg", m.success_2cm_02deg},
                       {"5cm_0.5deg", m.success_5cm_05deg}};
  j["latency_ms"] = {{"projection", m.projection_ms},
                     {"network", m.network_ms},
                     {"flow_solve", m.solve_ms},
                     {"total", m.total_ms}};
  j["frames"] = s.frames;
  if (run != nullptr) {
    j["matching"] = {{"frames", m.match_frames},
                     {"flow_error_rms_cells", m.match_error_rms_cells},
                     {"true_flow_rms_cells", m.match_truth_rms_cells},
                     {"error_ratio", m.match_error_ratio()},
                     {"stride", run->feature_stride},
                     {"cell_px", {run->cell_width_px, run->cell_height_px}}};
  }
  return j;
}

std::string error_cells(const geometry::PoseError& e) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", e.translation_cm.x(),
                e.translation_cm.y(), e.translation_cm.z(), e.rotation_deg.x(), e.rotation_deg.y(),
                e.rotation_deg.z(), e.translation_l2_cm, e.geodesic_deg);
  return buf;
}

std::string error_header(const std::string& p) {
  return p + "x_cm," + p + "y_cm," + p + "z_cm," + p + "roll_deg," + p + "pitch_deg," + p +
         "yaw_deg," + p + "l2_cm," + p + "geodesic_deg";
}

void write_histograms(const std::filesystem::path& out_dir,
                      const std::vector<FrameResult>& frames,
                      int bins) {
  struct Kind {
    const char* file;
    const char* label;
    double (*value)(const geometry::PoseError&);
  };
  const Kind kinds[] = {{"histogram_translation.png", "translation error ||t(E)|| [cm]",
                         [](const geometry::PoseError& e) { return e.translation_l2_cm; }},
                        {"histogram_rotation.png", "rotation error (geodesic angle of R(E)) [deg]",
                         [](const geometry::PoseError& e) { return e.geodesic_deg; }}};
  for (const auto& k : kinds) {
    std::vector<double> initial, model;
    for (const auto& f : frames) {
      initial.push_back(k.value(f.initial));
      model.push_back(k.value(f.model));
    }
    HistogramStyle style;
    style.bins = bins;
    style.x_label = k.label;
    style.title = "initial deviation (" + std::to_string(frames.size()) + " frames)";
    style.colour = cv::Scalar(150, 150, 150);
    const cv::Mat top = draw_histogram(initial, style);
    style.title = "model (" + std::to_string(frames.size()) + " frames)";
    style.colour = cv::Scalar(40, 110, 200);
    const cv::Mat bottom = draw_histogram(model, style);
    cv::Mat both;
    cv::vconcat(top, bottom, both);
    io::write_image_rgb(out_dir / k.file, both);
  }
}

void write_overlays(const std::filesystem::path& out_dir,
                    const std::vector<FrameResult>& frames,
                    const dataset::KittiDataset& dataset,
                    int64_t count) {
  if (count <= 0) return;
  for (const size_t i : evenly_spaced(frames.size(), static_cast<size_t>(count))) {
    std::string name = frames[i].name;
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    io::write_image_rgb(out_dir / ("overlay_" + name + ".png"),
                        draw_qualitative(dataset, frames[i]));
  }
}
}  // namespace

Metrics compute_metrics(const std::vector<FrameResult>& frames, bool initial) {
  const auto errors = errors_of(frames, initial);
  Metrics m;
  m.summary = geometry::summarize_errors(errors);
  m.success_1cm_01deg = geometry::success_rate(errors, 1.0, 0.1);
  m.success_2cm_02deg = geometry::success_rate(errors, 2.0, 0.2);
  m.success_5cm_05deg = geometry::success_rate(errors, 5.0, 0.5);
  if (!initial && !frames.empty()) {
    for (const auto& f : frames) {
      m.projection_ms += f.projection_ms;
      m.network_ms += f.network_ms;
      m.solve_ms += f.solve_ms;
      m.total_ms += f.total_ms;
      if (f.match.cells > 0) {
        ++m.match_frames;
        m.match_error_rms_cells += f.match.error_rms_cells;
        m.match_truth_rms_cells += f.match.truth_rms_cells;
      }
    }
    const auto count = static_cast<double>(frames.size());
    m.projection_ms /= count;
    m.network_ms /= count;
    m.solve_ms /= count;
    m.total_ms /= count;
    if (m.match_frames > 0) {
      m.match_error_rms_cells /= static_cast<double>(m.match_frames);
      m.match_truth_rms_cells /= static_cast<double>(m.match_frames);
    }
  }
  return m;
}

std::string metrics_json(const std::vector<FrameResult>& frames, const RunInfo& run) {
  ordered_json j = metrics_block(compute_metrics(frames, false), &run);
  j["initial"] = metrics_block(compute_metrics(frames, true), nullptr);
  j["run"] = {{"checkpoint", run.checkpoint},
              {"data", run.data},
              {"preset", run.preset},
              {"split", run.split},
              {"dataset", run.dataset_description},
              {"device", run.device},
              {"perturbations", run.perturbations},
              {"max_translation_m", run.max_translation_m},
              {"max_rotation_deg", run.max_rotation_deg},
              {"iterations", run.iterations},
              {"batch_size", run.batch_size},
              {"image_offset", run.image_offset},
              {"image_sequence_offset", run.image_sequence_offset},
              {"flow_solve", run.flow_solve},
              {"hypotheses", run.hypotheses},
              {"hypothesis_t_cm", run.hypothesis_t_cm},
              {"hypothesis_r_deg", run.hypothesis_r_deg},
              {"config_yaml", run.config_yaml}};
  return j.dump(2) + "\n";
}

std::string per_frame_csv(const std::vector<FrameResult>& frames) {
  std::string out = "frame," + error_header("init_") + "," + error_header("") +
                    ",tx_m,ty_m,tz_m,qw,qx,qy,qz,projection_ms,network_ms,total_ms,flow_solve_ms,"
                    "match_cells,flow_error_rms_cells,true_flow_rms_cells\n";
  for (const auto& f : frames) {
    const Eigen::Vector3d t = f.T_est.translation();
    const Eigen::Vector4d q = geometry::quaternion_from_rotation(f.T_est.linear());
    char buf[400];
    std::snprintf(buf, sizeof(buf),
                  ",%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.4f,%.4f,%.4f,%.4f,%lld,%.6f,%.6f\n", t.x(),
                  t.y(), t.z(), q[0], q[1], q[2], q[3], f.projection_ms, f.network_ms, f.total_ms,
                  f.solve_ms, static_cast<long long>(f.match.cells), f.match.error_rms_cells,
                  f.match.truth_rms_cells);
    out += f.name + "," + error_cells(f.initial) + "," + error_cells(f.model) + buf;
  }
  return out;
}

void write_report(const std::filesystem::path& out_dir,
                  const std::vector<FrameResult>& frames,
                  const RunInfo& run,
                  const dataset::KittiDataset& dataset,
                  const ReportOptions& options) {
  core::write_file_atomic(out_dir / "metrics.json", metrics_json(frames, run));
  core::write_file_atomic(out_dir / "per_frame.csv", per_frame_csv(frames));
  core::write_file_atomic(out_dir / "table.md", table_markdown(frames, run));
  write_histograms(out_dir, frames, options.histogram_bins);
  write_overlays(out_dir, frames, dataset, options.num_overlays);
}

}  // namespace calibformer::eval
