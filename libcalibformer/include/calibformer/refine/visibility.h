#pragma once
/// @file Which LiDAR returns the camera sees: a coarse z-buffer in the camera image.
///
/// The LiDAR sees surfaces that the camera, a few decimetres away, sees hidden behind nearer
/// objects. Every return is projected with the current extrinsic; a grid of `cell_px` cells keeps
/// the nearest depth per cell, and a point is visible when its depth is at most
/// (1 + relative_tolerance) * d + absolute_tolerance_m, d the nearest depth in the
/// (2 * window_cells + 1)^2 cells around it. The window bridges the gaps between the sparse
/// returns of a nearer surface (HDL-64E: ~0.4 deg between beams, 4-5 px at f = 550-720 px); for
/// sparser sensors it widens to reach half the ring spacing in the image (for_ring_spacing:
/// a VLP-16's 2 deg are 25 px at f = 720 px, a window of 4 cells). Each return is projected
/// once; a lens model's returns beyond the image's widest angle (Camera::image_angle_rad) are
/// refused before that.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::refine {

struct VisibilityOptions {
  double cell_px = 4.0;               ///< z-buffer cell size [px]
  int window_cells = 1;               ///< neighbourhood radius of the occlusion test [cells]
  double relative_tolerance = 0.1;    ///< depth margin, fraction of the occluder's depth
  double absolute_tolerance_m = 0.3;  ///< depth margin [m]
  double min_depth_m = 1.0;           ///< nearer points are not used [m]
  double max_depth_m = 80.0;          ///< farther points are not used [m]
  /// @throws ConfigError naming the field.
  void validate() const;
  /// These options with the window widened, where needed, to reach half of `ring_spacing_px`.
  VisibilityOptions for_ring_spacing(double ring_spacing_px) const;
};

/// Projection of a camera-frame point through the camera into a width x height image (pixel
/// centres at integer coordinates): false when outside the lens model's field of view (a
/// pinhole: z <= 0) or outside [-0.5, size - 0.5). A pinhole projects with K's own arithmetic.
bool project_point(const camera::Camera& camera,
                   int width,
                   int height,
                   const Eigen::Vector3d& p,
                   double* u,
                   double* v);

class DepthBuffer {
 public:
  /// Projects every point (LiDAR frame) with T_cam_lidar through the camera. The depth of a
  /// point is its z for a pinhole and its range for the other lens models (whose view reaches
  /// beside and behind the image plane).
  DepthBuffer(const std::vector<Eigen::Vector3f>& points,
              const geometry::Pose& T_cam_lidar,
              const camera::Camera& camera,
              int width,
              int height,
              const VisibilityOptions& options);

  /// Whether a camera-frame point lies in the image, within the depth range, and in front of
  /// (or on) the nearest surface around its pixel.
  bool visible(const Eigen::Vector3d& p_cam) const;
  /// visible() of the constructor's point i at its T_cam_lidar, from the projection the
  /// constructor made (the same answer, without projecting again).
  bool visible_point(size_t i) const;

 private:
  camera::Camera camera_;
  int width_, height_, cols_, rows_;
  VisibilityOptions options_;
  /// Points with z below this times their range lie beyond every image pixel's angle
  /// (Camera::image_angle_rad, with a margin) and are not projected; -inf: no such bound.
  double min_cos_in_image_;
  std::vector<float> nearest_;       ///< min depth over each cell's window, rows_ x cols_
  std::vector<int32_t> point_cell_;  ///< each point's cell, -1 where it is not in the buffer
  std::vector<double> point_depth_;  ///< each point's depth where it is in the buffer

  /// The cell of a camera-frame point of depth `depth`, or -1 outside the image or the range.
  int32_t cell_of(const Eigen::Vector3d& p, double depth) const;
  bool in_front(double depth, int32_t cell) const;
};

}  // namespace calibformer::refine
