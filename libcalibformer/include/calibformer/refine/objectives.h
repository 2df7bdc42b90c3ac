#pragma once
/// @file The two alignment objectives of the geometric refinement, per frame, as Ceres cost
/// functions of the update xi (update.h; the points are given in the camera frame of T_start).
///
/// Edge alignment (Levinson and Thrun): every visible LiDAR edge sample i with weight w_i has
/// the residual sqrt(scale * w_i) * (1 - F(u_i, v_i)), F the stage's edge field of the sample's
/// orientation (bicubic interpolation) at the sample's projection. A sample that leaves the image
/// keeps the residual sqrt(scale * w_i) with no gradient. The frame's sum of squares is scale times
/// the weighted misalignment sum_i w_i (1 - F_i)^2.
///
/// NID (normalised information distance) between LiDAR intensity (reflectance ranks) and image
/// grey level over the frame's visible returns: NID = (H(X, Y) - I(X; Y)) / H(X, Y) in [0, 1],
/// 0 when one predicts the other. The joint histogram is a Parzen estimate: each value spreads
/// over four neighbouring bins with cubic B-spline weights, so the histogram, and NID, are
/// differentiable in the grey level, which is interpolated bicubically at the projection.
/// NID is not a sum of squares; the frame's one residual is sqrt(scale * NID), so bounds and a
/// robust loss still apply. Returns outside the image drop out of the histogram.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>

#include "calibformer/camera/camera.h"
#include "calibformer/refine/image_features.h"

namespace calibformer::refine {

enum class Objective { kEdges, kNid, kBoth };

/// "edges", "nid" or "both". @throws ConfigError naming --objective otherwise.
Objective parse_objective(const std::string& name);
std::string objective_name(Objective objective);

/// What one frame contributes to one stage: camera-frame points (of T_start) and the maps.
struct FrameTerms {
  const ImageLevel* level = nullptr;         ///< the stage's edge field and grey image
  camera::Camera camera;                     ///< the frame's lens, intrinsics and image size
  std::vector<Eigen::Vector3d> edge_points;  ///< visible edge samples
  std::vector<double> edge_weights;
  std::vector<uint8_t> edge_orientation;    ///< EdgeOrientation: index of the edge field
  std::vector<Eigen::Vector3d> nid_points;  ///< visible returns used for NID
  std::vector<float> nid_intensity;         ///< their intensity in [0, 1]
};

/// Edge-alignment residuals of one frame, one per edge sample (DYNAMIC residuals, xi of size 6).
/// Its Jacobian is in closed form.
std::unique_ptr<ceres::CostFunction> make_edge_cost(const FrameTerms& terms, double scale);

/// The same residuals differentiated by ceres::AutoDiffCostFunction (for tests: the two agree).
std::unique_ptr<ceres::CostFunction> make_edge_cost_autodiff(const FrameTerms& terms, double scale);

/// The NID residual of one frame (1 residual, xi of size 6), `bins` histogram bins per axis.
/// Its Jacobian is taken through each return's grey value in closed form.
std::unique_ptr<ceres::CostFunction> make_nid_cost(const FrameTerms& terms, int bins, double scale);

/// The same residual differentiated by ceres::AutoDiffCostFunction (for tests: the two agree).
std::unique_ptr<ceres::CostFunction> make_nid_cost_autodiff(const FrameTerms& terms,
                                                            int bins,
                                                            double scale);

/// sum_i w_i F(u_i, v_i) / sum_i w_i over the edge samples inside the image at xi = 0
/// (0 when none is inside): 1 means every sample lies on the strongest image edges.
double edge_alignment(const FrameTerms& terms);

/// NID at xi = 0 (1 when fewer than 2 returns are inside the image).
double nid(const FrameTerms& terms, int bins);

}  // namespace calibformer::refine
