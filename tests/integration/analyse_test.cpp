// `coordinator analyse JOURNAL`: the scene's analysis again from a FULL journal, with no node,
// gives the live run's metrics bit for bit (docs/journal.md). The implicit scheme with
// --check-determinism records several Advanced replies per window; the accepted one is the last.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "run_helpers.hpp"

namespace qs::test {
namespace {

namespace fs = std::filesystem;

void expect_same_metrics(const nlohmann::json& live, const nlohmann::json& again) {
  ASSERT_GE(again.size(), 3u) << again.dump();
  // The same set: every metric of the live run that is not a node's ("dem.*", "cfd.*", and the
  // reduced ones, which have a "dem." or "cfd." twin).
  for (const auto& [k, v] : live.items())
    if (k.find('.') == std::string::npos && !live.contains("dem." + k) && !live.contains("cfd." + k)) {
      EXPECT_TRUE(again.contains(k)) << k << " is missing from the analysis";
    }
  for (const auto& [k, v] : again.items()) {
    ASSERT_TRUE(live.contains(k)) << k;
    const double x = live[k].get<double>(), y = v.get<double>();
    EXPECT_EQ(std::memcmp(&x, &y, sizeof x), 0) << k << ": " << x << " live, " << y << " from the journal";
  }
}

TEST(Analyse, GivesTheLiveRunsMetricsBitForBit) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/settling/stokes.textproto"), dir / "live",
                                 "--check-determinism --set coupling.scheme=SERIAL_IMPLICIT "
                                 "--set coupling.implicit.rel_tolerance=1e-10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto a = run_command(bin("coordinator") + " analyse " + dir / "live/journal.qsj" + " --out " + dir / "again");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  expect_same_metrics(read_json(dir / "live/summary.json")["metrics"], read_json(dir / "again/analysis.json")["metrics"]);
  // The compared series, as the live run wrote it.
  EXPECT_EQ(run_command("cmp " + dir / "live/trace.csv" + " " + dir / "again/trace.csv").exit_code, 0);
  EXPECT_NE(a.output.find("terminal_velocity_rel_error = "), std::string::npos) << a.output;
}

// An analysis that reads the fluid's cells (the permeability of the consolidation column).
TEST(Analyse, AFluidAnalysisToo) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/consolidation/permeability.textproto"), dir / "live");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto a = run_command(bin("coordinator") + " analyse " + dir / "live/journal.qsj" + " --out " + dir / "again");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  expect_same_metrics(read_json(dir / "live/summary.json")["metrics"], read_json(dir / "again/analysis.json")["metrics"]);
}

TEST(Analyse, AJournalWithoutPayloadsIsRefused) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/settling/stokes.textproto"), dir / "live",
                                 "--journal-mode headers");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto a = run_command(bin("coordinator") + " analyse " + dir / "live/journal.qsj" + " --out " + dir / "again");
  EXPECT_EQ(a.exit_code, 2) << a.output;
  EXPECT_NE(a.output.find("needs a full journal"), std::string::npos) << a.output;
  EXPECT_FALSE(fs::exists(dir / "again"));
}

TEST(Analyse, ASceneWithoutAnalysisIsRefused) {
  TempDir dir;
  ASSERT_EQ(coordinator_run(source("configs/oscillators/scene.textproto"), dir / "live", "--set time.t_end_s=0.2").exit_code, 0);
  const auto a = run_command(bin("coordinator") + " analyse " + dir / "live/journal.qsj" + " --out " + dir / "again");
  EXPECT_EQ(a.exit_code, 2) << a.output;
  EXPECT_NE(a.output.find("no analysis section"), std::string::npos) << a.output;
  EXPECT_FALSE(fs::exists(dir / "again"));
}

}  // namespace
}  // namespace qs::test
