#pragma once
// The paper's published rows (Tables I-IV), as printed there, for table.md and tables.md.
#include <array>
#include <string>
#include <vector>

namespace calibformer::eval::paper {

/// Mean X Y Z [cm], Mean Roll Pitch Yaw [deg], as printed in the paper.
using Cells = std::array<const char*, 8>;

/// One row: its errors and, for Tables II and III, the latency [ms] (nullptr where the paper
/// gives none).
struct Row {
  const char* method;
  Cells cells;
  const char* latency_ms = nullptr;
};

/// The error columns of every table, after its first column(s).
inline constexpr const char* kErrorHeader =
    "Translation (cm) Mean | X | Y | Z | Rotation (deg) Mean | Roll | Pitch | Yaw";

/// `columns` ("| A | B |") and the markdown separator below it, one "---" per column.
inline std::string table_head(const std::string& columns) {
  std::string out = columns + "\n|";
  for (size_t i = 1; i + 1 < columns.size(); ++i) {
    if (columns[i] == '|') out += "---|";
  }
  return out + "---|\n";
}

/// " | c0 | c1 | ... | c7": the cells of a row after its first column.
inline std::string cells_markdown(const Row& r) {
  std::string out;
  for (const char* c : r.cells) out += std::string(" | ") + c;
  return out;
}

// CalibFormer at (+-0.5 m, +-5 deg), upsampling 4x: Table I's lower half, Table II's "w/ all
// modules" and Table III's 4x are this one model.
inline const Cells kCalibFormerDev05 = {"0.8751", "0.7594", "0.6027", "1.2633",
                                        "0.0562", "0.0249", "0.1041", "0.0395"};
inline constexpr const char* kCalibFormerLatencyMs = "27.79";
// Without upsampling: Table II's "w/o upsampling" and Table III's 1x.
inline const Cells kNoUpsampling = {"1.1617", "0.8904", "0.7955", "1.7991",
                                    "0.0985", "0.0350", "0.2054", "0.0550"};
inline constexpr const char* kNoUpsamplingLatencyMs = "13.15";

// Table I, upper half: deviation (+-0.25 m, +-10 deg), KITTI odometry.
inline const std::vector<Row> kTable1Dev025 = {
    {"CalibRCNN (paper)", {"5.3", "6.2", "4.3", "5.4", "0.428", "0.199", "0.64", "0.446"}},
    {"CALNet (paper)", {"3.03", "3.65", "1.63", "3.80", "0.20", "0.10", "0.38", "0.12"}},
    {"PSNet (paper)", {"3.1", "3.8", "2.8", "2.6", "0.15", "0.06", "0.26", "0.12"}},
    {"CalibFormer (paper)",
     {"1.1877", "1.1006", "0.9015", "1.5611", "0.1406", "0.0764", "0.2588", "0.0865"}}};

// Table I, lower half: deviation (+-0.5 m, +-5 deg), KITTI odometry.
inline const std::vector<Row> kTable1Dev05 = {
    {"LCCNet (paper)",
     {"1.6737", "1.6695", "1.3192", "2.0325", "0.1576", "0.0556", "0.3080", "0.1091"}},
    {"CalibDepth (paper)",
     {"0.9188", "0.9971", "0.5655", "1.1938", "0.1633", "0.0411", "0.0605", "0.3883"}},
    {"CalibFormer (paper)", kCalibFormerDev05}};

// Table II: ablations on KITTI odometry, (+-0.5 m, +-5 deg), latency on an RTX 3060.
inline const std::vector<Row> kTable2Ablation = {
    {"w/ all modules", kCalibFormerDev05, kCalibFormerLatencyMs},
    {"w/o multi-head correlation",
     {"1.0970", "0.9300", "0.9408", "1.4203", "0.0691", "0.0332", "0.1245", "0.0496"},
     "26.21"},
    {"w/o swin transformer encoder",
     {"1.0809", "0.7727", "0.8980", "1.5720", "0.0742", "0.0383", "0.1375", "0.0414"},
     "26.35"},
    {"w/o transformer architecture",
     {"1.2366", "1.0320", "0.9645", "1.7133", "0.0750", "0.0426", "0.1258", "0.0566"},
     "20.79"},
    {"w/o upsampling", kNoUpsampling, kNoUpsamplingLatencyMs}};

// Table III: upsampling rates, (+-0.5 m, +-5 deg); 4x is the paper's configuration.
inline const std::vector<Row> kTable3Upsampling = {
    {"1x", kNoUpsampling, kNoUpsamplingLatencyMs},
    {"2x",
     {"1.0925", "0.8435", "0.7813", "1.6526", "0.0858", "0.0284", "0.1781", "0.0509"},
     "19.66"},
    {"4x", kCalibFormerDev05, kCalibFormerLatencyMs},
    {"8x",
     {"0.8409", "0.6839", "0.6449", "1.1939", "0.0576", "0.0242", "0.1050", "0.0437"},
     "39.32"}};

// Table IV: trained on odometry, tested on the KITTI raw 2011_09_26 drives, (+-0.5 m, +-5 deg).
inline const std::vector<Row> kTable4Raw = {
    {"LCCNet (paper)",
     {"2.4896", "1.9233", "2.4894", "3.0561", "0.1937", "0.0868", "0.3647", "0.1297"}},
    {"CalibDepth (paper)",
     {"2.5413", "3.4261", "1.7634", "2.4345", "0.2818", "0.0689", "0.1546", "0.6220"}},
    {"CalibFormer (paper)",
     {"1.1037", "1.0382", "0.7043", "1.5685", "0.0805", "0.0380", "0.1556", "0.0479"}}};

}  // namespace calibformer::eval::paper
