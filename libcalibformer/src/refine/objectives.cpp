#include "calibformer/refine/objectives.h"

#include <cmath>

#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

#include "objectives_impl.h"

namespace calibformer::refine {

Objective parse_objective(const std::string& name) {
  if (name == "edges") return Objective::kEdges;
  if (name == "nid") return Objective::kNid;
  if (name == "both") return Objective::kBoth;
  throw ConfigError(str("--objective ", name, ": expected edges, nid or both"));
}

std::string objective_name(Objective objective) {
  switch (objective) {
    case Objective::kEdges:
      return "edges";
    case Objective::kNid:
      return "nid";
    case Objective::kBoth:
      return "both";
  }
  return "both";
}

namespace {

/// The edge residuals of one frame, their Jacobian from EdgeFunctor::residuals_and_jacobian;
/// without a Jacobian, the functor on doubles (as ceres::AutoDiffCostFunction evaluates it).
class EdgeCost final : public ceres::CostFunction {
 public:
  EdgeCost(const FrameTerms& terms, double scale) : functor_(terms, scale) {
    set_num_residuals(static_cast<int>(terms.edge_points.size()));
    mutable_parameter_block_sizes()->push_back(6);
  }

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    if (jacobians == nullptr || jacobians[0] == nullptr) return functor_(parameters[0], residuals);
    functor_.residuals_and_jacobian(parameters[0], residuals, jacobians[0]);
    return true;
  }

 private:
  detail::EdgeFunctor functor_;
};

void check_edge_terms(const FrameTerms& terms, const char* caller) {
  CALIBFORMER_CHECK(terms.level != nullptr && !terms.edge_points.empty(), caller,
                    ": a frame needs its level and at least one edge sample");
}

void check_nid_terms(const FrameTerms& terms, int bins, const char* caller) {
  CALIBFORMER_CHECK(terms.level != nullptr && terms.nid_points.size() == terms.nid_intensity.size(),
                    caller, ": a frame needs its level and one intensity per point");
  CALIBFORMER_CHECK(bins >= 2, caller, ": bins = ", bins, ", expected >= 2");
}

}  // namespace

std::unique_ptr<ceres::CostFunction> make_edge_cost(const FrameTerms& terms, double scale) {
  check_edge_terms(terms, "make_edge_cost");
  return std::make_unique<EdgeCost>(terms, scale);
}

std::unique_ptr<ceres::CostFunction> make_edge_cost_autodiff(const FrameTerms& terms,
                                                             double scale) {
  check_edge_terms(terms, "make_edge_cost_autodiff");
  return std::make_unique<ceres::AutoDiffCostFunction<detail::EdgeFunctor, ceres::DYNAMIC, 6>>(
      new detail::EdgeFunctor(terms, scale), static_cast<int>(terms.edge_points.size()));
}

namespace {

/// The NID residual sqrt(scale NID + 1e-12) of one frame, its Jacobian from
/// NidFunctor::nid_with_gradient; without a Jacobian, the functor on doubles (as
/// ceres::AutoDiffCostFunction evaluates it).
class NidCost final : public ceres::SizedCostFunction<1, 6> {
 public:
  NidCost(const FrameTerms& terms, int bins, double scale)
      : functor_(terms, bins, scale), scale_(scale) {}

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const double* xi = parameters[0];
    if (jacobians == nullptr || jacobians[0] == nullptr) return functor_(xi, residuals);
    double gradient[6];
    const double value = functor_.nid_with_gradient(xi, gradient);
    residuals[0] = std::sqrt(scale_ * value + 1e-12);
    for (int k = 0; k < 6; ++k) jacobians[0][k] = scale_ * gradient[k] / (2.0 * residuals[0]);
    return true;
  }

 private:
  detail::NidFunctor functor_;
  double scale_;
};

}  // namespace

std::unique_ptr<ceres::CostFunction> make_nid_cost(const FrameTerms& terms,
                                                   int bins,
                                                   double scale) {
  check_nid_terms(terms, bins, "make_nid_cost");
  return std::make_unique<NidCost>(terms, bins, scale);
}

std::unique_ptr<ceres::CostFunction> make_nid_cost_autodiff(const FrameTerms& terms,
                                                            int bins,
                                                            double scale) {
  check_nid_terms(terms, bins, "make_nid_cost_autodiff");
  return std::make_unique<ceres::AutoDiffCostFunction<detail::NidFunctor, 1, 6>>(
      new detail::NidFunctor(terms, bins, scale));
}

double edge_alignment(const FrameTerms& terms) {
  const BicubicMap fields[2] = {BicubicMap(terms.level->edge_field[0]),
                                BicubicMap(terms.level->edge_field[1])};
  double sum = 0.0, weight = 0.0;
  for (size_t i = 0; i < terms.edge_points.size(); ++i) {
    const Eigen::Vector3d& p = terms.edge_points[i];  // at the terms' own pose: xi = 0
    double u = 0.0, v = 0.0, f = 0.0;
    if (!detail::project(terms.camera, terms.level->grey.cols, terms.level->grey.rows, p, &u, &v)) {
      continue;
    }
    fields[terms.edge_orientation[i]].Evaluate(v, u, &f);
    sum += terms.edge_weights[i] * f;
    weight += terms.edge_weights[i];
  }
  return weight > 0.0 ? sum / weight : 0.0;
}

double nid(const FrameTerms& terms, int bins) {
  const detail::NidFunctor functor(terms, bins, 1.0);
  const double xi[6] = {0, 0, 0, 0, 0, 0};
  return functor.nid_of(xi);
}

}  // namespace calibformer::refine
