#include "quicksand/log.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

namespace qs::log {
namespace {
std::string g_program = "quicksand";
Level initial_level() {
  const char* v = std::getenv("QS_LOG");
  if (!v) return Level::info;
  if (!std::strcmp(v, "debug")) return Level::debug;
  if (!std::strcmp(v, "warn")) return Level::warn;
  if (!std::strcmp(v, "error")) return Level::error;
  return Level::info;
}
Level g_level = initial_level();
std::mutex g_mutex;
const char* name(Level l) {
  switch (l) {
    case Level::debug:
      return "debug";
    case Level::info:
      return "info";
    case Level::warn:
      return "warning";
    case Level::error:
      return "error";
  }
  return "?";
}
}  // namespace

void set_program(std::string name) {
  g_program = std::move(name);
}
void set_level(Level level) {
  g_level = level;
}
Level level() {
  return g_level;
}

void write(Level level, std::string_view message) {
  std::lock_guard lock(g_mutex);
  std::fprintf(stderr, "[%s] %s: %.*s\n", g_program.c_str(), name(level), static_cast<int>(message.size()),
               message.data());
  std::fflush(stderr);
}

}  // namespace qs::log
