#pragma once
/// @file The template definitions of Camera::project and Camera::unproject (included at the end
/// of camera.h; formulas in its file comment).
///
/// T is double or a ceres::Jet. The arithmetic uses the functions that ADL finds for both
/// (sqrt, atan2, sin, cos) and every decision looks at values only (value_of), so this header
/// needs no Ceres include. The iterative inverses run Newton's method on doubles and end with
/// one Newton step in T from the converged solution: that step keeps the value and gives the
/// exact first derivatives (implicit function theorem) without differentiating the iterations.
/// The distortion polynomials are evaluated on a Jet's value, and their derivatives applied to
/// its derivative part by the chain rule (first_order): the same values as the Jet arithmetic,
/// at a fraction of its cost.
#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>

namespace calibformer::camera {
namespace detail {

using Coeffs = std::array<double, 8>;

/// Newton's method stops once a step is below this times (1 + |x|): machine precision.
constexpr double kNewtonStepTol = 1e-15;
constexpr int kNewtonMaxIter = 20;
/// A Newton solution counts as converged when its residual (in normalised coordinates) is
/// below this times (1 + |target|), i.e. about 1e-9 px for focal lengths up to 1000 px.
constexpr double kNewtonResidualTol = 1e-12;
/// Below this squared ratio off the optical axis the angle equals the ratio to double precision;
/// the series used there avoids sqrt(0), whose derivative a Jet cannot carry.
constexpr double kAxisTol2 = 1e-16;
/// radtan's distortion is searched up to |m| = 1e3 (89.94 deg off the axis) for the field of
/// view; a map still one-to-one there is taken as valid up to it.
constexpr double kRadtanSearchEnd = 1e3;

/// The value of a double or of a ceres::Jet (its member `a`).
inline double value_of(double x) { return x; }
template <typename J>
double value_of(const J& jet) {
  return jet.a;
}

/// x^2 + y^2 of the values of x and y (for a test: no derivatives computed).
template <typename T>
double squared_norm_of(const T& x, const T& y) {
  const double a = value_of(x), b = value_of(y);
  return a * a + b * b;
}

/// f(x) to first order, from f's value and slope at x's value: for a Jet, value f with
/// derivatives slope * x.v; for a double, f.
template <typename T>
T first_order(const T& x, double f, double slope) {
  if constexpr (std::is_same_v<T, double>) {
    return f;
  } else {
    T out = x;
    out.a = f;
    out.v *= slope;
    return out;
  }
}

/// A map of (x, y) to first order, from its values (fx, fy) and its Jacobian j (row-major 2x2)
/// at (x, y)'s values.
template <typename T>
void first_order(const T& x,
                 const T& y,
                 double fx,
                 double fy,
                 const std::array<double, 4>& j,
                 T* out_x,
                 T* out_y) {
  if constexpr (std::is_same_v<T, double>) {
    *out_x = fx;
    *out_y = fy;
  } else {
    T ox = x, oy = y;
    ox.a = fx;
    ox.v = j[0] * x.v + j[1] * y.v;
    oy.a = fy;
    oy.v = j[2] * x.v + j[3] * y.v;
    *out_x = ox;
    *out_y = oy;
  }
}

/// Whether radtan's rational terms k4..k6 are used. Without them (the common case) the radial
/// factor's denominator is exactly 1, and the division, the costliest operation of a
/// projection, is skipped: the same values.
inline bool radtan_rational(const Coeffs& k) { return k[5] != 0 || k[6] != 0 || k[7] != 0; }

/// radtan's radial factor (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3), with
/// k = (k1 k2 p1 p2 k3 k4 k5 k6); omni uses it with k3..k6 = 0.
inline double radtan_radial(const Coeffs& k, double r2) {
  const double num = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  if (!radtan_rational(k)) return num;
  const double den = 1 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
  return num / den;
}

/// radtan's distortion of m with the radial factor at m given.
inline void radtan_distort_with(
    const Coeffs& k, double mx, double my, double radial, double* mdx, double* mdy) {
  const double r2 = mx * mx + my * my;
  const double mxy = mx * my;
  *mdx = mx * radial + 2.0 * k[2] * mxy + k[3] * (r2 + 2 * mx * mx);
  *mdy = my * radial + k[2] * (r2 + 2 * my * my) + 2.0 * k[3] * mxy;
}

/// radtan's distortion of normalised coordinates m (doubles) to distorted ones md.
inline void radtan_distort(const Coeffs& k, double mx, double my, double* mdx, double* mdy) {
  radtan_distort_with(k, mx, my, radtan_radial(k, mx * mx + my * my), mdx, mdy);
}

/// The radial factor at r2 and its derivative with respect to r2.
inline void radtan_radial_and_slope(const Coeffs& k, double r2, double* radial, double* slope) {
  const double num = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  const double dnum = k[0] + r2 * (2 * k[1] + 3 * r2 * k[4]);
  if (!radtan_rational(k)) {
    *radial = num;
    *slope = dnum;
    return;
  }
  const double den = 1 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
  const double dden = k[5] + r2 * (2 * k[6] + 3 * r2 * k[7]);
  *radial = num / den;
  *slope = (dnum * den - num * dden) / (den * den);
}

/// d md / d m of radtan_distort at m, row-major, from the radial factor and its slope at m.
inline std::array<double, 4> radtan_jacobian(
    const Coeffs& k, double mx, double my, double radial, double slope) {
  const double cross = 2 * mx * my * slope + 2 * k[2] * mx + 2 * k[3] * my;
  return {radial + 2 * mx * mx * slope + 2 * k[2] * my + 6 * k[3] * mx, cross, cross,
          radial + 2 * my * my * slope + 6 * k[2] * my + 2 * k[3] * mx};
}

/// d md / d m of radtan_distort at m, row-major.
inline std::array<double, 4> radtan_jacobian(const Coeffs& k, double mx, double my) {
  double radial = 0, slope = 0;
  radtan_radial_and_slope(k, mx * mx + my * my, &radial, &slope);
  return radtan_jacobian(k, mx, my, radial, slope);
}

/// radtan_distort of m (doubles) and its d md / d m (radtan_jacobian), the radial factor
/// computed once for both.
inline std::array<double, 4> radtan_distort_and_jacobian(
    const Coeffs& k, double mx, double my, double* mdx, double* mdy) {
  double radial = 0, slope = 0;
  radtan_radial_and_slope(k, mx * mx + my * my, &radial, &slope);
  radtan_distort_with(k, mx, my, radial, mdx, mdy);
  return radtan_jacobian(k, mx, my, radial, slope);
}

/// radtan_distort for a double or a Jet (its derivatives through radtan_jacobian).
template <typename T>
void radtan_distort(const Coeffs& k, const T& mx, const T& my, T* mdx, T* mdy) {
  const double x = value_of(mx), y = value_of(my);
  double dx = 0, dy = 0;
  const std::array<double, 4> d = radtan_distort_and_jacobian(k, x, y, &dx, &dy);
  first_order(mx, my, dx, dy, d, mdx, mdy);
}

/// Solves f(x) = target for x in [lo, hi], where f increases and f(lo) <= target <= f(hi), by
/// Newton's method kept inside a shrinking bracket (bisection where a step would leave it).
/// f_df(x, &f, &df) evaluates f and its derivative.
template <typename F>
double solve_increasing(const F& f_df, double target, double lo, double hi) {
  double x = std::clamp(target, lo, hi);
  for (int i = 0; i < 200; ++i) {
    double f = 0, df = 0;
    f_df(x, &f, &df);
    const double residual = f - target;
    if (residual == 0) return x;
    (residual > 0 ? hi : lo) = x;
    const bool newton_ok = df > 0;
    const double newton = newton_ok ? x - residual / df : x;
    if (newton_ok && std::abs(newton - x) <= kNewtonStepTol * (1 + std::abs(x))) return newton;
    x = newton_ok && newton > lo && newton < hi ? newton : 0.5 * (lo + hi);
    if (hi - lo <= kNewtonStepTol * (1 + std::abs(x))) return x;
  }
  return x;
}

/// Starting point for radtan_undistort: m along md at the radius in [0, search_radius] whose
/// radial map gives |md| (the exact solution when there is no tangential distortion).
inline void radtan_initial_guess(
    const Coeffs& k, double search_radius, double mdx, double mdy, double* mx, double* my) {
  *mx = mdx;
  *my = mdy;
  const double rho = std::hypot(mdx, mdy);
  if (rho == 0) return;
  const auto f_df = [&k](double r, double* f, double* df) {
    double radial = 0, slope = 0;
    radtan_radial_and_slope(k, r * r, &radial, &slope);
    *f = r * radial;
    *df = radial + 2 * r * r * slope;
  };
  double f_max = 0, df_max = 0;
  f_df(search_radius, &f_max, &df_max);
  const double r = rho < f_max ? solve_increasing(f_df, rho, 0.0, search_radius) : search_radius;
  *mx = mdx * r / rho;
  *my = mdy * r / rho;
}

/// Solves radtan_distort(m) = md for m by Newton's method, starting in [0, search_radius]
/// (finite; where the radial map increases). False when it does not converge or the solution
/// lies beyond max_radius (outside the valid field of view).
inline bool radtan_undistort(const Coeffs& k,
                             double max_radius,
                             double search_radius,
                             double mdx,
                             double mdy,
                             double* mx,
                             double* my) {
  radtan_initial_guess(k, search_radius, mdx, mdy, mx, my);
  for (int i = 0; i < kNewtonMaxIter; ++i) {
    double ex = 0, ey = 0;
    radtan_distort(k, *mx, *my, &ex, &ey);
    ex -= mdx;
    ey -= mdy;
    const auto j = radtan_jacobian(k, *mx, *my);
    const double det = j[0] * j[3] - j[1] * j[2];
    if (!(std::abs(det) > 0)) return false;
    const double sx = (j[3] * ex - j[1] * ey) / det, sy = (j[0] * ey - j[2] * ex) / det;
    *mx -= sx;
    *my -= sy;
    if (std::hypot(sx, sy) <= kNewtonStepTol * (1 + std::hypot(*mx, *my))) break;
  }
  double ex = 0, ey = 0;
  radtan_distort(k, *mx, *my, &ex, &ey);
  const double residual = std::hypot(ex - mdx, ey - mdy);
  return residual <= kNewtonResidualTol * (1 + std::hypot(mdx, mdy)) &&
         std::hypot(*mx, *my) <= max_radius;
}

/// One Newton step in T from the converged doubles m toward md: the value stays m and the
/// derivatives become d m / d md = J(m)^-1.
template <typename T>
void radtan_newton_step(
    const Coeffs& k, double mx, double my, const T& mdx, const T& mdy, T* out_x, T* out_y) {
  double ex = 0, ey = 0;
  radtan_distort(k, mx, my, &ex, &ey);
  const auto j = radtan_jacobian(k, mx, my);
  const double det = j[0] * j[3] - j[1] * j[2];
  const T rx = mdx - T(ex), ry = mdy - T(ey);
  *out_x = T(mx) + (T(j[3]) * rx - T(j[1]) * ry) / T(det);
  *out_y = T(my) + (T(j[0]) * ry - T(j[2]) * rx) / T(det);
}

/// theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8), k = (k1 k2 k3 k4).
inline double equidistant_theta_d(const Coeffs& k, double theta) {
  const double t2 = theta * theta;
  return theta * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}

/// d theta_d / d theta.
inline double equidistant_slope(const Coeffs& k, double theta) {
  const double t2 = theta * theta;
  return 1 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])));
}

