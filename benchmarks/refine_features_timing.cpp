/// refine_features_timing: what do the features cost per frame on one thread (the 100 ms
/// target of docs/experiments/refine_targets.md)? The frames of a sequence prepared as `refine`
/// prepares them (without de-skewing, whose ICP is timed apart as motion), every frame's
/// features kept. Then the parts, in a second pass that keeps no map: what the first pass costs
/// beyond their sum is memory fresh to the process (the kept maps are 60 bytes a pixel).
///
///   refine_features_timing SEQUENCE
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/lidar_features.h"
#include "calibformer/refine/visibility.h"

#include "study/flags.h"

using namespace calibformer;
using namespace calibformer::study;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

enum Part { kImage, kScan, kLuma, kStrength, kFields, kGrey, kLidar, kParts };
const char* const kPartNames[kParts] = {"image read",    "scan read, rings", "luma, equalise",
                                        "edge strength", "edge fields",      "grey blurs",
                                        "LiDAR features"};
using PartTimes = std::array<double, kParts>;

/// The edge fields and grey blurs of every stage, timed into `t`.
void time_stages(const cv::Mat& grey,
                 const cv::Mat (&edge)[2],
                 const refine::ImageFeatureOptions& image,
                 PartTimes* t) {
  for (const double w : image.edge_widths_px) {
    auto t0 = Clock::now();
    for (const auto& e : edge) {
      cv::Mat field;
      cv::GaussianBlur(refine::inverse_distance_transform(e, std::exp(-1.0 / w)), field,
                       cv::Size(0, 0), image.field_smoothing_px);
    }
    (*t)[kFields] += since(t0);
    t0 = Clock::now();
    cv::Mat blurred;
    cv::GaussianBlur(grey, blurred, cv::Size(0, 0), std::max(0.5, w * image.grey_blur_ratio));
    (*t)[kGrey] += since(t0);
  }
}

/// One frame's features part by part, keeping nothing, timed into `t`.
void time_parts(const refine::FrameSource& s,
                const io::KittiCalib& calib,
                const refine::PrepareOptions& options,
                PartTimes* t) {
  auto t0 = Clock::now();
  const cv::Mat rgb = io::read_image_rgb(s.image);
  (*t)[kImage] += since(t0);
  t0 = Clock::now();
  const auto rows = refine::read_source_scan(s, s.cloud);
  const refine::Scan scan = refine::make_scan(rows.data(), rows.size(), options.lidar.min_range_m);
  (*t)[kScan] += since(t0);
  t0 = Clock::now();
  cv::Mat luma, grey;
  cv::cvtColor(rgb, luma, cv::COLOR_RGB2GRAY);
  cv::equalizeHist(luma, luma);
  luma.convertTo(grey, CV_32F, 1.0 / 255.0);
  (*t)[kLuma] += since(t0);
  t0 = Clock::now();
  cv::Mat edge[2];
  refine::edge_strength(grey, options.image.pre_blur_sigma_px, options.image.edge_percentile, edge);
  (*t)[kStrength] += since(t0);
  time_stages(grey, edge, options.image, t);
  // The returns that can come into view, as prepare_frames marks them.
  t0 = Clock::now();
  const auto in_view = refine::view_mask(scan, calib.T_cam_lidar,
                                         camera::Camera::pinhole(calib.K, rgb.cols, rgb.rows));
  const auto lidar = refine::extract_lidar_features(scan, in_view, options.lidar);
  (*t)[kLidar] += since(t0);
}

void features_timing(const fs::path& sequence) {
  const auto calib = io::read_kitti_calib(sequence / "calib.txt");
  std::vector<refine::RejectedFrame> rejected;
  const auto sources = refine::list_sequence_frames(sequence, {}, 0.1, &rejected);
  refine::PrepareOptions options;
  options.deskew = false;
  options.threads = 1;
  const auto prepared = refine::prepare_frames(
      sources, refine::pinhole_for_sources(calib.K, sources), calib.T_cam_lidar, options);
  PartTimes t{};
  for (const auto& s : sources) time_parts(s, calib, options, &t);
  const double n = static_cast<double>(sources.size());
  std::printf("# Features of %s, %zu frames, one thread: ms per frame\n", sequence.c_str(),
              sources.size());
  std::printf("%-30s %7.1f\n", "as refine prepares them, kept", 1000.0 * prepared.features_s / n);
  std::printf("parts, keeping nothing:\n");
  for (int k = 0; k < kParts; ++k) {
    std::printf("  %-28s %7.1f\n", kPartNames[k], 1000.0 * t[static_cast<size_t>(k)] / n);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string sequence;
  CLI::App app{"What do the features cost per frame on one thread, and part by part?",
               "refine_features_timing"};
  app.add_option("sequence", sequence, "Sequence folder (calib.txt, image_2/, velodyne/)")
      ->required();
  app.callback([&] { features_timing(sequence); });
  return run_study(app, argc, argv);
}
