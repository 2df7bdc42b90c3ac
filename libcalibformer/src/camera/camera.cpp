#include "calibformer/camera/camera.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <ceres/jet.h>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

namespace calibformer::camera {
namespace {

/// Name, accepted coefficient counts and coefficient names of one lens model.
struct ModelSpec {
  LensModel model;
  const char* name;
  std::array<int, 3> counts;  ///< accepted coefficient counts, padded with -1
  const char* expected;       ///< the counts and names as the error message gives them
  std::array<const char*, 8> coeff_names;
};

constexpr std::array<ModelSpec, 5> kModelSpecs = {{
    {LensModel::kPinhole, "pinhole", {0, -1, -1}, "0", {}},
    {LensModel::kRadtan,
     "radtan",
     {4, 5, 8},
     "4, 5 or 8 (k1 k2 p1 p2 [k3 [k4 k5 k6]])",
     {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"}},
    {LensModel::kEquidistant,
     "equidistant",
     {4, -1, -1},
     "4 (k1 k2 k3 k4)",
     {"k1", "k2", "k3", "k4"}},
    {LensModel::kOmni, "omni", {5, -1, -1}, "5 (xi k1 k2 p1 p2)", {"xi", "k1", "k2", "p1", "p2"}},
    {LensModel::kDoubleSphere, "double_sphere", {2, -1, -1}, "2 (xi alpha)", {"xi", "alpha"}},
}};

using detail::kRadtanSearchEnd;
/// Grid steps of the field-of-view searches, absolute at first and then relative to the position.
constexpr double kRadialSearchStep = 1e-4;
constexpr double kDetSearchStep = 1e-2;
/// Azimuths sampled for the smallest Jacobian determinant at one radius before refining.
constexpr int kDetAzimuths = 32;

const ModelSpec& spec_of(LensModel model) {
  for (const ModelSpec& spec : kModelSpecs) {
    if (spec.model == model) return spec;
  }
  CALIBFORMER_CHECK(false, "unknown LensModel value ", static_cast<int>(model));
  return kModelSpecs[0];
}

void check_finite(const char* model, const std::string& field, double value) {
  if (!std::isfinite(value)) {
    throw ConfigError(str("camera model ", model, ": ", field, " is not finite (", value, ")"));
  }
}

template <typename V>
void check_positive(const char* model, const char* field, V value) {
  if (!(value > 0)) {
    throw ConfigError(str("camera model ", model, ": ", field, " must be > 0, got ", value));
  }
}

void check_coeff_count(const ModelSpec& spec, size_t count) {
  for (const int expected : spec.counts) {
    if (expected >= 0 && static_cast<size_t>(expected) == count) return;
  }
  throw ConfigError(str("camera model ", spec.name, ": ", count,
                        count == 1 ? " coefficient" : " coefficients", ", expected ",
                        spec.expected));
}

/// Largest omni xi accepted.
constexpr double kMaxOmniXi = 100.0;

/// Refuses coefficients outside the range where the model is defined.
void check_coeff_range(LensModel model, const std::vector<double>& c) {
  // Real mirrors and fisheyes have xi of 0 to a few (KITTI-360's: 2.2); a huge xi cancels the
  // axis ray's z = (xi + 1) - xi in floating point.
  if (model == LensModel::kOmni && !(c[0] >= 0 && c[0] <= kMaxOmniXi)) {
    throw ConfigError(str("camera model omni: xi must be in [0, ", kMaxOmniXi, "], got ", c[0]));
  }
  if (model == LensModel::kDoubleSphere) {
    // xi = -1 puts the second sphere's centre on the first one: md is 0 / 0 on the axis.
    if (!(c[0] > -1 && c[0] <= 1)) {
      throw ConfigError(str("camera model double_sphere: xi must be in (-1, 1], got ", c[0]));
    }
    if (!(c[1] >= 0 && c[1] < 1)) {
      throw ConfigError(str("camera model double_sphere: alpha must be in [0, 1), got ", c[1]));
    }
  }
}

void validate(const Camera& cam) {
  const ModelSpec& spec = spec_of(cam.model());
  check_positive(spec.name, "width", cam.width());
  check_positive(spec.name, "height", cam.height());
  const std::array<std::pair<const char*, double>, 5> fields = {{
      {"fx", cam.fx()},
      {"fy", cam.fy()},
      {"cx", cam.cx()},
      {"cy", cam.cy()},
      {"skew", cam.skew()},
  }};
  for (const auto& [field, value] : fields) check_finite(spec.name, field, value);
  check_positive(spec.name, "fx", cam.fx());
  check_positive(spec.name, "fy", cam.fy());
  check_coeff_count(spec, cam.coeffs().size());
  for (size_t i = 0; i < cam.coeffs().size(); ++i) {
    check_finite(spec.name, str("coefficient ", spec.coeff_names[i]), cam.coeffs()[i]);
  }
  check_coeff_range(cam.model(), cam.coeffs());
}

/// Bisects [lo, hi] (ok at lo, not at hi) down to the last point where ok holds.
template <typename Pred>
double bisect_last_ok(const Pred& ok, double lo, double hi) {
  for (int i = 0; i < 200 && hi - lo > 1e-16 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ok(mid) ? lo : hi) = mid;
  }
  return lo;
}

/// The last point of [0, end] before ok first fails, found on a grid of steps max(step,
/// step x), fine enough not to step over a turn of the low-degree polynomial maps here, and
/// refined by bisection; end when ok holds all along.
template <typename Pred>
double last_ok(const Pred& ok, double end, double step) {
  double lo = 0.0;
  while (lo < end) {
    const double hi = std::min(end, lo + step * std::max(1.0, lo));
    if (!ok(hi)) return bisect_last_ok(ok, lo, hi);
    lo = hi;
  }
  return end;
}

/// The minimum of f on [a, b] by golden-section search, for a unimodal f (an error of d in the
/// minimiser changes the minimum by O(d^2) only).
template <typename F>
double golden_min(const F& f, double a, double b) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  for (int i = 0; i < 30; ++i) {  // the interval shrinks to 1e-6 of its width
    if (fc < fd) {
      b = d, d = c, fd = fc;
      c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd;
      d = a + g * (b - a), fd = f(d);
    }
  }
  return std::min(fc, fd);
}

/// The smallest det(d md / d m) of radtan's distortion over the azimuths at radius r: the least
/// of kDetAzimuths samples, refined around it (the determinant is a low-degree trigonometric
/// polynomial of the azimuth).
double radtan_min_det(const detail::Coeffs& k, double r) {
  const auto det = [&k, r](double phi) {
    const auto j = detail::radtan_jacobian(k, r * std::cos(phi), r * std::sin(phi));
    return j[0] * j[3] - j[1] * j[2];
  };
  const double spacing = 2 * M_PI / kDetAzimuths;
  double best = INFINITY, best_phi = 0.0;
  for (int i = 0; i < kDetAzimuths; ++i) {
    const double value = det(i * spacing);
    if (value < best) best = value, best_phi = i * spacing;
  }
  return std::min(best, golden_min(det, best_phi - spacing, best_phi + spacing));
}

/// Largest radius up to which radtan's distortion is one-to-one: its radial map r radial(r)
/// increases with a positive denominator (the derivative has the sign of
/// N D + 2 r^2 (N' D - N D'), ' = d / d r^2) and, where tangential terms make the map depend on
/// the azimuth, its Jacobian determinant stays positive at every azimuth (the tangential terms
/// fold the map shortly before the radial map turns).
double radtan_max_radius(const detail::Coeffs& k, double end) {
  const auto increasing = [&k](double r) {
    const double r2 = r * r;
    const double num = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    const double den = 1 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
    const double dnum = k[0] + r2 * (2 * k[1] + 3 * r2 * k[4]);
    const double dden = k[5] + r2 * (2 * k[6] + 3 * r2 * k[7]);
    return den > 0 && num * den + 2 * r2 * (dnum * den - num * dden) > 0;
  };
  const double radial_limit = last_ok(increasing, end, kRadialSearchStep);
  if (k[2] == 0 && k[3] == 0) return radial_limit;
  return last_ok([&k](double r) { return radtan_min_det(k, r) > 0; }, radial_limit, kDetSearchStep);
}

/// Largest angle in (0, pi] up to which theta_d increases.
double equidistant_max_angle(const detail::Coeffs& k) {
  return last_ok([&k](double t) { return detail::equidistant_slope(k, t) > 0; }, M_PI,
                 kRadialSearchStep);
}

/// Largest angle off the axis that omni projects: the fold s_z = min_sz, or earlier the angle
/// at which |m| = sin(theta) / (cos(theta) + xi), increasing up to the fold, reaches max_radius.
double omni_max_angle(double xi, double min_sz, double max_radius) {
  const double fold_angle = std::acos(min_sz);
  if (std::isinf(max_radius)) return fold_angle;
  const auto inside = [&](double t) { return std::sin(t) / (std::cos(t) + xi) <= max_radius; };
  return bisect_last_ok(inside, 0.0, fold_angle);
}

}  // namespace

std::string to_string(LensModel model) { return spec_of(model).name; }

LensModel parse_lens_model(const std::string& name) {
  std::string known;
  for (const ModelSpec& spec : kModelSpecs) {
    if (name == spec.name) return spec.model;
    known += known.empty() ? spec.name : str(", ", spec.name);
  }
  throw ConfigError(str("unknown camera model '", name, "' (known: ", known, ")"));
}

Camera Camera::pinhole(const Eigen::Matrix3d& K, int width, int height) {
  if (K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1) {
    std::ostringstream k;
    k << K.format(Eigen::IOFormat(Eigen::FullPrecision, 0, " ", "; ", "", "", "[", "]"));
    throw ConfigError(
        str("camera model pinhole: K must be [fx skew cx; 0 fy cy; 0 0 1], got ", k.str()));
  }
  return make(LensModel::kPinhole, width, height, K(0, 0), K(1, 1), K(0, 2), K(1, 2), {}, K(0, 1));
}

Camera Camera::make(LensModel model,
                    int width,
                    int height,
                    double fx,
                    double fy,
                    double cx,
                    double cy,
                    const std::vector<double>& coeffs,
                    double skew) {
  Camera cam;
  cam.model_ = model;
  cam.width_ = width;
  cam.height_ = height;
  cam.fx_ = fx;
  cam.fy_ = fy;
  cam.cx_ = cx;
  cam.cy_ = cy;
  cam.skew_ = skew;
  cam.coeffs_ = coeffs;
  cam.finish();
  return cam;
}

void Camera::finish() {
  validate(*this);
  const std::vector<double>& c = coeffs_;
  k_.fill(0.0);
  switch (model_) {
    case LensModel::kPinhole:
      max_angle_rad_ = M_PI / 2;
      break;
    case LensModel::kRadtan:
      std::copy(c.begin(), c.end(), k_.begin());
      max_radius_ = radtan_max_radius(k_, kRadtanSearchEnd);
      max_angle_rad_ = std::atan(max_radius_);
      break;
    case LensModel::kEquidistant:
      std::copy(c.begin(), c.end(), k_.begin());
      max_angle_rad_ = equidistant_max_angle(k_);
      break;
    case LensModel::kOmni: {
      xi_ = c[0];
      std::copy(c.begin() + 1, c.end(), k_.begin());
      min_cos_ = -std::min(xi_, 1.0 / xi_);
      // For xi > 1 nothing projects beyond the fold s_z = -1 / xi, where |m| = 1 / sqrt(xi^2 - 1)
      // is stationary: when the distortion holds up to there, s_z alone bounds the view.
      const double end = xi_ > 1 ? 1.0 / std::sqrt(xi_ * xi_ - 1.0) : kRadtanSearchEnd;
      max_radius_ = radtan_max_radius(k_, end);
      if (xi_ > 1 && max_radius_ >= end) max_radius_ = INFINITY;
      max_angle_rad_ = omni_max_angle(xi_, min_cos_, max_radius_);
      break;
    }
    case LensModel::kDoubleSphere: {
      xi_ = c[0];
      alpha_ = c[1];
      const double w1 = alpha_ <= 0.5 ? alpha_ / (1 - alpha_) : (1 - alpha_) / alpha_;
      const double w2 = (w1 + xi_) / std::sqrt(2 * w1 * xi_ + xi_ * xi_ + 1);
      min_cos_ = -w2;
      max_angle_rad_ = std::acos(-w2);
      max_unproject_r2_ = alpha_ > 0.5 ? 1.0 / (2 * alpha_ - 1) : INFINITY;
      break;
    }
  }
  image_angle_rad_ = corner_angle_rad();
}

double Camera::corner_angle_rad() const {
  const bool tangential = (model_ == LensModel::kRadtan || model_ == LensModel::kOmni) &&
                          (k_[2] != 0.0 || k_[3] != 0.0);
  if (tangential) return max_angle_rad_;
  // The pixel rectangle maps affinely onto the normalised plane, where the distorted radius
  // (convex) peaks at a corner, and the angle grows with that radius over the field of view.
  double angle = 0.0;
  for (const double u : {-0.5, width_ - 0.5}) {
    for (const double v : {-0.5, height_ - 0.5}) {
      Eigen::Vector3d ray;
      if (!unproject(Eigen::Vector2d(u, v), &ray)) return max_angle_rad_;
      angle = std::max(angle, std::atan2(std::hypot(ray.x(), ray.y()), ray.z()));
    }
  }
  return std::min(angle, max_angle_rad_);
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d k;
  k << fx_, skew_, cx_, 0, fy_, cy_, 0, 0, 1;
  return k;
}

bool Camera::in_field_of_view(const Eigen::Vector3d& p) const {
  Eigen::Vector2d uv;
  return project(p.data(), uv.data());
}

bool Camera::project_to_image(const Eigen::Vector3d& p, Eigen::Vector2d* uv) const {
  CALIBFORMER_CHECK(uv != nullptr, "Camera::project_to_image: uv is null");
  return project(p.data(), uv->data()) && in_image(uv->x(), uv->y());
}

bool Camera::distort_radtan(const Eigen::Vector3d& p,
                            Eigen::Vector2d* md,
                            Eigen::Matrix<double, 2, 3>* dmd_dp) const {
  double mx = 0, my = 0;
  if (!detail::radtan_normalised(max_radius_, p.data(), &mx, &my)) return false;
  const auto d = detail::radtan_distort_and_jacobian(k_, mx, my, &md->x(), &md->y());
  // d md / d p = (d md / d m) (d m / d p), d m / d p = [1 0 -mx; 0 1 -my] / z.
  const double iz = 1.0 / p.z();
  for (int i = 0; i < 2; ++i) {
    const double a = d[2 * i] * iz, b = d[2 * i + 1] * iz;
    dmd_dp->row(i) << a, b, -(a * mx + b * my);
  }
  return true;
}

bool Camera::distort_omni(const Eigen::Vector3d& p,
                          Eigen::Vector2d* md,
                          Eigen::Matrix<double, 2, 3>* dmd_dp) const {
  double mx = 0, my = 0, norm = 0, den = 0;
  if (!detail::omni_normalised(xi_, min_cos_, max_radius_, p.data(), &mx, &my, &norm, &den)) {
    return false;
  }
  const auto d = detail::radtan_distort_and_jacobian(k_, mx, my, &md->x(), &md->y());
  // m = (x, y) / den with d den / d p = g = (0, 0, 1) + xi p / |p|: d m / d p = (e - m g) / den.
  const double inv_den = 1.0 / den, xi_norm = xi_ / norm;
  const Eigen::RowVector3d g(xi_norm * p.x(), xi_norm * p.y(), 1.0 + xi_norm * p.z());
  Eigen::Matrix<double, 2, 3> dm_dp;
  dm_dp.row(0) = (-mx * inv_den) * g;
  dm_dp.row(1) = (-my * inv_den) * g;
  dm_dp(0, 0) += inv_den;
  dm_dp(1, 1) += inv_den;
  dmd_dp->row(0) = d[0] * dm_dp.row(0) + d[1] * dm_dp.row(1);
  dmd_dp->row(1) = d[2] * dm_dp.row(0) + d[3] * dm_dp.row(1);
  return true;
}

bool Camera::project_through_jets(const Eigen::Vector3d& p,
                                  Eigen::Vector2d* uv,
                                  Eigen::Matrix<double, 2, 3>* jacobian) const {
  using Jet = ceres::Jet<double, 3>;
  const std::array<Jet, 3> pj = {Jet(p.x(), 0), Jet(p.y(), 1), Jet(p.z(), 2)};
  std::array<Jet, 2> uvj;
  if (!project(pj.data(), uvj.data())) return false;
  for (int r = 0; r < 2; ++r) {
    (*uv)(r) = uvj[static_cast<size_t>(r)].a;
    jacobian->row(r) = uvj[static_cast<size_t>(r)].v.transpose();
  }
  return true;
}

bool Camera::project(const Eigen::Vector3d& p,
                     Eigen::Vector2d* uv,
                     Eigen::Matrix<double, 2, 3>* jacobian) const {
  CALIBFORMER_CHECK(uv != nullptr, "Camera::project: uv is null");
  if (jacobian == nullptr) return project(p.data(), uv->data());
  // radtan and omni in closed form (jacobian_in_closed_form), the others through Jets.
  Eigen::Vector2d md;
  Eigen::Matrix<double, 2, 3> dmd_dp;
  bool ok = false;
  switch (model_) {
    case LensModel::kRadtan:
      ok = distort_radtan(p, &md, &dmd_dp);
      break;
    case LensModel::kOmni:
      ok = distort_omni(p, &md, &dmd_dp);
      break;
    default:
      return project_through_jets(p, uv, jacobian);
  }
  if (!ok) return false;
  *uv << fx_ * md.x() + skew_ * md.y() + cx_, fy_ * md.y() + cy_;
  jacobian->row(0) = fx_ * dmd_dp.row(0) + skew_ * dmd_dp.row(1);
  jacobian->row(1) = fy_ * dmd_dp.row(1);
  return true;
}

bool Camera::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const {
  CALIBFORMER_CHECK(ray != nullptr, "Camera::unproject: ray is null");
  return unproject(uv.data(), ray->data());
}

Camera Camera::scaled(double sx, double sy, int new_width, int new_height) const {
  CALIBFORMER_CHECK(std::isfinite(sx) && std::isfinite(sy) && sx > 0 && sy > 0,
                    "Camera::scaled: scales must be finite and > 0, got ", sx, ", ", sy);
  return make(model_, new_width, new_height, sx * fx_, sy * fy_, sx * (cx_ + 0.5) - 0.5,
              sy * (cy_ + 0.5) - 0.5, coeffs_, sx * skew_);
}

std::string Camera::describe() const {
  std::ostringstream out;
  out << to_string(model_) << " " << width_ << "x" << height_ << " fx=" << fx_ << " fy=" << fy_
      << " cx=" << cx_ << " cy=" << cy_;
  if (skew_ != 0) out << " skew=" << skew_;
  size_t first_k = 0;
  if (model_ == LensModel::kOmni || model_ == LensModel::kDoubleSphere) {
    out << " xi=" << coeffs_[0];
    first_k = 1;
  }
  if (model_ == LensModel::kDoubleSphere) {
    out << " alpha=" << coeffs_[1];
  } else if (model_ != LensModel::kPinhole) {
    out << " k=[";
    for (size_t i = first_k; i < coeffs_.size(); ++i) {
      out << (i > first_k ? ", " : "") << coeffs_[i];
    }
    out << "]";
  }
  return out.str();
}

bool Camera::operator==(const Camera& other) const {
  return model_ == other.model_ && width_ == other.width_ && height_ == other.height_ &&
         fx_ == other.fx_ && fy_ == other.fy_ && cx_ == other.cx_ && cy_ == other.cy_ &&
         skew_ == other.skew_ && coeffs_ == other.coeffs_;
}

}  // namespace calibformer::camera