/// equidistant_theta_d for a double or a Jet (its derivatives through equidistant_slope).
template <typename T>
T equidistant_theta_d(const Coeffs& k, const T& theta) {
  const double t = value_of(theta);
  return first_order(theta, equidistant_theta_d(k, t), equidistant_slope(k, t));
}

template <typename T>
bool project_pinhole(const T* p, T* mx, T* my) {
  if (!(value_of(p[2]) > 0)) return false;
  *mx = p[0] / p[2];
  *my = p[1] / p[2];
  return true;
}

/// radtan's normalised coordinates m = (x, y) / z; false behind the camera or beyond its
/// field of view (|m| > max_radius).
template <typename T>
bool radtan_normalised(double max_radius, const T* p, T* mx, T* my) {
  return project_pinhole(p, mx, my) && squared_norm_of(*mx, *my) <= max_radius * max_radius;
}

template <typename T>
bool project_radtan(const Coeffs& k, double max_radius, const T* p, T* mdx, T* mdy) {
  T mx(0), my(0);
  if (!radtan_normalised(max_radius, p, &mx, &my)) return false;
  radtan_distort(k, mx, my, mdx, mdy);
  return true;
}

template <typename T>
bool project_equidistant(const Coeffs& k, double max_angle, const T* p, T* mdx, T* mdy) {
  using std::atan2;
  using std::sqrt;
  const T r2 = p[0] * p[0] + p[1] * p[1];
  const double z = value_of(p[2]);
  if (z > 0 && value_of(r2) < kAxisTol2 * z * z) {
    // theta / r = (1 - t^2 / 3) / z and theta^2 = t^2 (t = r / z) to double precision here.
    const T t2 = r2 / (p[2] * p[2]);
    const T scale = (T(1) + T(k[0] - 1.0 / 3.0) * t2) / p[2];
    *mdx = scale * p[0];
    *mdy = scale * p[1];
    return true;
  }
  if (!(value_of(r2) > 0)) return false;  // behind on the axis (or p = 0): no azimuth
  const T r = sqrt(r2);
  const T theta = atan2(r, p[2]);
  if (!(value_of(theta) <= max_angle)) return false;
  const T scale = equidistant_theta_d(k, theta) / r;
  *mdx = scale * p[0];
  *mdy = scale * p[1];
  return true;
}

