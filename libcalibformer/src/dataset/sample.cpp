#include "calibformer/dataset/sample.h"

#include <algorithm>
#include <cmath>

#include <c10/util/StringUtil.h>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/keyed_rng.h"
#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/tensor/lidar_image.h"
#include "calibformer/tensor/se3.h"

namespace calibformer::dataset {
namespace {
// Sub-stream keys of one sample's KeyedRng(seed, {epoch, index, kind}).
constexpr uint64_t kKeyDeviation = 1, kKeyPhotometric = 2, kKeyPoints = 3;

void photometric_jitter(cv::Mat& rgb, const PhotometricOptions& o, core::KeyedRng& rng) {
  const double b = rng.uniform(1 - o.brightness, 1 + o.brightness);
  const double c = rng.uniform(1 - o.contrast, 1 + o.contrast);
  const double s = rng.uniform(1 - o.saturation, 1 + o.saturation);
  cv::Mat f;
  rgb.convertTo(f, CV_32FC3);
  cv::Mat grey, grey3;
  cv::cvtColor(f, grey, cv::COLOR_RGB2GRAY);
  const double mean_grey = cv::mean(grey)[0];
  cv::cvtColor(grey, grey3, cv::COLOR_GRAY2RGB);
  cv::addWeighted(f, s, grey3, 1.0 - s, 0.0, f);  // saturation
  // contrast about the mean grey, then brightness; convertTo saturates to [0, 255]
  f.convertTo(rgb, CV_8UC3, c * b, (1.0 - c) * mean_grey * b);
}

torch::Tensor subsample_points(const torch::Tensor& scan,
                               const geometry::Pose& T,
                               int64_t count,
                               core::KeyedRng& rng) {
  auto out = torch::empty({count, 3}, torch::kFloat32);
  const auto a = scan.accessor<float, 2>();
  auto o = out.accessor<float, 2>();
  const auto n = static_cast<uint64_t>(scan.size(0));
  const Eigen::Matrix3d r = T.linear();
  const Eigen::Vector3d t = T.translation();
  for (int64_t i = 0; i < count; ++i) {
    const auto j = static_cast<int64_t>(rng.uniform_index(n));
    const Eigen::Vector3d p = r * Eigen::Vector3d(a[j][0], a[j][1], a[j][2]) + t;
    for (int k = 0; k < 3; ++k) o[i][k] = static_cast<float>(p[k]);
  }
  return out;
}
}  // namespace

geometry::InputGeometry input_geometry(const config::InputConfig& input) {
  geometry::InputGeometry g;
  g.pad_width = input.pad_width;
  g.pad_height = input.pad_height;
  g.net_width = input.net_width;
  g.net_height = input.net_height;
  g.max_depth_m = input.max_depth_m;
  return g;
}

void SampleOptions::validate() const {
  input.validate();
  deviation.validate();
  if (num_loss_points <= 0) {
    throw ConfigError(c10::str("data.num_loss_points = ", num_loss_points, ", expected > 0"));
  }
  if (match_stride < 0) {
    throw ConfigError(c10::str("match_stride = ", match_stride, ", expected >= 0"));
  }
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"brightness", photometric.brightness},
        {"contrast", photometric.contrast},
        {"saturation", photometric.saturation}}) {
    if (!(v >= 0 && v < 1)) {
      throw ConfigError(c10::str("data.photometric.", name, " = ", v, ", expected in [0, 1)"));
    }
  }
}

SampleMaker::SampleMaker(const KittiDataset* dataset, SampleOptions options)
    : dataset_(dataset), options_(std::move(options)) {
  options_.validate();
  if (options_.fixed_deviations && options_.fixed_deviations->size() < dataset_->size()) {
    throw ConfigError(c10::str("fixed training deviations: ", options_.fixed_deviations->size(),
                               " given for a dataset of ", dataset_->size(), " frames"));
  }
}

Sample SampleMaker::make(size_t index,
                         uint64_t epoch,
                         const std::optional<geometry::Pose>& fixed_dT) const {
  const auto& seq = dataset_->sequence_of(index);
  try {
    const uint64_t seed = options_.seed;
    core::KeyedRng dev_rng(seed, {epoch, index, kKeyDeviation});
    const geometry::Pose dT =
        fixed_dT ? *fixed_dT
                 : (options_.fixed_deviations
                        ? (*options_.fixed_deviations)[index]
                        : geometry::sample_perturbation(options_.deviation, dev_rng));
    const geometry::Pose T_init = dT * seq.calib.T_cam_lidar;

    NetworkImage image = read_network_image(dataset_->image_path(index), seq.calib.K,
                                            options_.input, seq.width, seq.height);
    if (options_.photometric.enabled) {
      core::KeyedRng rng(seed, {epoch, index, kKeyPhotometric});
      photometric_jitter(image.rgb, options_.photometric, rng);
    }
    Sample s;
    s.index = static_cast<int64_t>(index);
    s.camera = image_to_tensor(image.rgb);
    const auto scan = points_tensor(io::read_velodyne_bin(dataset_->scan_path(index)));
    const auto& spec = image.spec;
    s.lidar = tensor::project_lidar_image(scan, T_init, spec);
    if (options_.match_stride > 0) {
      s.flow = tensor::calibration_flow(scan, T_init, seq.calib.T_cam_lidar, spec,
                                        options_.match_stride);
    }
    s.target = tensor::pose_to_tensor(dT, torch::kFloat32);
    s.T_init = tensor::pose_to_tensor(T_init);
    s.T_cam_lidar = tensor::pose_to_tensor(seq.calib.T_cam_lidar);
    core::KeyedRng point_rng(seed, {epoch, index, kKeyPoints});
    s.points = subsample_points(scan, seq.calib.T_cam_lidar, options_.num_loss_points, point_rng);
    return s;
  } catch (const Error& e) {
    throw FormatError(c10::str("frame ", dataset_->frame_name(index), ": ", e.what()));
  }
}

Batch collate(const std::vector<Sample>& samples) {
  TORCH_CHECK(!samples.empty(), "collate: empty batch");
  const auto stack = [&](torch::Tensor Sample::*field) {
    std::vector<torch::Tensor> ts;
    ts.reserve(samples.size());
    for (const auto& s : samples) ts.push_back(s.*field);
    return torch::stack(ts);
  };
  Batch b;
  b.camera = stack(&Sample::camera);
  b.lidar = stack(&Sample::lidar);
  b.target = stack(&Sample::target);
  b.T_init = stack(&Sample::T_init);
  b.T_cam_lidar = stack(&Sample::T_cam_lidar);
  b.points = stack(&Sample::points);
  if (samples.front().flow.defined()) b.flow = stack(&Sample::flow);
  for (const auto& s : samples) b.indices.push_back(s.index);
  return b;
}

Batch Batch::to(const torch::Device& device) const {
  Batch b = *this;
  for (torch::Tensor* t :
       {&b.camera, &b.lidar, &b.target, &b.T_init, &b.T_cam_lidar, &b.points, &b.flow}) {
    if (t->defined()) *t = t->to(device, /*non_blocking=*/t->is_pinned());
  }
  return b;
}

}  // namespace calibformer::dataset
