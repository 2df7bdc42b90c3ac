#include "calibformer/refine/pairing.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/io/kitti_sequence.h"

namespace calibformer::refine {
namespace fs = std::filesystem;
namespace {

/// A file with its time [s].
struct Stamped {
  fs::path path;
  double time = 0.0;
};

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// The folder's frame files, sorted by name. @throws IoError when it is no folder.
std::vector<fs::path> frame_files(const fs::path& dir,
                                  bool (*keep)(const fs::path&),
                                  const char* flag,
                                  const char* what) {
  if (!fs::is_directory(dir)) {
    throw IoError(
        str(flag, " '", dir.string(), "': no such folder (expected a folder of ", what, ")"));
  }
  std::vector<fs::path> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::error_code ec;
    if (entry.is_regular_file(ec) && !ec && keep(entry.path())) out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw IoError(str(flag, " '", dir.string(), "': no ", what, " in it"));
  return out;
}

/// The files' times from their names, or from DIR/times.txt; empty when neither gives them.
std::vector<Stamped> stamp(const std::vector<fs::path>& files, bool from_names) {
  std::vector<Stamped> out;
  if (from_names) {
    for (const auto& f : files) out.push_back({f, *stem_time_s(frame_stem(f))});
    return out;
  }
  const fs::path times_path = files.front().parent_path() / "times.txt";
  if (!fs::exists(times_path)) return {};
  const std::vector<double> times = io::read_kitti_times(times_path);
  if (times.size() != files.size()) {
    throw ConfigError(str(times_path.string(), ": ", times.size(), " times for ", files.size(),
                          " files, expected one line a file in name order"));
  }
  for (size_t i = 0; i < files.size(); ++i) out.push_back({files[i], times[i]});
  return out;
}

/// Sorts by time and skips files whose time repeats an earlier one's.
std::vector<Stamped> without_duplicates(std::vector<Stamped> files,
                                        std::vector<RejectedFrame>* skipped) {
  std::stable_sort(files.begin(), files.end(),
                   [](const Stamped& a, const Stamped& b) { return a.time < b.time; });
  std::vector<Stamped> out;
  for (const auto& f : files) {
    if (!out.empty() && std::fabs(f.time - out.back().time) < 1e-6) {
      skipped->push_back({frame_stem(f.path), str(f.path.string(), ": the same time as ",
                                                  out.back().path.string(), " (a duplicate)")});
      continue;
    }
    out.push_back(f);
  }
  return out;
}

/// Index of the scan nearest in time to t (scans sorted by time, not empty).
size_t nearest(const std::vector<Stamped>& scans, double t) {
  const auto it = std::lower_bound(scans.begin(), scans.end(), t,
                                   [](const Stamped& s, double v) { return s.time < v; });
  const auto k = static_cast<size_t>(it - scans.begin());
  if (k == 0) return 0;
  if (k == scans.size()) return k - 1;
  return t - scans[k - 1].time <= scans[k].time - t ? k - 1 : k;
}

/// A frame of image i and scan k, with the scan next to it in time as its neighbour.
FrameSource make_source(const Stamped& image, const std::vector<Stamped>& scans, size_t k) {
  FrameSource s{frame_stem(image.path), image.path, scans[k].path, {}, 0.0};
  for (const size_t j : {k + 1, k - 1}) {
    if (j >= scans.size()) continue;  // k - 1 wraps for k = 0
    const double dt = scans[j].time - scans[k].time;
    if (std::fabs(dt) > 1e-4 && std::fabs(dt) < 1.0) {
      s.neighbour_cloud = scans[j].path;
      s.neighbour_dt_s = dt;
      break;
    }
  }
  return s;
}

/// Time pairing (rules 1 and 2 of the file comment).
PairedFrames pair_by_time(std::vector<Stamped> images,
                          std::vector<Stamped> scans,
                          PairingMethod method,
                          const PairingOptions& options) {
  PairedFrames out;
  out.method = method;
  images = without_duplicates(std::move(images), &out.skipped);
  scans = without_duplicates(std::move(scans), &out.skipped);
  const double max_gap = options.max_pair_gap_ms / 1000.0;
  std::map<size_t, size_t> image_of_scan;  // scan -> the nearest image that took it
  for (size_t i = 0; i < images.size(); ++i) {
    const size_t k = nearest(scans, images[i].time);
    const double gap = std::fabs(scans[k].time - images[i].time);
    const std::string name = frame_stem(images[i].path);
    if (gap > max_gap) {
      out.skipped.push_back(
          {name, str(images[i].path.string(), ": the nearest scan, ", scans[k].path.string(),
                     ", is ", gap * 1000.0, " ms away (more than --max-pair-gap-ms ",
                     options.max_pair_gap_ms, ")")});
      continue;
    }
    const auto taken = image_of_scan.find(k);
    if (taken == image_of_scan.end()) {
      image_of_scan[k] = i;
      continue;
    }
    const size_t other = taken->second;
    const bool nearer = gap < std::fabs(scans[k].time - images[other].time);
    const size_t loser = nearer ? other : i;
    if (nearer) taken->second = i;
    out.skipped.push_back({frame_stem(images[loser].path),
                           str(images[loser].path.string(), ": its scan ", scans[k].path.string(),
                               " is nearer to ", images[nearer ? i : other].path.string())});
  }
  std::vector<std::pair<size_t, size_t>> pairs;  // image, scan; in image time order
  for (const auto& [k, i] : image_of_scan) pairs.emplace_back(i, k);
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [i, k] : pairs) {
    out.largest_gap_s = std::max(out.largest_gap_s, std::fabs(scans[k].time - images[i].time));
    out.sources.push_back(make_source(images[i], scans, k));
  }
  return out;
}

/// Rule 3: the i-th image with the i-th scan.
PairedFrames pair_by_index(const std::vector<fs::path>& images,
                           const std::vector<fs::path>& scans,
                           const fs::path& image_dir,
                           const fs::path& scan_dir) {
  if (images.size() != scans.size()) {
    throw ConfigError(str("--images '", image_dir.string(), "' holds ", images.size(),
                          " images and --scans '", scan_dir.string(), "' ", scans.size(),
                          " scans: without timestamps in the names or a times.txt in each "
                          "folder, pairing by sorted index needs as many of each"));
  }
  PairedFrames out;
  out.method = PairingMethod::kIndex;
  std::vector<Stamped> stamped;
  for (size_t i = 0; i < scans.size(); ++i)
    stamped.push_back({scans[i], 0.1 * static_cast<double>(i)});
  for (size_t i = 0; i < images.size(); ++i) {
    out.sources.push_back(make_source({images[i], 0.0}, stamped, i));
  }
  return out;
}

/// The frames of `selection` among the pairs (evenly spaced, as list_sequence_frames).
void select_frames(const SequenceSelection& selection, PairedFrames* p) {
  const auto n = static_cast<int64_t>(p->sources.size());
  const auto [begin, end] = selection.range.value_or(std::make_pair(int64_t{0}, n));
  if (end > n) {
    throw ConfigError(str("--frames ", begin, ":", end, ": ", n, " frames were paired"));
  }
  const int64_t count = std::min(end - begin, selection.max_frames);
  std::vector<FrameSource> kept;
  for (int64_t k = 0; k < count; ++k) {
    kept.push_back(p->sources[static_cast<size_t>(begin + (k * (end - begin)) / count)]);
  }
  p->sources = std::move(kept);
}

}  // namespace