/// omni's normalised coordinates m = s_xy / (s_z + xi) with s = p / |p|, with |p| and the
/// denominator den = z + xi |p| of m = (x, y) / den; false outside its field of view
/// (s_z <= min_sz, or |m| > max_radius).
template <typename T>
bool omni_normalised(
    double xi, double min_sz, double max_radius, const T* p, T* mx, T* my, T* norm, T* den) {
  using std::sqrt;
  const T norm2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
  if (!(value_of(norm2) > 0)) return false;
  *norm = sqrt(norm2);
  if (!(value_of(p[2]) > min_sz * value_of(*norm))) return false;
  *den = p[2] + T(xi) * *norm;
  *mx = p[0] / *den;
  *my = p[1] / *den;
  return squared_norm_of(*mx, *my) <= max_radius * max_radius;
}

template <typename T>
bool project_omni(
    const Coeffs& k, double xi, double min_sz, double max_radius, const T* p, T* mdx, T* mdy) {
  T mx(0), my(0), norm(0), den(0);
  if (!omni_normalised(xi, min_sz, max_radius, p, &mx, &my, &norm, &den)) return false;
  radtan_distort(k, mx, my, mdx, mdy);
  return true;
}

template <typename T>
bool project_double_sphere(double xi, double alpha, double min_cos, const T* p, T* mdx, T* mdy) {
  using std::sqrt;
  const T xy2 = p[0] * p[0] + p[1] * p[1];
  const T d1_sq = xy2 + p[2] * p[2];
  if (!(value_of(d1_sq) > 0)) return false;
  const T d1 = sqrt(d1_sq);
  if (!(value_of(p[2]) > min_cos * value_of(d1))) return false;  // Usenko 2018, eq. 45
  const T zs = T(xi) * d1 + p[2];
  const T d2 = sqrt(xy2 + zs * zs);
  const T den = T(alpha) * d2 + T(1 - alpha) * zs;
  if (!(value_of(den) > 0)) return false;
  *mdx = p[0] / den;
  *mdy = p[1] / den;
  return true;
}

