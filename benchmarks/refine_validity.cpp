/// refine_validity: does the score prefer the truth? The frames of a sequence at the truth
/// against 40 random moves of exactly 5 cm / 0.5 deg and of 2 cm / 0.2 deg: how often ours and
/// the naive edge score (refine_trials.h) score the truth higher (for comparing score variants).
///
///   refine_validity SEQUENCE [--deskew] [flags]
#include <cstdio>
#include <string>
#include <utility>

#include "calibformer/core/str.h"

#include "study/drive.h"
#include "study/flags.h"
#include "study/refine_trials.h"

using namespace calibformer;
using namespace calibformer::study;

namespace {

struct ValidityArgs {
  DriveOptions drive;
  refine::SolveOptions solve = study_solve_options();
  std::string sequence;
  bool deskew = false;
};

void run_validity(const ValidityArgs& a) {
  const Drive drive = load_drive(a.sequence, a.deskew, 40, a.drive);
  print_validity_header();
  const auto maps = naive_maps(drive);
  for (const auto& [t, r] : {std::pair{0.05, 0.5}, std::pair{0.02, 0.2}}) {
    print_validity(
        str(drive.frames.size(), " frames, ", t * 100, " cm / ", r, " deg"),
        validity(drive.frames, maps, drive.calib.T_cam_lidar, t, r * kDegToRad, 40, a.solve, 360),
        40);
  }
}

}  // namespace

int main(int argc, char** argv) {
  ValidityArgs a;
  CLI::App app{
      "Does the score prefer the truth? The truth against random moves of 5 cm / 0.5 deg and "
      "2 cm / 0.2 deg, ours and the naive edge score (at most 40 frames of a sequence)",
      "refine_validity"};
  app.add_option("sequence", a.sequence, "Sequence folder (calib.txt, image_2/, velodyne/)")
      ->required();
  app.add_flag("--deskew", a.deskew, "De-skew the scans (default: as stored)");
  add_feature_flags(&app, &a.drive);
  add_selection_flags(&app, &a.drive);
  add_solve_flags(&app, &a.solve);
  app.callback([&a] { run_validity(a); });
  return run_study(app, argc, argv);
}