const char* to_string(PairingMethod method) {
  switch (method) {
    case PairingMethod::kTimestamps:
      return "timestamps in the file names";
    case PairingMethod::kTimesFiles:
      return "times.txt";
    case PairingMethod::kIndex:
      break;
  }
  return "sorted index";
}

void PairingOptions::validate() const {
  if (!(max_pair_gap_ms > 0.0 && max_pair_gap_ms <= 10000.0)) {
    throw ConfigError(str("--max-pair-gap-ms ", max_pair_gap_ms, ": expected (0, 10000] ms"));
  }
}

bool is_image_file(const fs::path& p) {
  const std::string e = p.extension().string();
  return e == ".png" || e == ".jpg" || e == ".jpeg";
}

bool is_scan_file(const fs::path& p) {
  const std::string e = p.extension().string();
  return e == ".bin" || e == ".pcd" || e == ".ply";
}

std::string frame_stem(const fs::path& path) {
  std::string name = path.filename().string();
  for (const char* ext : {".pcd.bin", ".bin", ".pcd", ".ply", ".png", ".jpg", ".jpeg"}) {
    if (ends_with(name, ext)) return name.substr(0, name.size() - std::string(ext).size());
  }
  return path.stem().string();
}

std::optional<double> stem_time_s(const std::string& stem) {
  size_t start = stem.size();
  while (start > 0 &&
         (std::isdigit(static_cast<unsigned char>(stem[start - 1])) || stem[start - 1] == '.')) {
    --start;
  }
  const std::string t = stem.substr(start);
  const size_t dot = t.find('.');
  if (t.empty() || t.front() == '.' || t.back() == '.' ||
      (dot != std::string::npos && t.find('.', dot + 1) != std::string::npos)) {
    return std::nullopt;
  }
  if (dot != std::string::npos) return std::stod(t);  // seconds, from any origin
  static const std::pair<size_t, double> kUnits[] = {{10, 1.0}, {13, 1e-3}, {16, 1e-6}, {19, 1e-9}};
  for (const auto& [digits, unit] : kUnits) {
    if (t.size() == digits) {
      // Split to keep the sub-second digits exact in a double.
      const double whole = std::stod(t.substr(0, 10));
      const double fraction = digits > 10 ? std::stod(t.substr(10)) * unit : 0.0;
      // Since the epoch, from 1973 on: a zero-padded frame number (0000003030) is no time.
      if (whole < 1e8) return std::nullopt;
      return whole + fraction;
    }
  }
  return std::nullopt;
}

