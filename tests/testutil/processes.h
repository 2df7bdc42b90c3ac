#pragma once
/// @file Child processes for multi-process tests (data parallel training): run several commands
/// at once with a deadline, so a test never hangs on a stuck rendezvous.
#include <string>
#include <utility>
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

/// Runs the calibformer command of this build folder (calibformer_binary()) with `args` through
/// the shell.
ProcessResult run_calibformer(const std::string& args);

/// The line of `flag` in a command's --help text, "" when it has none.
std::string help_line(const std::string& help, const std::string& flag);

/// One child process, started with extra environment variables and optionally a file-size limit
/// (setrlimit RLIMIT_FSIZE with SIGXFSZ ignored, so writes past it fail with EFBIG as on a full
/// disk). stdout and stderr go to a log file. Killed (SIGKILL) when destroyed while running.
class ChildProcess {
 public:
  struct Options {
    /// added to this process's, replacing those of the same name
    std::vector<std::pair<std::string, std::string>> env;
    long long max_file_bytes = -1;  ///< RLIMIT_FSIZE; -1: none
  };
  ChildProcess(const std::vector<std::string>& argv, const Options& options);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// True once the process has ended (reaps it).
  bool finished();
  /// Waits at most `timeout_s`; kills it after that. The result with its output.
  ProcessResult wait(double timeout_s);
  /// SIGKILL and reap.
  void kill();
  std::string output() const;

 private:
  int pid_ = -1;
  int status_ = 0;
  bool done_ = false;
  bool killed_ = false;
  std::string log_;
};

/// Waits up to `timeout_s` for `path` to exist. True when it does.
bool wait_for_file(const std::string& path, double timeout_s);

/// Connects to 127.0.0.1:`port`, sends `bytes` and closes. False when nothing listens there.
bool send_tcp(int port, const std::string& bytes);

/// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0, then released).
int free_tcp_port();

}  // namespace calibformer::testutil
