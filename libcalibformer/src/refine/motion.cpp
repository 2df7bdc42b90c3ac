#include "calibformer/refine/motion.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>

#include "calibformer/core/check.h"
#include "calibformer/core/order_stats.h"

namespace calibformer::refine {
namespace {

/// Point set adaptor for nanoflann.
struct Cloud {
  std::vector<Eigen::Vector3f> points;
  size_t kdtree_get_point_count() const { return points.size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return points[i][static_cast<Eigen::Index>(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};
using KdTree = nanoflann::
    KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3, uint32_t>;

/// One centroid per occupied voxel, of the returns within the range gate.
std::vector<Eigen::Vector3f> voxel_centroids(const std::vector<Eigen::Vector3f>& points,
                                             const IcpOptions& o) {
  struct Sum {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    int n = 0;
  };
  std::unordered_map<int64_t, Sum> voxels;
  const double inv = 1.0 / o.voxel_m;
  for (const auto& p : points) {
    const double r = p.norm();
    if (r < o.min_range_m || r > o.max_range_m) continue;
    const auto ix = static_cast<int64_t>(std::floor(p.x() * inv)) & 0x1FFFFF;
    const auto iy = static_cast<int64_t>(std::floor(p.y() * inv)) & 0x1FFFFF;
    const auto iz = static_cast<int64_t>(std::floor(p.z() * inv)) & 0x1FFFFF;
    Sum& s = voxels[(ix << 42) | (iy << 21) | iz];
    s.p += p.cast<double>();
    ++s.n;
  }
  std::vector<std::pair<int64_t, Eigen::Vector3f>> keyed;
  keyed.reserve(voxels.size());
  for (const auto& [key, s] : voxels) keyed.emplace_back(key, (s.p / s.n).cast<float>());
  // Sorted by key, so the result does not depend on the hash map's iteration order.
  std::sort(keyed.begin(), keyed.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector3f> out;
  out.reserve(keyed.size());
  for (const auto& [key, p] : keyed) out.push_back(p);
  return out;
}

/// Unit normals of planar neighbourhoods (NaN where the neighbourhood is not planar).
std::vector<Eigen::Vector3f> planar_normals(const Cloud& cloud, const KdTree& tree, int k) {
  std::vector<Eigen::Vector3f> normals(cloud.points.size());
  std::vector<uint32_t> index(static_cast<size_t>(k));
  std::vector<float> dist2(static_cast<size_t>(k));
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const size_t found =
        tree.knnSearch(cloud.points[i].data(), static_cast<size_t>(k), index.data(), dist2.data());
    normals[i].setConstant(std::numeric_limits<float>::quiet_NaN());
    if (found < 5) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (size_t j = 0; j < found; ++j) mean += cloud.points[index[j]].cast<double>();
    mean /= static_cast<double>(found);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t j = 0; j < found; ++j) {
      const Eigen::Vector3d d = cloud.points[index[j]].cast<double>() - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    // Planar: the smallest spread is well below the middle one.
    if (eig.eigenvalues()(0) > 0.05 * eig.eigenvalues()(1)) continue;
    normals[i] = eig.eigenvectors().col(0).cast<float>();
  }
  return normals;
}

geometry::Pose small_motion(const Vector6d& xi) {
  return geometry::pose_from_rt(geometry::rotation_from_axis_angle(xi.tail<3>()), xi.head<3>());
}

/// The fraction of the sweep since its start at which the sensor faces `azimuth`, in [0, 1).
double sweep_phase(double azimuth, const ScanTiming& timing) {
  double a = timing.rotation * (azimuth - timing.seam_azimuth_rad);
  a = std::fmod(std::fmod(a, 2.0 * M_PI) + 2.0 * M_PI, 2.0 * M_PI);
  return a / (2.0 * M_PI);
}

}  // namespace

namespace {

/// return_times of a scan with per-point times (see motion.h).
std::vector<double> stored_return_times(const Scan& scan, const ScanTiming& timing) {
  constexpr double kNearReferenceRad = 2.0 * M_PI / 180.0;
  std::vector<double> near;
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const auto& p = scan.points[i];
    const double d =
        std::remainder(std::atan2(p.y(), p.x()) - timing.reference_azimuth_rad, 2.0 * M_PI);
    if (std::fabs(d) <= kNearReferenceRad) near.push_back(scan.time_s[i]);
  }
  double reference = 0.0;
  if (!near.empty()) {
    reference = core::upper_median(near);
  } else {
    for (const double t : scan.time_s) reference += t / static_cast<double>(scan.time_s.size());
  }
  std::vector<double> times(scan.points.size());
  for (size_t i = 0; i < times.size(); ++i) times[i] = scan.time_s[i] - reference;
  return times;
}

}  // namespace

std::vector<double> return_times(const Scan& scan, const ScanTiming& timing) {
  if (!scan.time_s.empty() && scan.time_s.size() == scan.points.size()) {
    return stored_return_times(scan, timing);
  }
  const double reference = sweep_phase(timing.reference_azimuth_rad, timing);
  std::vector<double> times(scan.points.size());
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const auto& p = scan.points[i];
    times[i] = (sweep_phase(std::atan2(p.y(), p.x()), timing) - reference) * timing.period_s;
  }
  return times;
}

void deskew_scan(Scan& scan, const Vector6d& velocity, const ScanTiming& timing) {
  const std::vector<double> times = return_times(scan, timing);
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const Vector6d xi = velocity * times[i];
    scan.points[i] = (small_motion(xi) * scan.points[i].cast<double>()).cast<float>();
  }
}

Vector6d velocity_from_motion(const geometry::Pose& T_a_b, double dt_s) {
  CALIBFORMER_CHECK(dt_s > 0.0, "velocity_from_motion: dt = ", dt_s, " s, expected > 0");
  Vector6d v;
  v.head<3>() = T_a_b.translation() / dt_s;
  v.tail<3>() = geometry::axis_angle_from_rotation(T_a_b.linear()) / dt_s;
  return v;
}

double seam_step_m(const Scan& scan, const ScanTiming& timing, int min_rings) {
  constexpr double kDegree = 1.0 / 360.0;  // of a sweep
  std::vector<double> steps;
  for (int64_t k = 0; k < scan.num_rings(); ++k) {
    std::vector<double> first, last;
    for (int64_t i = scan.ring_begin[k]; i < scan.ring_begin[k + 1]; ++i) {
      const auto& p = scan.points[static_cast<size_t>(i)];
      const double range = std::hypot(p.x(), p.y());
      if (range < 3.0 || range > 40.0) continue;
      const double phase = sweep_phase(std::atan2(p.y(), p.x()), timing);
      if (phase < kDegree) first.push_back(range);
      if (phase > 1.0 - kDegree) last.push_back(range);
    }
    if (first.size() >= 2 && last.size() >= 2) {
      steps.push_back(core::upper_median(last) - core::upper_median(first));
    }
  }
  if (static_cast<int>(steps.size()) < min_rings) return std::nan("");
  return core::upper_median(steps);
}

double estimate_seam_azimuth(const Scan& scan) {
  std::vector<double> starts;
  for (int64_t k = 0; k < scan.num_rings(); ++k) {
    if (scan.ring_begin[k + 1] - scan.ring_begin[k] < 100) continue;
    const auto& p = scan.points[static_cast<size_t>(scan.ring_begin[k])];
    starts.push_back(std::atan2(p.y(), p.x()));
  }
  if (starts.empty()) return M_PI;
  // Circular median: the start with the least summed angular distance to the others.
  double best = starts[0], best_cost = 1e300;
  for (const double a : starts) {
    double cost = 0.0;
    for (const double b : starts) cost += std::fabs(std::remainder(a - b, 2.0 * M_PI));
    if (cost < best_cost) best_cost = cost, best = a;
  }
  return best;
}

IcpResult icp_point_to_plane(const std::vector<Eigen::Vector3f>& source,
                             const std::vector<Eigen::Vector3f>& target,
                             const geometry::Pose& init,
                             const IcpOptions& options) {
  Cloud tgt{voxel_centroids(target, options)};
  const std::vector<Eigen::Vector3f> src = voxel_centroids(source, options);
  CALIBFORMER_CHECK(src.size() >= 100 && tgt.points.size() >= 100,
                    "icp_point_to_plane: too few points after voxel reduction (source ", src.size(),
                    ", target ", tgt.points.size(), ", expected >= 100)");
  KdTree tree(3, tgt, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const std::vector<Eigen::Vector3f> normals = planar_normals(tgt, tree, options.normal_neighbours);
  IcpResult result;
  result.T_target_source = init;
  for (const double gate : options.max_distances_m) {
    for (int it = 0; it < options.iterations_per_round; ++it) {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Vector6d g = Vector6d::Zero();
      double sum_r2 = 0.0;
      int64_t inliers = 0;
      for (const auto& p : src) {
        const Eigen::Vector3d x = result.T_target_source * p.cast<double>();
        const Eigen::Vector3f xf = x.cast<float>();
        uint32_t j = 0;
        float d2 = 0.0F;
        if (tree.knnSearch(xf.data(), 1, &j, &d2) != 1 || d2 > gate * gate) continue;
        const Eigen::Vector3d n = normals[j].cast<double>();
        if (!std::isfinite(n.x())) continue;
        const double r = n.dot(x - tgt.points[j].cast<double>());
        Vector6d J;
        J.head<3>() = n;
        J.tail<3>() = x.cross(n);
        const double w = std::fabs(r) <= options.huber_m ? 1.0 : options.huber_m / std::fabs(r);
        H += w * J * J.transpose();
        g += w * J * r;
        sum_r2 += r * r;
        ++inliers;
      }
      if (inliers < 6) break;
      const Vector6d step = H.ldlt().solve(-g);
      result.T_target_source = small_motion(step) * result.T_target_source;
      result.rms_m = std::sqrt(sum_r2 / static_cast<double>(inliers));
      result.inliers = inliers;
      ++result.iterations;
      if (step.head<3>().norm() < 1e-5 && step.tail<3>().norm() < 1e-6) break;
    }
  }
  return result;
}

}  // namespace calibformer::refine
