// Errors and exit codes shared by all quicksand programs.
//
// Exit codes are stable and documented (docs/user-guide.md):
//   0 ok, 1 run failed, 2 usage or config error, 3 peer or protocol error.
// A user error carries four parts: where (file:line:col, or node + window + iteration), what is
// wrong, the rule, and the fix. Internal invariants use QS_ASSERT, which aborts.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace qs {

enum class ExitCode : int { ok = 0, run_failed = 1, usage = 2, peer = 3 };

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, std::string where, std::string what, std::string rule = {}, std::string fix = {});
  ExitCode code() const { return code_; }
  const std::string& where() const { return where_; }
  const std::string& what_part() const { return what_; }
  const std::string& rule() const { return rule_; }
  const std::string& fix() const { return fix_; }

 private:
  ExitCode code_;
  std::string where_, what_, rule_, fix_;
};

// Bad scene, bad command line: exit 2.
class ConfigError : public Error {
 public:
  ConfigError(std::string where, std::string what, std::string rule = {}, std::string fix = {})
      : Error(ExitCode::usage, std::move(where), std::move(what), std::move(rule), std::move(fix)) {}
};

// A node misbehaved, died, hung, or spoke the protocol wrongly: exit 3.
class PeerError : public Error {
 public:
  PeerError(std::string where, std::string what, std::string rule = {}, std::string fix = {})
      : Error(ExitCode::peer, std::move(where), std::move(what), std::move(rule), std::move(fix)) {}
};

// The run itself failed (diverged, not converged, not deterministic, replay diverged): exit 1.
class RunError : public Error {
 public:
  RunError(std::string where, std::string what, std::string rule = {}, std::string fix = {})
      : Error(ExitCode::run_failed, std::move(where), std::move(what), std::move(rule), std::move(fix)) {}
};

// Formats an error the way every program prints it, one part per line:
//   where: what
//     rule: ...
//     fix:  ...
// (the logger puts "[program] error:" in front).
std::string format_error(const Error& e);

[[noreturn]] void assertion_failed(const char* expr, const char* file, int line);

}  // namespace qs

#define QS_ASSERT(expr) ((expr) ? (void)0 : ::qs::assertion_failed(#expr, __FILE__, __LINE__))
