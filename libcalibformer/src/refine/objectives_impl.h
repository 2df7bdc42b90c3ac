#pragma once
// Templated residual functors of refine/objectives.h.
#include <cmath>
#include <type_traits>
#include <vector>

#include <ceres/jet.h>

#include "calibformer/refine/bicubic_map.h"
#include "calibformer/refine/objectives.h"

#include "update_impl.h"

namespace calibformer::refine::detail {

inline double real_part(double x) { return x; }
template <typename T, int N>
double real_part(const ceres::Jet<T, N>& x) {
  return x.a;
}

/// A lens projection on a Jet through the camera's closed-form 2x3 Jacobian, chained onto p's
/// derivatives (Camera::jacobian_in_closed_form); the values are the double projection's.
template <int N>
bool project_chained(const camera::Camera& camera,
                     const Eigen::Matrix<ceres::Jet<double, N>, 3, 1>& p,
                     ceres::Jet<double, N>* uv) {
  Eigen::Vector2d value;
  Eigen::Matrix<double, 2, 3> d;
  if (!camera.project(Eigen::Vector3d(p.x().a, p.y().a, p.z().a), &value, &d)) return false;
  for (int i = 0; i < 2; ++i) {
    uv[i].a = value[i];
    uv[i].v = d(i, 0) * p.x().v + d(i, 1) * p.y().v + d(i, 2) * p.z().v;
  }
  return true;
}

/// Projects a camera-frame point through the frame's lens model; false when it lies outside the
/// model's field of view (for a pinhole: depth <= 1 mm) or its pixel outside the image. A pinhole
/// projects with K's own arithmetic, (fx x + skew y) / z + cx.
template <typename T>
bool project(const camera::Camera& camera,
             int width,
             int height,
             const Eigen::Matrix<T, 3, 1>& p,
             T* u,
             T* v) {
  if (camera.is_pinhole()) {
    if (!(real_part(p.z()) > 1e-3)) return false;
    *u = (camera.fx() * p.x() + camera.skew() * p.y()) / p.z() + camera.cx();
    *v = camera.fy() * p.y() / p.z() + camera.cy();
  } else {
    const double x = real_part(p.x()), y = real_part(p.y()), z = real_part(p.z());
    if (!(x * x + y * y + z * z > 1e-6)) return false;
    T uv[2];
    bool ok = false;
    if constexpr (std::is_same_v<T, double>) {
      ok = camera.project(p.data(), uv);
    } else {
      ok = camera.jacobian_in_closed_form() ? project_chained(camera, p, uv)
                                            : camera.project(p.data(), uv);
    }
    if (!ok) return false;
    *u = uv[0];
    *v = uv[1];
  }
  const double ur = real_part(*u), vr = real_part(*v);
  return ur >= -0.5 && ur < width - 0.5 && vr >= -0.5 && vr < height - 0.5;
}

/// Cubic B-spline weights of the four bins around continuous bin coordinate b (bin k's centre
/// at k), and the first of them; bins outside [0, bins) fold onto the border bins.
template <typename T>
int spline_weights(const T& b, T w[4]) {
  const int k = static_cast<int>(std::floor(real_part(b)));
  const T t = b - double(k);
  const T t2 = t * t, t3 = t2 * t;
  w[0] = (1.0 - 3.0 * t + 3.0 * t2 - t3) / 6.0;
  w[1] = (4.0 - 6.0 * t2 + 3.0 * t3) / 6.0;
  w[2] = (1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3) / 6.0;
  w[3] = t3 / 6.0;
  return k - 1;
}

inline int clamp_bin(int k, int bins) { return k < 0 ? 0 : (k >= bins ? bins - 1 : k); }

class EdgeFunctor {
 public:
  EdgeFunctor(const FrameTerms& terms, double scale)
      : terms_(terms),
        fields_{BicubicMap(terms.level->edge_field[0]), BicubicMap(terms.level->edge_field[1])} {
    for (const double w : terms.edge_weights) sqrt_weights_.push_back(std::sqrt(scale * w));
  }

