// dem_node under the coordinator, as a user runs it: a dry scene (no CFD node), its outputs, its
// determinism and replay, and the errors a bad DEM scene gets (exit 2, file:line:col of the
// user's scene, the rule and the fix).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "run_helpers.hpp"

namespace fs = std::filesystem;
using namespace qs::test;  // NOLINT(google-build-using-namespace)

namespace {

const std::string kBed = source("bench/dem_bed/bed.textproto");
// 10 windows of 100 steps: the lattice of DEM_BENCH protocol A starts to fall.
const std::string kShort = "--set time.t_end_s=0.0089098";

std::string write_scene(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir / name;
  std::ofstream(path) << text;
  return path;
}

std::string bed_text() {
  std::ifstream in(kBed);
  std::string s((std::istreambuf_iterator<char>(in)), {});
  // The copy lives elsewhere: point its particle file back to the bench folder.
  const std::string from = "path: \"init_10.txt\"";
  s.replace(s.find(from), from.size(), "path: \"" + source("bench/dem_bed/init_10.txt") + "\"");
  return s;
}

// A probe's CSV file: its header line and its rows of numbers.
struct Csv {
  std::string header;
  std::vector<std::vector<double>> rows;
};
Csv read_csv(const std::string& path) {
  Csv c;
  std::ifstream in(path);
  std::getline(in, c.header);
  for (std::string line; std::getline(in, line);) {
    std::vector<double> row;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) row.push_back(std::stod(cell));
    c.rows.push_back(row);
  }
  return c;
}

TEST(DemNodeIntegration, DrySceneRunsDeterministicallyAndReplays) {
  TempDir dir;
  const auto r = coordinator_run(kBed, dir / "out", kShort + " --check-determinism");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["models"]["cfd"], "none");
  EXPECT_EQ(s["metrics"]["dem.particles"].get<double>(), 1000);
  EXPECT_EQ(s["metrics"]["dem.steps"].get<double>(), 1000);
  const auto rep = run_command(bin("coordinator") + " replay " + dir / "out/journal.qsj" +
                               " --role dem --out " + dir / "replay");
  EXPECT_EQ(rep.exit_code, 0) << rep.output;
  EXPECT_NE(rep.output.find("bit for bit"), std::string::npos) << rep.output;
}

TEST(DemNodeIntegration, OutputsParticlesContactsAndProbes) {
  TempDir dir;
  std::string text = bed_text();
  text.replace(text.find("output { no_vtk: true no_bulk: true untimed_steps: 12000 }"),
               std::string("output { no_vtk: true no_bulk: true untimed_steps: 12000 }").size(),
               "output { trace { id: 1000 } }");
  text += "output { every_windows: 5 }\n";
  const auto r = coordinator_run(write_scene(dir, "bed.textproto", text), dir / "out", kShort);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"particles_000004.vtp", "particles_000009.vtp", "contacts_000009.vtp",
                        "particles.pvd", "contacts.pvd", "bulk.csv", "trace_1000.csv"})
    EXPECT_TRUE(fs::exists(dir / ("out/dem/" + std::string(f)))) << f;
  // The trace has a header and one row per window plus the initial one.
  std::ifstream in(dir / "out/dem/trace_1000.csv");
  std::string line;
  int rows = 0;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("t,x,y,z,vx", 0), 0u) << line;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 11);

  // bulk.csv: the first row against the particle file (1 mm grains of 2650 kg/m^3 on a lattice of
  // pitch 1.2 mm, apart: no contacts, no stored energy), the last against the run's metrics.
  const Csv bulk = read_csv(dir / "out/dem/bulk.csv");
  EXPECT_EQ(bulk.header,
            "t,particles,kinetic_translational_j,kinetic_rotational_j,potential_gravity_j,elastic_j,"
            "total_energy_j,coordination_number,wall_contacts,max_overlap_ratio");
  const auto& table = bulk.rows;
  ASSERT_EQ(table.size(), 11u);
  const double m = 2650 * 4.0 / 3.0 * M_PI * 0.125e-9;
  double ke = 0, pe = 0;
  std::ifstream init(source("bench/dem_bed/init_10.txt"));
  for (std::string l; std::getline(init, l);) {
    if (l.empty() || l[0] == '#') continue;
    std::stringstream ss(l);
    double id, x, y, z, vx, vy, vz;
    ss >> id >> x >> y >> z >> vx >> vy >> vz;
    ke += 0.5 * m * (vx * vx + vy * vy + vz * vz);
    pe += m * 9.81 * z;
  }
  const auto& first = table.front();
  EXPECT_EQ(first[0], 0.0);
  EXPECT_EQ(first[1], 1000.0);
  EXPECT_NEAR(first[2] / ke, 1.0, 1e-12);  // sums in another order
  EXPECT_EQ(first[3], 0.0);
  EXPECT_NEAR(first[4] / pe, 1.0, 1e-12);
  EXPECT_EQ(first[5], 0.0);
  EXPECT_NEAR(first[6] / (ke + pe), 1.0, 1e-12);
  EXPECT_EQ(first[7], 0.0);
  EXPECT_EQ(first[8], 0.0);
  const auto& last = table.back();
  const auto sm = read_json(dir / "out/summary.json")["metrics"];
  EXPECT_NEAR(last[0], 0.0089098, 1e-12);
  EXPECT_DOUBLE_EQ(last[2] + last[3], sm["dem.kinetic_energy_j"].get<double>());
  EXPECT_DOUBLE_EQ(last[7], sm["dem.coordination_number"].get<double>());
  EXPECT_DOUBLE_EQ(last[2] + last[3] + last[4] + last[5], last[6]);
  EXPECT_GT(last[8], 0.0);  // the falling lattice has reached the floor by then (1000 steps)
}

