// Child processes of the coordinator: launched with their stdout and stderr in a log file,
// killed when the coordinator dies (PR_SET_PDEATHSIG) or stops, never left behind.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace qs::coord {

class Process {
 public:
  // Starts `argv[0]` (a path) with the arguments; output goes to `log_path`.
  // `env` is added to the coordinator's environment ("NAME=value").
  Process(std::vector<std::string> argv, const std::string& log_path, std::vector<std::string> env = {});
  ~Process();  // kills and reaps
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  // Non-blocking: has it exited? Then a description ("exited with code 1", "killed by SIGKILL").
  std::optional<std::string> exited();
  // Waits up to `seconds` for a voluntary exit, then SIGTERM, then SIGKILL.
  void stop(double seconds);
  // The last `lines` lines of its log.
  std::string log_tail(int lines = 20) const;
  // Where the log is for a user: its mirror in the output folder when it was copied there (the
  // run folder's file goes with the run folder).
  const std::string& log_path() const { return mirror_.empty() ? log_path_ : mirror_; }
  // Moves the log to `dest` (the run's output folder, once the scene is checked): renamed where it
  // can be, else copied now and again when the process is stopped (the child keeps its file).
  void move_log(const std::string& dest);

 private:
  void sync_log() const;
  pid_t pid_ = -1;
  bool reaped_ = false;
  int status_ = 0;
  std::string log_path_;
  std::string mirror_;  // where the log is copied to (move_log across file systems)
};

// A program name from the scene: a path, a name beside the coordinator's own executable, or a
// name on PATH. Throws ConfigError naming the scene field when none is found.
std::string resolve_program(const std::string& program, const std::string& where);

}  // namespace qs::coord
