#pragma once
/// @file A tiny KITTI odometry tree for tests: images with structure and scans that see it.
#include <filesystem>
#include <string>

namespace calibformer::testutil {

/// Writes root/sequences/NN/{image_2,velodyne,calib.txt} for `sequences` x `frames` with images
/// of width x height px (random blocks) and 2000-point scans in front of the camera, using the
/// real 2011_09_26 calib.txt fixture. Deterministic for a given `seed`.
std::filesystem::path make_kitti_tree(
    const std::string& name, int sequences, int frames, int width, int height, unsigned seed = 0);

}  // namespace calibformer::testutil
