#include "testutil/processes.h"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include "testutil/temp_files.h"

extern char** environ;

namespace calibformer::testutil {
namespace {
using Clock = std::chrono::steady_clock;

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

std::vector<ProcessResult> run_processes(const std::vector<std::vector<std::string>>& commands,
                                         double timeout_s,
                                         double grace_s) {
  std::vector<std::unique_ptr<ChildProcess>> children;
  for (const auto& c : commands) {
    children.push_back(std::make_unique<ChildProcess>(c, ChildProcess::Options{}));
  }
  std::vector<ProcessResult> results(commands.size());
  std::vector<bool> ended(commands.size(), false);
  const auto start = Clock::now();
  std::optional<Clock::time_point> first_failure;
  size_t running = commands.size();
  while (running > 0) {
    for (size_t i = 0; i < children.size(); ++i) {
      if (ended[i] || !children[i]->finished()) continue;
      results[i] = children[i]->wait(0.0);
      if (results[i].exit_code != 0 && !first_failure) first_failure = Clock::now();
      ended[i] = true;
      --running;
    }
    const auto now = Clock::now();
    const bool late =
        std::chrono::duration<double>(now - start).count() > timeout_s ||
        (first_failure && std::chrono::duration<double>(now - *first_failure).count() > grace_s);
    for (size_t i = 0; late && i < children.size(); ++i) {
      if (ended[i]) continue;
      children[i]->kill();
      results[i].timed_out = true;
      results[i].output = children[i]->output();
      ended[i] = true;
      --running;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return results;
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const Options& options) {
  static int count = 0;
  log_ = (temp_dir() /
          ("child_" + std::to_string(::getpid()) + "_" + std::to_string(++count) + ".log"))
             .string();
  // Everything exec needs is built before fork: the child only makes async-signal-safe calls.
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry(*e);
    const bool replaced = std::any_of(options.env.begin(), options.env.end(), [&](const auto& kv) {
      return entry.compare(0, kv.first.size() + 1, kv.first + "=") == 0;
    });
    if (!replaced) env_strings.push_back(entry);
  }
  for (const auto& [k, v] : options.env) env_strings.push_back(k + "=" + v);
  std::vector<char*> envp, args;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_copy = argv;
  for (auto& a : argv_copy) args.push_back(a.data());
  args.push_back(nullptr);
  const long long limit = options.max_file_bytes;
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
    }
    if (limit >= 0) {
      ::signal(SIGXFSZ, SIG_IGN);
      rlimit rl{static_cast<rlim_t>(limit), static_cast<rlim_t>(limit)};
      ::setrlimit(RLIMIT_FSIZE, &rl);
    }
    ::execve(args[0], args.data(), envp.data());
    ::_exit(127);
  }
  pid_ = pid;
  if (pid < 0) done_ = true;
}

ChildProcess::~ChildProcess() {
  if (!done_) kill();
}

bool ChildProcess::finished() {
  if (done_) return true;
  if (::waitpid(pid_, &status_, WNOHANG) == pid_) done_ = true;
  return done_;
}

void ChildProcess::kill() {
  if (done_) return;
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, &status_, 0);
  done_ = killed_ = true;
}

std::string ChildProcess::output() const { return read_all(log_); }

ProcessResult ChildProcess::wait(double timeout_s) {
  const auto start = Clock::now();
  ProcessResult r;
  while (!finished()) {
    if (std::chrono::duration<double>(Clock::now() - start).count() > timeout_s) {
      kill();
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  r.exit_code = (!killed_ && pid_ > 0 && WIFEXITED(status_)) ? WEXITSTATUS(status_) : -1;
  r.output = output();
  return r;
}

bool wait_for_file(const std::string& path, double timeout_s) {
  const auto start = Clock::now();
  while (::access(path.c_str(), F_OK) != 0) {
    if (std::chrono::duration<double>(Clock::now() - start).count() > timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

bool send_tcp(int port, const std::string& bytes) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  if (ok)
    ok = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
  ::close(fd);
  return ok;
}

int free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("free_tcp_port: socket() failed");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  if (!ok) throw std::runtime_error("free_tcp_port: bind/getsockname on 127.0.0.1 failed");
  return ntohs(addr.sin_port);
}

ProcessResult run_calibformer(const std::string& args) {
  return run_shell(calibformer_binary() + " " + args);
}

std::string help_line(const std::string& help, const std::string& flag) {
  const auto at = help.find("  " + flag + " ");
  if (at == std::string::npos) return "";
  return help.substr(at, help.find('\n', at) - at);
}

ProcessResult run_shell(const std::string& command) {
  ProcessResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return result;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe) != nullptr) result.output += buf;
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

}  // namespace calibformer::testutil
