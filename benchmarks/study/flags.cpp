#include "study/flags.h"

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <utility>
#include <vector>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/threads.h"
#include "calibformer/refine/objectives.h"

namespace calibformer::study {
namespace {

double parse_double(const std::string& name, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) {
    throw CLI::ValidationError(name, str("'", text, "' is not a number"));
  }
  return v;
}

int parse_int(const std::string& name, const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno != 0 || v < INT_MIN ||
      v > INT_MAX) {
    throw CLI::ValidationError(name, str("'", text, "' is not an integer"));
  }
  return static_cast<int>(v);
}

/// "W1/W2/...": the widths of the edge fields, coarse to fine [px].
std::vector<double> parse_widths(const std::string& name, const std::string& text) {
  std::vector<double> widths;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t end = std::min(text.find('/', pos), text.size());
    widths.push_back(parse_double(name, text.substr(pos, end - pos)));
    pos = end + 1;
  }
  return widths;
}

/// " (default V)" for a help text.
template <typename T>
std::string by_default(const T& value) {
  return str(" (default ", value, ")");
}

void add_image_flags(CLI::App* app, refine::ImageFeatureOptions* o) {
  const refine::ImageFeatureOptions d;
  std::string widths;
  for (const double w : d.edge_widths_px) widths += (widths.empty() ? "" : "/") + str(w);
  app->add_option_function<std::string>(
         "--edge-widths-px",
         [o](const std::string& v) { o->edge_widths_px = parse_widths("--edge-widths-px", v); },
         "Widths of the edge fields, one stage each, coarse to fine: W1/W2/... [px]" +
             by_default(widths))
      ->type_name("W1/W2/...");
  add_double_flag(
      app, "--max-finest-width-deg", [o](double v) { o->max_finest_width_deg = v; },
      "A lens whose finest stage spans more at the image centre gets one at half its width [deg]" +
          by_default(d.max_finest_width_deg));
  add_double_flag(
      app, "--min-stage-width-px", [o](double v) { o->min_stage_width_px = v; },
      "No further stage narrower than this [px]" + by_default(d.min_stage_width_px));
  add_double_flag(
      app, "--grey-blur-ratio", [o](double v) { o->grey_blur_ratio = v; },
      "NID grey blur sigma over the field width" + by_default(d.grey_blur_ratio));
  add_double_flag(
      app, "--field-smoothing-px", [o](double v) { o->field_smoothing_px = v; },
      "Gaussian sigma applied to each edge field [px]" + by_default(d.field_smoothing_px));
  add_double_flag(
      app, "--pre-blur-sigma-px", [o](double v) { o->pre_blur_sigma_px = v; },
      "Gaussian blur before the image gradient [px]" + by_default(d.pre_blur_sigma_px));
  add_double_flag(
      app, "--edge-percentile", [o](double v) { o->edge_percentile = v; },
      "Gradient quantile mapped to edge strength 1" + by_default(d.edge_percentile));
}

void add_lidar_flags(CLI::App* app, refine::PrepareOptions* o) {
  const refine::PrepareOptions d;
  add_int_flag(
      app, "--min-neighbours", [o](int v) { o->lidar.min_neighbours = v; },
      "Coherent LiDAR edge samples needed nearby to keep one" + by_default(d.lidar.min_neighbours));
  add_double_flag(
      app, "--reflectance-contrast", [o](double v) { o->lidar.reflectance_contrast = v; },
      "Reflectance step over its 95th percentile for an edge (0: none)" +
          by_default(d.lidar.reflectance_contrast));
  add_switch_flag(
      app, "--local-order", [o](bool v) { o->lidar.require_local_order = v; },
      "Require the ring's local order at a depth edge" +
          by_default(d.lidar.require_local_order ? 1 : 0));
  add_double_flag(
      app, "--min-jump-m", [o](double v) { o->lidar.min_jump_m = v; },
      "Smallest range jump that counts as an edge [m]" + by_default(d.lidar.min_jump_m));
  add_double_flag(
      app, "--deskew-scale", [o](double v) { o->timing.period_s *= v; },
      "Scales every return's de-skewing displacement (through the sweep period)");
  add_int_flag(
      app, "--lidar-rotation", [o](int v) { o->timing.rotation = v; },
      "Sweep direction: +1 counter-clockwise, -1 clockwise seen from above" +
          by_default(d.timing.rotation));
}

