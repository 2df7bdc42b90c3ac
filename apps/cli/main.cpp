/// calibformer: targetless LiDAR-camera extrinsic calibration. Subcommands live in cmd_*.cpp.
#include <cstdio>
#include <exception>

#include <c10/util/Exception.h>

#include "calibformer/core/device.h"
#include "calibformer/core/error.h"
#include "commands.h"

namespace calibformer::cli {

void add_common_options(CLI::App* cmd, CommonOptions* options) {
  cmd->add_option("--threads", options->threads,
                  "CPU threads for LibTorch (default: all hardware threads)");
  cmd->add_option("--onednn", options->onednn,
                  "CPU convolutions through oneDNN: auto (on with LibTorch 1.x, off with 2.x, "
                  "where Debian's 2.6 gives NaN; docs/architecture.md), on, off");
}

int apply_common_options(const CommonOptions& options) {
  core::tune_allocator();
  core::set_onednn(core::parse_onednn(options.onednn));
  return core::set_num_threads(options.threads);
}

}  // namespace calibformer::cli

int main(int argc, char** argv) {
  using namespace calibformer;
  CLI::App app{"calibformer: transformer-based targetless LiDAR-camera calibration"};
  app.require_subcommand(1);
  cli::register_project(app);
  cli::register_synth(app);
  cli::register_model_info(app);
  cli::register_train(app);
  cli::register_eval(app);
  cli::register_perturbations(app);
  cli::register_tables(app);
  cli::register_refine(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // Bad flags are configuration errors (exit 2), as a bad flag value is.
    app.exit(e);
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "calibformer: configuration error: %s\n", e.what());
    return 2;
  } catch (const c10::Error& e) {
    std::fprintf(stderr, "calibformer: %s\n", e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibformer: %s\n", e.what());
    return 1;
  }
  return 0;
}
