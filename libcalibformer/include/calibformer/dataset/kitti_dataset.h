#pragma once
/// @file An index of KITTI-layout frames (odometry `sequences/NN/{image_2,velodyne,calib.txt}`
/// or raw `DATE/DATE_drive_XXXX_sync/{image_02/data,velodyne_points/data}` with the DATE
/// folder's calibration), validated when built: files exist, scans are whole 16-byte records,
/// PNG headers give one image size per sequence. No image is decoded.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "calibformer/io/kitti_calib.h"

namespace calibformer::dataset {

struct SequenceInfo {
  std::string name;                 ///< "00" (odometry) or "2011_09_26_drive_0001" (raw)
  std::filesystem::path image_dir;  ///< folder of NNNNNN.png
  std::filesystem::path scan_dir;   ///< folder of NNNNNN.bin
  io::KittiCalib calib;
  int64_t width = 0, height = 0;    ///< image size [px], equal for every frame
  std::vector<std::string> frames;  ///< frame stems ("000000"), sorted
};

struct FrameRef {
  int32_t sequence = 0;  ///< index into KittiDataset::sequences()
  int64_t frame = 0;     ///< index into SequenceInfo::frames
};

class KittiDataset {
 public:
  /// Odometry layout: root/sequences/NN for each name in `sequences`.
  /// @throws IoError / FormatError naming the file, before any training starts.
  static KittiDataset odometry(const std::filesystem::path& root,
                               const std::vector<std::string>& sequences);
  /// One odometry-layout sequence folder `dir` ({image_2, velodyne, calib.txt}), named by the
  /// folder's name (a drive of the user's rig, `calibformer adapt`).
  static KittiDataset folder(const std::filesystem::path& dir);
  /// Raw layout: root/DATE/DATE_drive_XXXX_sync for each drive name "DATE_drive_XXXX".
  static KittiDataset raw(const std::filesystem::path& root,
                          const std::vector<std::string>& drives);

  size_t size() const { return frames_.size(); }
  const FrameRef& frame(size_t i) const { return frames_.at(i); }
  const std::vector<SequenceInfo>& sequences() const { return sequences_; }
  const SequenceInfo& sequence_of(size_t i) const;
  /// The image of frame i, or with `frame_offset` > 0 the image that many frames later, wrapping
  /// at the sequence's end (eval --image-offset); with `sequence_offset` > 0 taken from the
  /// sequence that many places later in sequences(), wrapping, at the same position modulo its
  /// length (eval --image-sequence-offset).
  std::filesystem::path image_path(size_t i,
                                   size_t frame_offset = 0,
                                   size_t sequence_offset = 0) const;
  std::filesystem::path scan_path(size_t i) const;
  /// "05/000123"
  std::string frame_name(size_t i) const;

  /// Keeps frames whose position within their sequence satisfies lo <= pos / count < hi.
  KittiDataset slice_fraction(double lo, double hi) const;

 private:
  void add_sequence(SequenceInfo info);
  std::vector<SequenceInfo> sequences_;
  std::vector<FrameRef> frames_;
};

/// Sequence lists of a named split preset for an odometry root:
/// - "paper": train and validation from 01-21, test 00 (validation is carved out of 01-21 by
///   the caller with slice_fraction, never from 00);
/// - "by-day": sequences grouped by identical calib.txt (one group per recording day); test = the
///   day of 00, validation = the day of 03, train = the other days;
/// - "synthetic": every sequence found; the last 20% (at least one) test, the one before
///   validation;
/// - "adapt": every sequence found trains, whole; validation is the last val_fraction of each,
///   frames that also train (`calibformer adapt`: one drive, no held-out frames); no test.
struct SplitSequences {
  std::vector<std::string> train, val, test;
  bool val_is_slice = false;  ///< "paper", "adapt": val = last val_fraction of each train sequence
  bool val_in_train = false;  ///< "adapt": the val slice is not carved out of train
};
/// @throws ConfigError for an unknown preset, IoError when the root has no sequences folder.
SplitSequences split_preset(const std::string& preset, const std::filesystem::path& root);

/// One split of a preset as a dataset, the one place that carves it (train, eval and the
/// benchmarks read it here): "train", "val" or "test" of split_preset(preset, root), where the
/// "paper" preset's val is the last val_fraction of each train sequence and its train the rest
/// ("adapt": train is every frame);
/// preset "raw" is the KITTI raw generalisation test (dataset::raw_generalisation_drives), with a
/// test split only. `description` (optional) receives a line for reports.
/// @throws ConfigError for an unknown preset or split; IoError when the root lacks the data.
KittiDataset open_split(const std::filesystem::path& root,
                        const std::string& preset,
                        const std::string& split,
                        double val_fraction,
                        std::string* description = nullptr);

/// Names of the odometry sequences present under root/sequences, sorted.
std::vector<std::string> list_sequences(const std::filesystem::path& root);

}  // namespace calibformer::dataset
