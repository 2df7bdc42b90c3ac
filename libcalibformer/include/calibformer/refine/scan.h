#pragma once
/// @file A LiDAR scan as the refinement sees it: points in the LiDAR frame in the order the sensor
/// wrote them, with the rings (one laser's sweep) recovered from that order.
///
/// Spinning LiDARs in the KITTI layout (KITTI, KITTI-360: HDL-64E) store a scan laser by laser,
/// each laser's points in azimuth order. The azimuth a = atan2(y, x) therefore advances
/// steadily in one direction (`direction`, +1 counter-clockwise seen from above) and steps back
/// by about a revolution (or, for scans cropped to a camera's view, by the view's width) where
/// the next laser begins. split_rings finds those places: a new ring starts where the azimuth
/// steps back by more than 20 deg, or where the azimuth travelled since the ring's first
/// return would complete a revolution (to within a quarter of the typical step).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace calibformer::refine {

struct Scan {
  std::vector<Eigen::Vector3f> points;  ///< LiDAR frame [m], in file order
  std::vector<float> reflectance;       ///< as stored (KITTI: 0..1)
  std::vector<int64_t> ring_begin;      ///< first point of each ring, then points.size()
  int direction = 1;                    ///< +1: azimuth increases along a ring, -1: decreases

  int64_t num_rings() const { return static_cast<int64_t>(ring_begin.size()) - 1; }
};

/// Builds a Scan from N x 4 float32 rows (x, y, z, reflectance), dropping non-finite points and
/// points nearer than `min_range_m` (sensor housing, ego vehicle).
Scan make_scan(const float* rows, int64_t num_points, double min_range_m);

/// Sets `direction` and `ring_begin` from the point order (see the file comment). A scan whose
/// points do not advance in azimuth (e.g. shuffled) gets one ring per point run that does.
void split_rings(Scan& scan);

/// Reflectance mapped to its rank in the scan, in [0, 1] (ties share their mean rank), so that
/// sensors with different reflectance scales (0..1, 0..255) fill a histogram alike.
std::vector<float> reflectance_ranks(const std::vector<float>& reflectance);

}  // namespace calibformer::refine
