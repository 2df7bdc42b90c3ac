/// refine_compensate: a copy of a sequence whose scans are motion-compensated (every return
/// moved into the sensor frame of the scan's time stamp with the ego speed and yaw rate that
/// ICP finds), as KITTI's odometry benchmark ships its scans: the input of
/// docs/experiments/refine_compensated_scans.md.
///
///   refine_compensate SEQUENCE OUT
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "calibformer/io/kitti_calib.h"
#include "calibformer/refine/frames.h"

#include "study/flags.h"
#include "study/refine_trials.h"

using namespace calibformer;
using namespace calibformer::study;
namespace fs = std::filesystem;

namespace {

void copy_if_exists(const fs::path& from, const fs::path& to) {
  if (fs::exists(from)) fs::copy_file(from, to, fs::copy_options::overwrite_existing);
}

void compensate(const fs::path& sequence, const fs::path& out) {
  refine::PrepareOptions prepare;
  prepare.keep_compensated = false;
  prepare.threads = 2;
  std::vector<refine::RejectedFrame> rejected;
  const auto sources = refine::list_sequence_frames(sequence, {}, 0.1, &rejected);
  const auto calib = io::read_kitti_calib(sequence / "calib.txt");
  const auto prepared = refine::prepare_frames(
      sources, refine::pinhole_for_sources(calib.K, sources), calib.T_cam_lidar, prepare);
  fs::create_directories(out / "image_2");
  fs::create_directories(out / "velodyne");
  fs::copy_file(sequence / "calib.txt", out / "calib.txt", fs::copy_options::overwrite_existing);
  copy_if_exists(sequence / "times.txt", out / "times.txt");
  for (size_t k = 0; k < sources.size() && k < prepared.motion.size(); ++k) {
    const auto& m = prepared.motion[k];
    refine::Vector6d velocity = refine::Vector6d::Zero();
    velocity[0] = m.speed_m_s;
    velocity[5] = m.yaw_rate_deg_s * kDegToRad;
    refine::write_compensated_scan(sources[k].cloud, out / "velodyne" / sources[k].cloud.filename(),
                                   velocity);
    fs::copy_file(sources[k].image, out / "image_2" / sources[k].image.filename(),
                  fs::copy_options::overwrite_existing);
    std::printf("%s: %.2f m/s, %.2f deg/s\n", m.name.c_str(), m.speed_m_s, m.yaw_rate_deg_s);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string sequence, out;
  CLI::App app{
      "A copy of a sequence with motion-compensated scans (the ego speed and yaw rate "
      "from ICP), as KITTI's odometry benchmark ships its scans",
      "refine_compensate"};
  app.add_option("sequence", sequence, "Sequence folder (calib.txt, image_2/, velodyne/)")
      ->required();
  app.add_option("out", out, "The copy's folder")->required();
  app.callback([&] { compensate(sequence, out); });
  return run_study(app, argc, argv);
}
