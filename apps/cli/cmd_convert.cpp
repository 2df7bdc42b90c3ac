// calibformer convert: a folder of scans to PCD or PLY files (docs/lidars.md).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/point_cloud_file.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/refine/pairing.h"

#include "commands.h"

namespace calibformer::cli {
namespace {
namespace fs = std::filesystem;

struct ConvertArgs {
  CommonOptions common;
  std::string scans, out, to = "pcd", encoding = "binary", cloud_format = "auto";
  bool force = false;
};

/// Writes one scan in the target format under `dir`.
void convert_one(const fs::path& scan, const fs::path& dir, const ConvertArgs& a) {
  const io::PointCloud cloud = io::read_scan(scan, io::parse_cloud_format(a.cloud_format));
  const std::string stem = refine::frame_stem(scan);
  if (a.to == "pcd") {
    io::write_pcd(dir / (stem + ".pcd"), cloud, io::parse_pcd_encoding(a.encoding));
  } else {
    io::write_ply(dir / (stem + ".ply"), cloud, a.encoding != "ascii");
  }
}

void run_convert(const ConvertArgs& a) {
  apply_common_options(a.common);
  if (a.to != "pcd" && a.to != "ply") throw ConfigError("--to " + a.to + ": expected pcd or ply");
  if (a.to == "ply" && a.encoding == "binary_compressed") {
    throw ConfigError("--encoding binary_compressed: PLY has ascii and binary only");
  }
  io::parse_pcd_encoding(a.encoding);  // names a bad --encoding
  if (!fs::is_directory(a.scans)) {
    throw ConfigError(str("--scans '", a.scans, "': no such folder (expected a folder of scans)"));
  }
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(a.scans)) {
    if (e.is_regular_file() && refine::is_scan_file(e.path())) scans.push_back(e.path());
  }
  std::sort(scans.begin(), scans.end());
  if (scans.empty()) throw ConfigError(str("--scans '", a.scans, "': no .bin, .pcd or .ply file"));
  core::OutputFolder out(a.out, a.force, "convert.json");
  for (const auto& s : scans) convert_one(s, out.staging(), a);
  const fs::path times = fs::path(a.scans) / "times.txt";
  if (fs::exists(times)) fs::copy_file(times, out.staging() / "times.txt");
  core::write_file_atomic(out.staging() / "convert.json",
                          str("{\"scans\": ", scans.size(), ", \"to\": \"", a.to,
                              "\", \"encoding\": \"", a.encoding, "\"}\n"));
  out.commit();
  std::fprintf(stderr, "wrote %zu %s scans to %s\n", scans.size(), a.to.c_str(), a.out.c_str());
}

}  // namespace

void register_convert(CLI::App& app) {
  auto a = std::make_shared<ConvertArgs>();
  CLI::App* cmd = app.add_subcommand(
      "convert", "Write a folder of scans (KITTI .bin, nuScenes .pcd.bin, PCD, PLY) as PCD or PLY");
  cmd->add_option("--scans", a->scans, "Folder of scans")->required();
  cmd->add_option("--to", a->to, "pcd or ply")->capture_default_str();
  cmd->add_option("--encoding", a->encoding, "ascii, binary or binary_compressed (PCD only)")
      ->capture_default_str();
  cmd->add_option("--cloud-format", a->cloud_format,
                  "Input format: auto (by the name), kitti, nuscenes, pcd, ply")
      ->capture_default_str();
  cmd->add_option("--out", a->out,
                  "Output folder: one file a scan, times.txt where the input has one, convert.json")
      ->required();
  cmd->add_flag("--force", a->force, "Replace an existing output folder");
  add_common_options(cmd, &a->common);
  cmd->callback([a]() { run_convert(*a); });
}

}  // namespace calibformer::cli
