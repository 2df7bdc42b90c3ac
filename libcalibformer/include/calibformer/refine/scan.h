#pragma once
/// @file A LiDAR scan as the refinement sees it: points in the LiDAR frame, grouped into rings
/// (one laser's sweep), each ring in azimuth order.
///
/// Where the rings come from (RingSource), in this order:
/// 1. A `ring` channel of the file (nuScenes, PCD/PLY `ring`): points are grouped by it.
/// 2. The file order, when it is ring by ring (KITTI, KITTI-360: HDL-64E store a scan laser by
///    laser, each laser's points in azimuth order). The azimuth a = atan2(y, x) then advances
///    steadily in one direction (`direction`, +1 counter-clockwise seen from above) and steps
///    back by about a revolution (or, for scans cropped to a camera's view, by the view's width)
///    where the next laser begins. split_rings finds those places: a new ring starts where the
///    azimuth steps back by more than 20 deg, or where the azimuth travelled since the ring's
///    first return would complete a revolution (to within a quarter of the typical step). The
///    order is taken when it gives between 4 and 1024 rings holding at least 80 % of the
///    points in rings of 32 returns or more.
/// 3. Otherwise (scans in azimuth order, as nuScenes writes them, or shuffled), the elevation
///    angles: rings_from_elevation clusters them (see there). It fails where the lasers'
///    elevations are closer than their spread: lasers mounted at different heights (HDL-64E:
///    centimetres apart) see near objects at elevations up to ~1 deg from their far returns,
///    so near returns of a 64-beam sensor can be put on a neighbouring ring. Sensors with
///    1 deg or more between beams (VLP-16, HDL-32E) are recovered cleanly beyond ~5 m.
/// Rings from a ring channel or from the elevations are sorted by azimuth within each ring
/// (clockwise from behind, the way Velodyne and Ouster sensors spin), so any point order of the
/// same scan gives the same Scan.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "calibformer/io/velodyne_io.h"

namespace calibformer::refine {

/// Where a scan's rings came from (see the file comment).
enum class RingSource : uint8_t { kFileOrder = 0, kRingField = 1, kElevation = 2 };
/// "file order" | "ring field" | "elevation".
const char* to_string(RingSource source);

struct Scan {
  std::vector<Eigen::Vector3f> points;  ///< LiDAR frame [m], in file order
  std::vector<float> reflectance;       ///< as stored (KITTI: 0..1)
  std::vector<double> time_s;           ///< per-point times where the file has them, else empty
  std::vector<int64_t> ring_begin;      ///< first point of each ring, then points.size()
  int direction = 1;                    ///< +1: azimuth increases along a ring, -1: decreases
  RingSource ring_source = RingSource::kFileOrder;

  int64_t num_rings() const { return static_cast<int64_t>(ring_begin.size()) - 1; }
};

/// Builds a Scan from N x 4 float32 rows (x, y, z, reflectance), dropping non-finite points and
/// points nearer than `min_range_m` (sensor housing, ego vehicle), and finds its rings from the
/// point order or, failing that, the elevations.
Scan make_scan(const float* rows, int64_t num_points, double min_range_m);

/// As above, with the cloud's ring channel where it has one.
Scan make_scan(const io::PointCloud& cloud, double min_range_m);

/// Sets `direction` and `ring_begin` from the point order (see the file comment). A scan whose
/// points do not advance in azimuth (e.g. shuffled) gets one ring per point run that does.
void split_rings(Scan& scan);

/// Whether the rings split_rings found look like a spinning LiDAR's (see the file comment).
bool plausible_rings(const Scan& scan);

/// Ring ids (0: the highest) from the elevation angles: a histogram of the elevations of
/// returns beyond 5 m (all returns when fewer than 1000 are that far), in 0.02 deg bins, smoothed
/// over 0.1 deg; each local maximum holding at least 0.1 % of the counted returns (and 10), and at
/// least 0.2 deg above the next, is a laser; a return belongs to the laser whose elevation is
/// nearest.
std::vector<int32_t> rings_from_elevation(const std::vector<Eigen::Vector3f>& points);

/// Reorders `scan` ring by ring, each ring sorted by azimuth clockwise from behind (azimuth
/// +180 deg), from one ring id per point; sets ring_begin, direction (-1) and `source`.
void group_rings(Scan& scan, const std::vector<int32_t>& ring_ids, RingSource source);

/// Elevation of a return seen from the sensor's origin [rad].
double elevation_of(const Eigen::Vector3f& p);

/// Each ring's elevation [rad]: the median over its returns beyond 10 m (near returns carry the
/// lasers' vertical offsets), or over all of them when fewer than 20 are that far.
std::vector<double> ring_elevations(const Scan& scan);

/// The median elevation step between rings adjacent in elevation [rad] (0 with fewer than two).
double ring_spacing_rad(const Scan& scan);

/// Reflectance mapped to its rank in the scan, in [0, 1] (ties share their mean rank), so that
/// sensors with different reflectance scales (0..1, 0..255) fill a histogram alike.
std::vector<float> reflectance_ranks(const std::vector<float>& reflectance);

}  // namespace calibformer::refine
