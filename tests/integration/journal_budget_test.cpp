// The journal's size (docs/journal.md, "Size"): validate and run print an estimate made from the
// nodes' reports before anything is written, and a run whose journal would not fit in the free
// space is refused (exit 2, nothing written), naming the modes that fit.
#include <gtest/gtest.h>
#include <sys/statvfs.h>

#include <cmath>
#include <filesystem>
#include <regex>

#include <fmt/format.h>

#include "run_helpers.hpp"

namespace qs::test {
namespace {

namespace fs = std::filesystem;

// The number before `unit` after `label` in `text` ("full about 7.78 MB"), in bytes.
double size_after(const std::string& text, const std::string& label) {
  const std::regex re(label + R"( about ([0-9.]+) (B|kB|MB|GB|TB))");
  std::smatch m;
  if (!std::regex_search(text, m, re)) return NAN;
  const std::string u = m[2];
  const double scale = u == "B" ? 1 : u == "kB" ? 1e3 : u == "MB" ? 1e6 : u == "GB" ? 1e9 : 1e12;
  return std::stod(m[1]) * scale;
}

// The DEM bench bed (1000 grains, 120 windows, no fluid): the printed FULL and HEADERS estimates
// against the journals the runs write. The estimate counts each output once (or twice when its
// frames are too small to be referenced) and 350 B of envelope per message; FULL measured within
// 1% on this scene and on the settling scenes (docs/journal.md).
TEST(JournalBudget, TheEstimateMatchesTheJournalWritten) {
  TempDir dir;
  const auto v = run_command(bin("coordinator") + " validate " + source("bench/dem_bed/bed.textproto"));
  ASSERT_EQ(v.exit_code, 0) << v.output;
  const double full = size_after(v.output, "journal: full"), headers = size_after(v.output, "headers");
  ASSERT_TRUE(std::isfinite(full) && std::isfinite(headers)) << v.output;
  ASSERT_EQ(coordinator_run(source("bench/dem_bed/bed.textproto"), dir / "f").exit_code, 0);
  ASSERT_EQ(coordinator_run(source("bench/dem_bed/bed.textproto"), dir / "h", "--journal-mode headers").exit_code, 0);
  // FULL within 5%: the estimate is printed to 3 digits; the outputs dominate.
  EXPECT_NEAR(full, static_cast<double>(fs::file_size(dir / "f/journal.qsj")), 0.05 * full);
  // HEADERS within a factor 2: the estimate takes one mean envelope, 350 B, where a dry DEM node's
  // messages are 175 B and a coupled node's 250-490 B (docs/journal.md).
  const double h = static_cast<double>(fs::file_size(dir / "h/journal.qsj"));
  EXPECT_GT(h, 0.5 * headers);
  EXPECT_LT(h, 2 * headers);
}

// So many windows that a FULL journal needs twice the free space of the disk the test runs on
// (each window writes at least the 1000 grains' 64 kB): refused before anything is written; the
// headers mode, 1% of it, is named as fitting.
TEST(JournalBudget, AJournalThatWouldNotFitIsRefused) {
  TempDir dir;
  struct statvfs st {};
  ASSERT_EQ(::statvfs(dir.path.c_str(), &st), 0);
  const double free = static_cast<double>(st.f_bavail) * static_cast<double>(st.f_frsize);
  const double windows = std::ceil(2 * free / 64000) + 1;
  ASSERT_LT(windows, 1e11) << "a disk this large needs another scene";
  const double t_end = windows * 8.9098e-4;
  const auto r = coordinator_run(source("bench/dem_bed/bed.textproto"), dir / "out",
                                 fmt::format("--set time.t_end_s={:.17g}", t_end));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("the journal would take about"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--journal-mode headers"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out")) << r.output;
  // The same run without a journal is not refused for it (validate only: it would run for days).
  const auto v = run_command(bin("coordinator") + " validate " + source("bench/dem_bed/bed.textproto") +
                             fmt::format(" --set time.t_end_s={:.17g}", t_end));
  EXPECT_EQ(v.exit_code, 0) << v.output;
}

}  // namespace
}  // namespace qs::test
