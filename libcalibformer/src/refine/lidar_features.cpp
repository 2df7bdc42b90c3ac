#include "calibformer/refine/lidar_features.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"

namespace calibformer::refine {
namespace {

struct EdgeSink {
  const Scan& scan;
  const LidarFeatureOptions& options;
  double cos_max_gap;       ///< of the pairs it is considering (along a ring or across rings)
  float reflectance_scale;  ///< the scan's 95th reflectance percentile
  const std::vector<uint8_t>& in_view;  ///< empty: every return
  std::vector<EdgeSample>* samples;

  bool seen(int64_t i) const { return in_view.empty() || in_view[static_cast<size_t>(i)] != 0; }

  const Eigen::Vector3f& at(int64_t i) const { return scan.points[static_cast<size_t>(i)]; }
  float refl(int64_t i) const { return scan.reflectance[static_cast<size_t>(i)]; }
  bool close(int64_t a, int64_t b) const {
    return at(a).dot(at(b)) >= cos_max_gap * at(a).norm() * at(b).norm();
  }
  /// |value(x) - value(x_out)| when x_out is a return next to x, else 0.
  template <typename Value>
  float step_beyond(int64_t x, int64_t x_out, Value value) const {
    return x_out >= 0 && close(x, x_out) ? std::fabs(value(x_out) - value(x)) : 0.0F;
  }

  /// Adds the sample of the neighbour pair (a, b) when it is a depth or reflectance
  /// discontinuity. a_out and b_out are the next returns beyond a and beyond b on the same line
  /// (-1 when there is none): a continuous surface seen at a grazing angle steps in range as
  /// much beyond the pair as within it, an occlusion boundary does not; likewise a reflectance
  /// gradient against the border of a lane marking.
  void consider(
      int64_t a, int64_t b, int64_t a_out, int64_t b_out, EdgeOrientation orientation) const {
    if ((!seen(a) && !seen(b)) || !close(a, b)) return;
    const float ra = at(a).norm(), rb = at(b).norm();
    const float near = std::min(ra, rb);
    const float jump = std::fabs(ra - rb);
    auto range = [&](int64_t i) { return at(i).norm(); };
    auto reflectance = [&](int64_t i) { return refl(i); };
    const Eigen::Vector3f da = at(a) / ra, db = at(b) / rb;
    if (jump > std::max(options.min_jump_m, options.relative_jump * near)) {
      const float beyond = std::max(step_beyond(a, a_out, range), step_beyond(b, b_out, range));
      if (jump <= options.jump_contrast * beyond) return;
      samples->push_back({(da + db).normalized() * near, std::min(1.0F, std::sqrt(jump)),
                          orientation, false, ra < rb});  // near_is_first
      return;
    }
    if (options.reflectance_contrast <= 0.0 || reflectance_scale <= 0.0F) return;
    // A reflectance edge lies on one continuous surface: the two ranges nearly agree.
    if (jump > std::max(0.1F, 0.02F * near)) return;
    const float contrast = std::fabs(refl(a) - refl(b)) / reflectance_scale;
    if (contrast < options.reflectance_contrast) return;
    const float beyond =
        std::max(step_beyond(a, a_out, reflectance), step_beyond(b, b_out, reflectance)) /
        reflectance_scale;
    if (contrast <= options.jump_contrast * beyond) return;
    samples->push_back({0.5F * (at(a) + at(b)),
                        options.reflectance_weight * std::min(1.0F, contrast), orientation, true});
  }
};

/// Indices of one ring's returns sorted by azimuth, with the azimuths.
struct RingIndex {
  std::vector<double> azimuth;
  std::vector<int64_t> index;
};

RingIndex index_ring(const Scan& scan, int64_t ring, const std::vector<uint8_t>& in_view) {
  RingIndex r;
  std::vector<std::pair<double, int64_t>> items;
  for (int64_t i = scan.ring_begin[ring]; i < scan.ring_begin[ring + 1]; ++i) {
    if (!in_view.empty() && in_view[static_cast<size_t>(i)] == 0) continue;
    const auto& p = scan.points[static_cast<size_t>(i)];
    items.emplace_back(std::atan2(p.y(), p.x()), i);
  }
  std::sort(items.begin(), items.end());
  for (const auto& [a, i] : items) {
    r.azimuth.push_back(a);
    r.index.push_back(i);
  }
  return r;
}

/// The return of `ring` nearest in azimuth to `a` (the ring is circular), or -1 when empty.
int64_t nearest_in_azimuth(const RingIndex& ring, double a) {
  if (ring.azimuth.empty()) return -1;
  const auto it = std::lower_bound(ring.azimuth.begin(), ring.azimuth.end(), a);
  const size_t n = ring.azimuth.size();
  const size_t hi = it == ring.azimuth.end() ? 0 : static_cast<size_t>(it - ring.azimuth.begin());
  const size_t lo = (hi + n - 1) % n;
  auto distance = [&](size_t k) {
    return std::fabs(std::remainder(ring.azimuth[k] - a, 2.0 * M_PI));
  };
  return ring.index[distance(lo) < distance(hi) ? lo : hi];
}

}  // namespace

void LidarFeatureOptions::validate() const {
  auto check = [](bool ok, const char* field, double value, const char* expected) {
    if (!ok) throw ConfigError(str("refine.", field, " = ", value, ", expected ", expected));
  };
  check(min_range_m >= 0.0 && std::isfinite(min_range_m), "min_range_m", min_range_m, ">= 0");
  check(min_jump_m > 0.0 && std::isfinite(min_jump_m), "min_jump_m", min_jump_m, "> 0");
  check(relative_jump >= 0.0 && relative_jump < 1.0, "relative_jump", relative_jump, "in [0, 1)");
  check(max_gap_deg > 0.0 && max_gap_deg < 90.0, "max_gap_deg", max_gap_deg, "in (0, 90)");
  check(min_neighbours >= 0 && min_neighbours <= 20, "min_neighbours", min_neighbours,
        "in [0, 20]");
  check(coherence_deg > 0.0 && coherence_deg < 30.0, "coherence_deg", coherence_deg, "in (0, 30)");
  check(reflectance_contrast >= 0.0 && std::isfinite(reflectance_contrast), "reflectance_contrast",
        reflectance_contrast, ">= 0 (0: no reflectance edges)");
  check(reflectance_weight > 0.0 && reflectance_weight <= 1.0, "reflectance_weight",
        reflectance_weight, "in (0, 1]");
  check(max_ring_spacing_deg >= 0.0 && max_ring_spacing_deg < 90.0, "max_ring_spacing_deg",
        max_ring_spacing_deg, "in [0, 90)");
  check(gap_steps >= 1.0 && gap_steps <= 20.0, "gap_steps", gap_steps, "in [1, 20]");
  check(gap_steps_across >= 1.0 && gap_steps_across <= 5.0, "gap_steps_across", gap_steps_across,
        "in [1, 5]");
  check(jump_contrast >= 0.0 && std::isfinite(jump_contrast), "jump_contrast", jump_contrast,
        ">= 0");
}

double azimuth_step_rad(const Scan& scan) {
  std::vector<double> steps;
  for (int64_t k = 0; k < scan.num_rings(); ++k) {
    for (int64_t i = scan.ring_begin[k] + 1; i < scan.ring_begin[k + 1]; ++i) {
      const auto& a = scan.points[static_cast<size_t>(i - 1)];
      const auto& b = scan.points[static_cast<size_t>(i)];
      const double d = std::fabs(
          std::remainder(std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x()), 2.0 * M_PI));
      if (d > 0.0) steps.push_back(d);
    }
  }
  return steps.empty() ? 0.0 : core::upper_median(steps);
}