// A wall sensor's time series: the floor's normal force binned by radius from the box's centre
// (4 bins of 1.5 mm up to 6 mm), a sample every window, each averaged over its last half window.
// The falling lattice (lowest layer 0.1 mm above the floor) reaches the floor after ~4.5 ms, so
// the first samples are zero and the last ones carry force; each pressure is its bin's force over
// the bin's annulus.
TEST(DemNodeIntegration, WallSensorWritesItsTimeSeries) {
  TempDir dir;
  std::string text = bed_text();
  const std::string floor = "walls { name: \"floor\" plane { point_m { z: 0 } normal { z: 1 } } }";
  text.replace(text.find(floor), floor.size(),
               "walls { name: \"floor\" plane { point_m { z: 0 } normal { z: 1 } } sensor { bins: 4 min_m: 0 "
               "max_m: 0.006 centre_m { x: 0.006 y: 0.006 } every_s: 8.9098e-4 average_s: 4.4549e-4 } }");
  const auto r = coordinator_run(write_scene(dir, "bed.textproto", text), dir / "out", kShort);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Csv csv = read_csv(dir / "out/dem/wall_floor.csv");
  EXPECT_EQ(csv.header,
            "t,force_n_0.00075,force_n_0.00225,force_n_0.00375,force_n_0.00525,pressure_pa_0.00075,"
            "pressure_pa_0.00225,pressure_pa_0.00375,pressure_pa_0.00525");
  const auto& rows = csv.rows;
  for (const auto& row : rows) ASSERT_EQ(row.size(), 9u);
  // The first sample is due at the start and taken by the first step (a sensor sees the forces of
  // steps); then one per window.
  ASSERT_EQ(rows.size(), 11u);
  EXPECT_NEAR(rows[0][0], 8.9098e-6, 1e-15);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (k > 0) {
      EXPECT_NEAR(rows[k][0], k * 8.9098e-4, 1e-12) << k;
    }
    for (int b = 0; b < 4; ++b) {
      const double r0 = 1.5e-3 * b, r1 = r0 + 1.5e-3;
      EXPECT_DOUBLE_EQ(rows[k][5 + b], rows[k][1 + b] / (M_PI * (r1 * r1 - r0 * r0))) << k << " " << b;
      EXPECT_GE(rows[k][1 + b], 0.0) << k << " " << b;
    }
  }
  auto total = [](const std::vector<double>& row) { return row[1] + row[2] + row[3] + row[4]; };
  EXPECT_EQ(total(rows[1]), 0.0);   // 0.9 ms: still falling
  EXPECT_EQ(total(rows[4]), 0.0);   // 3.6 ms
  EXPECT_GT(total(rows[5]), 0.0);   // 4.5 ms: the lowest layer lands
  EXPECT_GT(total(rows[10]), 0.0);  // 8.9 ms: on the floor after its first bounce
}

