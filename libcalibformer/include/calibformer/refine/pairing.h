#pragma once
/// @file Frames from two plain folders, one of images and one of scans, as exported from a ROS
/// bag or a logger (`--images DIR --scans DIR`).
///
/// Pairing, the first rule that applies:
/// 1. **Timestamps in the file names**: every file of both folders ends its name (before the
///    extension) in a time, `1532402927.612460` (seconds, a decimal point) or an integer of 10,
///    13, 16 or 19 digits (seconds, milliseconds, microseconds, nanoseconds since the epoch, from
///    1973 on, so that a zero-padded frame number such as KITTI-360's `0000003030` is none;
///    `n015-...__CAM_FRONT__1532402927612460.jpg`, `1532402927612460.pcd`). Each image takes
///    the scan nearest in time; a pair further apart than `max_pair_gap_ms` is skipped, naming
///    both files, and a scan nearest to two images goes to the nearer. Two files of one folder
///    with the same time are duplicates: the second is skipped, naming the first.
/// 2. **times.txt**: each folder holds one, a time in seconds per line for its files in name
///    order (KITTI's times.txt); then as 1.
/// 3. **Sorted index**: the i-th image with the i-th scan, when both folders hold as many
///    (consecutive scans are then taken 0.1 s apart, for de-skewing).
/// The largest gap of the pairs kept is reported. Images are PNG or JPEG; scans KITTI `.bin`,
/// nuScenes `.pcd.bin`, `.pcd` or `.ply` (io/point_cloud_file.h).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibformer/refine/frames.h"

namespace calibformer::refine {

enum class PairingMethod { kTimestamps, kTimesFiles, kIndex };
/// "timestamps in the file names" | "times.txt" | "sorted index".
const char* to_string(PairingMethod method);

struct PairingOptions {
  double max_pair_gap_ms = 50.0;  ///< `--max-pair-gap-ms`: farther pairs are skipped
  /// @throws ConfigError naming the flag.
  void validate() const;
};

struct PairedFrames {
  std::vector<FrameSource> sources;    ///< the selected pairs, in time order
  std::vector<RejectedFrame> skipped;  ///< unpaired and duplicate files, with the reason
  PairingMethod method = PairingMethod::kIndex;
  double largest_gap_s = 0.0;  ///< over the pairs kept (0 for the sorted index)
};

/// The time [s] at the end of a file name's stem (see the file comment), or nullopt.
std::optional<double> stem_time_s(const std::string& stem);

/// A frame's image (.png, .jpg, .jpeg) or scan (.bin, hence .pcd.bin, .pcd, .ply), by extension.
bool is_image_file(const std::filesystem::path& path);
bool is_scan_file(const std::filesystem::path& path);

/// The stem of a frame file: its name without .pcd.bin, .bin, .pcd, .ply, .png, .jpg or .jpeg.
std::string frame_stem(const std::filesystem::path& path);

/// Pairs the folders' files and selects frames (`selection`, as list_sequence_frames).
/// @throws IoError when a folder is missing; ConfigError when nothing pairs (naming the files
///         and the gap), for index pairing of unequal counts, or a bad selection.
PairedFrames pair_folder_frames(const std::filesystem::path& images,
                                const std::filesystem::path& scans,
                                const SequenceSelection& selection,
                                const PairingOptions& options);

}  // namespace calibformer::refine
