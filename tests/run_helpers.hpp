// Helpers for tests that run the real programs: run a command, capture its output and exit code,
// read summary.json.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace qs::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
  double seconds = 0;
};

inline std::string bin(const std::string& name) {
  return std::string(QS_BIN_DIR) + "/" + name;
}
inline std::string source(const std::string& rel) {
  return std::string(QS_SOURCE_DIR) + "/" + rel;
}

inline CommandResult run_command(const std::string& command) {
  CommandResult r;
  const auto t0 = std::chrono::steady_clock::now();
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

// A fresh folder under the system temp dir, removed by the destructor.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() /
           ("qs-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  nlohmann::json j;
  if (in) in >> j;
  return j;
}

// summary.json's metrics[key] (NaN, and a test failure, when absent).
inline double summary_metric(const nlohmann::json& s, const char* key) {
  EXPECT_TRUE(s["metrics"].contains(key)) << key;
  return s["metrics"].value(key, static_cast<double>(NAN));  // a double default: value() returns its type
}

// `coordinator run SCENE --out OUT [extra]`
inline CommandResult coordinator_run(const std::string& scene, const std::string& out,
                                     const std::string& extra = "") {
  return run_command(bin("coordinator") + " run " + scene + " --out " + out + " --no-progress " + extra);
}

// Waits up to `seconds` for the file at `path` to hold `text` (a coordinator's log line, e.g. the
// start command it prints for --attach once the endpoint is bound). True when it does.
inline bool wait_for_text(const std::string& path, const std::string& text, double seconds = 10) {
  for (int i = 0; i < static_cast<int>(seconds * 100); ++i) {
    std::ifstream in(path);
    const std::string got((std::istreambuf_iterator<char>(in)), {});
    if (got.find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

inline bool process_alive(long pid) {
  if (pid <= 0) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  if (!stat) return false;
  std::string s;
  std::getline(stat, s);
  // state is the field after the ")" of the command name; Z (zombie) is not alive
  const auto close = s.rfind(')');
  return close != std::string::npos && close + 2 < s.size() && s[close + 2] != 'Z';
}

}  // namespace qs::test
