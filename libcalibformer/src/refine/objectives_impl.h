#pragma once
// Templated residual functors of refine/objectives.h.
#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

#include <ceres/jet.h>
#include <ceres/rotation.h>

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

/// Whether pixel (u, v) lies in a width x height image (pixel centres at integers).
inline bool in_image(double u, double v, int width, int height) {
  return u >= -0.5 && u < width - 0.5 && v >= -0.5 && v < height - 0.5;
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
  return in_image(real_part(*u), real_part(*v), width, height);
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

/// Points moved by exp(xi) and projected, with the derivatives d u / d xi and d v / d xi: the
/// values of PointUpdate and project on Jets to the bit (the same operations on the values), the
/// derivatives in closed form, d (u, v) / d p times d p / d xi = [I | (d R / d phi_k) q].
class MovedProjection {
 public:
  MovedProjection(const camera::Camera& camera, int width, int height, const double* xi)
      : camera_(camera), width_(width), height_(height), t_{xi[0], xi[1], xi[2]} {
    // R on a Jet of the angles: the operations of PointUpdate<Jet<double, 6>> on the values.
    using Jet3 = ceres::Jet<double, 3>;
    const Jet3 phi[3] = {Jet3(xi[3], 0), Jet3(xi[4], 1), Jet3(xi[5], 2)};
    Jet3 R[9];
    ceres::AngleAxisToRotationMatrix(phi, ceres::RowMajorAdapter3x3(R));
    for (int k = 0; k < 9; ++k) {
      R_[k] = R[k].a;
      for (int j = 0; j < 3; ++j) dR_[j][k] = R[k].v[j];
    }
  }

  /// The pixel of q (camera frame of the terms' pose) and its derivatives; false where project()
  /// on Jets is false.
  bool operator()(
      const Eigen::Vector3d& q, double* u, double* v, double du[6], double dv[6]) const {
    const Eigen::Vector3d p(R_[0] * q.x() + R_[1] * q.y() + R_[2] * q.z() + t_[0],
                            R_[3] * q.x() + R_[4] * q.y() + R_[5] * q.z() + t_[1],
                            R_[6] * q.x() + R_[7] * q.y() + R_[8] * q.z() + t_[2]);
    Eigen::Matrix<double, 2, 3> d;  // d (u, v) / d p
    if (!pixel(p, u, v, &d)) return false;
    for (int i = 0; i < 3; ++i) {
      du[i] = d(0, i);
      dv[i] = d(1, i);
    }
    for (int j = 0; j < 3; ++j) {  // d p / d phi_j = (d R / d phi_j) q
      const double* dR = dR_[j];
      const Eigen::Vector3d dp(dR[0] * q.x() + dR[1] * q.y() + dR[2] * q.z(),
                               dR[3] * q.x() + dR[4] * q.y() + dR[5] * q.z(),
                               dR[6] * q.x() + dR[7] * q.y() + dR[8] * q.z());
      du[3 + j] = d.row(0).dot(dp);
      dv[3 + j] = d.row(1).dot(dp);
    }
    return in_image(*u, *v, width_, height_);
  }

 private:
  /// project()'s value of p on Jets, and d (u, v) / d p.
  bool pixel(const Eigen::Vector3d& p, double* u, double* v, Eigen::Matrix<double, 2, 3>* d) const {
    if (camera_.is_pinhole()) {
      if (!(p.z() > 1e-3)) return false;
      const double iz = 1.0 / p.z();  // a Jet's quotient: the numerator times 1 / z
      const double nu = camera_.fx() * p.x() + camera_.skew() * p.y(), nv = camera_.fy() * p.y();
      *u = nu * iz + camera_.cx();
      *v = nv * iz + camera_.cy();
      *d << camera_.fx() * iz, camera_.skew() * iz, -nu * iz * iz, 0.0, camera_.fy() * iz,
          -nv * iz * iz;
      return true;
    }
    if (!(p.squaredNorm() > 1e-6)) return false;
    if (camera_.jacobian_in_closed_form()) {
      Eigen::Vector2d uv;
      if (!camera_.project(p, &uv, d)) return false;
      *u = uv.x();
      *v = uv.y();
      return true;
    }
    using Jet3 = ceres::Jet<double, 3>;
    const Jet3 pj[3] = {Jet3(p.x(), 0), Jet3(p.y(), 1), Jet3(p.z(), 2)};
    Jet3 uv[2];
    if (!camera_.project(pj, uv)) return false;
    *u = uv[0].a;
    *v = uv[1].a;
    d->row(0) = uv[0].v.transpose();
    d->row(1) = uv[1].v.transpose();
    return true;
  }

  const camera::Camera& camera_;
  int width_, height_;
  double R_[9];      ///< row-major
  double dR_[3][9];  ///< d R / d phi_j, row-major
  double t_[3];
};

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

  /// The residuals at xi, as operator() on Jets gives them (the same values to the bit), and
  /// their Jacobian (one row of 6 a residual) in closed form (MovedProjection).
  void residuals_and_jacobian(const double* xi, double* residuals, double* jacobian) const {
    const int width = terms_.level->grey.cols, height = terms_.level->grey.rows;
    const MovedProjection moved(terms_.camera, width, height, xi);
    for (size_t i = 0; i < terms_.edge_points.size(); ++i) {
      double* row = jacobian + 6 * i;
      double u = 0, v = 0, du[6], dv[6];
      if (!moved(terms_.edge_points[i], &u, &v, du, dv)) {
        residuals[i] = sqrt_weights_[i];
        std::fill(row, row + 6, 0.0);
        continue;
      }
      double f = 0, dfdv = 0, dfdu = 0;
      fields_[terms_.edge_orientation[i]].evaluate(v, u, &f, &dfdv, &dfdu);
      residuals[i] = sqrt_weights_[i] * (1.0 - f);
      for (int k = 0; k < 6; ++k) row[k] = -sqrt_weights_[i] * (dfdv * dv[k] + dfdu * du[k]);
    }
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
      add_return(i, first, wg, &joint, &grey_marginal, &lidar_marginal);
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

  /// NID at xi, as nid_of on Jets gives it (the same value to the bit), and its gradient
  /// d NID / d xi (6 values). The derivative is taken through each return's grey value in
  /// closed form: d NID / d g_i = sum over its bins of d NID / d (bin mass) times d (its spline
  /// weight) / d g_i, chained onto d g_i / d xi (MovedProjection), instead of carrying six
  /// derivatives through every histogram bin (docs/experiments/refine_closed_form_jacobians.md).
  double nid_with_gradient(const double* xi, double* gradient) const {
    std::fill(gradient, gradient + 6, 0.0);
    Histograms h(static_cast<size_t>(bins_));
    const std::vector<GreySample> seen = grey_samples(xi, &h);
    if (h.count < 2.0) return 1.0;
    const double h_joint = entropy_as_on_jets(h.joint, h.count);
    const double h_grey = entropy_as_on_jets(h.grey, h.count);
    double h_lidar = 0.0;
    for (const double m : h.lidar) {
      if (m > 0.0) h_lidar -= (m / h.count) * std::log(m / h.count);
    }
    // d NID / d H_joint and d NID / d H_grey, onto each bin's mass.
    const double by_joint = (h_grey + h_lidar) / (h_joint * h_joint);
    const double by_grey = -1.0 / h_joint;
    std::vector<double> d_joint(h.joint.size()), d_grey(h.grey.size());
    for (size_t k = 0; k < h.joint.size(); ++k) {
      d_joint[k] = by_joint * entropy_slope(h.joint[k], h.count);
    }
    for (size_t k = 0; k < h.grey.size(); ++k) {
      d_grey[k] = by_grey * entropy_slope(h.grey[k], h.count);
    }
    for (const GreySample& g : seen) {
      const double d_nid_d_g = grey_slope(g, d_joint, d_grey);
      for (int k = 0; k < 6; ++k) gradient[k] += d_nid_d_g * g.dg[k];
    }
    return 2.0 - (h_grey + h_lidar) * (1.0 / h_joint);  // a Jet's quotient, as nid_of's
  }

 private:
  /// The three histograms of nid_of on doubles, and how many returns fell inside the image.
  struct Histograms {
    explicit Histograms(size_t b) : joint(b * b, 0.0), grey(b, 0.0), lidar(b, 0.0) {}
    std::vector<double> joint, grey, lidar;
    double count = 0.0;
  };

  /// A return inside the image: its LiDAR index, its grey value's first bin, the slopes of its
  /// four grey weights d w / d g, and d g / d xi.
  struct GreySample {
    size_t i = 0;
    int first = 0;
    double dw_dg[4] = {};
    double dg[6] = {};
  };

  /// Projects every return at xi (MovedProjection: nid_of's values on Jets), adds it to the
  /// histograms in the same order as nid_of, and returns those inside the image.
  std::vector<GreySample> grey_samples(const double* xi, Histograms* h) const {
    const int width = terms_.level->grey.cols, height = terms_.level->grey.rows;
    const MovedProjection moved(terms_.camera, width, height, xi);
    std::vector<GreySample> seen;
    seen.reserve(terms_.nid_points.size());
    for (size_t i = 0; i < terms_.nid_points.size(); ++i) {
      double u = 0, v = 0, du[6], dv[6];
      if (!moved(terms_.nid_points[i], &u, &v, du, dv)) continue;
      double g = 0, dgdv = 0, dgdu = 0;
      grey_.evaluate(v, u, &g, &dgdv, &dgdu);
      GreySample s;
      s.i = i;
      for (int k = 0; k < 6; ++k) s.dg[k] = dgdv * dv[k] + dgdu * du[k];
      // The weights on a Jet of the bin coordinate: nid_of's values to the bit, and their slopes.
      using Jet1 = ceres::Jet<double, 1>;
      Jet1 w1[4];
      s.first = spline_weights(Jet1(g * double(bins_) - 0.5, 0), w1);
      double wg[4];
      for (int a = 0; a < 4; ++a) {
        wg[a] = w1[a].a;
        s.dw_dg[a] = w1[a].v[0] * double(bins_);
      }
      add_return(i, s.first, wg, &h->joint, &h->grey, &h->lidar);
      h->count += 1.0;
      seen.push_back(s);
    }
    return seen;
  }

  /// Adds return i to the histograms: its LiDAR weights to the LiDAR marginal, its grey weights
  /// wg (of the bins from `first`) to the grey marginal, and their products to the joint one.
  template <typename T>
  void add_return(size_t i,
                  int first,
                  const T wg[4],
                  std::vector<T>* joint,
                  std::vector<T>* grey,
                  std::vector<double>* lidar) const {
    const auto b = static_cast<size_t>(bins_);
    const double* wl = &lidar_weights_[4 * i];
    for (int c = 0; c < 4; ++c) {
      (*lidar)[static_cast<size_t>(clamp_bin(lidar_first_[i] + c, bins_))] += wl[c];
    }
    for (int a = 0; a < 4; ++a) {
      const auto row = static_cast<size_t>(clamp_bin(first + a, bins_));
      (*grey)[row] += wg[a];
      for (int c = 0; c < 4; ++c) {
        const auto col = static_cast<size_t>(clamp_bin(lidar_first_[i] + c, bins_));
        (*joint)[row * b + col] += wg[a] * wl[c];
      }
    }
  }

  /// d NID / d g of one return: its four grey weights' slopes against the slopes of the bins
  /// they add to.
  double grey_slope(const GreySample& g,
                    const std::vector<double>& d_joint,
                    const std::vector<double>& d_grey) const {
    const auto b = static_cast<size_t>(bins_);
    const double* wl = &lidar_weights_[4 * g.i];
    double slope = 0.0;
    for (int a = 0; a < 4; ++a) {
      const auto row = static_cast<size_t>(clamp_bin(g.first + a, bins_));
      double by_mass = d_grey[row];
      for (int c = 0; c < 4; ++c) {
        const auto col = static_cast<size_t>(clamp_bin(lidar_first_[g.i] + c, bins_));
        by_mass += wl[c] * d_joint[row * b + col];
      }
      slope += g.dw_dg[a] * by_mass;
    }
    return slope;
  }

  /// d H / d m of one bin's term -(m / n) log(m / n) of the entropy (0 where entropy skips it).
  static double entropy_slope(double m, double count) {
    return m > 1e-12 ? -(std::log(m / count) + 1.0) / count : 0.0;
  }

  /// entropy() as its Jet form computes the value: a Jet divided by a number is multiplied by
  /// its inverse.
  static double entropy_as_on_jets(const std::vector<double>& masses, double count) {
    const double inverse = 1.0 / count;
    double h = 0.0;
    for (const double m : masses) {
      if (m > 1e-12) h -= (m * inverse) * std::log(m * inverse);
    }
    return h;
  }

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
