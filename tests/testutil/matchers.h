#pragma once
/// @file gmock matchers for poses, quaternions and tensors.
#include <gmock/gmock.h>
#include <torch/types.h>

#include "calibformer/geometry/pose.h"

namespace calibformer::testutil {

/// q and -q are the same rotation (Ceres IsNearQuaternion).
MATCHER_P2(IsNearQuaternion, expected, tol, "equals expected up to sign") {
  return (arg - expected).cwiseAbs().maxCoeff() <= tol ||
         (arg + expected).cwiseAbs().maxCoeff() <= tol;
}

/// Two poses agree to `tol` elementwise on their 4x4 matrices.
MATCHER_P2(IsNearPose, expected, tol, "pose matrices agree elementwise") {
  const double err = (arg.matrix() - expected.matrix()).cwiseAbs().maxCoeff();
  *result_listener << "max abs difference " << err;
  return err <= tol;
}

/// Tensors allclose with absolute and relative tolerances.
MATCHER_P3(IsCloseTensor, expected, rtol, atol, "tensors allclose") {
  if (arg.sizes() != expected.sizes()) {
    *result_listener << "shape " << arg.sizes() << " vs " << expected.sizes();
    return false;
  }
  const torch::Tensor a = arg.to(torch::kFloat64).cpu();
  const torch::Tensor b = expected.to(torch::kFloat64).cpu();
  const torch::Tensor diff = (a - b).abs().max();
  *result_listener << "max abs difference " << diff.item().toDouble();
  return torch::allclose(a, b, rtol, atol);
}

}  // namespace calibformer::testutil
