#pragma once
/// @file Subcommand registration. Each cmd_*.cpp parses its flags and wires library calls;
/// no logic lives here. Only main.cpp catches exceptions.
#include <optional>

#include <CLI/CLI.hpp>

namespace calibformer::cli {

/// Flags every computing command shares.
struct CommonOptions {
  std::optional<int> threads;  ///< --threads N (default: the hardware's core count)
  std::string onednn = "auto";  ///< --onednn auto|on|off (core::set_onednn)
};

/// Adds --threads and --onednn to a subcommand.
void add_common_options(CLI::App* cmd, CommonOptions* options);
/// Applies them (torch's thread count, oneDNN) and returns the thread count in effect.
/// @throws ConfigError for a bad value.
int apply_common_options(const CommonOptions& options);

void register_project(CLI::App& app);
void register_synth(CLI::App& app);
void register_model_info(CLI::App& app);
void register_train(CLI::App& app);
void register_eval(CLI::App& app);
void register_perturbations(CLI::App& app);
void register_tables(CLI::App& app);
void register_refine(CLI::App& app);

}  // namespace calibformer::cli
