#include "calibformer/refine/scan.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "calibformer/core/check.h"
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

std::vector<double> elevations(const std::vector<Eigen::Vector3f>& points) {
  std::vector<double> e(points.size());
  for (size_t i = 0; i < points.size(); ++i) e[i] = elevation_of(points[i]);
  return e;
}

/// The lasers' elevations [rad], highest first (see rings_from_elevation).
std::vector<double> laser_elevations(const std::vector<double>& elevation,
                                     const std::vector<Eigen::Vector3f>& points) {
  constexpr double kBin = 0.02 * M_PI / 180.0, kFarM = 5.0, kMinPeakShare = 0.001;
  constexpr double kMinSeparation = 0.2 * M_PI / 180.0;
  constexpr int kHalfWindow = 2;  // 5 bins: 0.1 deg
  std::vector<double> use;
  for (size_t i = 0; i < points.size(); ++i) {
    if (points[i].norm() > kFarM) use.push_back(elevation[i]);
  }
  if (use.size() < 1000) use = elevation;
  if (use.empty()) return {};
  const auto [lo, hi] = std::minmax_element(use.begin(), use.end());
  const auto bins = static_cast<size_t>((*hi - *lo) / kBin) + 1 + 2 * kHalfWindow;
  std::vector<double> count(bins, 0.0), smooth(bins, 0.0);
  const double base = *lo - kHalfWindow * kBin;
  for (const double e : use) count[static_cast<size_t>((e - base) / kBin)] += 1.0;
  for (size_t b = 0; b < bins; ++b) {
    for (int d = -kHalfWindow; d <= kHalfWindow; ++d) {
      const auto j = static_cast<int64_t>(b) + d;
      if (j >= 0 && j < static_cast<int64_t>(bins)) smooth[b] += count[static_cast<size_t>(j)];
    }
  }
  const double min_count = std::max(10.0, kMinPeakShare * static_cast<double>(use.size()));
  // Peaks from the highest bin down; a peak too near the last kept one replaces it when taller.
  std::vector<std::pair<double, double>> peaks;  // elevation, smoothed count
  for (size_t b = bins; b-- > 0;) {
    const double c = smooth[b];
    const bool is_max =
        c >= min_count && (b + 1 == bins || c >= smooth[b + 1]) && (b == 0 || c > smooth[b - 1]);
    if (!is_max) continue;
    const double e = base + (static_cast<double>(b) + 0.5) * kBin;
    if (!peaks.empty() && peaks.back().first - e < kMinSeparation) {
      if (c > peaks.back().second) peaks.back() = {e, c};
      continue;
    }
    peaks.emplace_back(e, c);
  }
  std::vector<double> out;
  for (const auto& [e, c] : peaks) out.push_back(e);
  return out;
}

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
  io::PointCloud cloud = io::PointCloud::from_rows(rows, num_points);
  return make_scan(cloud, min_range_m);
}

Scan make_scan(const io::PointCloud& cloud, double min_range_m) {
  const int64_t num_points = cloud.size();
  const bool has_ring = static_cast<int64_t>(cloud.ring.size()) == num_points && num_points > 0;
  const bool has_time = static_cast<int64_t>(cloud.time_s.size()) == num_points && num_points > 0;
  Scan scan;
  std::vector<int32_t> ring_ids;
  scan.points.reserve(static_cast<size_t>(num_points));
  scan.reflectance.reserve(static_cast<size_t>(num_points));
  const double min_range2 = min_range_m * min_range_m;
  for (int64_t i = 0; i < num_points; ++i) {
    const float* r = cloud.data() + 4 * i;
    if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2]) ||
        !std::isfinite(r[3])) {
      continue;
    }
    const Eigen::Vector3f p(r[0], r[1], r[2]);
    if (p.squaredNorm() < min_range2) continue;
    scan.points.push_back(p);
    scan.reflectance.push_back(r[3]);
    if (has_ring) ring_ids.push_back(cloud.ring[static_cast<size_t>(i)]);
    if (has_time) scan.time_s.push_back(cloud.time_s[static_cast<size_t>(i)]);
  }
  if (has_ring) {
    group_rings(scan, ring_ids, RingSource::kRingField);
    return scan;
  }
  split_rings(scan);
  if (!plausible_rings(scan)) {
    group_rings(scan, rings_from_elevation(scan.points), RingSource::kElevation);
  }
  return scan;
}

const char* to_string(RingSource source) {
  switch (source) {
    case RingSource::kRingField:
      return "ring field";
    case RingSource::kElevation:
      return "elevation";
    case RingSource::kFileOrder:
      break;
  }
  return "file order";
}

