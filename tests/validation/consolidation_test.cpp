// Benchmark 2 of the paper, run as a user runs it (issue #5): Terzaghi's one-way drained
// consolidation of a column of 100 spheres, with c_v from two measurement runs that
// tools/consolidation.sh makes first (seepage for K, a dry load step for M). The margins are the targets; the
// measured figures are in docs/benchmarks.md.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "run_helpers.hpp"

namespace fs = std::filesystem;
using namespace qs::test;  // NOLINT(google-build-using-namespace)

namespace {

// tools/consolidation.sh with this build's coordinator: the two measurements, then the scene.
CommandResult study(const std::string& out, const std::string& options = "", const std::string& scenes = "") {
  return run_command("QS_COORDINATOR=" + bin("coordinator") + (scenes.empty() ? "" : " QS_CONSOLIDATION_SCENES=" + scenes) +
                     " " + source("tools/consolidation.sh") + " " + out + " " + options + " 2>&1");
}

TEST(Consolidation, TerzaghiWithMeasuredCv) {
  TempDir dir;
  // Each window repeated from saved state must give the same bits: this covers the servo plate's
  // position across a restore (a translation back by the difference of displacements rounded
  // differently from the steps that moved it).
  const auto r = study(dir / "out", "--check-determinism");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/consolidation/summary.json");
  EXPECT_LE(summary_metric(s, "pore_pressure_rms_error"), 0.03);
  EXPECT_LE(summary_metric(s, "degree_of_consolidation_max_error"), 0.03);
  // The target; measured 0.018 (docs/benchmarks.md: the worst contact is near the drained
  // top at T_v = 0.05, where u is interpolated between cell centres).
  EXPECT_LE(summary_metric(s, "effective_stress_balance_max_error"), 0.02);
  for (const char* p : {"cv", "H", "p0", "fluid_viscosity", "permeability_m2", "constrained_modulus_pa"})
    EXPECT_TRUE(s["parameters"].contains(p)) << p;
  // c_v is the product of the two measurements, not a fit, and they are the measurement runs'.
  const auto& p = s["parameters"];
  EXPECT_NEAR(p["cv"].get<double>(),
              p["permeability_m2"].get<double>() * p["constrained_modulus_pa"].get<double>() / p["fluid_viscosity"].get<double>(),
              1e-12 * p["cv"].get<double>());
  const auto k = read_json(dir / "out/permeability/summary.json");
  const auto m = read_json(dir / "out/dry_load/summary.json");
  EXPECT_EQ(k["status"], "ok");
  EXPECT_EQ(m["status"], "ok");
  EXPECT_EQ(p["permeability_m2"].get<double>(), summary_metric(k, "permeability_m2"));
  EXPECT_EQ(p["constrained_modulus_pa"].get<double>(), summary_metric(m, "constrained_modulus_pa"));
  // The permeability agrees with what the drag law implies for the measured porosity (Di Felice's
  // beta inverted for K) to the kernel's smoothing of the column's ends (1% here).
  EXPECT_LT(std::abs(summary_metric(k, "permeability_rel_difference_from_law")), 0.02);
  // pore_pressure.csv: the names scripts rely on, five T_v with points across the column.
  std::ifstream csv(dir / "out/consolidation/pore_pressure.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("Tv,z_over_H,p_over_p0", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_GE(rows, 5 * 30);
}

// The scene alone has no c_v: a config error at the analysis, naming the script, before anything
// runs.
TEST(Consolidation, TheSceneWithoutItsMeasurementsIsAConfigError) {
  TempDir dir;
  const auto r = coordinator_run(source("configs/consolidation/scene.textproto"), dir / "out");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("scene.textproto:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("tools/consolidation.sh"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// A measurement run that fails stops the study with its exit code, before an analysis on stale or
// missing figures.
TEST(Consolidation, AFailedMeasurementRunStopsTheStudy) {
  TempDir dir;
  fs::create_directories(dir / "scenes");
  for (const char* f : {"scene", "permeability", "dry_load"})
    fs::copy_file(source(std::string("configs/consolidation/") + f + ".textproto"),
                  dir / ("scenes/" + std::string(f) + ".textproto"));
  std::ifstream in(dir / "scenes/dry_load.textproto");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  in.close();
  text.replace(text.find("t_end_s: 0.6"), std::string("t_end_s: 0.6").size(), "t_end_s: 0.3");  // ends at the step
  std::ofstream(dir / "scenes/dry_load.textproto") << text;
  const auto r = study(dir / "out", "", dir / "scenes");
  // The load-step analysis refuses the scene (its run ends at the step) before it runs: exit 2 at
  // the line, and the study stops there.
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("dry_load.textproto:"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "out/permeability/summary.json"));
  EXPECT_FALSE(fs::exists(dir / "out/dry_load"));
  EXPECT_FALSE(fs::exists(dir / "out/consolidation"));
}

}  // namespace
