#pragma once
/// @file gmock matchers for tensors.
#include <gmock/gmock.h>
#include <torch/types.h>

#include "testutil/matchers.h"

namespace calibformer::testutil {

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
