// The run's private folder (sockets, logs until the scene is checked) and the sweep of the
// folders that killed coordinators left behind (docs/decisions.md §47).
#pragma once

#include <filesystem>
#include <string>

namespace qs::coord {

// Whether process pid exists and is not a zombie, or is not ours to signal.
bool process_running(long pid);
// Removes, in `parent`, the run folders of this user whose coordinator is gone.
void remove_stale_run_dirs(const std::filesystem::path& parent);
// Where the private run folder goes: $TMPDIR if set, absolute and short enough, else /tmp.
std::string run_dir_parent();

// A private folder (mode 0700) quicksand-<pid>-XXXXXX in `parent`, removed with its contents.
struct RunDir {
  std::string path;
  explicit RunDir(const std::string& parent);
  RunDir(const RunDir&) = delete;
  RunDir& operator=(const RunDir&) = delete;
  ~RunDir();
};

}  // namespace qs::coord
