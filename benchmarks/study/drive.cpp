#include "study/drive.h"

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "calibformer/io/image_io.h"
#include "calibformer/refine/motion.h"

namespace calibformer::study {
namespace {

namespace fs = std::filesystem;

void apply_elevation(const DriveOptions& options, std::vector<refine::FrameSource>* sources) {
  if (!options.elevation_offset_deg) return;
  for (auto& s : *sources) s.elevation_offset_rad = *options.elevation_offset_deg * M_PI / 180.0;
}

void apply_top_weight(const DriveOptions& options, std::vector<refine::RefineFrame>* frames) {
  if (!options.top_weight) return;
  for (auto& f : *frames) {
    for (auto& e : f.lidar.edges) {
      if (e.orientation == refine::EdgeOrientation::kHorizontal && !e.reflectance &&
          !e.near_is_first) {
        e.weight *= *options.top_weight;
      }
    }
  }
}

/// Prepares `sources` into `d` (frames, their sources, the features' options and times).
void prepare_into(const std::vector<refine::FrameSource>& sources,
                  const refine::PrepareOptions& prepare,
                  const DriveOptions& options,
                  Drive* d) {
  auto prepared = refine::prepare_frames(sources, refine::pinhole_for_sources(d->calib.K, sources),
                                         d->calib.T_cam_lidar, prepare);
  d->sources = refine::used_sources(sources, prepared);
  d->frames = std::move(prepared.frames);
  apply_top_weight(options, &d->frames);
  d->image = prepare.image;
  d->features_s = prepared.features_s;
  d->motion_s = prepared.motion_s;
}

}  // namespace

Drive load_drive(const fs::path& sequence,
                 bool deskew,
                 int64_t max_frames,
                 const DriveOptions& options) {
  Drive d;
  d.name = sequence.string();
  d.calib = io::read_kitti_calib(sequence / "calib.txt");
  std::vector<refine::RejectedFrame> rejected;
  refine::SequenceSelection selection;
  selection.max_frames = options.max_frames.value_or(max_frames);
  selection.range = options.frames;
  auto sources = refine::list_sequence_frames(sequence, selection, 0.1, &rejected);
  apply_elevation(options, &sources);
  refine::PrepareOptions prepare = options.prepare;
  prepare.deskew = deskew;
  prepare.threads = 2;
  prepare_into(sources, prepare, options, &d);
  return d;
}

Drive single_frame(const fs::path& image,
                   const fs::path& cloud,
                   const fs::path& calib,
                   const DriveOptions& options,
                   std::optional<double> assumed_speed_m_s) {
  Drive d;
  d.name = cloud.stem().string();
  d.calib = io::read_kitti_calib(calib);
  refine::PrepareOptions prepare = options.prepare;
  prepare.deskew = false;
  std::vector<refine::FrameSource> sources = {{d.name, image, cloud, {}, 0.0}};
  apply_elevation(options, &sources);
  if (assumed_speed_m_s) {
    // Written to a temporary scan that the frame then reads.
    const auto rows = refine::read_source_scan(sources[0], cloud);
    refine::Scan scan = refine::make_scan(rows.data(), rows.size(), 0.0);
    deskew_forward(*assumed_speed_m_s, &scan);
    const fs::path out = fs::temp_directory_path() / ("study_skew_" + d.name + ".bin");
    refine::write_scan(out, scan);
    sources[0].cloud = out;
    sources[0].elevation_offset_rad = 0.0;  // already applied by read_source_scan
  }
  prepare_into(sources, prepare, options, &d);
  return d;
}

fs::path synthetic_sequence(const fs::path& root, int d) {
  char name[16];
  std::snprintf(name, sizeof name, "%02d", d);
  return root / "sequences" / name;
}

void deskew_forward(double speed_m_s, refine::Scan* scan) {
  refine::Vector6d velocity = refine::Vector6d::Zero();
  velocity[0] = speed_m_s;
  refine::deskew_scan(*scan, velocity, refine::ScanTiming{});
}

refine::ImageBase image_base(const Drive& drive, size_t frame) {
  return refine::compute_image_base(io::read_image_rgb(drive.sources.at(frame).image), drive.image);
}

cv::Mat naive_map(const Drive& drive, size_t frame) {
  const refine::ImageBase base = image_base(drive, frame);
  cv::Mat m;
  cv::magnitude(base.edge_strength[0], base.edge_strength[1], m);
  cv::GaussianBlur(m, m, cv::Size(0, 0), 2.0);
  return m;
}

std::vector<cv::Mat> naive_maps(const Drive& drive) {
  std::vector<cv::Mat> maps;
  for (size_t f = 0; f < drive.frames.size(); ++f) maps.push_back(naive_map(drive, f));
  return maps;
}

}  // namespace calibformer::study
