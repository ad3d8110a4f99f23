#include "journal_budget.hpp"

#include <sys/statvfs.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "quicksand/error.hpp"
#include "quicksand/log.hpp"

namespace qs::coord {

namespace fs = std::filesystem;

namespace {

// Envelope, diagnostics and record framing of one message, measured on the settling scenes'
// HEADERS journals (347 B per record on average, docs/journal.md).
constexpr double kRecordBytes = 350;
// The header's schemas (FileDescriptorSet) and versions, besides the scene text.
constexpr double kHeaderBytes = 16e3;

std::string bytes_text(double b) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB"};
  int u = 0;
  while (b >= 1000 && u < 4) {
    b /= 1000;
    ++u;
  }
  return u == 0 ? fmt::format("{:.0f} {}", b, units[u]) : fmt::format("{:.3g} {}", b, units[u]);
}

std::string mode_text(const journal::Options& m) {
  switch (m.mode) {
    case journal::Mode::full: return "full";
    case journal::Mode::headers: return "headers";
    default: return fmt::format("window:{}", m.window_k);
  }
}

// Free bytes for an unprivileged writer on the file system of `path` (its nearest existing folder).
double free_bytes(const std::string& path) {
  fs::path p = fs::absolute(path).parent_path();
  while (!p.empty() && !fs::exists(p)) p = p.parent_path();
  struct statvfs st {};
  if (p.empty() || ::statvfs(p.c_str(), &st) != 0) return INFINITY;
  return static_cast<double>(st.f_bavail) * static_cast<double>(st.f_frsize);
}

}  // namespace

double JournalEstimate::bytes(const journal::Options& mode, std::uint32_t advances) const {
  const double w = static_cast<double>(windows) * advances;
  const double headers = header_bytes + w * window_record_bytes;
  const double payload = static_cast<double>(windows) *
                         (advances * window_payload_bytes + (advances > 1 ? advances - 1 : 0) * repeat_payload_bytes);
  switch (mode.mode) {
    case journal::Mode::full: return headers + payload;
    case journal::Mode::headers: return headers;
    default:  // the last K windows whole, appended on a failure
      return headers + (windows > 0 ? payload / static_cast<double>(windows) : 0.0) *
                           static_cast<double>(std::min<std::uint64_t>(mode.window_k, windows));
  }
}

JournalEstimate estimate_journal(const ResolvedScene& s, bool check_determinism) {
  JournalEstimate e;
  e.windows = s.windows;
  e.header_bytes = kHeaderBytes + static_cast<double>(s.text.size());
  std::vector<Role> roles{Role::dem};
  if (s.has_cfd) roles.push_back(Role::cfd);
  for (Role r : roles) {
    const auto it = s.reports.find(r);
    if (it == s.reports.end() || !it->second.values.count("output_bytes_max")) {
      e.unknown_reason = fmt::format("the {} node reports no output_bytes_max", role_name(r));
      return e;
    }
    // The journal writes a frame of 4 KiB or more once and refers to it when it is forwarded to the
    // partner; smaller frames twice. A DEM or CFD output's smallest field is about a twelfth of it.
    const double out = it->second.values.at("output_bytes_max");
    e.window_payload_bytes += out < 12 * 4096 && s.has_cfd ? 2 * out : out;
    e.window_record_bytes += 2 * kRecordBytes;  // Advance and Advanced
  }
  const bool implicit = s.scheme == cfg::SERIAL_IMPLICIT;
  // Each iteration after the first sends the CFD node the accelerated DEM output: new buffers.
  if (implicit) e.repeat_payload_bytes = s.reports.at(Role::dem).values.at("output_bytes_max");
  e.advances_low = implicit ? std::max<std::uint32_t>(1, s.min_iterations) : 1;
  e.advances_high = implicit ? s.max_iterations : 1;
  if (check_determinism) {
    e.advances_low *= 2;
    e.advances_high *= 2;
  }
  e.known = true;
  return e;
}

std::string describe_journal(const JournalEstimate& e, const journal::Options& mode, const std::string& path) {
  if (path == "none") return "journal: none";
  if (!e.known) return fmt::format("journal: {} (size not estimated: {})", mode_text(mode), e.unknown_reason);
  auto size = [&](const journal::Options& m) {
    const double lo = e.bytes(m, e.advances_low), hi = e.bytes(m, e.advances_high);
    return hi > lo ? fmt::format("{} to {}", bytes_text(lo), bytes_text(hi)) : bytes_text(lo);
  };
  std::string line = fmt::format("journal: {} about {}", mode_text(mode), size(mode));
  if (mode.mode != journal::Mode::headers) line += fmt::format(" (headers about {})", size({journal::Mode::headers, 0}));
  if (e.advances_high > e.advances_low)
    line += fmt::format("; {} to {} advances per window (implicit iterations, determinism repeats)", e.advances_low,
                        e.advances_high);
  const double free = free_bytes(path);
  if (std::isfinite(free)) line += fmt::format("; {} free", bytes_text(free));
  return line;
}

void check_journal_fits(const JournalEstimate& e, const journal::Options& mode, const std::string& path) {
  if (path == "none" || !e.known) return;
  const double free = free_bytes(path);
  if (!std::isfinite(free)) return;
  if (e.bytes(mode, e.advances_low) <= free) {
    if (e.bytes(mode, e.advances_high) > free)
      log::warn("the journal takes about {} at {} advances per window and {} has {} free: a run that needs many "
                "iterations can fill it (--journal-mode headers or window:K, or --journal FILE elsewhere)",
                bytes_text(e.bytes(mode, e.advances_high)), e.advances_high, fs::absolute(path).parent_path().string(),
                bytes_text(free));
    return;
  }
  // What fits: headers, and the largest K of window:K.
  std::vector<std::string> fit;
  const journal::Options headers{journal::Mode::headers, 0};
  if (e.bytes(headers, e.advances_low) <= free) {
    fit.push_back(fmt::format("--journal-mode headers (about {})", bytes_text(e.bytes(headers, e.advances_low))));
    const double per = e.advances_low * e.window_payload_bytes;
    const double k = per > 0 ? std::floor((free - e.bytes(headers, e.advances_low)) / per) : 0;
    if (k >= 1)
      fit.push_back(fmt::format("--journal-mode window:{}", static_cast<std::uint64_t>(std::min(k, 1e6))));
  }
  fit.push_back("--journal none");
  throw ConfigError(
      fmt::format("--journal-mode {}", mode_text(mode)),
      fmt::format("the journal would take about {} and {} has {} free", bytes_text(e.bytes(mode, e.advances_low)),
                  fs::absolute(path).parent_path().string(), bytes_text(free)),
      "a run that fills its disk would stop half-way; its journal must fit before it starts (replay and "
      "analyse need full, crash triage window:K, timing headers: docs/journal.md)",
      fmt::format("use {}, or --journal FILE on a larger disk", fmt::join(fit, ", or ")));
}

}  // namespace qs::coord
