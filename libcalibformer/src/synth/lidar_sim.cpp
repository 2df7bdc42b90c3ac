#include "calibformer/synth/lidar_sim.h"

#include <algorithm>
#include <cmath>

#include "calibformer/core/keyed_rng.h"
#include "calibformer/core/parallel.h"

namespace calibformer::synth {
namespace {

constexpr uint64_t kLidarTag = 0x4C49444152ULL;  // "LIDAR"
constexpr uint64_t kOrderTag = 0x4F52444552ULL;  // "ORDER"
constexpr double kEnergyRange = 20.0;            ///< range normaliser of the return energy [m]

/// One beam's sweep; appends returns to `out`.
void sweep_beam(const SceneSnapshot& snapshot,
                const Eigen::Isometry3f& T_world_lidar,
                double elevation,
                int64_t beam,
                const LidarConfig& cfg,
                const FrameKey& key,
                std::vector<float>* out) {
  core::KeyedRng rng(key.seed, {kLidarTag, key.sequence, key.frame, static_cast<uint64_t>(beam)});
  const auto ce = static_cast<float>(std::cos(elevation)),
             se = static_cast<float>(std::sin(elevation));
  const Vec3 origin = T_world_lidar.translation();
  const Eigen::Matrix3f R = T_world_lidar.linear();
  for (int64_t j = 0; j < cfg.columns; ++j) {
    const double az =
        M_PI - 2.0 * M_PI * (static_cast<double>(j) + 0.5) / static_cast<double>(cfg.columns);
    const Vec3 d_lidar(ce * static_cast<float>(std::cos(az)), ce * static_cast<float>(std::sin(az)),
                       se);
    // Fixed draws per ray (dropout, range noise, reflectance noise) keep the stream aligned.
    const double u_drop = rng.uniform();
    const double n_range = rng.normal();
    const double u_refl = rng.uniform();
    const Ray ray{origin, R * d_lidar};
    Hit hit;
    if (!snapshot.intersect(ray, static_cast<float>(cfg.max_range_m), &hit)) continue;
    if (hit.t < cfg.min_range_m) continue;
    const SurfaceSample s =
        snapshot.surface(ray, hit, static_cast<float>(cfg.beam_divergence_rad) * hit.t);
    const double cos_inc = std::min(1.0f, std::abs(ray.dir.dot(hit.normal)));
    const double rel = hit.t / kEnergyRange;
    const double energy = s.reflectance * cos_inc / (rel * rel);
    const double p_detect =
        cfg.detection_energy > 0 ? 1.0 - std::exp(-energy / cfg.detection_energy) : 1.0;
    const double p_keep = (1.0 - cfg.dropout) * (1.0 - s.dropout) * p_detect;
    if (u_drop >= p_keep) continue;
    const double range = hit.t + cfg.range_noise_m * n_range;
    const double falloff = 1.0 / (1.0 + hit.t * hit.t * 1e-4);  // 1 / (1 + (t / 100 m)^2)
    const double refl = s.reflectance * (0.35 + 0.65 * cos_inc) * falloff * (0.92 + 0.16 * u_refl);
    const Vec3 p = d_lidar * static_cast<float>(range);
    out->insert(out->end(), {p.x(), p.y(), p.z(), static_cast<float>(std::clamp(refl, 0.0, 1.0))});
  }
}

/// The rows of `scan` in `order` (see PointOrder); the azimuth order keeps the beams of one
/// azimuth top first, as the ring order stores them.
void reorder_points(LidarScan& scan, PointOrder order, const FrameKey& key) {
  if (order == PointOrder::kRing) return;
  const auto n = static_cast<size_t>(scan.num_points());
  std::vector<size_t> index(n);
  for (size_t i = 0; i < n; ++i) index[i] = i;
  if (order == PointOrder::kAzimuth) {
    std::vector<double> phase(n);  // clockwise from behind, as the beams sweep
    for (size_t i = 0; i < n; ++i) {
      phase[i] = M_PI - std::atan2(scan.points[4 * i + 1], scan.points[4 * i]);
    }
    std::stable_sort(index.begin(), index.end(),
                     [&](size_t a, size_t b) { return phase[a] < phase[b]; });
  } else {
    core::KeyedRng rng(key.seed, {kOrderTag, key.sequence, key.frame});
    for (size_t i = n; i > 1; --i) {
      std::swap(index[i - 1],
                index[static_cast<size_t>(rng.uniform() * static_cast<double>(i)) % i]);
    }
  }
  std::vector<float> out(scan.points.size());
  for (size_t k = 0; k < n; ++k) {
    std::copy_n(scan.points.begin() + static_cast<std::ptrdiff_t>(4 * index[k]), 4,
                out.begin() + static_cast<std::ptrdiff_t>(4 * k));
  }
  scan.points = std::move(out);
}

}  // namespace

std::vector<double> lidar_elevations(const LidarConfig& cfg) {
  const int64_t half = cfg.beams / 2;
  std::vector<double> e(static_cast<size_t>(cfg.beams));
  const double upper_step = (cfg.max_elevation_rad - cfg.block_split_rad) /
                            static_cast<double>(half - 1 > 0 ? half - 1 : 1);
  for (int64_t i = 0; i < half; ++i)
    e[static_cast<size_t>(i)] = cfg.max_elevation_rad - upper_step * static_cast<double>(i);
  // The lower block starts one upper step below the split and spans to min_elevation.
  const double lower_top = cfg.block_split_rad - upper_step;
  const double lower_step =
      (lower_top - cfg.min_elevation_rad) / static_cast<double>(half - 1 > 0 ? half - 1 : 1);
  for (int64_t i = 0; i < half; ++i)
    e[static_cast<size_t>(half + i)] = lower_top - lower_step * static_cast<double>(i);
  return e;
}

LidarScan simulate_lidar(const SceneSnapshot& snapshot,
                         const geometry::Pose& T_world_lidar,
                         const LidarConfig& cfg,
                         const FrameKey& key,
                         int threads) {
  const std::vector<double> elevations = lidar_elevations(cfg);
  std::vector<std::vector<float>> beams(static_cast<size_t>(cfg.beams));
  const Eigen::Isometry3f T = T_world_lidar.cast<float>();
  core::parallel_for(cfg.beams, threads, 1, [&](int64_t b) {
    auto& out = beams[static_cast<size_t>(b)];
    out.reserve(static_cast<size_t>(4 * cfg.columns));
    sweep_beam(snapshot, T, elevations[static_cast<size_t>(b)], b, cfg, key, &out);
  });
  LidarScan scan;
  scan.num_rays = cfg.beams * cfg.columns;
  size_t total = 0;
  for (const auto& b : beams) total += b.size();
  scan.points.reserve(total);
  for (const auto& b : beams) scan.points.insert(scan.points.end(), b.begin(), b.end());
  reorder_points(scan, cfg.point_order, key);
  return scan;
}

}  // namespace calibformer::synth