template <typename T>
bool unproject_radtan(const Coeffs& k, double max_radius, const T& mdx, const T& mdy, T* ray) {
  double mx = 0, my = 0;
  if (!radtan_undistort(k, max_radius, max_radius, value_of(mdx), value_of(mdy), &mx, &my)) {
    return false;
  }
  radtan_newton_step(k, mx, my, mdx, mdy, &ray[0], &ray[1]);
  ray[2] = T(1);
  return true;
}

template <typename T>
bool unproject_equidistant(const Coeffs& k, double max_angle, const T& mdx, const T& mdy, T* ray) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T rho2 = mdx * mdx + mdy * mdy;
  if (value_of(rho2) < kAxisTol2) {  // theta = rho and sin(theta) / rho = 1 to double precision
    ray[0] = mdx;
    ray[1] = mdy;
    ray[2] = T(1) - rho2 / T(2);
    return true;
  }
  const double rho = std::sqrt(value_of(rho2));
  if (!(rho <= equidistant_theta_d(k, max_angle))) return false;  // beyond the image circle
  const auto f_df = [&k](double t, double* f, double* df) {
    *f = equidistant_theta_d(k, t);
    *df = equidistant_slope(k, t);
  };
  const double theta0 = solve_increasing(f_df, rho, 0.0, max_angle);
  const double slope = equidistant_slope(k, theta0);
  const double residual = equidistant_theta_d(k, theta0) - rho;
  if (!(std::abs(residual) <= kNewtonResidualTol * (1 + rho)) || !(slope > 0)) return false;
  const T rho_t = sqrt(rho2);
  const T theta = T(theta0) + (rho_t - T(equidistant_theta_d(k, theta0))) / T(slope);
  const T scale = sin(theta) / rho_t;
  ray[0] = scale * mdx;
  ray[1] = scale * mdy;
  ray[2] = cos(theta);
  return true;
}

