#pragma once
/// @file gmock matchers for poses and quaternions (tensor_matchers.h: tensors).
#include <gmock/gmock.h>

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

}  // namespace calibformer::testutil
