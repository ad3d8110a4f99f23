// lammps_dem_node, the DEM role on LAMMPS (issue 16, docs/lammps.md): the scenes' LAMMPS twins
// give dem_node's benchmark metrics (each within 2%, error metrics within a stated absolute
// margin, the Terzaghi RMS within 0.005), 1 and 2 MPI ranks give the same trajectories, a saved and
// restored window repeats bit for bit (--check-determinism, implicit coupling), its journal replays,
// bad settings are refused at file:line:col before LAMMPS runs, and nothing else links LAMMPS.
// Skipped, with a message, when the node is not built (liblammps-dev missing: tools/lammps-deps.sh).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "run_helpers.hpp"

#ifndef QS_HAVE_LAMMPS
#define QS_HAVE_LAMMPS 0
#endif

namespace qs::test {
namespace {

namespace fs = std::filesystem;

class Lammps : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!QS_HAVE_LAMMPS)
      GTEST_SKIP() << "lammps_dem_node is not built: it needs Debian's liblammps-dev and openmpi-bin "
                      "(tools/lammps-deps.sh installs them; .ci/run does)";
  }
  TempDir tmp;
};

// A copy of `scene` in `dir` with `from` replaced by `to` (the scenes varied here have no relative
// paths; a copy beside the shipped scenes could be picked up by a test that lists them).
std::string variant(const std::string& scene, const std::string& from, const std::string& to, const std::string& name,
                    const TempDir& dir) {
  std::ifstream in(scene);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  const std::string path = dir / name;
  std::ofstream(path) << text;
  return path;
}

// Each metric the two runs share, within 2% (the issue's figure), except the error metrics
// (*_error, *_rel: already differences from a reference, of 1e-5 .. 1e-2), within `abs_error`.
void expect_twins(const nlohmann::json& ours, const nlohmann::json& lammps, const std::vector<std::string>& keys, double abs_error) {
  for (const auto& k : keys) {
    const double a = summary_metric(ours, k.c_str()), b = summary_metric(lammps, k.c_str());
    const bool error_metric = k.find("error") != std::string::npos || (k.size() > 4 && k.substr(k.size() - 4) == "_rel");
    if (error_metric)
      EXPECT_NEAR(b, a, abs_error) << k << ": dem_node " << a << ", lammps_dem_node " << b;
    else
      EXPECT_NEAR(b, a, 0.02 * std::abs(a)) << k << ": dem_node " << a << ", lammps_dem_node " << b;
  }
}

TEST_F(Lammps, PaperSettlingTwinMatchesDemNode) {
  const auto a = coordinator_run(source("configs/settling/paper.textproto"), tmp / "dem");
  const auto b = coordinator_run(source("configs/settling/paper_lammps.textproto"), tmp / "lammps");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const auto sa = read_json(tmp / "dem/summary.json"), sb = read_json(tmp / "lammps/summary.json");
  // The benchmark's targets (settling_test), met by the LAMMPS twin itself.
  EXPECT_LT(summary_metric(sb, "entry_time_rel_error"), 0.01);
  EXPECT_LT(summary_metric(sb, "terminal_velocity_rel_error"), 0.02);
  EXPECT_LT(summary_metric(sb, "bottom_time_rel_error"), 0.03);
  // 0.001: a tenth of the tightest target above.
  expect_twins(sa, sb,
               {"terminal_velocity_m_per_s", "entry_time_s", "bottom_time_s", "bounce_velocity_m_per_s",
                "terminal_velocity_rel_error", "entry_time_rel_error", "bottom_time_rel_error", "velocity_rel_l2_error",
                "surface_speed_rise_rel"},
               0.001);
}

TEST_F(Lammps, StokesTwinMatchesDemNode) {
  const auto a = coordinator_run(source("configs/settling/stokes.textproto"), tmp / "dem");
  const auto b = coordinator_run(source("configs/settling/stokes_lammps.textproto"), tmp / "lammps");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const auto sa = read_json(tmp / "dem/summary.json"), sb = read_json(tmp / "lammps/summary.json");
  EXPECT_LT(summary_metric(sb, "velocity_rel_l2_error"), 0.01);
  EXPECT_LT(summary_metric(sb, "terminal_velocity_rel_error"), 0.005);
  // 2e-4: a twentieth of the tightest target above (dem_node 2e-7, the twin 5.4e-5: docs/lammps.md §7).
  expect_twins(sa, sb, {"terminal_velocity_m_per_s", "terminal_velocity_rel_error", "velocity_rel_l2_error"}, 2e-4);
}

