// Fuzz targets of the scan, sequence, deviation and image readers (fuzz_targets.h).
#include <cmath>
#include <filesystem>

#include <opencv2/core.hpp>
#include <torch/types.h>

#include "calibformer/data/image_io.h"
#include "calibformer/data/kitti_sequence.h"
#include "calibformer/data/perturbation_file.h"
#include "calibformer/data/velodyne_io.h"
#include "fuzz_targets.h"
#include "target_util.h"

namespace calibformer::fuzz {
namespace fs = std::filesystem;

namespace {
/// read_scan's contract: [N, 4] float32, every value finite.
void check_scan(const torch::Tensor& points, const char* call) {
  expect_result(points.dim() == 2 && points.size(1) == 4 && points.scalar_type() == torch::kFloat32,
                call, "returned a tensor that is not [N, 4] float32");
  expect_result(points.isfinite().all().item<bool>(), call, "returned non-finite values");
}
}  // namespace

void velodyne(const uint8_t* data, size_t size) {
  static const fs::path folder = scratch_dir("velodyne");
  const fs::path kitti = folder / "x.bin", nuscenes = folder / "x.pcd.bin";
  write_bytes(kitti, as_text(data, size));
  write_bytes(nuscenes, as_text(data, size));
  expect_calibformer_errors("read_scan(kKitti)", [&] {
    check_scan(data::read_scan(kitti, data::CloudFormat::kKitti), "read_scan(kKitti)");
  });
  expect_calibformer_errors("read_scan(kNuscenes)", [&] {
    check_scan(data::read_scan(nuscenes, data::CloudFormat::kNuscenes), "read_scan(kNuscenes)");
  });
}

void poses_times(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("poses_times") / "00.txt";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_kitti_poses", [&] {
    for (const auto& pose : data::read_kitti_poses(path)) {
      expect_result(pose.matrix().allFinite(), "read_kitti_poses", "returned a non-finite pose");
    }
  });
  expect_calibformer_errors("read_kitti_times", [&] {
    for (const double t : data::read_kitti_times(path)) {
      expect_result(std::isfinite(t), "read_kitti_times", "returned a non-finite time");
    }
  });
}

void perturbations(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("perturbations") / "deviations.csv";
  write_bytes(path, as_text(data, size));
  expect_calibformer_errors("read_deviations + deviations_for_frames", [&] {
    const auto deviations = data::read_deviations(path);
    for (const auto& d : deviations) {
      expect_result(d.frame >= 0 && d.dT.matrix().allFinite(), "read_deviations",
                    "returned a negative frame or a non-finite dT");
    }
    const auto poses = data::deviations_for_frames(deviations, deviations.size(), path.string());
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
      expect_calibformer_errors("read_png_size", [&] { header_size = data::read_png_size(path); });
  expect_calibformer_errors("read_image_rgb", [&] {
    const cv::Mat rgb = data::read_image_rgb(path);
    expect_result(!rgb.empty() && rgb.type() == CV_8UC3, "read_image_rgb",
                  "returned an image that is not CV_8UC3");
    // Dataset indexing trusts read_png_size for the size read_image_rgb will decode.
    expect_result(!has_header || rgb.size() == header_size, "read_image_rgb",
                  "decoded a size other than read_png_size's");
  });
}

}  // namespace calibformer::fuzz
