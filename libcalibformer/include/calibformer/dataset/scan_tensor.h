#pragma once
/// @file Scans between the torch-free readers (io::PointCloud) and the network's tensors.
#include <torch/types.h>

#include "calibformer/io/velodyne_io.h"

namespace calibformer::dataset {

/// The cloud's rows as a [N, 4] float32 CPU tensor (a copy).
torch::Tensor points_tensor(const io::PointCloud& cloud);

/// A [N, 4] float32 tensor (any device) as a PointCloud (a copy).
/// @throws c10::Error for another shape or dtype.
io::PointCloud point_cloud(const torch::Tensor& points);

}  // namespace calibformer::dataset
