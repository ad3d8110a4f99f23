#include "process.hpp"

#include <filesystem>

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "quicksand/error.hpp"

extern char** environ;

namespace qs::coord {

namespace {
std::string describe_status(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with code {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = sigabbrev_np(sig);
    return fmt::format("was killed by SIG{}", name ? name : std::to_string(sig).c_str());
  }
  return "stopped";
}
bool executable(const std::string& p) {
  return ::access(p.c_str(), X_OK) == 0;
}
}  // namespace

std::string resolve_program(const std::string& program, const std::string& where) {
  if (program.find('/') != std::string::npos) {
    if (executable(program)) return program;
  } else {
    char self[4096];
    const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
    if (n > 0) {
      self[n] = '\0';
      std::string dir(self);
      dir = dir.substr(0, dir.find_last_of('/'));
      if (executable(dir + "/" + program)) return dir + "/" + program;
    }
    if (const char* path = std::getenv("PATH")) {
      std::string p(path);
      std::size_t at = 0;
      while (at <= p.size()) {
        const auto colon = p.find(':', at);
        const std::string d = p.substr(at, colon == std::string::npos ? std::string::npos : colon - at);
        if (!d.empty() && executable(d + "/" + program)) return d + "/" + program;
        if (colon == std::string::npos) break;
        at = colon + 1;
      }
    }
  }
  throw ConfigError(where, fmt::format("program '{}' not found", program),
                    "a bare name is looked up beside the coordinator, then on PATH; a path must be "
                    "executable",
                    "build it (tools/build.sh) or give its path");
}

Process::Process(std::vector<std::string> argv, const std::string& log_path,
                 std::vector<std::string> extra_env)
    : log_path_(log_path) {
  const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    throw RunError(log_path, "cannot create a node's log file", "the run folder must be writable",
                   "check the permissions of the output folder");
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  // The environment is prepared before fork: only async-signal-safe calls happen in the child.
  std::string coord_pid = fmt::format("QS_COORDINATOR_PID={}", ::getpid());
  std::vector<char*> env;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "QS_COORDINATOR_PID=", 19) != 0) env.push_back(*e);
  env.push_back(coord_pid.data());
  for (auto& e : extra_env) env.push_back(e.data());
  env.push_back(nullptr);
  const pid_t parent = ::getpid();
  pid_ = ::fork();
  if (pid_ < 0) {
    ::close(fd);
    throw RunError("launch", fmt::format("cannot start {}: {}", argv[0], std::strerror(errno)),
                   "the machine must allow another process", "free resources and retry");
  }
  if (pid_ == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, 0);
    ::execve(args[0], args.data(), env.data());
    const char msg[] = "coordinator: exec failed\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }
  ::close(fd);
}

Process::~Process() {
  stop(0.5);
  sync_log();
}

void Process::move_log(const std::string& dest) {
  if (::rename(log_path_.c_str(), dest.c_str()) == 0) {
    log_path_ = dest;
    return;
  }
  mirror_ = dest;
  sync_log();
}

void Process::sync_log() const {
  if (mirror_.empty()) return;
  std::error_code ec;
  std::filesystem::copy_file(log_path_, mirror_, std::filesystem::copy_options::overwrite_existing, ec);
}

std::optional<std::string> Process::exited() {
  if (pid_ <= 0) return std::string("never started");
  if (!reaped_) {
    pid_t r;
    do r = ::waitpid(pid_, &status_, WNOHANG);
    while (r < 0 && errno == EINTR);
    if (r == 0) return std::nullopt;
    if (r < 0) return std::string("is gone (its exit status was lost: SIGCHLD is ignored)");
    reaped_ = true;
  }
  return describe_status(status_);
}

void Process::stop(double seconds) {
  if (pid_ <= 0 || reaped_) return;
  using Clock = std::chrono::steady_clock;
  auto wait_until = [&](Clock::time_point deadline) {
    while (Clock::now() < deadline) {
      if (exited()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return exited().has_value();
  };
  if (wait_until(Clock::now() +
                 std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds))))
    return;
  ::kill(pid_, SIGTERM);
  if (wait_until(Clock::now() + std::chrono::milliseconds(500))) return;
  ::kill(pid_, SIGKILL);
  while (::waitpid(pid_, &status_, 0) < 0 && errno == EINTR) {
  }
  reaped_ = true;
}

std::string Process::log_tail(int lines) const {
  std::ifstream in(log_path_);
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  std::string out;
  for (const auto& l : tail) out += "    | " + l + "\n";
  return out.empty() ? "    | (nothing)\n" : out;
}

}  // namespace qs::coord
