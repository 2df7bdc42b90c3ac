#include "calibformer/eval/paper_tables.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

#include <c10/util/StringUtil.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/io/json_rows.h"

#include "paper_rows_impl.h"

namespace calibformer::eval {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

/// What one measured row needs from a metrics.json.
struct Measured {
  double model[8];    ///< translation mean x y z [cm], rotation mean roll pitch yaw [deg]
  double initial[8];  ///< the same for the initial deviation
  double network_ms = 0.0;
  int64_t frames = 0;
  std::string device, preset, split, dataset;
};

/// What a table requires of the evaluation it reads.
struct Expect {
  double max_translation_m;
  double max_rotation_deg;
  const char* preset;  ///< nullptr: any
};

constexpr Expect kDev05{0.5, 5.0, nullptr};
constexpr Expect kDev025{0.25, 10.0, nullptr};
constexpr Expect kRaw{0.5, 5.0, "raw"};

const json& field(const json& j, const char* key, const std::string& where, const fs::path& file) {
  if (!j.is_object() || !j.contains(key)) {
    throw FormatError(c10::str(file.string(), ": field '", where, key, "' is missing"));
  }
  return j.at(key);
}

double number(const json& j, const char* key, const std::string& where, const fs::path& file) {
  const json& v = field(j, key, where, file);
  if (!v.is_number()) {
    throw FormatError(c10::str(file.string(), ": field '", where, key, "' is ", io::json_excerpt(v),
                               ", expected a number"));
  }
  return v.get<double>();
}

std::string text(const json& j, const char* key, const std::string& where, const fs::path& file) {
  const json& v = field(j, key, where, file);
  if (!v.is_string()) {
    throw FormatError(c10::str(file.string(), ": field '", where, key, "' is ", io::json_excerpt(v),
                               ", expected a string"));
  }
  return v.get<std::string>();
}

void read_block(const json& j, const std::string& where, const fs::path& file, double out[8]) {
  const json& t = field(j, "translation_cm", where, file);
  const json& r = field(j, "rotation_deg", where, file);
  const std::string tw = where + "translation_cm.", rw = where + "rotation_deg.";
  const char* tk[] = {"mean", "x", "y", "z"};
  const char* rk[] = {"mean", "roll", "pitch", "yaw"};
  for (int i = 0; i < 4; ++i) {
    out[i] = number(t, tk[i], tw, file);
    out[4 + i] = number(r, rk[i], rw, file);
  }
}

std::optional<Measured> read_measured(const fs::path& eval_dir,
                                      const std::string& name,
                                      const Expect& expect) {
  const fs::path file = eval_dir / name / "metrics.json";
  if (!fs::exists(file)) return std::nullopt;
  json j;
  try {
    j = json::parse(core::read_file(file, std::uintmax_t{64} << 20, "metrics JSON"));
  } catch (const json::exception& e) {
    throw FormatError(c10::str(file.string(), ": not valid JSON (", e.what(), ")"));
  }
  Measured m;
  read_block(j, "", file, m.model);
  read_block(field(j, "initial", "", file), "initial.", file, m.initial);
  m.network_ms = number(field(j, "latency_ms", "", file), "network", "latency_ms.", file);
  m.frames = static_cast<int64_t>(number(j, "frames", "", file));
  const json& run = field(j, "run", "", file);
  m.device = text(run, "device", "run.", file);
  m.preset = text(run, "preset", "run.", file);
  m.split = text(run, "split", "run.", file);
  m.dataset = text(run, "dataset", "run.", file);
  const double t = number(run, "max_translation_m", "run.", file);
  const double r = number(run, "max_rotation_deg", "run.", file);
  if (std::abs(t - expect.max_translation_m) > 1e-6 ||
      std::abs(r - expect.max_rotation_deg) > 1e-6) {
    throw FormatError(c10::str(file.string(), ": run.max_translation_m / run.max_rotation_deg are ",
                               t, " / ", r, ", expected ", expect.max_translation_m, " / ",
                               expect.max_rotation_deg, " for the table that reads '", name, "'"));
  }
  if (expect.preset != nullptr && m.preset != expect.preset) {
    throw FormatError(c10::str(file.string(), ": run.preset is '", m.preset, "', expected '",
                               expect.preset, "' for the table that reads '", name, "'"));
  }
  return m;
}

std::string cells(const double v[8]) {
  std::string out;
  char buf[32];
  for (int i = 0; i < 8; ++i) {
    std::snprintf(buf, sizeof(buf), " | %.4f", v[i]);
    out += buf;
  }
  return out;
}

std::string latency_cell(double ms) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), " | %.2f", ms);
  return buf;
}

constexpr const char* kNotMeasured = " | not measured | | | | | | |";

/// Reads the eval folders and keeps track of which were found.
class Collector {
 public:
  explicit Collector(fs::path eval_dir) : eval_dir_(std::move(eval_dir)) {}

  const Measured* get(const std::string& name, const Expect& expect) {
    auto it = cache_.find(name);
    if (it == cache_.end()) {
      it = cache_.emplace(name, read_measured(eval_dir_, name, expect)).first;
      (it->second ? result_.measured : result_.missing).push_back(name);
    }
    return it->second ? &*it->second : nullptr;
  }

  /// "- label: name/metrics.json (N frames of D, preset P, split S, device X)" or "not measured".
  std::string source(const std::string& label, const std::string& name) const {
    const auto& m = cache_.at(name);
    if (!m) return c10::str("- ", label, ": not measured (no ", name, "/metrics.json)\n");
    return c10::str("- ", label, ": ", name, "/metrics.json (", m->frames, " frames of ",
                    m->dataset, ", preset ", m->preset, ", split ", m->split, ", device ",
                    m->device, ")\n");
  }

