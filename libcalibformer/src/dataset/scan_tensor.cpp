#include "calibformer/dataset/scan_tensor.h"

namespace calibformer::dataset {

torch::Tensor points_tensor(const io::PointCloud& cloud) {
  return torch::from_blob(const_cast<float*>(cloud.data()), {cloud.size(), 4}, torch::kFloat32)
      .clone();
}

io::PointCloud point_cloud(const torch::Tensor& points) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 4 && points.scalar_type() == torch::kFloat32,
              "point_cloud: expected [N, 4] float32 points, got ", points.sizes(), " ",
              points.scalar_type());
  const auto cpu = points.cpu().contiguous();
  return io::PointCloud::from_rows(cpu.data_ptr<float>(), cpu.size(0));
}

}  // namespace calibformer::dataset