TEST(DemNodeIntegration, BadMaterialIsAConfigErrorAtItsLine) {
  TempDir dir;
  std::string text = bed_text();
  text.replace(text.find("restitution: 0.5"), std::string("restitution: 0.5").size(), "restitution: 1.5");
  const std::string scene = write_scene(dir, "bad.textproto", text);
  const auto r = coordinator_run(scene, dir / "out");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(scene + ":19:5:"), std::string::npos) << r.output;  // the restitution line
  EXPECT_NE(r.output.find("dem.materials[0].restitution is 1.5"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rule:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(DemNodeIntegration, StepAboveTheRayleighLimitIsRefusedWithTheNumbers) {
  TempDir dir;
  // 100 steps of 4.5e-5 s = one Rayleigh time each (the limit is half of it).
  const auto r = coordinator_run(kBed, dir / "out", "--set time.window_s=0.0045 --set time.t_end_s=0.009");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("Rayleigh time 4.455e-05 s"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("fix:  set time.window_s to at most"), std::string::npos) << r.output;
}

// The linear law's step limit: t_c = pi sqrt(m* / k_n) of the lightest grains (m* = m / 2 of a 1 mm
// grain of 2650 kg/m^3), and the step may be t_c / 10 at the default fraction. With k_n = 1000 N/m,
// t_c = 8.275e-5 s, and the bed's step of 8.91e-6 s is refused; with 100 N/m (t_c = 2.6e-4 s) the
// same scene runs.
TEST(DemNodeIntegration, HookeStepAboveItsContactTimeLimitIsRefusedWithTheNumbers) {
  TempDir dir;
  const std::string from = "normal { hertz { restitution_mapping: TSUJI } }";
  for (const char* k : {"1000", "100"}) {
    std::string text = bed_text();
    text.replace(text.find(from), from.size(),
                 std::string("normal { hooke { stiffness_n_per_m: ") + k + " } }");
    const auto r = coordinator_run(write_scene(dir, std::string("hooke_") + k + ".textproto", text),
                                   dir / ("out_" + std::string(k)), kShort);
    if (std::string(k) == "1000") {
      EXPECT_EQ(r.exit_code, 2) << r.output;
      EXPECT_NE(r.output.find("linear contact time 8.275e-05 s"), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("set time.window_s to at most 0.0008275 s"), std::string::npos) << r.output;
    } else {
      ASSERT_EQ(r.exit_code, 0) << r.output;
      const auto s = read_json(dir / ("out_" + std::string(k) + "/summary.json"));
      EXPECT_EQ(s["metrics"]["dem.particles"].get<double>(), 1000);
    }
  }
}

// Fluid forces in a dry scene: dem_node reports them (its fluid_force_form), and the coordinator
// refuses a scene with no fluid to give them, before anything runs.
TEST(DemNodeIntegration, FluidForcesWithoutAFluidAreRefused) {
  TempDir dir;
  const auto r = coordinator_run(kBed, dir / "out", "--set 'dem.fluid_forces.drag.stokes={}'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("the DEM node has fluid forces (drag law stokes) but the scene has no fluid"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(DemNodeIntegration, UnknownMaterialGetsASuggestion) {
  TempDir dir;
  std::string text = bed_text();
  text.replace(text.find("walls { name: \"floor\""), std::string("walls { name: \"floor\"").size(),
               "walls { name: \"floor\" material: \"glas\"");
  const auto r = coordinator_run(write_scene(dir, "bad.textproto", text), dir / "out");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("did you mean 'glass'?"), std::string::npos) << r.output;
}

}  // namespace

namespace {

TEST(DemNodeIntegration, WindowDerivedFromTheRayleighTimeWhenNotSet) {
  TempDir dir;
  std::string text = bed_text();
  text.replace(text.find("window_s: 8.9098e-4"), std::string("window_s: 8.9098e-4").size(), "");
  const auto r = run_command(bin("coordinator") + " validate " + write_scene(dir, "s.textproto", text));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // DEM_BENCH: 0.2 x the Rayleigh time 4.45491e-5 s = 8.9098e-6 s (DEM_BENCH.md section 3).
  EXPECT_NE(r.output.find("DEM step 8.9098"), std::string::npos) << r.output;
  // The coordinator derives it from the step dem_node reports as preferred, which dem_node explains.
  EXPECT_NE(r.output.find("window derived: 100 DEM steps of 8.91e-06 s, the step the DEM node prefers"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("preferred step 8.91e-06 s = 0.2 x Rayleigh time"), std::string::npos) << r.output;
}

}  // namespace

namespace {

// The bed scene with state files every 5 windows, run for 10 windows into dir/a; returns the scene.
std::string run_with_state_files(const TempDir& dir) {
  std::string text = bed_text();
  const std::string out_line = "output { no_vtk: true no_bulk: true untimed_steps: 12000 }";
  text.replace(text.find(out_line), out_line.size(), "output { no_vtk: true state_file: true }");
  text += "output { every_windows: 5 }\n";
  const std::string scene = write_scene(dir, "bed.textproto", text);
  const auto a = coordinator_run(scene, dir / "a", kShort + " --journal none");
  EXPECT_EQ(a.exit_code, 0) << a.output;
  return scene;
}

TEST(DemNodeIntegration, RestartFromAStateFileIsBitIdentical) {
  // 10 windows in one go against 5 windows, then a restart from the state after window 4 for the
  // other 5: the final state files are the same bytes.
  TempDir dir;
  const std::string scene = run_with_state_files(dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  const auto b = coordinator_run(scene, dir / "b",
                                 "--journal none --set time.t_end_s=0.0044549 --set dem.restart_file=" +
                                     dir / "a/dem/state_000004.qsdem");
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const auto cmp =
      run_command("cmp " + dir / "a/dem/state_000009.qsdem" + " " + dir / "b/dem/state_000004.qsdem");
  EXPECT_EQ(cmp.exit_code, 0) << cmp.output;
}

TEST(DemNodeIntegration, RestartFromAStateOfAnotherLayoutIsRefusedWithTheReason) {
  // A state without the format tag (the layout before 2026-12-14 began with the time) is refused
  // at the start, with what and why, instead of restoring lists whose history it would misfile.
  TempDir dir;
  const std::string scene = run_with_state_files(dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  const auto cut = run_command("tail -c +5 " + dir / "a/dem/state_000004.qsdem" + " > " + dir / "old.qsdem");
  ASSERT_EQ(cut.exit_code, 0) << cut.output;
  const auto b = coordinator_run(
      scene, dir / "b",
      "--journal none --set time.t_end_s=0.0044549 --set dem.restart_file=" + dir / "old.qsdem");
  EXPECT_EQ(b.exit_code, 2) << b.output;  // bad input, refused when dem_node is configured
  EXPECT_FALSE(fs::exists(dir / "b")) << b.output;      // before anything is written
  EXPECT_NE(b.output.find("another version of dem_node"), std::string::npos) << b.output;
  EXPECT_NE(b.output.find("old.qsdem"), std::string::npos) << b.output;
}

}  // namespace

namespace {

TEST(DemNodeIntegration, ContinuousInsertionIsDeterministicAndReplays) {
  // 60 grains poured at 6000 per second into a box over a floor, in batches of one window: the
  // grains arrive during the run, the state (with the inserter's progress) saves and restores bit
  // for bit (--check-determinism), and the run replays.
  TempDir dir;
  const std::string scene = write_scene(dir, "pour.textproto", R"(
name: "pour"
time { window_s: 8.9098e-4 t_end_s: 0.0178196 dem_substeps: 100 }
dem {
  launch { program: "dem_node" }
  materials { name: "sand" density_kg_per_m3: 2650 youngs_modulus_pa: 1e7 poisson_ratio: 0.3 restitution: 0.5 friction: 0.5 }
  contact { rolling { elastic_plastic {} } }
  insertion {
    box { min_m { x: 0 y: 0 z: 0.002 } max_m { x: 0.01 y: 0.01 z: 0.006 } }
    size { uniform { min_diameter_m: 0.8e-3 max_diameter_m: 1.2e-3 } }
    count: 60 seed: 3 rate_per_s: 6000
  }
  walls { name: "floor" plane { point_m {} normal { z: 1 } } }
  output { no_vtk: true }
}
)");
  const auto r = coordinator_run(scene, dir / "out", "--check-determinism");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = read_json(dir / "out/summary.json");
  EXPECT_EQ(s["metrics"]["dem.particles"].get<double>(), 60);
  // bulk.csv counts the grains window by window: they arrive over the first ~10 ms.
  std::ifstream in(dir / "out/dem/bulk.csv");
  std::string line;
  std::getline(in, line);
  std::vector<double> counts;
  while (std::getline(in, line)) counts.push_back(std::stod(line.substr(line.find(',') + 1)));
  ASSERT_GE(counts.size(), 3u);
  EXPECT_LT(counts.front(), 60);
  EXPECT_EQ(counts.back(), 60);
  const auto rep = run_command(bin("coordinator") + " replay " + dir / "out/journal.qsj" +
                               " --role dem --out " + dir / "replay");
  EXPECT_EQ(rep.exit_code, 0) << rep.output;
}

}  // namespace