SensorGaps sensor_gaps(const Scan& scan, const LidarFeatureOptions& options) {
  SensorGaps g;
  g.ring_spacing_rad = ring_spacing_rad(scan);
  g.azimuth_step_rad = azimuth_step_rad(scan);
  const double floor = options.max_gap_deg * kDegToRad;
  g.along_ring_rad = std::max(floor, options.gap_steps * g.azimuth_step_rad);
  g.across_rings_rad = std::max(floor, options.gap_steps_across * g.ring_spacing_rad);
  g.coherence_rad =
      std::max(options.coherence_deg * kDegToRad, options.gap_steps_across * g.ring_spacing_rad);
  g.pairs_across_rings = options.vertical_edges && scan.num_rings() >= 2 &&
                         g.ring_spacing_rad <= options.max_ring_spacing_deg * kDegToRad;
  return g;
}

std::vector<EdgeSample> find_depth_edges(const Scan& scan,
                                         const LidarFeatureOptions& options,
                                         const std::vector<uint8_t>& in_view) {
  return find_depth_edges(scan, options, sensor_gaps(scan, options), in_view);
}

std::vector<EdgeSample> find_depth_edges(const Scan& scan,
                                         const LidarFeatureOptions& options,
                                         const SensorGaps& gaps,
                                         const std::vector<uint8_t>& in_view) {
  std::vector<EdgeSample> samples;
  std::vector<float> reflectance = scan.reflectance;
  const float reflectance_scale = reflectance.empty() ? 0.0F : core::percentile(reflectance, 0.95);
  const EdgeSink sink{scan,    options, std::cos(gaps.along_ring_rad), reflectance_scale,
                      in_view, &samples};
  for (int64_t k = 0; k < scan.num_rings(); ++k) {
    const int64_t begin = scan.ring_begin[k], end = scan.ring_begin[k + 1];
    for (int64_t i = begin + 1; i < end; ++i) {
      sink.consider(i - 1, i, i - 2 >= begin ? i - 2 : -1, i + 1 < end ? i + 1 : -1,
                    EdgeOrientation::kVertical);
    }
  }
  if (!gaps.pairs_across_rings) return samples;
  const EdgeSink across{scan,    options, std::cos(gaps.across_rings_rad), reflectance_scale,
                        in_view, &samples};
  const std::vector<double> elevation = ring_elevations(scan);
  std::vector<int64_t> order(elevation.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return elevation[static_cast<size_t>(a)] > elevation[static_cast<size_t>(b)];
  });
  std::vector<RingIndex> rings;
  for (const int64_t k : order) rings.push_back(index_ring(scan, k, in_view));
  auto azimuth = [](const Eigen::Vector3f& p) { return std::atan2(p.y(), p.x()); };
  // Rings in elevation order; pair each return with the nearest-azimuth return one ring down.
  for (size_t k = 0; k + 1 < rings.size(); ++k) {
    for (const int64_t i : rings[k].index) {
      const double a = azimuth(scan.points[static_cast<size_t>(i)]);
      const int64_t j = nearest_in_azimuth(rings[k + 1], a);
      if (j < 0) continue;
      // The lasers of a spinning sensor sit at different heights, so two rings of nearly the
      // same angle cross near the sensor: where ring k + 1 is seen above ring k, the two are
      // not neighbours there, and their range difference on the road is no edge.
      if (options.require_local_order && elevation_of(scan.points[static_cast<size_t>(j)]) >=
                                             elevation_of(scan.points[static_cast<size_t>(i)])) {
        continue;
      }
      const int64_t above = k > 0 ? nearest_in_azimuth(rings[k - 1], a) : -1;
      const int64_t below =
          k + 2 < rings.size()
              ? nearest_in_azimuth(rings[k + 2], azimuth(scan.points[static_cast<size_t>(j)]))
              : -1;
      across.consider(i, j, above, below, EdgeOrientation::kHorizontal);
    }
  }
  return samples;
}