void add_search_flags(CLI::App* app, refine::SolveOptions* o) {
  const refine::SolveOptions d;
  add_switch_flag(
      app, "--hops", [o](bool v) { o->hops = v; },
      "Search again from the best edge result moved by the hops" + by_default(d.hops ? 1 : 0));
  add_double_flag(
      app, "--hop-m", [o](double v) { o->tuning.hop_m = v; },
      "Hop along each camera axis [m]" + by_default(d.tuning.hop_m));
  add_double_flag(
      app, "--hop-deg", [o](double v) { o->tuning.hop_rad = v * M_PI / 180.0; },
      "Hop about each camera axis [deg]" + by_default(d.tuning.hop_rad * 180.0 / M_PI));
  add_int_flag(
      app, "--hop-stages", [o](int v) { o->tuning.hop_stages = v; },
      "Finest stages the hops search over" + by_default(d.tuning.hop_stages));
  add_int_flag(
      app, "--hop-distances", [o](int v) { o->tuning.hop_distances = v; },
      "Hops at 1, 2, ... this many times hop-m and hop-deg" + by_default(d.tuning.hop_distances));
  add_int_flag(
      app, "--rounds", [o](int v) { o->tuning.rounds = v; },
      "Rounds of the whole search, each centred on the last's result" +
          by_default(d.tuning.rounds));
  add_double_flag(
      app, "--hop-growth", [o](double v) { o->tuning.hop_growth = v; },
      "Each round's hops over the previous round's" + by_default(d.tuning.hop_growth));
  add_int_flag(
      app, "--full-candidates", [o](int v) { o->tuning.full_candidates = v; },
      "Best distinct edge results the full objective runs from" +
          by_default(d.tuning.full_candidates));
  add_double_flag(
      app, "--distinct-m", [o](double v) { o->tuning.distinct_m = v; },
      "Edge results closer than this are one candidate [m]" + by_default(d.tuning.distinct_m));
  add_int_flag(
      app, "--fine-full-stages", [o](int v) { o->tuning.fine_full_stages = v; },
      "Finest stages of the full objective" + by_default(d.tuning.fine_full_stages));
}

void add_objective_flags(CLI::App* app, refine::SolveOptions* o) {
  const refine::SolveOptions d;
  app->add_option_function<std::string>(
      "--objective",
      [o](const std::string& v) {
        try {
          o->objective = refine::parse_objective(v);
        } catch (const ConfigError& e) {
          throw CLI::ValidationError(std::string(e.what()));  // names the flag
        }
      },
      "edges, nid or both" + by_default(refine::objective_name(d.objective)));
  add_double_flag(
      app, "--nid-weight", [o](double v) { o->tuning.nid_weight = v; },
      "Weight of the mean NID" + by_default(d.tuning.nid_weight));
  add_int_flag(
      app, "--nid-max-points", [o](int v) { o->tuning.nid_max_points = v; },
      "Visible returns per frame used for NID" + by_default(d.tuning.nid_max_points));
  add_double_flag(
      app, "--bound-t-cm", [o](double v) { o->bound_translation_m = v / 100; },
      "Largest change of the translation per axis [cm]" + by_default(100 * d.bound_translation_m));
  add_double_flag(
      app, "--bound-r-deg", [o](double v) { o->bound_rotation_rad = v * M_PI / 180; },
      "Largest change of the rotation per axis [deg]" +
          by_default(d.bound_rotation_rad * 180.0 / M_PI));
  add_int_flag(
      app, "--iterations-per-stage", [o](int v) { o->max_iterations_per_stage = v; },
      "Most solver iterations per stage" + by_default(d.max_iterations_per_stage));
  add_double_flag(
      app, "--held-near-m", [o](double v) { o->tuning.held_translation_near_m = v; },
      "Translation held: samples nearer than this count less [m]" +
          by_default(d.tuning.held_translation_near_m));
  add_double_flag(
      app, "--held-near-power", [o](double v) { o->tuning.held_translation_near_power = v; },
      "... as (r / held-near-m) to this power" + by_default(d.tuning.held_translation_near_power));
}

}  // namespace

