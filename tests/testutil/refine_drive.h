#pragma once
/// @file Drives prepared for the refinement, shared by the refine and calibrate tests.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>

#include "calibformer/camera/camera.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/refine/frames.h"

namespace calibformer::testutil {

struct PreparedDrive {
  io::KittiCalib calib;   ///< the sequence's calib.txt (its extrinsic is the truth)
  camera::Camera camera;  ///< the frames' camera (camchain.yaml's lens where there is one)
  refine::PreparedFrames prepared;  ///< its frames, ready for refine_extrinsic
};

/// The frames of one KITTI odometry sequence (all, or [A, B); at most `max_frames` evenly
/// spaced ones, as `refine --max-frames`) prepared with 2 threads; fails the calling test when
/// a frame is rejected. With `deskew`, `keep_compensated` false de-skews every scan
/// (`--deskew on`) instead of leaving motion-compensated ones as stored (`--deskew auto`).
PreparedDrive prepare_sequence(const std::filesystem::path& sequence,
                               std::optional<std::pair<int64_t, int64_t>> range,
                               bool deskew,
                               int64_t max_frames = 40,
                               bool keep_compensated = true);

/// A small synthetic drive (one sequence of `frames` frames, `seed`; instantaneous scans, so
/// no de-skewing) rendered under temp_dir() / name and prepared.
PreparedDrive synthetic_drive(const std::string& name,
                              int frames = 8,
                              uint64_t seed = 41,
                              camera::LensModel lens = camera::LensModel::kPinhole);

}  // namespace calibformer::testutil