std::vector<EdgeSample> coherent_edges(const std::vector<EdgeSample>& samples,
                                       const LidarFeatureOptions& options) {
  return coherent_edges(samples, options, options.coherence_deg * kDegToRad);
}

std::vector<EdgeSample> coherent_edges(const std::vector<EdgeSample>& samples,
                                       const LidarFeatureOptions& options,
                                       double window) {
  if (options.min_neighbours <= 0) return samples;
  // Sorted by azimuth, neighbours are found in a window of the sorted order.
  std::vector<std::pair<double, size_t>> by_azimuth;
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto& p = samples[i].point;
    by_azimuth.emplace_back(std::atan2(p.y(), p.x()), i);
  }
  std::sort(by_azimuth.begin(), by_azimuth.end());
  const double cos_window = std::cos(window);
  std::vector<EdgeSample> out;
  const size_t n = by_azimuth.size();
  for (size_t k = 0; k < n; ++k) {
    const EdgeSample& s = samples[by_azimuth[k].second];
    const Eigen::Vector3f d = s.point.normalized();
    const float r = s.point.norm();
    int found = 0;
    size_t visited = 0;  // both sides together visit each other sample at most once
    for (int side : {-1, 1}) {
      for (size_t step = 1; visited + 1 < n && found < options.min_neighbours; ++step) {
        ++visited;
        const size_t j = (k + n + static_cast<size_t>(side) * step) % n;
        const double gap =
            std::fabs(std::remainder(by_azimuth[j].first - by_azimuth[k].first, 2.0 * M_PI));
        if (gap > window) break;
        const EdgeSample& o = samples[by_azimuth[j].second];
        if (o.orientation != s.orientation) continue;
        if (o.point.normalized().dot(d) < cos_window) continue;
        if (std::fabs(o.point.norm() - r) > 0.1F * r) continue;
        ++found;
      }
    }
    if (found >= options.min_neighbours) out.push_back(s);
  }
  return out;
}

LidarFeatures extract_lidar_features(const Scan& scan,
                                     const std::vector<uint8_t>& in_view,
                                     const LidarFeatureOptions& options) {
  options.validate();
  CALIBFORMER_CHECK(in_view.empty() || in_view.size() == scan.points.size(),
                    "extract_lidar_features: ", in_view.size(), " view flags for ",
                    scan.points.size(), " returns");
  LidarFeatures f;
  f.gaps = sensor_gaps(scan, options);
  f.rings = scan.num_rings();
  f.ring_source = scan.ring_source;
  f.edges = coherent_edges(find_depth_edges(scan, options, f.gaps, in_view), options,
                           f.gaps.coherence_rad);
  std::vector<float> reflectance;
  for (size_t i = 0; i < scan.points.size(); ++i) {
    if (!in_view.empty() && in_view[i] == 0) continue;
    f.points.push_back(scan.points[i]);
    reflectance.push_back(scan.reflectance[i]);
  }
  f.intensity = reflectance_ranks(reflectance);
  return f;
}

}  // namespace calibformer::refine
