#pragma once
/// @file Adapting a trained network to one drive of the user's rig without ground truth
/// (docs/adapt.md). The label is the drive's own refined calibration: a result.json written by
/// `calibformer refine` or `calibrate`. It is checked before anything is written (the pose was
/// determined and taken, its 1-sigma and score pass AdaptOptions, its camera is the drive's),
/// because a wrong label teaches the network a wrong answer. The drive is then seen through a
/// label view (its images and scans, with the label's extrinsic as calib.txt) on which
/// train::run_training fine-tunes the base network, unchanged: fresh deviations per sample
/// around the label, validation on a fixed slice of the drive's frames (preset "adapt").
#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibformer/camera/camera.h"
#include "calibformer/config/calib_config.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/train/trainer.h"

namespace calibformer::train {

/// What a label must show to be trusted.
/// Example: AdaptOptions o; o.max_sigma_translation_m = 0.01;  // a stricter 1 cm
struct AdaptOptions {
  /// Each camera axis' 1-sigma of the label's translation at most this [m]. 2 cm: twice the
  /// 0.9-1.8 cm refine reports on 20 real KITTI-360 frames, the size of error a network stage
  /// is asked to remove (docs/calibrate.md's success criterion).
  double max_sigma_translation_m = 0.02;
  /// Each axis' 1-sigma of the label's rotation at most this [rad]: 0.1 deg (refine reports
  /// 0.03-0.04 deg on those frames; the success criterion's angle).
  double max_sigma_rotation_rad = 0.1 * M_PI / 180.0;
  /// The label's score (score_after) at least this. The score's absolute value depends on the
  /// scene and is not comparable across drives (docs/refine.md "The alignment score"), so the
  /// default asks only what refine itself asks of a result it takes: score_after at least
  /// score_before, the start not kept, the pose determined. Set it for a rig whose scores are
  /// known.
  double min_score = 0.0;
  /// @throws ConfigError naming the field, e.g. "max_sigma_translation_m = -1, expected > 0".
  void validate() const;
};

/// The parts of a result.json that adapt reads.
struct AdaptLabel {
  std::filesystem::path path;
  std::string sha256;  ///< of the file
  std::string source;  ///< "refine" or "calibrate" (a result.json with "stages")
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();
  double score_before = 0.0, score_after = 0.0;
  bool kept_start = false;
  bool determined = false;
  bool determinacy_tested = false;
  std::string determinacy_reason;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);  ///< NaN where null
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);   ///< NaN where null
  double lidar_elevation_offset_deg = 0.0;  ///< the correction the scans were refined with
  camera::Camera camera;                    ///< "camera", else the one camera of rig.yaml beside it
  std::string camera_origin;                ///< where the camera was read, for messages
};

/// Reads a label. @throws IoError (missing), FormatError naming the file and the field that is
/// missing or of the wrong type (or, with no "camera", a rig.yaml beside it that has none).
AdaptLabel read_adapt_label(const std::filesystem::path& path);

/// Checks that a label can be trusted: determined (the determinacy test ran and passed), the
/// start not kept, score_after >= score_before and >= min_score, every 1-sigma known and within
/// its bound, scans read as stored (no elevation correction: training reads them so).
/// @throws ConfigError naming the file, the field, its value and the bound.
void check_adapt_label(const AdaptLabel& label, const AdaptOptions& options);

/// Checks that the label's camera is the drive's: a pinhole (a KITTI calib.txt describes a
/// rectified camera) of the same image size and K (to 1e-9 relative).
/// @throws ConfigError naming both files, the field and both values.
void check_label_camera(const AdaptLabel& label, const dataset::SequenceInfo& drive);

/// Writes the label view `run_dir`/label_view/sequences/00: image_2 and velodyne as symbolic
/// links to the drive's folders, calib.txt the drive's calibration with the label's T_cam_lidar.
/// Returns the view's root (a KITTI odometry-layout root). @throws IoError.
std::filesystem::path write_label_view(const dataset::SequenceInfo& drive,
                                       const AdaptLabel& label,
                                       const std::filesystem::path& run_dir);

/// The fine-tuning config: the base checkpoint's config, the overlay's keys over it
/// (configs/adapt.yaml, config::apply_config_file), then the --set overrides, validated.
/// @throws ConfigError as the config readers do, and for any key that changes model.* or
///         input.* (the base weights fit the base network and input only), naming it.
config::CalibConfig adapt_config(const config::CalibConfig& base,
                                 const std::filesystem::path& overlay,
                                 const std::vector<std::string>& overrides);

struct AdaptRunOptions {
  std::filesystem::path drive;            ///< KITTI odometry-layout sequence folder
  std::filesystem::path labels;           ///< its result.json from refine or calibrate
  std::filesystem::path base_checkpoint;  ///< the network to start from
  bool base_shipped = false;              ///< the shipped default model, verified
  std::string base_sha256;                ///< the shipped model's sha256; else empty
  std::filesystem::path overlay;          ///< configs/adapt.yaml (or the user's)
  std::vector<std::string> overrides;     ///< --set key=value
  AdaptOptions checks;
  /// out_dir, resume, max_minutes, max_steps, device, progress; data_root, preset,
  /// init_weights and checkpoint_metadata are set by run_adaptation.
  TrainRunOptions train;
};

struct AdaptSummary {
  TrainSummary train;
  AdaptLabel label;
  std::filesystem::path adapt_json;  ///< out_dir/adapt.json
  int64_t frames = 0;                ///< the drive's frames, all of which train
};

/// Checks the label and the drive, then writes out_dir/label_view and out_dir/adapt.json
/// (atomic; also embedded in every checkpoint) and fine-tunes `base_config`'s network from
/// base_checkpoint's weights. Nothing is written when a check fails. With train.resume, an
/// existing adapt.json must name the same drive, label (sha256) and base checkpoint.
/// @throws ConfigError (a label or config refused, a resume of another adaptation), IoError,
///         FormatError, and what run_training throws.
AdaptSummary run_adaptation(const config::CalibConfig& base_config, const AdaptRunOptions& options);

}  // namespace calibformer::train
