#include "testutil/refine_drive.h"

#include <gtest/gtest.h>

#include "calibformer/io/camera_calib.h"
#include "calibformer/synth/dataset_writer.h"

#include "testutil/temp_files.h"

namespace calibformer::testutil {

PreparedDrive prepare_sequence(const std::filesystem::path& sequence,
                               std::optional<std::pair<int64_t, int64_t>> range,
                               bool deskew,
                               int64_t max_frames,
                               bool keep_compensated) {
  PreparedDrive d;
  d.calib = io::read_kitti_calib(sequence / "calib.txt");
  const bool lens = std::filesystem::exists(sequence / "camchain.yaml");
  refine::SequenceSelection selection;
  selection.range = range;
  selection.max_frames = max_frames;
  std::vector<refine::RejectedFrame> rejected;
  const auto sources = refine::list_sequence_frames(sequence, selection, 0.1, &rejected);
  EXPECT_TRUE(rejected.empty());
  refine::PrepareOptions prepare;
  prepare.deskew = deskew;
  prepare.keep_compensated = keep_compensated;
  prepare.threads = 2;
  d.camera = lens ? io::read_camera_calib(sequence / "camchain.yaml").camera
                  : refine::pinhole_for_sources(d.calib.K, sources);
  d.prepared = refine::prepare_frames(sources, d.camera, d.calib.T_cam_lidar, prepare);
  EXPECT_TRUE(d.prepared.rejected.empty());
  return d;
}

PreparedDrive synthetic_drive(const std::string& name,
                              int frames,
                              uint64_t seed,
                              camera::LensModel lens) {
  synth::SynthConfig config;
  config.num_sequences = 1;
  config.num_frames = frames;
  config.seed = seed;
  config.threads = 2;
  config.camera.lens = lens;
  const std::filesystem::path root = temp_dir() / name;
  synth::write_synth_dataset(config, root, false);
  return prepare_sequence(root / "sequences" / "00", std::nullopt, false);
}

}  // namespace calibformer::testutil
