#include "calibformer/refine/covariance.h"

#include <cmath>
#include <utility>
#include <vector>

#include <ceres/covariance.h>

namespace calibformer::refine {

Eigen::MatrixXd scaled_covariance(
    ceres::Problem& problem, const double* x, int n, double final_cost, int threads) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(n, n, NAN);
  const int m = problem.NumResiduals();
  const int free = problem.ParameterBlockTangentSize(x);  // n less the held components
  if (m <= free) return out;
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.null_space_rank = -1;
  options.num_threads = threads;
  ceres::Covariance covariance(options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{x, x}};
  if (!covariance.Compute(blocks, &problem)) return out;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(n, n);
  covariance.GetCovarianceBlock(x, x, c.data());
  return c * (2.0 * final_cost / static_cast<double>(m - free));
}

}  // namespace calibformer::refine
