#pragma once
/// @file LiDAR features of the geometric refinement: depth-discontinuity samples and reflectance.
///
/// Two returns are neighbours when they are consecutive in a ring (horizontal neighbours) or sit
/// at the nearest azimuth in the ring next in elevation (vertical neighbours), and their
/// directions are close: along a ring at most max(`max_gap_deg`, `gap_steps` azimuth steps),
/// across rings at most max(`max_gap_deg`, `gap_steps_across` ring spacings), both measured on
/// the scan (SensorGaps: the median azimuth step along rings, the median elevation step between
/// adjacent rings). A 64-beam HDL-64E (0.17 deg steps, ~0.4 deg between rings) keeps the 1 deg
/// floor; a 32-beam HDL-32E (1.33 deg) pairs across 2 deg, a VLP-16 (2 deg) across 3 deg. A
/// neighbour pair whose ranges differ by more than max(min_jump_m, relative_jump * near range), and
/// by more than `jump_contrast` times the range step from each of the two to its next return on the
/// same line (a ground or wall seen at a grazing angle steps steadily; an occlusion boundary steps
/// once), is a depth discontinuity: the true edge of the nearer surface lies somewhere between the
/// two beams, so its sample is placed on the bisector of the two directions at the nearer range
/// (the nearer return alone would sit inside the surface by half a beam step on average, a bias of
/// ~0.1 deg on HDL-64E). Its weight is min(1, sqrt(jump / 1 m)) (Levinson and Thrun weight edges by
/// the square root of the jump). A horizontal pair straddles an image edge that runs vertically
/// (the side of a pole), a vertical pair one that runs horizontally (the top of a car): the sample
/// keeps that orientation, and is matched only with image gradients across it (image_features.h).
/// Foliage gives depth jumps everywhere and edges nowhere in particular, so a sample is kept
/// only when at least `min_neighbours` samples of its orientation lie within
/// max(`coherence_deg`, `gap_steps_across` ring spacings) of its direction at a similar range
/// (within 10 %): edges of solid objects form chains over several beams.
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
  double max_gap_deg = 1.0;       ///< largest angle between neighbours, at least [deg]
  double gap_steps = 3.0;         ///< ... and along a ring up to this many azimuth steps
  double gap_steps_across = 1.5;  ///< ... and across rings up to this many ring spacings
  double jump_contrast = 3.0;     ///< a jump must exceed this many times the steps beyond it
  bool vertical_edges = true;     ///< also pair returns across rings (horizontal image edges)
  /// ... but only where the rings are at most this far apart [deg]: a pair across rings places
  /// its edge to within half the spacing, 1 deg on a VLP-16, which biases the translation by
  /// centimetres (docs/experiments/sparse_lidar_edges.md).
  double max_ring_spacing_deg = 1.0;
  /// Pair two rings' returns only where the upper ring is seen above the lower one (rings of
  /// nearly the same angle cross near the sensor: their returns are not neighbours there).
  bool require_local_order = true;
  double reflectance_contrast = 0.35;  ///< reflectance step / 95th percentile for an edge (0: off)
  float reflectance_weight = 0.5F;     ///< weight of a reflectance edge of full contrast
  int min_neighbours = 2;              ///< coherent samples needed nearby to keep a sample
  double coherence_deg = 1.5;          ///< ... within this angle [deg]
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

/// The sensor's sampling, measured on a scan, and the neighbour gaps it gives [rad].
struct SensorGaps {
  double azimuth_step_rad = 0.0;    ///< median azimuth step along a ring
  double ring_spacing_rad = 0.0;    ///< median elevation step between adjacent rings
  double along_ring_rad = 0.0;      ///< largest angle between neighbours in a ring
  double across_rings_rad = 0.0;    ///< ... between neighbours in adjacent rings
  double coherence_rad = 0.0;       ///< the coherence filter's window
  bool pairs_across_rings = false;  ///< vertical_edges, and rings close enough (see above)
};

/// The gaps of `scan` under `options` (see the file comment).
SensorGaps sensor_gaps(const Scan& scan, const LidarFeatureOptions& options);

struct LidarFeatures {
  std::vector<Eigen::Vector3f> points;  ///< the returns that can be in view (NID, z-buffer)
  std::vector<float> intensity;         ///< their reflectance ranks among them, in [0, 1]
  std::vector<EdgeSample> edges;        ///< depth and reflectance edge samples
  SensorGaps gaps;                      ///< the scan's sampling
  int64_t rings = 0;
  RingSource ring_source = RingSource::kFileOrder;
};

/// Extracts the edge samples of a scan (rings already split) and keeps the returns that can be
/// in view. in_view: one flag per return (empty: all); a pair yields a sample when one of its
/// two returns is flagged. Only the camera's view matters, and it is a fraction of the sweep.
LidarFeatures extract_lidar_features(const Scan& scan,
                                     const std::vector<uint8_t>& in_view,
                                     const LidarFeatureOptions& options);

/// The edge samples alone, before the coherence filter (exposed for tests on hand-made scans).
/// Measures the gaps on the scan (sensor_gaps), or takes them.
std::vector<EdgeSample> find_depth_edges(const Scan& scan,
                                         const LidarFeatureOptions& options,
                                         const std::vector<uint8_t>& in_view = {});
std::vector<EdgeSample> find_depth_edges(const Scan& scan,
                                         const LidarFeatureOptions& options,
                                         const SensorGaps& gaps,
                                         const std::vector<uint8_t>& in_view = {});

/// The samples with at least `min_neighbours` coherent neighbours (see the file comment), within
/// `coherence_deg` or within `window_rad`.
std::vector<EdgeSample> coherent_edges(const std::vector<EdgeSample>& samples,
                                       const LidarFeatureOptions& options);
std::vector<EdgeSample> coherent_edges(const std::vector<EdgeSample>& samples,
                                       const LidarFeatureOptions& options,
                                       double window_rad);

}  // namespace calibformer::refine