template <typename T>
bool unproject_omni(const Coeffs& k,
                    double xi,
                    double min_sz,
                    double max_radius,
                    const T& mdx,
                    const T& mdy,
                    T* ray) {
  using std::sqrt;
  // For xi > 1 nothing lies beyond the fold |m| = 1 / sqrt(xi^2 - 1) (max_radius may be infinite).
  const double fold_radius = xi > 1 ? 1 / std::sqrt(xi * xi - 1) : kRadtanSearchEnd;
  const double search_radius = std::min(max_radius, fold_radius);
  double mx0 = 0, my0 = 0;
  if (!radtan_undistort(k, max_radius, search_radius, value_of(mdx), value_of(mdy), &mx0, &my0)) {
    return false;
  }
  T mx(0), my(0);
  radtan_newton_step(k, mx0, my0, mdx, mdy, &mx, &my);
  const T r2 = mx * mx + my * my;
  const T disc = T(1) + T(1 - xi * xi) * r2;
  if (!(value_of(disc) > 0)) return false;              // beyond the fold of xi > 1
  const T lambda = (T(xi) + sqrt(disc)) / (T(1) + r2);  // s = (lambda m, lambda - xi), |s| = 1
  ray[0] = lambda * mx;
  ray[1] = lambda * my;
  ray[2] = lambda - T(xi);
  return value_of(ray[2]) > min_sz;
}

template <typename T>
bool unproject_double_sphere(
    double xi, double alpha, double min_cos, double max_r2, const T& mx, const T& my, T* ray) {
  using std::sqrt;
  const T r2 = mx * mx + my * my;
  if (!(value_of(r2) <= max_r2)) return false;
  const T a = T(1) - T(2 * alpha - 1) * r2;
  const T mz = (T(1) - T(alpha * alpha) * r2) / (T(alpha) * sqrt(a) + T(1 - alpha));
  const T b = mz * mz + T(1 - xi * xi) * r2;
  if (!(value_of(b) >= 0)) return false;
  const T scale = (mz * T(xi) + sqrt(b)) / (mz * mz + r2);
  ray[0] = scale * mx;
  ray[1] = scale * my;
  ray[2] = scale * mz - T(xi);
  return value_of(ray[2]) > min_cos;  // the projection's domain, eq. 45
}

}  // namespace detail

template <typename T>
bool Camera::project(const T* p, T* uv) const {
  T mx(0), my(0);
  bool ok = false;
  switch (model_) {
    case LensModel::kPinhole:
      ok = detail::project_pinhole(p, &mx, &my);
      break;
    case LensModel::kRadtan:
      ok = detail::project_radtan(k_, max_radius_, p, &mx, &my);
      break;
    case LensModel::kEquidistant:
      ok = detail::project_equidistant(k_, max_angle_rad_, p, &mx, &my);
      break;
    case LensModel::kOmni:
      ok = detail::project_omni(k_, xi_, min_cos_, max_radius_, p, &mx, &my);
      break;
    case LensModel::kDoubleSphere:
      ok = detail::project_double_sphere(xi_, alpha_, min_cos_, p, &mx, &my);
      break;
  }
  if (!ok) return false;
  uv[0] = T(fx_) * mx + T(skew_) * my + T(cx_);
  uv[1] = T(fy_) * my + T(cy_);
  return true;
}

template <typename T>
bool Camera::unproject(const T* uv, T* ray) const {
  using std::sqrt;
  const T my = (uv[1] - T(cy_)) / T(fy_);
  const T mx = (uv[0] - T(cx_) - T(skew_) * my) / T(fx_);
  bool ok = false;
  switch (model_) {
    case LensModel::kPinhole:
      ray[0] = mx;
      ray[1] = my;
      ray[2] = T(1);
      ok = true;
      break;
    case LensModel::kRadtan:
      ok = detail::unproject_radtan(k_, max_radius_, mx, my, ray);
      break;
    case LensModel::kEquidistant:
      ok = detail::unproject_equidistant(k_, max_angle_rad_, mx, my, ray);
      break;
    case LensModel::kOmni:
      ok = detail::unproject_omni(k_, xi_, min_cos_, max_radius_, mx, my, ray);
      break;
    case LensModel::kDoubleSphere:
      ok = detail::unproject_double_sphere(xi_, alpha_, min_cos_, max_unproject_r2_, mx, my, ray);
      break;
  }
  if (!ok) return false;
  // The formulas give unit rays in exact arithmetic; normalising removes their rounding.
  const T norm = sqrt(ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]);
  for (int i = 0; i < 3; ++i) ray[i] /= norm;
  return true;
}

}  // namespace calibformer::camera
