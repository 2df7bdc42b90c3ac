#include "testutil/kitti_tree.h"

#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <torch/types.h>

#include "calibformer/core/file_util.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/velodyne_io.h"

#include "testutil/temp_files.h"

namespace calibformer::testutil {
namespace fs = std::filesystem;

fs::path make_kitti_tree(
    const std::string& name, int sequences, int frames, int width, int height, unsigned seed) {
  const fs::path root = temp_dir() / name;
  const std::string calib =
      core::read_file(source_dir() / "tests/fixtures" / "kitti_odometry_2011_09_26" / "calib.txt");
  torch::manual_seed(seed);
  for (int s = 0; s < sequences; ++s) {
    char seq[16];
    std::snprintf(seq, sizeof(seq), "%02d", s);
    const fs::path dir = root / "sequences" / seq;
    core::write_file_atomic(dir / "calib.txt", calib);
    for (int f = 0; f < frames; ++f) {
      char stem[16];
      std::snprintf(stem, sizeof(stem), "%06d", f);
      cv::Mat img(height, width, CV_8UC3, cv::Scalar(40, 60, 80));
      const auto blocks = torch::rand({12, 5});
      for (int b = 0; b < 12; ++b) {
        const int x = static_cast<int>(blocks[b][0].item<float>() * static_cast<float>(width));
        const int y = static_cast<int>(blocks[b][1].item<float>() * static_cast<float>(height));
        const int v = static_cast<int>(blocks[b][2].item<float>() * 255);
        cv::rectangle(img, cv::Rect(x, y, width / 8, height / 4), cv::Scalar(v, 255 - v, v / 2),
                      cv::FILLED);
      }
      io::write_image_rgb(dir / "image_2" / (std::string(stem) + ".png"), img);
      auto pts = torch::rand({2000, 4});
      pts.select(1, 0).mul_(30).add_(5);
      pts.select(1, 1).mul_(20).add_(-10);
      pts.select(1, 2).mul_(3).add_(-1.5);
      io::write_velodyne_bin(dir / "velodyne" / (std::string(stem) + ".bin"),
                             dataset::point_cloud(pts));
    }
  }
  return root;
}

}  // namespace calibformer::testutil