PairedFrames pair_folder_frames(const fs::path& image_dir,
                                const fs::path& scan_dir,
                                const SequenceSelection& selection,
                                const PairingOptions& options) {
  options.validate();
  const auto images = frame_files(image_dir, is_image_file, "--images", "images (PNG, JPEG)");
  const auto scans = frame_files(scan_dir, is_scan_file, "--scans", "scans (.bin, .pcd, .ply)");
  const auto named = [](const std::vector<fs::path>& files) {
    return std::all_of(files.begin(), files.end(),
                       [](const fs::path& f) { return stem_time_s(frame_stem(f)).has_value(); });
  };
  PairedFrames paired;
  if (named(images) && named(scans)) {
    paired =
        pair_by_time(stamp(images, true), stamp(scans, true), PairingMethod::kTimestamps, options);
  } else if (auto ti = stamp(images, false), ts = stamp(scans, false); !ti.empty() && !ts.empty()) {
    paired = pair_by_time(std::move(ti), std::move(ts), PairingMethod::kTimesFiles, options);
  } else {
    paired = pair_by_index(images, scans, image_dir, scan_dir);
  }
  if (paired.sources.empty()) {
    throw ConfigError(
        str("--images '", image_dir.string(), "' and --scans '", scan_dir.string(),
            "': no image has a scan within --max-pair-gap-ms ", options.max_pair_gap_ms, " (by ",
            to_string(paired.method), "); ",
            paired.skipped.empty() ? std::string("") : paired.skipped.front().reason));
  }
  select_frames(selection, &paired);
  return paired;
}

}  // namespace calibformer::refine
