#include "calibformer/refine/scan.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "calibformer/core/order_stats.h"

namespace calibformer::refine {
namespace {

/// A ring starts where the azimuth falls back by more than this (a full sweep falls back by
/// about 360 deg, a sweep cropped to a camera's field of view by its width; noise by far less).
constexpr double kRingFallback = 20.0 * M_PI / 180.0;

double wrap_pi(double a) {
  while (a > M_PI) a -= 2.0 * M_PI;
  while (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

double azimuth(const Eigen::Vector3f& p) { return std::atan2(p.y(), p.x()); }

/// +1 when most small azimuth steps between consecutive points are positive.
int azimuth_direction(const std::vector<Eigen::Vector3f>& points) {
  constexpr double kSmallStep = 2.0 * M_PI / 180.0;
  int64_t positive = 0, negative = 0;
  for (size_t i = 1; i < points.size(); ++i) {
    const double d = wrap_pi(azimuth(points[i]) - azimuth(points[i - 1]));
    if (std::fabs(d) > kSmallStep || d == 0.0) continue;
    (d > 0 ? positive : negative) += 1;
  }
  return positive >= negative ? 1 : -1;
}

}  // namespace

Scan make_scan(const float* rows, int64_t num_points, double min_range_m) {
  Scan scan;
  scan.points.reserve(static_cast<size_t>(num_points));
  scan.reflectance.reserve(static_cast<size_t>(num_points));
  const double min_range2 = min_range_m * min_range_m;
  for (int64_t i = 0; i < num_points; ++i) {
    const float* r = rows + 4 * i;
    if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2]) ||
        !std::isfinite(r[3])) {
      continue;
    }
    const Eigen::Vector3f p(r[0], r[1], r[2]);
    if (p.squaredNorm() < min_range2) continue;
    scan.points.push_back(p);
    scan.reflectance.push_back(r[3]);
  }
  split_rings(scan);
  return scan;
}

void split_rings(Scan& scan) {
  scan.ring_begin.clear();
  const size_t n = scan.points.size();
  scan.ring_begin.push_back(0);
  if (n == 0) return;
  scan.direction = azimuth_direction(scan.points);
  // Steps in the scan's direction; the typical one separates a ring's last return (a full
  // revolution minus one step from its first) from the next ring's first (a full revolution).
  std::vector<double> steps(n, 0.0);
  std::vector<double> small;
  for (size_t i = 1; i < n; ++i) {
    steps[i] = scan.direction * wrap_pi(azimuth(scan.points[i]) - azimuth(scan.points[i - 1]));
    if (std::fabs(steps[i]) < 2.0 * M_PI / 180.0) small.push_back(std::fabs(steps[i]));
  }
  const double typical = small.empty() ? 0.0 : core::upper_median(small);
  const double revolution = 2.0 * M_PI - 0.25 * typical;
  double travelled = 0.0;  // since the current ring's first return
  for (size_t i = 1; i < n; ++i) {
    if (steps[i] < -kRingFallback || travelled + steps[i] >= revolution) {
      scan.ring_begin.push_back(static_cast<int64_t>(i));
      travelled = 0.0;
    } else {
      travelled += steps[i];
    }
  }
  scan.ring_begin.push_back(static_cast<int64_t>(n));
}

std::vector<float> reflectance_ranks(const std::vector<float>& reflectance) {
  const size_t n = reflectance.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return reflectance[a] < reflectance[b]; });
  std::vector<float> ranks(n, 0.0F);
  if (n < 2) return ranks;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j + 1 < n && reflectance[order[j + 1]] == reflectance[order[i]]) ++j;
    const auto rank = static_cast<float>(0.5 * static_cast<double>(i + j) / static_cast<double>(n - 1));
    for (size_t k = i; k <= j; ++k) ranks[order[k]] = rank;
    i = j + 1;
  }
  return ranks;
}

}  // namespace calibformer::refine
