// Fuzz targets of the scan, sequence, deviation and image readers (fuzz_targets.h).
#include <cmath>
#include <filesystem>

#include <opencv2/core.hpp>

#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_sequence.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/io/velodyne_io.h"

#include "fuzz_targets.h"
#include "target_util.h"

namespace calibformer::fuzz {
namespace fs = std::filesystem;

namespace {
/// read_scan's contract: [N, 4] float32, every value finite.
void check_scan(const io::PointCloud& points, const char* call) {
  expect_result(points.rows.size() % 4 == 0, call, "returned rows that are not N x 4");
  bool finite = true;
  for (const float v : points.rows) finite = finite && std::isfinite(v);
  expect_result(finite, call, "returned non-finite values");
}
}  // namespace

void velodyne(const uint8_t* data, size_t size) {
  static const fs::path folder = scratch_dir("velodyne");
  const fs::path kitti = folder / "x.bin", nuscenes = folder / "x.pcd.bin";
  write_bytes(kitti, as_text(data, size));
  write_bytes(nuscenes, as_text(data, size));
  expect_calibformer_errors("read_scan(kKitti)", [&] {
    check_scan(io::read_scan(kitti, io::CloudFormat::kKitti), "read_scan(kKitti)");
  });
  expect_calibformer_errors("read_scan(kNuscenes)", [&] {
    check_scan(io::read_scan(nuscenes, io::CloudFormat::kNuscenes), "read_scan(kNuscenes)");
  });
}

void point_cloud(const uint8_t* data, size_t size) {
  static const fs::path folder = scratch_dir("point_cloud");
  const fs::path pcd = folder / "x.pcd", ply = folder / "x.ply";
  write_bytes(pcd, as_text(data, size));
  write_bytes(ply, as_text(data, size));
  for (const auto& [path, call] : {std::pair{pcd, "read_pcd"}, std::pair{ply, "read_ply"}}) {
    expect_calibformer_errors(call, [&, call = call, path = path] {
      const io::PointCloud c = io::read_scan(path);
      check_scan(c, call);
      const auto n = static_cast<size_t>(c.size());
      expect_result(c.ring.empty() || c.ring.size() == n, call, "returned rings of another size");
      expect_result(c.time_s.empty() || c.time_s.size() == n, call,
                    "returned times of another size");
      for (const double t : c.time_s) {
        expect_result(std::isfinite(t) && t >= 0.0 && t <= 0.5, call,
                      "returned a time outside [0, 0.5] s");
      }
    });
  }
}

void poses_times(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("poses_times") / "00.txt";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_kitti_poses", [&] {
    for (const auto& pose : io::read_kitti_poses(path)) {
      expect_result(pose.matrix().allFinite(), "read_kitti_poses", "returned a non-finite pose");
    }
  });
  expect_calibformer_errors("read_kitti_times", [&] {
    for (const double t : io::read_kitti_times(path)) {
      expect_result(std::isfinite(t), "read_kitti_times", "returned a non-finite time");
    }
  });
}

void perturbations(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("perturbations") / "deviations.csv";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_deviations + deviations_for_frames", [&] {
    const auto deviations = io::read_deviations(path);
    for (const auto& d : deviations) {
      expect_result(d.frame >= 0 && d.dT.matrix().allFinite(), "read_deviations",
                    "returned a negative frame or a non-finite dT");
    }
    const auto poses = io::deviations_for_frames(deviations, deviations.size(), path.string());
    expect_result(poses.size() == deviations.size(), "deviations_for_frames",
                  "returned the wrong number of poses");
  });
}

void image_header(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("image_header") / "x.png";
  static const bool single_threaded = [] {
    cv::setNumThreads(0);  // no OpenCV worker threads in a fuzzing process
    return true;
  }();
  (void)single_threaded;
  write_bytes(path, as_text(data, size));
  cv::Size header_size;
  const bool has_header =
      expect_calibformer_errors("read_png_size", [&] { header_size = io::read_png_size(path); });
  expect_calibformer_errors("read_image_rgb", [&] {
    const cv::Mat rgb = io::read_image_rgb(path);
    expect_result(!rgb.empty() && rgb.type() == CV_8UC3, "read_image_rgb",
                  "returned an image that is not CV_8UC3");
    // Dataset indexing trusts read_png_size for the size read_image_rgb will decode.
    expect_result(!has_header || rgb.size() == header_size, "read_image_rgb",
                  "decoded a size other than read_png_size's");
  });
}

}  // namespace calibformer::fuzz