TEST_F(Lammps, ConsolidationTwinMatchesDemNode) {
  const std::string tool = source("tools/consolidation.sh");
  const auto a = run_command(tool + " " + (tmp / "dem"));
  const auto b = run_command("QS_CONSOLIDATION_SUFFIX=_lammps " + tool + " " + (tmp / "lammps"));
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  for (const char* run : {"permeability", "dry_load", "consolidation"}) {
    const auto sa = read_json(tmp / (std::string("dem/") + run + "/summary.json"));
    const auto sb = read_json(tmp / (std::string("lammps/") + run + "/summary.json"));
    if (std::string(run) == "permeability") expect_twins(sa, sb, {"permeability_m2", "bed_porosity"}, 0);
    if (std::string(run) == "dry_load") expect_twins(sa, sb, {"constrained_modulus_pa", "settlement_m"}, 0);
    if (std::string(run) == "consolidation") {
      EXPECT_LE(summary_metric(sb, "pore_pressure_rms_error"), 0.03);  // consolidation_test's target
      // The issue's 0.005 for the RMS; the degree of consolidation within the same.
      expect_twins(sa, sb, {"pore_pressure_rms_error", "degree_of_consolidation_max_error"}, 0.005);
    }
  }
}

// 100 grains in a column cut across the two ranks' boundary: the same positions, bit for bit.
TEST_F(Lammps, TwoRanksGiveTheSameTrajectory) {
  const std::string scene = source("configs/consolidation/dry_load_lammps.textproto");
  const std::string two = variant(scene, "launch { program: \"lammps_dem_node\" }",
                                  "launch { program: \"lammps_dem_node\" args: [\"--ranks\", \"2\"] }", "two.textproto", tmp);
  const auto a = coordinator_run(scene, tmp / "one");
  const auto b = coordinator_run(two, tmp / "two");
  fs::remove(two);
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const auto sa = read_json(tmp / "one/summary.json"), sb = read_json(tmp / "two/summary.json");
  EXPECT_EQ(summary_metric(sb, "dem.ranks"), 2);
  for (const char* k : {"dem.mean_z_m", "dem.max_z_m", "dem.plate_position_m", "settlement_m", "constrained_modulus_pa"})
    EXPECT_EQ(summary_metric(sa, k), summary_metric(sb, k)) << k;
}

