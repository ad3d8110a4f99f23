// Record a run, replay each role against its live node; a changed parameter is found.
#include <gtest/gtest.h>

#include "run_helpers.hpp"

namespace qs::test {
namespace {

const std::string kScene = source("configs/oscillators/scene.textproto");
const std::string kImplicit =
    "--set coupling.scheme=SERIAL_IMPLICIT --set coupling.waveform=LINEAR "
    "--set coupling.implicit.rel_tolerance=1e-10 --set coupling.implicit.aitken.initial_omega=0.5";

class Replay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const auto r = coordinator_run(kScene, *dir_ / "rec", kImplicit);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() { delete dir_; }
  static CommandResult replay(const std::string& role, const std::string& extra = "") {
    return run_command(bin("coordinator") + " replay " + (*dir_ / "rec/journal.qsj") + " --role " + role +
                       " --out " + (*dir_ / ("replay-" + role)) + " " + extra);
  }
  static TempDir* dir_;
};
TempDir* Replay::dir_ = nullptr;

TEST_F(Replay, EachRoleReproducesBitForBit) {
  for (const char* role : {"dem", "cfd"}) {
    const auto r = replay(role);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("reproduced"), std::string::npos) << r.output;
    // The live role ran alone against the replay node and got the recorded metrics.
    const auto rec = read_json(*dir_ / "rec/summary.json");
    const auto rep = read_json(*dir_ / (std::string("replay-") + role + "/summary.json"));
    EXPECT_EQ(rep["nodes"][role == std::string("dem") ? "cfd" : "dem"]["program"], "replay_node");
    EXPECT_EQ(rep["iterations"]["total"], rec["iterations"]["total"]);
    const std::string m = std::string(role) + ".max_abs_error";
    EXPECT_EQ(rep["metrics"][m].get<double>(), rec["metrics"][m].get<double>());
  }
}

TEST_F(Replay, AChangedParameterIsReportedAtItsFirstDivergence) {
  // A spring one part in 1e8 stiffer: the first Advanced already differs in the last digits.
  const auto r = replay("dem", "--set dem.oscillator.stiffness_n_per_m=4.00000004");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("first divergence"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("window 0, iteration 0"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("field 'displacement'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("index 0"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("difference"), std::string::npos) << r.output;
}

TEST_F(Replay, ALaterChangeIsFoundInItsWindow) {
  // The CFD mass's start position enters its Init output, so it diverges before any window.
  const auto r = replay("cfd", "--set cfd.oscillator.x0_m=1e-3");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("first divergence in Ready"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("field 'force'"), std::string::npos) << r.output;
}

// A run that failed (here: the CFD node killed in window 20) is replayed up to the window before.
TEST(ReplayIntegration, AFailedRunIsReplayedUpToItsLastWholeWindow) {
  TempDir dir;
  const auto rec = coordinator_run(
      kScene, dir / "rec",
      kImplicit + " --set cfd.oscillator.fault.kind=KILL --set cfd.oscillator.fault.at_window=20");
  ASSERT_EQ(rec.exit_code, 3) << rec.output;
  const auto r = run_command(bin("coordinator") + " replay " + (dir / "rec/journal.qsj") +
                             " --role dem --out " + (dir / "rep"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("reproduced"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("up to window 19"), std::string::npos) << r.output;
  EXPECT_EQ(read_json(dir / "rep/summary.json")["windows"], 20);
}

}  // namespace
}  // namespace qs::test
