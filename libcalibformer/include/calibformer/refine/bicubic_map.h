#pragma once
/// @file Bicubic interpolation of the refinement's image maps, with the gradient.
#include <algorithm>
#include <cmath>
#include <cstddef>

#include <opencv2/core.hpp>

#include "calibformer/core/check.h"

namespace calibformer::refine {

/// Bicubic interpolation of a CV_32FC1 map (pixel centres at integer coordinates, the border
/// values continued beyond it), with its gradient: ceres::BiCubicInterpolator over
/// ceres::Grid2D<float, 1>, operation for operation, so that the values are the same to the bit
/// (ObjectivesTest.BicubicMapIsCeresBicubicInterpolatorToTheBit). It is inlined, and it reads the
/// 4 x 4 neighbourhood without clamping where that lies inside the map, so a call takes 0.8x the
/// time of Ceres' (docs/experiments/refine_bicubic_map.md). It reads the map in place: the map
/// must outlive it.
class BicubicMap {
 public:
  explicit BicubicMap(const cv::Mat& m) : data_(m.ptr<float>()), rows_(m.rows), cols_(m.cols) {
    CALIBFORMER_CHECK(m.type() == CV_32FC1 && m.isContinuous() && !m.empty(),
                      "BicubicMap: expected a continuous, non-empty CV_32FC1 map");
  }

  /// The value at row r, column c, and where not null its derivatives along r and c.
  void evaluate(double r, double c, double* f, double* dfdr, double* dfdc) const {
    const int row = static_cast<int>(std::floor(r));
    const int col = static_cast<int>(std::floor(c));
    const double x = c - col;
    double fr[4], dfr[4];
    if (row >= 1 && row + 2 < rows_ && col >= 1 && col + 2 < cols_) {
      const float* q = data_ + static_cast<ptrdiff_t>(row - 1) * cols_ + (col - 1);
      for (int k = 0; k < 4; ++k, q += cols_) hermite(q[0], q[1], q[2], q[3], x, &fr[k], &dfr[k]);
    } else {
      for (int k = 0; k < 4; ++k) {
        const int rk = row - 1 + k;
        hermite(at(rk, col - 1), at(rk, col), at(rk, col + 1), at(rk, col + 2), x, &fr[k], &dfr[k]);
      }
    }
    hermite(fr[0], fr[1], fr[2], fr[3], r - row, f, dfdr);
    if (dfdc != nullptr) hermite(dfr[0], dfr[1], dfr[2], dfr[3], r - row, dfdc, nullptr);
  }

  void Evaluate(double r, double c, double* f) const { evaluate(r, c, f, nullptr, nullptr); }

  template <typename JetT>
  void Evaluate(const JetT& r, const JetT& c, JetT* f) const {
    double value = 0.0, dfdr = 0.0, dfdc = 0.0;
    evaluate(r.a, c.a, &value, &dfdr, &dfdc);
    f->a = value;
    f->v = dfdr * r.v + dfdc * c.v;
  }

 private:
  /// ceres::CubicHermiteSpline of one value: f = ((a x + b) x + c) x + d and its slope.
  static void hermite(
      double p0, double p1, double p2, double p3, double x, double* f, double* dfdx) {
    const double a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
    const double b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
    const double c = 0.5 * (-p0 + p2);
    if (f != nullptr) *f = p1 + x * (c + x * (b + x * a));
    if (dfdx != nullptr) *dfdx = c + x * (2.0 * b + 3.0 * a * x);
  }

  double at(int r, int c) const {
    r = std::min(std::max(r, 0), rows_ - 1);
    c = std::min(std::max(c, 0), cols_ - 1);
    return static_cast<double>(data_[static_cast<ptrdiff_t>(r) * cols_ + c]);
  }

  const float* data_;
  int rows_, cols_;
};

}  // namespace calibformer::refine
