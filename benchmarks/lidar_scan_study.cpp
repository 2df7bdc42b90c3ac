/// lidar_scan_study: what do the scans themselves say about the LiDAR
/// (docs/experiments/refine_kitti360_pitch.md, refine_kitti_object_yaw.md,
/// refine_compensated_scans.md)?
///
///   lidar_scan_study ground-cone SCAN...   the ground's fall-off with distance along the path
///                                          (a check of the beams' elevations)
///   lidar_scan_study seam-step SCAN... [--assumed-speed-m-s V]
///                                          the ground's range step where a sweep starts and
///                                          ends (motion during a sweep)
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "calibformer/core/order_stats.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/refine/motion.h"
#include "calibformer/refine/scan.h"

#include "study/drive.h"
#include "study/flags.h"

using namespace calibformer;
using namespace calibformer::study;
namespace fs = std::filesystem;

namespace {

/// The returns along the car's path: |y| < 2.5 m, 4 m < |x| < 30 m, z < -1 m.
std::vector<Eigen::Vector3d> path_ground(const fs::path& path) {
  const auto rows = io::read_scan(path);
  const float* p = rows.data();
  std::vector<Eigen::Vector3d> ground;
  for (int64_t i = 0; i < rows.size(); ++i, p += 4) {
    if (std::fabs(p[1]) < 2.5f && std::fabs(p[0]) > 4.0f && std::fabs(p[0]) < 30.0f &&
        p[2] < -1.0f) {
      ground.emplace_back(p[0], p[1], p[2]);
    }
  }
  return ground;
}

/// z = a + b x + c y + k |x| by least squares, twice trimmed to residuals under 0.15 m and
/// 0.06 m: (a, b, c, k).
Eigen::Vector4d fit_cone(const std::vector<Eigen::Vector3d>& ground) {
  Eigen::Vector4d c = Eigen::Vector4d::Zero();
  for (const double trim : {1e9, 0.15, 0.06}) {
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    Eigen::Vector4d b = Eigen::Vector4d::Zero();
    for (const auto& q : ground) {
      const Eigen::Vector4d f(1.0, q.x(), q.y(), std::fabs(q.x()));
      if (std::fabs(q.z() - f.dot(c)) >= trim) continue;
      A += f * f.transpose();
      b += f * q.z();
    }
    c = A.ldlt().solve(b);
  }
  return c;
}

/// k < 0 is ground falling away ahead and behind alike, as beams that point too low show it
/// (road crests do too). Prints each scan's k as an angle and the median.
void run_ground_cone(const std::vector<std::string>& scans) {
  std::vector<double> angles;
  for (const fs::path path : scans) {
    const std::vector<Eigen::Vector3d> ground = path_ground(path);
    const Eigen::Vector4d c = fit_cone(ground);
    angles.push_back(std::atan(c[3]) * 180.0 / M_PI);
    std::printf("%s: %zu ground returns, slope %.4f, k %.5f (%+.3f deg)\n", path.filename().c_str(),
                ground.size(), c[1], c[3], angles.back());
  }
  std::printf("median k: %+.3f deg over %zu scans\n", core::median(angles), angles.size());
}

/// refine::seam_step_m of each scan as stored, or after de-skewing it for a forward speed
/// (which shows what a motion-compensated scan gives).
void run_seam_step(const std::vector<std::string>& scans, std::optional<double> speed_m_s) {
  for (const fs::path path : scans) {
    const auto rows = io::read_scan(path);
    refine::Scan scan = refine::make_scan(rows.data(), rows.size(), 0.0);
    if (speed_m_s) deskew_forward(*speed_m_s, &scan);
    std::printf("%s: step %+.3f m\n", path.filename().c_str(),
                refine::seam_step_m(scan, refine::ScanTiming{}));
  }
}

struct ScanArgs {
  std::vector<std::string> scans;
  std::optional<double> speed_m_s;
};

void register_commands(CLI::App& app) {
  auto cone = std::make_shared<ScanArgs>();
  CLI::App* cmd =
      app.add_subcommand("ground-cone",
                         "The ground's fall-off with distance along the path, per scan and median "
                         "(z = a + b x + c y + k |x|; k < 0: beams pointing too low, or a crest)");
  cmd->add_option("scans", cone->scans, "KITTI .bin scans")->required();
  cmd->callback([cone] { run_ground_cone(cone->scans); });

  auto seam = std::make_shared<ScanArgs>();
  cmd = app.add_subcommand("seam-step",
                           "The range step where each scan's sweep starts and ends "
                           "(a scan already motion-compensated has none)");
  cmd->add_option("scans", seam->scans, "KITTI .bin scans")->required();
  add_assumed_speed_flag(cmd, &seam->speed_m_s);
  cmd->callback([seam] { run_seam_step(seam->scans, seam->speed_m_s); });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "What do the scans themselves say about the LiDAR: its beams' elevations and its "
      "motion during a sweep?",
      "lidar_scan_study"};
  app.require_subcommand(1);
  register_commands(app);
  return run_study(app, argc, argv);
}
