#include "run_control.h"

#include "calibformer/tensor/device.h"

namespace calibformer::cli {

void add_run_control_options(CLI::App* cmd, RunControlOptions* o) {
  cmd->add_flag("--resume", o->resume, "Continue from OUT/last.pt when it exists");
  cmd->add_option("--max-minutes", o->max_minutes,
                  "Stop (with a checkpoint) after M minutes (0: no limit)")
      ->capture_default_str();
  cmd->add_option("--max-steps", o->max_steps,
                  "Stop (with a checkpoint) once the run has made N steps in all, resumes "
                  "included (a run resumed at N trains nothing; 0: no limit)")
      ->capture_default_str();
  cmd->add_option("--device", o->device, "cpu | cuda | cuda:N")->capture_default_str();
}

void apply_run_control_options(const RunControlOptions& o, train::TrainRunOptions* run) {
  run->resume = o.resume;
  run->max_minutes = o.max_minutes;
  if (o.max_steps != 0) run->max_steps = o.max_steps;
  run->device = tensor::parse_device(o.device);
}

}  // namespace calibformer::cli
