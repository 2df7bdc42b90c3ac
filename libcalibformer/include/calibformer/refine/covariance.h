#pragma once
/// @file The 1-sigma uncertainty of a least-squares estimate, from Ceres' covariance.
#include <cstdint>

#include <Eigen/Core>
#include <ceres/problem.h>

namespace calibformer::refine {

/// Covariance of the parameter block `x` (size n) of a solved problem: the Gauss-Newton
/// (J^T J)^-1 at the solution (ceres::Covariance, dense SVD, so a rank-deficient direction gives
/// a pseudo-inverse instead of a failure), scaled by the residual variance
/// sum r^2 / (m - k) = 2 * final_cost / (m - k) of the problem's m residuals, k being the
/// block's free components (n, or fewer where a SubsetManifold holds some; the held ones get
/// variance 0). Entries are NaN when the covariance cannot be computed or m <= k.
Eigen::MatrixXd scaled_covariance(
    ceres::Problem& problem, const double* x, int n, double final_cost, int threads);

}  // namespace calibformer::refine