  PaperTables& result() { return result_; }

 private:
  fs::path eval_dir_;
  std::map<std::string, std::optional<Measured>> cache_;
  PaperTables result_;
};

/// Tables I and IV: the initial deviation, the paper's rows, then ours, each line after `lead`.
std::string deviation_rows(const std::string& lead,
                           const Measured* m,
                           const std::vector<paper::Row>& rows) {
  std::string out = lead + "Initial deviation" + (m ? cells(m->initial) : kNotMeasured) + " |\n";
  for (const auto& r : rows) out += lead + r.method + paper::cells_markdown(r) + " |\n";
  return out + lead + "This reproduction" + (m ? cells(m->model) : kNotMeasured) + " |\n";
}

std::string table1(Collector& c) {
  std::string out =
      "## Table I. KITTI odometry\n\n"
      "Upper half (+-0.25 m, +-10 deg), lower half (+-0.5 m, +-5 deg).\n\n";
  out += paper::table_head(std::string("| Deviation | Method | ") + paper::kErrorHeader + " |");
  struct Half {
    const char* label;
    const char* name;
    Expect expect;
    const std::vector<paper::Row>* rows;
  };
  const Half halves[] = {{"(+-0.25 m, +-10 deg)", "table1_dev025", kDev025, &paper::kTable1Dev025},
                         {"(+-0.5 m, +-5 deg)", "table1_dev05", kDev05, &paper::kTable1Dev05}};
  std::string sources;
  for (const auto& h : halves) {
    out += deviation_rows(std::string("| ") + h.label + " | ", c.get(h.name, h.expect), *h.rows);
    sources += c.source(h.label, h.name);
  }
  return out + "\nMeasured rows:\n" + sources;
}

/// Tables II and III: per architecture the paper's row, then ours, with the latency column.
std::string latency_table(Collector& c,
                          const std::string& title,
                          const std::string& first_column,
                          const std::vector<paper::Row>& rows,
                          const std::vector<std::string>& names) {
  std::string out = "## " + title + "\n\n";
  out += paper::table_head("| " + first_column + " | " + paper::kErrorHeader + " | Latency (ms) |");
  std::string sources;
  for (size_t i = 0; i < rows.size(); ++i) {
    const Measured* m = c.get(names[i], kDev05);
    out += std::string("| ") + rows[i].method + " (paper)" + paper::cells_markdown(rows[i]) +
           " | " + rows[i].latency_ms + " |\n";
    out += std::string("| ") + rows[i].method + ", this reproduction" +
           (m ? cells(m->model) + latency_cell(m->network_ms) : std::string(kNotMeasured) + " |") +
           " |\n";
    sources += c.source(rows[i].method, names[i]);
  }
  return out + "\nMeasured rows:\n" + sources;
}

std::string table4(Collector& c) {
  std::string out =
      "## Table IV. Generalisation: trained on KITTI odometry, tested on the KITTI raw "
      "2011_09_26 drives (+-0.5 m, +-5 deg)\n\n";
  out += paper::table_head(std::string("| Method | ") + paper::kErrorHeader + " |");
  out += deviation_rows("| ", c.get("table4_raw", kRaw), paper::kTable4Raw);
  return out + "\nMeasured rows:\n" + c.source("KITTI raw 2011_09_26", "table4_raw");
}

}  // namespace

const std::vector<std::string>& paper_table_eval_names() {
  static const std::vector<std::string> names = {"table1_dev025",
                                                 "table1_dev05",
                                                 "ablation_wo_multi_head",
                                                 "ablation_wo_swin",
                                                 "ablation_wo_transformer",
                                                 "ablation_rate1",
                                                 "ablation_rate2",
                                                 "ablation_rate8",
                                                 "table4_raw"};
  return names;
}

PaperTables paper_tables_markdown(const fs::path& eval_dir) {
  Collector c(eval_dir);
  std::string md =
      "# CalibFormer's Tables I-IV, reproduced\n\n"
      "Rows marked (paper) are copied from the paper (its latencies were measured on an NVIDIA "
      "RTX 3060). The other rows were measured by `calibformer eval` and read from " +
      eval_dir.string() +
      "/<folder>/metrics.json, listed under each table. Latency is the network's forward pass "
      "per frame (`latency_ms.network`) on the device listed. Translation errors are the mean "
      "absolute per-axis errors in the camera frame, rotation errors the mean absolute Euler "
      "angles of the residual; Mean is the mean of the three (docs/frames.md).\n\n";
  md += table1(c) + "\n";
  md += latency_table(c, "Table II. Ablations, KITTI odometry (+-0.5 m, +-5 deg)",
                      "Network Architecture", paper::kTable2Ablation,
                      {"table1_dev05", "ablation_wo_multi_head", "ablation_wo_swin",
                       "ablation_wo_transformer", "ablation_rate1"}) +
        "\n";
  md += latency_table(c, "Table III. Upsampling rates, KITTI odometry (+-0.5 m, +-5 deg)",
                      "Upsampling Rate", paper::kTable3Upsampling,
                      {"ablation_rate1", "ablation_rate2", "table1_dev05", "ablation_rate8"}) +
        "\n";
  md += table4(c);
  PaperTables result = std::move(c.result());
  result.markdown = std::move(md);
  return result;
}

}  // namespace calibformer::eval
