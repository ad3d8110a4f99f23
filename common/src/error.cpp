#include "quicksand/error.hpp"

namespace qs {

Error::Error(ExitCode code, std::string where, std::string what, std::string rule, std::string fix)
    : std::runtime_error(where.empty() ? what : where + ": " + what),
      code_(code),
      where_(std::move(where)),
      what_(std::move(what)),
      rule_(std::move(rule)),
      fix_(std::move(fix)) {}

std::string format_error(const Error& e) {
  std::string s = e.where().empty() ? std::string() : e.where() + ": ";
  s += e.what_part();
  if (!e.rule().empty()) s += "\n  rule: " + e.rule();
  if (!e.fix().empty()) s += "\n  fix:  " + e.fix();
  return s;
}

void assertion_failed(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "internal error: assertion '%s' failed at %s:%d\n", expr, file, line);
  std::abort();
}

}  // namespace qs