// A save and restore (a LAMMPS restart file and a rebuild) repeats the window bit for bit, on one
// rank and two, with implicit coupling and with the determinism check.
TEST_F(Lammps, ImplicitCouplingRepeatsWindowsExactly) {
  // The consolidation column without its analysis (which needs the whole run), for 5 windows.
  const std::string scene = variant(source("configs/consolidation/scene_lammps.textproto"),
                                    "consolidation { plate: \"plate\" }", "", "implicit.textproto", tmp);
  const std::string two = variant(scene, "launch { program: \"lammps_dem_node\" }",
                                  "launch { program: \"lammps_dem_node\" args: [\"--ranks\", \"2\"] }", "two.textproto", tmp);
  const std::string opts =
      "--set time.t_end_s=0.005 --set coupling.scheme=SERIAL_IMPLICIT --set coupling.implicit.rel_tolerance=1e-6 "
      "--check-determinism";
  const auto a = coordinator_run(scene, tmp / "one", opts);
  const auto b = coordinator_run(two, tmp / "two", opts);
  fs::remove(two);
  fs::remove(scene);
  EXPECT_EQ(a.exit_code, 0) << a.output;
  EXPECT_EQ(b.exit_code, 0) << b.output;
  const auto r = run_command(bin("coordinator") + " replay " + (tmp / "one/journal.qsj") + " --role dem --out " + (tmp / "replay"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("match the journal bit for bit"), std::string::npos) << r.output;
}

// A grain thrown at the floor at 0.5 m/s in vacuum without gravity rebounds at the restitution its
// damping law realises (closures::restitution_of_damping, an independent RK4 of the clipped Hertz
// impact; validate prints it): 0.5503 for e = 0.5 with the TSUJI mapping, 0.5 with EXACT. The
// rebound speed is the dump's vz once the grain has left the floor (written with 6 digits).
// LAMMPS's velocity Verlet damps with the half-step velocity: the restitution converges to the
// ODE's at first order in the step (EXACT: 0.5094, 0.5007, 0.49999 at 12, 48 and 190 steps per
// contact), so the test takes 190 steps per contact and a margin of 5e-4.
TEST_F(Lammps, GrainReboundsAtItsRealisedRestitution) {
  for (const char* mapping : {"TSUJI", "EXACT"}) {
    const std::string scene = tmp / (std::string("drop_") + mapping + ".textproto");
    std::ofstream(scene) << R"(name: "drop"
time { t_end_s: 0.02 window_s: 0.001 dem_substeps: 1600 }
dem {
  launch { program: "lammps_dem_node" }
  materials { name: "sand" density_kg_per_m3: 2650 youngs_modulus_pa: 1e7 poisson_ratio: 0.3 restitution: 0.5 friction: 0.5 }
  contact { normal { hertz { restitution_mapping: )" << mapping << R"( } } tangential { mindlin {} } }
  insertion {
    size { monodisperse { diameter_m: 0.001 } }
    lattice { origin_m { x: 0.005 y: 0.005 z: 0.0025 } spacing_m: 0.001 nx: 1 ny: 1 nz: 1 }
    velocity_m_per_s { z: -0.5 }
  }
  walls { name: "floor" plane { point_m { z: 0 } normal { z: 1 } } }
  gravity { acceleration_m_per_s2 { z: 0 } }
  box_min_m { x: 0 y: 0 z: -0.001 }
  box_max_m { x: 0.01 y: 0.01 z: 0.012 }
}
output { every_windows: 1 }
)";
    const std::string out = tmp / (std::string("drop_") + mapping);
    const auto r = coordinator_run(scene, out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    // The last window's dump (id type radius x y z vx vy vz ...): the grain left the floor at
    // about 4 ms and flies at its rebound speed.
    std::ifstream in(out + "/dem/particles_000019.dump");
    ASSERT_TRUE(in);
    std::string line;
    while (std::getline(in, line) && line.rfind("ITEM: ATOMS", 0) != 0) {
    }
    double id, type, radius, x, y, z, vx, vy, vz;
    in >> id >> type >> radius >> x >> y >> z >> vx >> vy >> vz;
    const double expect = std::string(mapping) == "EXACT" ? 0.5 : 0.5503;
    EXPECT_GT(z, 0.0025) << mapping << ": the grain did not rebound";
    EXPECT_NEAR(vz / 0.5, expect, 5e-4) << mapping;
  }
}

TEST_F(Lammps, RefusesWhatLammpsCannotExpressBeforeItRuns) {
  const std::string scene = source("configs/settling/paper_lammps.textproto");
  struct Case {
    const char* from;
    const char* to;
    const char* says;
  } cases[] = {
      {"normal { z: 1 }", "normal { y: 1 z: 1 }", "not along x, y or z"},
      {"  box_min_m { x: 0 y: 0 z: -0.001 }\n", "", "no simulation box"},
      {"restitution: 0.5", "restitution: 0.01", "more damping than LAMMPS's tsuji fit reaches"},
      {"friction: 0.5", "friktion: 0.5", "friction"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string bad = variant(scene, c.from, c.to, "bad" + std::to_string(k++) + ".textproto", tmp);
    const auto r = coordinator_run(bad, tmp / ("bad" + std::to_string(k)));
    fs::remove(bad);
    EXPECT_EQ(r.exit_code, 2) << c.to << ":\n" << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(".textproto:"), std::string::npos) << "no file:line:col:\n" << r.output;
    EXPECT_FALSE(fs::exists(tmp / ("bad" + std::to_string(k) + "/summary.json"))) << "a refused run wrote its output";
  }
}

// LAMMPS is GPL-2: only lammps_dem_node links it.
TEST_F(Lammps, OnlyTheLammpsNodeLinksLammps) {
  for (const auto& entry : fs::directory_iterator(QS_BIN_DIR)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || name == "lammps_dem_node" || name.find('.') != std::string::npos) continue;
    const auto r = run_command("ldd " + entry.path().string());
    EXPECT_EQ(r.output.find("liblammps"), std::string::npos) << name << " links LAMMPS";
  }
  const auto r = run_command("ldd " + bin("lammps_dem_node"));
  EXPECT_NE(r.output.find("liblammps"), std::string::npos) << "the check above cannot see a link: " << r.output;
}

}  // namespace
}  // namespace qs::test
