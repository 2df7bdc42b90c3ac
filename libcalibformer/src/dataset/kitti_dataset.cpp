#include "calibformer/dataset/kitti_dataset.h"

#include <algorithm>
#include <map>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/dataset/raw_drives.h"
#include "calibformer/io/image_io.h"

namespace calibformer::dataset {
namespace fs = std::filesystem;
namespace {

std::vector<std::string> stems_with_ext(const fs::path& dir, const std::string& ext) {
  if (!fs::is_directory(dir)) throw IoError(c10::str("missing folder '", dir.string(), "'"));
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path().stem().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// Checks the frames of one sequence and fills width/height. No decoding.
void validate_sequence(SequenceInfo& s) {
  const auto images = stems_with_ext(s.image_dir, ".png");
  const auto scans = stems_with_ext(s.scan_dir, ".bin");
  if (images != scans) {
    throw FormatError(c10::str("sequence ", s.name, ": ", images.size(), " images in '",
                               s.image_dir.string(), "' but ", scans.size(), " scans in '",
                               s.scan_dir.string(), "' (frame names must match)"));
  }
  if (images.empty())
    throw FormatError(c10::str("sequence ", s.name, ": no frames in '", s.image_dir.string(), "'"));
  for (const auto& stem : images) {
    const fs::path bin = s.scan_dir / (stem + ".bin");
    const auto bytes = fs::file_size(bin);
    if (bytes == 0 || bytes % 16 != 0) {
      throw FormatError(c10::str(bin.string(), ": ", bytes,
                                 " bytes is not a positive multiple "
                                 "of 16 (x, y, z, r as float32)"));
    }
    const fs::path png = s.image_dir / (stem + ".png");
    const cv::Size size = io::read_png_size(png);
    if (s.width == 0) {
      s.width = size.width;
      s.height = size.height;
    } else if (size.width != s.width || size.height != s.height) {
      throw FormatError(c10::str(png.string(), ": image is ", size.width, "x", size.height,
                                 " px, expected ", s.width, "x", s.height,
                                 " like the sequence's first frame"));
    }
  }
  s.frames = images;
}
}  // namespace

void KittiDataset::add_sequence(SequenceInfo info) {
  validate_sequence(info);
  const auto index = static_cast<int32_t>(sequences_.size());
  for (size_t f = 0; f < info.frames.size(); ++f)
    frames_.push_back({index, static_cast<int64_t>(f)});
  sequences_.push_back(std::move(info));
}

KittiDataset KittiDataset::odometry(const fs::path& root,
                                    const std::vector<std::string>& sequences) {
  KittiDataset ds;
  for (const auto& name : sequences) {
    SequenceInfo s;
    s.name = name;
    const fs::path dir = root / "sequences" / name;
    s.image_dir = dir / "image_2";
    s.scan_dir = dir / "velodyne";
    if (fs::exists(dir / "camchain.yaml")) {
      // calibformer synth writes one for a lens model, whose images calib.txt's P2 does not
      // describe; the network's loader reads the pinhole calib.txt only.
      throw ConfigError(c10::str((dir / "camchain.yaml").string(),
                                 ": a lens-model camera; the network's loader reads pinhole "
                                 "sequences (calib.txt) only: expected no camchain.yaml"));
    }
    s.calib = io::read_kitti_calib(dir / "calib.txt");
    ds.add_sequence(std::move(s));
  }
  return ds;
}

KittiDataset KittiDataset::folder(const fs::path& dir) {
  KittiDataset ds;
  SequenceInfo s;
  const fs::path named = dir.filename().empty() ? dir.parent_path() : dir;  // "DRIVE/" too
  s.name = named.filename().string();
  s.image_dir = dir / "image_2";
  s.scan_dir = dir / "velodyne";
  s.calib = io::read_kitti_calib(dir / "calib.txt");
  ds.add_sequence(std::move(s));
  return ds;
}

KittiDataset KittiDataset::raw(const fs::path& root, const std::vector<std::string>& drives) {
  KittiDataset ds;
  for (const auto& name : drives) {
    if (name.size() < 10)
      throw ConfigError(c10::str("raw drive '", name, "': expected DATE_drive_XXXX"));
    SequenceInfo s;
    s.name = name;
    const fs::path day = root / name.substr(0, 10);
    const fs::path dir = day / (name + "_sync");
    s.image_dir = dir / "image_02" / "data";
    s.scan_dir = dir / "velodyne_points" / "data";
    s.calib = io::read_kitti_raw_calib(day);
    ds.add_sequence(std::move(s));
  }
  return ds;
}

const SequenceInfo& KittiDataset::sequence_of(size_t i) const {
  return sequences_.at(static_cast<size_t>(frame(i).sequence));
}

fs::path KittiDataset::image_path(size_t i, size_t frame_offset, size_t sequence_offset) const {
  const auto& ref = frame(i);
  const auto& s =
      sequences_.at((static_cast<size_t>(ref.sequence) + sequence_offset) % sequences_.size());
  const size_t pos = (static_cast<size_t>(ref.frame) + frame_offset) % s.frames.size();
  return s.image_dir / (s.frames.at(pos) + ".png");
}

fs::path KittiDataset::scan_path(size_t i) const {
  const auto& s = sequence_of(i);
  return s.scan_dir / (s.frames.at(static_cast<size_t>(frame(i).frame)) + ".bin");
}

std::string KittiDataset::frame_name(size_t i) const {
  const auto& s = sequence_of(i);
  return s.name + "/" + s.frames.at(static_cast<size_t>(frame(i).frame));
}

KittiDataset KittiDataset::slice_fraction(double lo, double hi) const {
  KittiDataset out;
  out.sequences_ = sequences_;
  for (const auto& f : frames_) {
    const auto n = static_cast<double>(sequences_[static_cast<size_t>(f.sequence)].frames.size());
    const double pos = static_cast<double>(f.frame) / n;
    if (pos >= lo && pos < hi) out.frames_.push_back(f);
  }
  return out;
}

std::vector<std::string> list_sequences(const fs::path& root) {
  const fs::path dir = root / "sequences";
  if (!fs::is_directory(dir))
    throw IoError(c10::str("no sequences folder in '", root.string(), "'"));
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_directory()) out.push_back(e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

SplitSequences split_preset(const std::string& preset, const fs::path& root) {
  const auto all = list_sequences(root);
  SplitSequences s;
  if (preset == "paper") {
    for (const auto& name : all) (name == "00" ? s.test : s.train).push_back(name);
    s.val = s.train;
    s.val_is_slice = true;
  } else if (preset == "by-day") {
    std::map<std::string, std::vector<std::string>> by_calib;  // calib.txt text -> sequences
    std::map<std::string, std::string> calib_of;
    for (const auto& name : all) {
      const std::string text = core::read_file(root / "sequences" / name / "calib.txt",
                                               core::kMaxSmallTextBytes, "KITTI calibration");
      by_calib[text].push_back(name);
      calib_of[name] = text;
    }
    const std::string test_day = calib_of.count("00") ? calib_of["00"] : "";
    const std::string val_day = calib_of.count("03") ? calib_of["03"] : "";
    for (const auto& [text, names] : by_calib) {
      auto& dst = text == test_day ? s.test : (text == val_day ? s.val : s.train);
      dst.insert(dst.end(), names.begin(), names.end());
    }
  } else if (preset == "synthetic") {
    const size_t n = all.size();
    const size_t n_test = std::max<size_t>(1, n / 5);
    for (size_t i = 0; i < n; ++i) {
      if (i + n_test >= n)
        s.test.push_back(all[i]);
      else if (i + n_test + 1 == n && n > 2)
        s.val.push_back(all[i]);
      else
        s.train.push_back(all[i]);
    }
  } else if (preset == "adapt") {
    s.train = all;
    s.val = all;
    s.val_is_slice = true;
    s.val_in_train = true;
  } else {
    throw ConfigError(
        c10::str("--preset ", preset, ": expected paper, by-day, synthetic or adapt"));
  }
  return s;
}

KittiDataset open_split(const fs::path& root,
                        const std::string& preset,
                        const std::string& split,
                        double val_fraction,
                        std::string* description) {
  if (split != "train" && split != "val" && split != "test") {
    throw ConfigError(c10::str("--split = ", split, ", expected train, val or test"));
  }
  std::string text;
  KittiDataset ds;
  if (preset == "raw") {
    if (split != "test") throw ConfigError("--preset raw has only a test split");
    const auto drives = raw_generalisation_drives(root);
    if (drives.empty()) {
      throw IoError(c10::str(root.string(), "/2011_09_26: no *_drive_XXXX_sync folders"));
    }
    text = c10::str("KITTI raw 2011_09_26 (", drives.size(), " drives, without 0067)");
    ds = KittiDataset::raw(root, drives);
  } else {
    const auto s = split_preset(preset, root);
    const bool slice = s.val_is_slice && split != "test";
    const auto& names = split == "test" ? s.test : (split == "train" || slice ? s.train : s.val);
    ds = KittiDataset::odometry(root, names);
    std::string joined;
    for (const auto& n : names) joined += (joined.empty() ? "" : ", ") + n;
    text = c10::str("KITTI-layout sequences ", joined, " of ", root.string());
    if (slice && split == "val") {
      text += c10::str(" (last ", val_fraction * 100, "% of each)");
      ds = ds.slice_fraction(1.0 - val_fraction, 1.0);
    } else if (slice && !s.val_in_train) {
      ds = ds.slice_fraction(0.0, 1.0 - val_fraction);
    }
  }
  if (description) *description = text;
  return ds;
}

}  // namespace calibformer::dataset