bool plausible_rings(const Scan& scan) {
  constexpr int64_t kMinRings = 4, kMaxRings = 1024, kMinRingPoints = 32;
  constexpr double kMinShare = 0.8;
  const int64_t rings = scan.num_rings();
  if (rings < kMinRings || rings > kMaxRings) return false;
  int64_t in_long_rings = 0;
  for (int64_t k = 0; k < rings; ++k) {
    const int64_t n = scan.ring_begin[k + 1] - scan.ring_begin[k];
    if (n >= kMinRingPoints) in_long_rings += n;
  }
  return static_cast<double>(in_long_rings) >= kMinShare * static_cast<double>(scan.points.size());
}

void group_rings(Scan& scan, const std::vector<int32_t>& ring_ids, RingSource source) {
  const size_t n = scan.points.size();
  CALIBFORMER_CHECK(ring_ids.size() == n, "group_rings: ", ring_ids.size(), " ring ids for ", n,
                    " points");
  // Clockwise from behind: the phase grows as the azimuth falls from +180 deg.
  std::vector<double> phase(n);
  for (size_t i = 0; i < n; ++i) {
    const double a = azimuth(scan.points[i]);
    phase[i] = a >= M_PI ? 0.0 : M_PI - a;
  }
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (ring_ids[a] != ring_ids[b]) return ring_ids[a] < ring_ids[b];
    return phase[a] < phase[b];
  });
  Scan out;
  out.points.reserve(n);
  out.reflectance.reserve(n);
  out.ring_begin.push_back(0);
  for (size_t k = 0; k < n; ++k) {
    const size_t i = order[k];
    if (k > 0 && ring_ids[i] != ring_ids[order[k - 1]]) {
      out.ring_begin.push_back(static_cast<int64_t>(k));
    }
    out.points.push_back(scan.points[i]);
    out.reflectance.push_back(scan.reflectance[i]);
    if (!scan.time_s.empty()) out.time_s.push_back(scan.time_s[i]);
  }
  if (n > 0) out.ring_begin.push_back(static_cast<int64_t>(n));
  out.direction = -1;
  out.ring_source = source;
  scan = std::move(out);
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

std::vector<int32_t> rings_from_elevation(const std::vector<Eigen::Vector3f>& points) {
  const std::vector<double> elevation = elevations(points);
  const std::vector<double> lasers = laser_elevations(elevation, points);
  std::vector<int32_t> ids(points.size(), 0);
  if (lasers.empty()) return ids;
  // lasers are sorted from the highest; a return takes the nearest one.
  for (size_t i = 0; i < points.size(); ++i) {
    const auto it = std::lower_bound(lasers.begin(), lasers.end(), elevation[i],
                                     [](double laser, double e) { return laser > e; });
    size_t k = static_cast<size_t>(it - lasers.begin());
    if (k == lasers.size() || (k > 0 && lasers[k - 1] - elevation[i] < elevation[i] - lasers[k])) {
      --k;
    }
    ids[i] = static_cast<int32_t>(k);
  }
  return ids;
}

double elevation_of(const Eigen::Vector3f& p) {
  return std::atan2(static_cast<double>(p.z()),
                    std::hypot(static_cast<double>(p.x()), static_cast<double>(p.y())));
}

std::vector<double> ring_elevations(const Scan& scan) {
  std::vector<double> out;
  for (int64_t k = 0; k < scan.num_rings(); ++k) {
    std::vector<double> far, all;
    for (int64_t i = scan.ring_begin[k]; i < scan.ring_begin[k + 1]; ++i) {
      const auto& p = scan.points[static_cast<size_t>(i)];
      const double e = elevation_of(p);
      all.push_back(e);
      if (p.norm() > 10.0F) far.push_back(e);
    }
    std::vector<double>& use = far.size() >= 20 ? far : all;
    out.push_back(use.empty() ? 0.0 : core::upper_median(use));
  }
  return out;
}

double ring_spacing_rad(const Scan& scan) {
  std::vector<double> e = ring_elevations(scan);
  if (e.size() < 2) return 0.0;
  std::sort(e.begin(), e.end());
  std::vector<double> steps;
  for (size_t k = 1; k < e.size(); ++k) steps.push_back(e[k] - e[k - 1]);
  return core::upper_median(steps);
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
    const auto rank =
        static_cast<float>(0.5 * static_cast<double>(i + j) / static_cast<double>(n - 1));
    for (size_t k = i; k <= j; ++k) ranks[order[k]] = rank;
    i = j + 1;
  }
  return ranks;
}

}  // namespace calibformer::refine
