#include "run_dir.hpp"

#include <errno.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string_view>

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs::coord {

namespace fs = std::filesystem;

// Whether process pid exists and is not a zombie (a killed coordinator stays one until its
// parent reaps it, which may be never if that is an init that does not), or is not ours to signal.
bool process_running(long pid) {
  if (::kill(static_cast<pid_t>(pid), 0) != 0) return errno != ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;  // no /proc: take it as alive
  const std::size_t close = line.rfind(')');   // the state follows the command name in parentheses
  return close == std::string::npos || close + 2 >= line.size() || line[close + 2] != 'Z';
}

// A run's private folders are named quicksand-<coordinator pid>-XXXXXX. A coordinator that is
// killed (SIGKILL, the OOM killer, a batch system's time limit) cannot remove its own; each new
// run removes, in the folder where it makes its own, those of this user whose coordinator is gone
// (decisions.md §47). A folder whose pid is alive, or not ours to signal, is left alone.
void remove_stale_run_dirs(const fs::path& parent) {
  std::error_code ec;
  fs::directory_iterator it(parent, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    constexpr std::string_view prefix = "quicksand-";
    if (name.rfind(prefix, 0) != 0) continue;
    const std::size_t dash = name.find('-', prefix.size());
    if (dash == std::string::npos || dash == prefix.size() || dash > prefix.size() + 9 ||
        name.size() != dash + 7)
      continue;
    long pid = 0;
    bool digits = true;
    for (std::size_t k = prefix.size(); k < dash; ++k) {
      digits &= name[k] >= '0' && name[k] <= '9';
      pid = pid * 10 + (name[k] - '0');
    }
    struct stat st {};
    if (!digits || pid <= 0 || pid == ::getpid() || ::lstat(it->path().c_str(), &st) != 0 ||
        !S_ISDIR(st.st_mode) || st.st_uid != ::getuid())
      continue;
    if (process_running(pid)) continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}

// Where the private run folder goes: $TMPDIR if it is set, absolute and short enough for the
// socket's path (a Unix socket's path has at most 107 bytes), else /tmp.
std::string run_dir_parent() {
  const char* t = std::getenv("TMPDIR");
  if (t && t[0] == '/' && std::strlen(t) <= 60 && fs::is_directory(t)) return t;
  return "/tmp";
}

RunDir::RunDir(const std::string& parent) {
  remove_stale_run_dirs(parent);
  std::string tmpl = fmt::format("{}/quicksand-{}-XXXXXX", parent, ::getpid());
  // mkdtemp makes it mode 0700
  if (!::mkdtemp(tmpl.data()))
    throw RunError(tmpl, "cannot create the private run folder", "the folder above must be writable",
                   "free space there");
  path = tmpl;
}

RunDir::~RunDir() {
  std::error_code ec;
  fs::remove_all(path, ec);
}

}  // namespace qs::coord
