#pragma once
/// @file LiDAR features of the geometric refinement: depth-discontinuity samples and reflectance.
///
/// Two returns are neighbours when they are consecutive in a ring (horizontal neighbours) or sit
/// at the nearest azimuth in the ring next in elevation (vertical neighbours), and their
/// directions are at most `max_gap_deg` apart. A neighbour pair whose ranges differ by more than
/// max(min_jump_m, relative_jump * near range), and by more than `jump_contrast` times the range
/// step from each of the two to its next return on the same line (a ground or wall seen at a
/// grazing angle steps steadily; an occlusion boundary steps once), is a depth discontinuity:
/// the true edge of the
/// nearer surface lies somewhere between the two beams, so its sample is placed on the bisector
/// of the two directions at the nearer range (the nearer return alone would sit inside the
/// surface by half a beam step on average, a bias of ~0.1 deg on HDL-64E). Its weight is
/// min(1, sqrt(jump / 1 m)) (Levinson and Thrun weight edges by the square root of the jump).
/// A horizontal pair straddles an image edge that runs vertically (the side of a pole), a
/// vertical pair one that runs horizontally (the top of a car): the sample keeps that
/// orientation, and is matched only with image gradients across it (image_features.h).
/// Foliage gives depth jumps everywhere and edges nowhere in particular, so a sample is kept
/// only when at least `min_neighbours` samples of its orientation lie within
/// `coherence_deg` of its direction at a similar range (within 10 %): edges of solid objects
/// form chains over several beams.
///
/// Reflectance edges: two neighbours on one continuous surface (ranges within
/// max(0.1 m, 2 %)) whose reflectance differs by at least `reflectance_contrast` times the
/// scan's 95th reflectance percentile, and by `jump_contrast` times the steps beyond them, give a
/// sample at their midpoint with weight reflectance_weight * min(1, contrast): the borders of
/// lane markings, stop lines and signs, which the camera sees as sharp edges on the road.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "calibformer/refine/scan.h"

namespace calibformer::refine {

struct LidarFeatureOptions {
  double min_range_m = 1.5;       ///< returns nearer than this are dropped (ego vehicle)
  double min_jump_m = 0.3;        ///< smallest range jump that counts as an edge [m]
  double relative_jump = 0.05;    ///< ... and at least this fraction of the near range
  double max_gap_deg = 1.0;       ///< largest angle between neighbours [deg]
  double jump_contrast = 3.0;     ///< a jump must exceed this many times the steps beyond it
  bool vertical_edges = true;     ///< also pair returns across rings (horizontal image edges)
  /// Pair two rings' returns only where the upper ring is seen above the lower one (rings of
  /// nearly the same angle cross near the sensor: their returns are not neighbours there).
  bool require_local_order = true;
  double reflectance_contrast = 0.35;  ///< reflectance step / 95th percentile for an edge (0: off)
  float reflectance_weight = 0.5F;     ///< weight of a reflectance edge of full contrast
  int min_neighbours = 2;         ///< coherent samples needed nearby to keep a sample
  double coherence_deg = 1.5;     ///< ... within this angle [deg]
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// Which way the image edge at a sample runs.
enum class EdgeOrientation : uint8_t { kVertical = 0, kHorizontal = 1 };

struct EdgeSample {
  Eigen::Vector3f point;  ///< LiDAR frame [m]
  float weight = 1.0F;    ///< in (0, 1]
  EdgeOrientation orientation = EdgeOrientation::kVertical;
  bool reflectance = false;  ///< a reflectance edge (lane marking), not a depth edge
  /// A depth edge whose pair's first return is the nearer: across rings the upper ring's (the
  /// bottom edge of an overhang; false: the top of an object), along a ring the earlier one.
  bool near_is_first = false;
};

struct LidarFeatures {
  std::vector<Eigen::Vector3f> points;  ///< the returns that can be in view (NID, z-buffer)
  std::vector<float> intensity;         ///< their reflectance ranks among them, in [0, 1]
  std::vector<EdgeSample> edges;        ///< depth and reflectance edge samples
};

/// Extracts the edge samples of a scan (rings already split) and keeps the returns that can be
/// in view. in_view: one flag per return (empty: all); a pair yields a sample when one of its
/// two returns is flagged. Only the camera's view matters, and it is a fraction of the sweep.
LidarFeatures extract_lidar_features(const Scan& scan, const std::vector<uint8_t>& in_view,
                                     const LidarFeatureOptions& options);

/// The edge samples alone, before the coherence filter (exposed for tests on hand-made scans).
std::vector<EdgeSample> find_depth_edges(const Scan& scan, const LidarFeatureOptions& options,
                                         const std::vector<uint8_t>& in_view = {});

/// The samples with at least `min_neighbours` coherent neighbours (see the file comment).
std::vector<EdgeSample> coherent_edges(const std::vector<EdgeSample>& samples,
                                       const LidarFeatureOptions& options);

}  // namespace calibformer::refine