CLI::Option* add_double_flag(CLI::App* app,
                             const std::string& name,
                             std::function<void(double)> set,
                             const std::string& help) {
  return app
      ->add_option_function<std::string>(
          name, [name, set](const std::string& v) { set(parse_double(name, v)); }, help)
      ->type_name("FLOAT");
}

CLI::Option* add_int_flag(CLI::App* app,
                          const std::string& name,
                          std::function<void(int)> set,
                          const std::string& help) {
  return app
      ->add_option_function<std::string>(
          name, [name, set](const std::string& v) { set(parse_int(name, v)); }, help)
      ->type_name("INT");
}

CLI::Option* add_switch_flag(CLI::App* app,
                             const std::string& name,
                             std::function<void(bool)> set,
                             const std::string& help) {
  auto parse = [name, set](const std::string& v) {
    if (v == "on" || v == "true") return set(true);
    if (v == "off" || v == "false") return set(false);
    set(parse_int(name, v) != 0);
  };
  return app->add_option_function<std::string>(name, parse, help)->type_name("0|1");
}

CLI::Option* add_double_flag(CLI::App* app,
                             const std::string& name,
                             std::optional<double>* out,
                             const std::string& help) {
  return add_double_flag(
      app, name, [out](double v) { *out = v; }, help);
}

void add_feature_flags(CLI::App* app, DriveOptions* options) {
  CLI::App* group = app->add_option_group("Features", "The frames' features and scans");
  add_image_flags(group, &options->prepare.image);
  add_lidar_flags(group, &options->prepare);
  add_double_flag(
      group, "--lidar-elevation-offset-deg",
      [options](double v) { options->elevation_offset_deg = v; },
      "Added to every return's elevation [deg], as the command's flag");
  add_double_flag(
      group, "--top-weight", [options](double v) { options->top_weight = static_cast<float>(v); },
      "Scales the weight of the objects' tops' edge samples (horizontal depth "
      "edges whose lower return is the near one)");
}

void add_selection_flags(CLI::App* app, DriveOptions* options) {
  CLI::App* group = app->add_option_group("Frames", "The frames of the sequence");
  group
      ->add_option_function<std::string>(
          "--frames",
          [options](const std::string& v) {
            try {
              options->frames = refine::parse_frame_range(v);
            } catch (const ConfigError& e) {
              throw CLI::ValidationError(std::string(e.what()));  // names the flag
            }
          },
          "Frames A:B of the sequence (0-based, B excluded; default: all)")
      ->type_name("A:B");
  add_int_flag(
      group, "--max-frames", [options](int v) { options->max_frames = v; },
      "At most this many frames, evenly spaced (default: the study's own count)");
}

void add_assumed_speed_flag(CLI::App* app, std::optional<double>* speed_m_s) {
  add_double_flag(app, "--assumed-speed-m-s", speed_m_s,
                  "De-skew each scan for this forward speed along LiDAR x first [m/s] (the "
                  "default time model; default: as stored)");
}

CLI::App* add_solve_flags(CLI::App* app, refine::SolveOptions* options) {
  CLI::App* group = app->add_option_group("Solve", "The solver's options");
  add_objective_flags(group, options);
  add_search_flags(group, options);
  return group;
}

void add_trial_flags(CLI::App* app, TrialOptions* options) {
  add_solve_flags(app, &options->solve)
      ->add_flag("--verbose", options->verbose,
                 "Print every trial's signed residual, errors and scores");
}

int run_study(CLI::App& app, int argc, char** argv) {
  core::tune_allocator();  // as every command does
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", app.get_name().c_str(), e.what());
    return 1;
  }
  return 0;
}

}  // namespace calibformer::study
