#pragma once
/// @file A camera as one value: its lens model, intrinsics and image size (docs/cameras.md).
///
/// Frames and pixels: a point p = (x, y, z) in the camera frame (x right, y down, z forward)
/// projects to pixel (u, v) with pixel centres at integer coordinates, as K and OpenCV use; a
/// pixel (u, v) is in the image when -0.5 <= u < width - 0.5 and -0.5 <= v < height - 0.5.
/// Every model maps normalised coordinates (mx, my) to pixels the same way:
///   u = fx mx + skew my + cx,   v = fy my + cy.
///
/// Models and their coefficients (`coeffs`, in this order):
/// | model         | coeffs                      | as in                                       |
/// |---------------|-----------------------------|---------------------------------------------|
/// | pinhole       | (none)                      | KITTI's rectified cameras                   |
/// | radtan        | k1 k2 p1 p2 [k3 [k4 k5 k6]] | OpenCV projectPoints; ROS plumb_bob (5),    |
/// |               |                             | rational_polynomial (8)                     |
/// | equidistant   | k1 k2 k3 k4                 | OpenCV cv::fisheye, Kalibr equidistant      |
/// | omni          | xi k1 k2 p1 p2              | Mei's unified model: cv::omnidir, Kalibr    |
/// |               |                             | omni, KITTI-360's fisheye cameras           |
/// | double_sphere | xi alpha                    | Usenko et al. 2018 (basalt)                 |
///
/// radtan: m = (x/z, y/z), r2 = |m|^2,
///   radial = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3),
///   md = m radial + (2 p1 mx my + p2 (r2 + 2 mx^2), p1 (r2 + 2 my^2) + 2 p2 mx my).
/// equidistant: theta = atan2(|(x, y)|, z), theta_d = theta (1 + k1 t^2 + k2 t^4 + k3 t^6 +
///   k4 t^8), md = theta_d (x, y) / |(x, y)|; defined beyond 90 deg from the axis.
/// omni: s = p / |p|, m = (sx, sy) / (sz + xi), then radtan's distortion with k1 k2 p1 p2.
/// double_sphere: d1 = |p|, d2 = |(x, y, xi d1 + z)|, md = (x, y) / (alpha d2 + (1 - alpha)
///   (xi d1 + z)).
///
/// Valid field of view: a point projects only where the model is one-to-one. For the distorted
/// models that is up to the first radius (angle) at which the radial map stops increasing,
/// found when the camera is made (radtan and omni: r radial(r) in |m|, with radtan's rational
/// denominator positive, searched up to |m| = 1e3, i.e. 89.94 deg; where p1 or p2 is non-zero,
/// also up to the first |m| at which det(d md / d m) reaches 0 at some azimuth, as tangential
/// terms fold the map slightly before the radial map turns; equidistant: theta_d(theta) in
/// (0, pi]). omni also needs sz > -min(xi, 1 / xi), double_sphere z > -w2 d1 (Usenko's eq. 45),
/// and its unprojection r^2 <= 1 / (2 alpha - 1) when alpha > 0.5. The valid field of view is
/// thus a cone of half-angle max_angle_rad(). project() returns false outside it, and
/// unproject() for pixels whose ray would lie outside it (e.g. the corners of a fisheye image
/// beyond its image circle; pixels within rounding, ~1e-12 px, of that circle may be refused).
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace calibformer::camera {

enum class LensModel { kPinhole, kRadtan, kEquidistant, kOmni, kDoubleSphere };

/// "pinhole", "radtan", "equidistant", "omni", "double_sphere".
std::string to_string(LensModel model);
/// The inverse of to_string. @throws ConfigError naming the value and the known models.
LensModel parse_lens_model(const std::string& name);

class Camera {
 public:
  /// A rectified pinhole camera (no distortion) with K's fx, fy, cx, cy and skew K(0, 1).
  /// @throws ConfigError for a non-positive size or focal length, non-finite values, or a K not
  /// of the form [fx skew cx; 0 fy cy; 0 0 1].
  static Camera pinhole(const Eigen::Matrix3d& K, int width, int height);

  /// Any model. `coeffs` as in the file comment: radtan takes 4, 5 or 8, equidistant 4, omni 5,
  /// double_sphere 2. @throws ConfigError naming the model, the count found and the counts
  /// expected, or a coefficient out of range (omni xi outside [0, 100], double_sphere alpha
  /// outside [0, 1) or xi outside (-1, 1]), or naming a non-positive size or focal length or a
  /// non-finite value. Finding the field of view costs up to ~1.5 ms (radtan, omni).
  static Camera make(LensModel model,
                     int width,
                     int height,
                     double fx,
                     double fy,
                     double cx,
                     double cy,
                     const std::vector<double>& coeffs,
                     double skew = 0.0);

  Camera() = default;  ///< an empty camera (width 0); only assignable

  LensModel model() const { return model_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  double skew() const { return skew_; }
  const std::vector<double>& coeffs() const { return coeffs_; }
  /// [fx skew cx; 0 fy cy; 0 0 1].
  Eigen::Matrix3d K() const;
  bool is_pinhole() const { return model_ == LensModel::kPinhole; }

  /// Largest angle from the optical axis that the model projects [rad] (pinhole pi / 2, open;
  /// up to pi for fisheye models), the same at every azimuth.
  double max_angle_rad() const { return max_angle_rad_; }
  /// Largest angle from the optical axis at which a point can land in the image [rad]: for the
  /// radially symmetric lenses (every model without tangential terms p1, p2) the angle of the
  /// farthest image corner (the rectangle's pixel edges), or max_angle_rad() where a corner lies
  /// beyond the field of view; max_angle_rad() otherwise. A point further off the axis projects
  /// outside the image, or not at all.
  double image_angle_rad() const { return image_angle_rad_; }
  /// Whether a camera-frame point lies in the valid field of view (see the file comment).
  bool in_field_of_view(const Eigen::Vector3d& p) const;
  /// Pixel-centre rule of the file comment.
  bool in_image(double u, double v) const {
    return u >= -0.5 && u < width_ - 0.5 && v >= -0.5 && v < height_ - 0.5;
  }

  /// Templated projection for Ceres automatic differentiation (T = double or ceres::Jet).
  /// p: 3 values (camera frame); uv: 2 values written. Returns false outside the valid field
  /// of view (uv is then left unspecified). Does not test the image bounds.
  template <typename T>
  bool project(const T* p, T* uv) const;

  /// project() on doubles, with the image-bounds test: false when the point is outside the
  /// field of view or its pixel outside the image.
  bool project_to_image(const Eigen::Vector3d& p, Eigen::Vector2d* uv) const;

  /// Projection and its 2 x 3 Jacobian d(u, v) / d(x, y, z). Returns false outside the field
  /// of view. In closed form where jacobian_in_closed_form(), else through Jets.
  bool project(const Eigen::Vector3d& p,
               Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* jacobian = nullptr) const;

  /// Whether project() with a Jacobian is in closed form (radtan, omni): 2.5x and 1.5x faster
  /// than the model's arithmetic on Jets of 6, so that a caller differentiating through the
  /// camera may chain it onto its own derivatives instead.
  bool jacobian_in_closed_form() const {
    return model_ == LensModel::kRadtan || model_ == LensModel::kOmni;
  }

  /// Templated unprojection: the unit ray (3 values) of pixel uv. Returns false where the pixel
  /// has no ray in the valid field of view. The distorted models invert their distortion by
  /// Newton iterations to machine precision.
  template <typename T>
  bool unproject(const T* uv, T* ray) const;

  /// unproject() on doubles.
  bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const;

  /// The same lens with the image resized by (sx, sy) = (new size / old size), under the
  /// pixel-centre convention: f' = s f, c' = s (c + 0.5) - 0.5, skew' = sx skew.
  /// @throws InvalidArgument for a non-finite or non-positive scale, ConfigError for a
  /// non-positive new size.
  Camera scaled(double sx, double sy, int new_width, int new_height) const;

  /// One line for reports, e.g. "equidistant 1280x960 fx=... fy=... cx=... cy=... k=[...]".
  std::string describe() const;

  /// Exact equality of model, size, intrinsics and coefficients as given (so radtan with 4
  /// coefficients differs from the same lens given k3 = 0).
  bool operator==(const Camera& other) const;
  bool operator!=(const Camera& other) const { return !(*this == other); }

 private:
  LensModel model_ = LensModel::kPinhole;
  int width_ = 0, height_ = 0;
  double fx_ = 1.0, fy_ = 1.0, cx_ = 0.0, cy_ = 0.0, skew_ = 0.0;
  std::vector<double> coeffs_;
  // coeffs_ unpacked for the templates (camera_impl.h), set by finish().
  std::array<double, 8> k_{};  ///< radtan, omni: k1 k2 p1 p2 k3 k4 k5 k6; equidistant: k1..k4
  double xi_ = 0.0;            ///< omni, double_sphere
  double alpha_ = 0.0;         ///< double_sphere
  /// Bound that z / |p| must exceed: omni -min(xi, 1 / xi), double_sphere -w2 (eq. 45).
  double min_cos_ = -1.0;
  /// radtan / omni: largest undistorted |m| projected (omni: infinite when the fold of xi > 1
  /// bounds the view first).
  double max_radius_ = INFINITY;
  double max_unproject_r2_ = INFINITY;  ///< double_sphere: 1 / (2 alpha - 1) if alpha > 0.5
  double max_angle_rad_ = M_PI / 2;
  double image_angle_rad_ = M_PI / 2;

  /// The distorted normalised coordinates md of p and d md / d p in closed form, with
  /// project()'s operations on the values (the same md); false outside the field of view.
  bool distort_radtan(const Eigen::Vector3d& p,
                      Eigen::Vector2d* md,
                      Eigen::Matrix<double, 2, 3>* dmd_dp) const;
  bool distort_omni(const Eigen::Vector3d& p,
                    Eigen::Vector2d* md,
                    Eigen::Matrix<double, 2, 3>* dmd_dp) const;
  /// project() with its Jacobian through a Jet of p's three coordinates (any model).
  bool project_through_jets(const Eigen::Vector3d& p,
                            Eigen::Vector2d* uv,
                            Eigen::Matrix<double, 2, 3>* jacobian) const;
  void finish();  ///< validates, then sets k_ .. image_angle_rad_ from model_ and coeffs_
  double corner_angle_rad() const;  ///< image_angle_rad() from the corners (see there)
};

}  // namespace calibformer::camera

#include "calibformer/camera/camera_impl.h"  // the template definitions
