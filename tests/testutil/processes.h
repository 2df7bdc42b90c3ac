#pragma once
/// @file Child processes for multi-process tests (data parallel training): run several commands
/// at once with a deadline, so a test never hangs on a stuck rendezvous.
#include <string>
#include <vector>

namespace calibformer::testutil {

struct ProcessResult {
  int exit_code = -1;      ///< -1 when killed or not started
  bool timed_out = false;  ///< killed at the deadline
  std::string output;      ///< stdout and stderr together
};

/// Starts every command (argv[0] is a path, no shell) at once and waits for all of them.
/// A process still running `timeout_s` after the start, or `grace_s` after another one failed,
/// is killed (SIGKILL).
std::vector<ProcessResult> run_processes(const std::vector<std::vector<std::string>>& commands,
                                         double timeout_s,
                                         double grace_s = 10.0);

/// Runs `command` through the shell and waits: its exit code (-1 when killed) and its stdout
/// and stderr together.
ProcessResult run_shell(const std::string& command);

/// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0, then released).
int free_tcp_port();

}  // namespace calibformer::testutil