  template <typename T>
  bool operator()(const T* xi, T* residuals) const {
    const int width = terms_.level->grey.cols, height = terms_.level->grey.rows;
    const PointUpdate<T> update(xi);
    for (size_t i = 0; i < terms_.edge_points.size(); ++i) {
      const Eigen::Matrix<T, 3, 1> p = update(terms_.edge_points[i]);
      T u, v, f;
      if (project(terms_.camera, width, height, p, &u, &v)) {
        fields_[terms_.edge_orientation[i]].Evaluate(v, u, &f);
        residuals[i] = sqrt_weights_[i] * (1.0 - f);
      } else {
        residuals[i] = T(sqrt_weights_[i]);
      }
    }
    return true;
  }

 private:
  const FrameTerms& terms_;
  BicubicMap fields_[2];
  std::vector<double> sqrt_weights_;
};

class NidFunctor {
 public:
  NidFunctor(const FrameTerms& terms, int bins, double scale)
      : terms_(terms), bins_(bins), scale_(scale), grey_(terms.level->grey) {
    for (const float y : terms.nid_intensity) {
      double w[4];
      const int first = spline_weights(static_cast<double>(y) * bins - 0.5, w);
      lidar_first_.push_back(first);
      for (double x : w) lidar_weights_.push_back(x);
    }
  }

  template <typename T>
  bool operator()(const T* xi, T* residual) const {
    *residual = ceres::sqrt(scale_ * nid_of(xi) + 1e-12);
    return true;
  }

  /// NID at xi (1 when fewer than 2 returns fall inside the image).
  template <typename T>
  T nid_of(const T* xi) const {
    const int width = terms_.level->grey.cols, height = terms_.level->grey.rows;
    const auto b = static_cast<size_t>(bins_);
    std::vector<T> joint(b * b, T(0.0)), grey_marginal(b, T(0.0));
    std::vector<double> lidar_marginal(b, 0.0);
    double count = 0.0;
    const PointUpdate<T> update(xi);
    for (size_t i = 0; i < terms_.nid_points.size(); ++i) {
      const Eigen::Matrix<T, 3, 1> p = update(terms_.nid_points[i]);
      T u, v, g;
      if (!project(terms_.camera, width, height, p, &u, &v)) continue;
      grey_.Evaluate(v, u, &g);
      T wg[4];
      const int first = spline_weights(T(g * double(bins_) - 0.5), wg);
      const double* wl = &lidar_weights_[4 * i];
      for (int c = 0; c < 4; ++c) {
        lidar_marginal[static_cast<size_t>(clamp_bin(lidar_first_[i] + c, bins_))] += wl[c];
      }
      for (int a = 0; a < 4; ++a) {
        const auto row = static_cast<size_t>(clamp_bin(first + a, bins_));
        grey_marginal[row] += wg[a];
        for (int c = 0; c < 4; ++c) {
          const auto col = static_cast<size_t>(clamp_bin(lidar_first_[i] + c, bins_));
          joint[row * b + col] += wg[a] * wl[c];
        }
      }
      count += 1.0;
    }
    if (count < 2.0) return T(1.0);
    const T h_joint = entropy(joint, count);
    const T h_grey = entropy(grey_marginal, count);
    double h_lidar = 0.0;
    for (const double m : lidar_marginal) {
      if (m > 0.0) h_lidar -= (m / count) * std::log(m / count);
    }
    return 2.0 - (h_grey + h_lidar) / h_joint;
  }

 private:
  template <typename T>
  static T entropy(const std::vector<T>& masses, double count) {
    T h(0.0);
    for (const T& m : masses) {
      if (real_part(m) > 1e-12) h -= (m / count) * ceres::log(m / count);
    }
    return h;
  }

  const FrameTerms& terms_;
  int bins_;
  double scale_;
  BicubicMap grey_;
  std::vector<int> lidar_first_;
  std::vector<double> lidar_weights_;
};

}  // namespace calibformer::refine::detail
