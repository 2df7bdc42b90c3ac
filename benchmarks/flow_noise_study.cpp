// How precise must the correlation's flow be for the flow solve to calibrate? (docs/evaluation.md
// "Flow solve"). On the test frames of DATA (their scans, calibrations, the fixed deviations),
// the true calibration flow of every frame gets i.i.d. Gaussian noise of sigma cells per axis and
// cell, and tensor::solve_correction_from_flow fits the correction from the identity. Prints,
// per sigma, the paper-format translation and rotation means and their ratio to the initial
// deviation's (the identity prediction), measured in the same run.
//
//   flow_noise_study DATA PERTURBATIONS_CSV [FRAMES=40] [STRIDE=8] [NET_W=256 NET_H=128]
//
// DATA: a KITTI-layout root read with the synthetic preset's test split.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/tensor/flow_solve.h"
#include "calibformer/tensor/lidar_image.h"

using namespace calibformer;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s DATA PERTURBATIONS_CSV [FRAMES] [STRIDE] [NET_W NET_H]\n",
                 argv[0]);
    return 2;
  }
  try {
    const std::string root = argv[1];
    const int64_t frames = argc > 3 ? std::atoll(argv[3]) : 40;
    const int64_t stride = argc > 4 ? std::atoll(argv[4]) : 8;
    geometry::InputGeometry input;
    input.net_width = argc > 6 ? std::atoll(argv[5]) : 256;
    input.net_height = argc > 6 ? std::atoll(argv[6]) : 128;
    const auto split = dataset::split_preset("synthetic", root);
    const auto dataset = dataset::KittiDataset::odometry(root, split.test);
    const auto n = std::min<size_t>(dataset.size(), static_cast<size_t>(frames));
    const auto dT = io::deviations_for_frames(io::read_deviations(argv[2]), n, argv[2]);
    std::printf("%zu frames of %s, stride %lld at %lldx%lld\n", n, root.c_str(),
                static_cast<long long>(stride), static_cast<long long>(input.net_width),
                static_cast<long long>(input.net_height));
    const double sigmas[] = {0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0};
    std::vector<geometry::PoseError> initial;
    std::vector<std::vector<geometry::PoseError>> solved(std::size(sigmas));
    torch::manual_seed(0);
    for (size_t i = 0; i < n; ++i) {
      const auto& seq = dataset.sequence_of(i);
      const auto spec = geometry::network_lidar_spec(input, seq.calib.K, seq.width, seq.height);
      const auto scan = dataset::points_tensor(io::read_velodyne_bin(dataset.scan_path(i)));
      const geometry::Pose T_gt = seq.calib.T_cam_lidar, T_init = dT[i] * T_gt;
      initial.push_back(geometry::pose_error(T_init, T_gt));
      const auto truth = tensor::calibration_flow(scan, T_init, T_gt, spec, stride);
      const auto weight = (truth[2] > 0).to(torch::kFloat32);
      for (size_t k = 0; k < std::size(sigmas); ++k) {
        const auto flow =
            truth.slice(0, 0, 2) + sigmas[k] * torch::randn({2, truth.size(1), truth.size(2)});
        const auto r = tensor::solve_correction_from_flow(scan, T_init, spec, stride, flow, weight,
                                                          geometry::Pose::Identity(), {});
        solved[k].push_back(geometry::pose_error(r.T_corr * T_init, T_gt));
      }
    }
    const auto init = geometry::summarize_errors(initial);
    std::printf("initial deviation: translation %.2f cm, rotation %.3f deg\n",
                init.translation_mean_cm, init.rotation_mean_deg);
    std::printf("sigma_cells  t_mean_cm (x / y / z)        ratio  r_mean_deg  ratio\n");
    for (size_t k = 0; k < std::size(sigmas); ++k) {
      const auto s = geometry::summarize_errors(solved[k]);
      std::printf("%5.2f  %8.3f (%6.2f / %6.2f / %6.2f)  %5.3f  %8.4f  %6.4f\n", sigmas[k],
                  s.translation_mean_cm, s.translation_cm.x(), s.translation_cm.y(),
                  s.translation_cm.z(), s.translation_mean_cm / init.translation_mean_cm,
                  s.rotation_mean_deg, s.rotation_mean_deg / init.rotation_mean_deg);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "flow_noise_study: %s\n", e.what());
    return 1;
  }
  return 0;
}
