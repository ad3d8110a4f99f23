// The hard cases of issue 18 (docs/benchmarks.md "Hard cases"), run as a user runs them: the
// coordinator with the real nodes on the scenes of configs/stability/, one scene per case. Each case
// must finish without NaN or blow-up, keep its energy bounded, and meet its accuracy figure against
// a reference the run does not produce itself: a closed form (the drag law's terminal velocity,
// formulas.md §2.4; Stokes' transient; the Rayleigh time), the drag law's ODE (the settling
// analysis, analysis/analysis.cpp), Terzaghi's series, or the energy balance. The margins are the
// issue's targets; the measured figures are in docs/benchmarks.md. CTest labels: validation and
// stability (`ctest --test-dir build -L stability`).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "run_helpers.hpp"

namespace fs = std::filesystem;
using namespace qs::test;  // NOLINT(google-build-using-namespace)

namespace {

std::string scene(const std::string& name) { return source("configs/stability/" + name + ".textproto"); }

// A CSV file with a header line, by column name.
std::map<std::string, std::vector<double>> read_csv(const std::string& path) {
  std::map<std::string, std::vector<double>> cols;
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> names;
  if (!std::getline(in, line)) return cols;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) names.push_back(line);
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    for (std::size_t k = 0; k < names.size() && std::getline(ss, cell, ','); ++k) cols[names[k]].push_back(std::stod(cell));
  }
  return cols;
}

// Every metric of the run is a finite number: no NaN or infinity anywhere (the analysis leaves out
// a metric it cannot form, so a NaN could only come from the nodes' own figures).
void expect_all_finite(const nlohmann::json& s) {
  ASSERT_TRUE(s.contains("metrics"));
  for (const auto& [key, v] : s["metrics"].items())
    if (v.is_number()) {
      EXPECT_TRUE(std::isfinite(v.get<double>())) << key;
    }
}

// The drag law's terminal velocity at eps = 1 for Di Felice's law (Dallavalle's Cd), in closed form
// (formulas.md §2.4): s = sqrt(4 Ar / 3), sqrt(Re_t) = (-4.8 + sqrt(23.04 + 2.52 s)) / 1.26,
// |v_t| = Re_t mu / (rho d). Independent of the analysis's bisection on the closures library's beta.
double dallavalle_terminal_velocity(const nlohmann::json& p) {
  const double d = p["particle_diameter"], rho_p = p["particle_density"], rho = p["fluid_density"];
  const double mu = p["fluid_viscosity"], g = p["gravity"];
  const double ar = rho * std::abs(rho_p - rho) * g * d * d * d / (mu * mu);
  const double s = std::sqrt(4 * ar / 3);
  const double sqrt_re = (-4.8 + std::sqrt(23.04 + 2.52 * s)) / 1.26;
  return sqrt_re * sqrt_re * mu / (rho * d);
}

struct SceneRun {
  CommandResult result;
  nlohmann::json summary;
};
SceneRun run_scene(const TempDir& dir, const std::string& scene_path, const std::string& out, const std::string& extra = "") {
  SceneRun r;
  r.result = coordinator_run(scene_path, dir / out, "--journal none " + extra);
  r.summary = read_json(dir / (out + "/summary.json"));
  return r;
}

// A run of `scene_path` that must succeed with every metric finite: its summary.
nlohmann::json run_ok(const TempDir& dir, const std::string& scene_path, const std::string& out, const std::string& extra = "") {
  const SceneRun r = run_scene(dir, scene_path, out, extra);
  EXPECT_EQ(r.result.exit_code, 0) << r.result.output;
  expect_all_finite(r.summary);
  return r.summary;
}

// The run's terminal velocity against the law's closed form, within `target`, with the kinetic
// energy's bound: the speed may exceed the reference's largest by the target at most, the kinetic
// energy by its square. The analysis's own reference must be the closed form too (its bisection
// converges to round-off).
void expect_law_terminal_velocity(const nlohmann::json& s, double target) {
  const double v_t = dallavalle_terminal_velocity(s["parameters"]);
  EXPECT_NEAR(summary_metric(s, "terminal_velocity_reference_m_per_s"), v_t, 1e-9 * v_t);
  EXPECT_LT(std::abs(summary_metric(s, "terminal_velocity_m_per_s") / v_t - 1), target);
  EXPECT_LT(summary_metric(s, "kinetic_energy_max_over_reference"), (1 + target) * (1 + target));
}

// Case 1: the grain's relaxation time is 1/27 of the window, 100 sub-steps; terminal velocity
// within 1% of the law's.
TEST(Stability, FineGrainRelaxingWithinTheWindowReachesTheLawsTerminalVelocity) {
  TempDir dir;
  const auto s = run_ok(dir, scene("fine_grain"), "out", "--check-determinism");
  const auto& p = s["parameters"];
  // The case's premise: tau_p = rho_p d^2 / (18 mu) far below the window (a tenth at most).
  const double d = p["particle_diameter"], tau_p = p["particle_density"].get<double>() * d * d / (18 * p["fluid_viscosity"].get<double>());
  EXPECT_LT(tau_p, 0.1 * p["window_s"].get<double>());
  EXPECT_EQ(s["dem_substeps"].get<int>(), 100);
  // The target, 1%; measured 0.02%, and a kinetic energy 1.0005 of the reference's.
  expect_law_terminal_velocity(s, 0.01);
}

// Case 2: a particle of 0.3 times the water's density, its added mass (C_m = 0.5) above its own,
// rises to the surface; rise velocity within 3% of the law's.
TEST(Stability, LightParticleRisesAtTheLawsVelocity) {
  TempDir dir;
  const auto s = run_ok(dir, scene("light_particle"), "out", "--check-determinism");
  const auto& p = s["parameters"];
  EXPECT_EQ(p["direction"], "rising");
  EXPECT_NEAR(p["particle_density"].get<double>() / p["fluid_density"].get<double>(), 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(p["added_mass_coefficient"].get<double>(), 0.5);
  // The target, 3%; measured 0.02%, and a kinetic energy 1.0004 of the reference's
  // (afterwards it floats, bobbing less).
  expect_law_terminal_velocity(s, 0.03);
  // It reaches the surface when the ODE does, within the target (measured 0.3%: the run's surface
  // is smeared over a cell).
  EXPECT_LT(summary_metric(s, "surface_time_rel_error"), 0.03);
  // It floats at the surface. The mixture density at its centre goes from the water's to the air's
  // between the centres of the 5 mm cells below and above the level, and it floats where that is
  // its own density, 1.0 mm above the level (measured 1.3 mm at the end, bobbing): within half a
  // cell.
  const auto trace = read_csv(dir / "out/trace.csv");
  ASSERT_FALSE(trace.at("z").empty());
  EXPECT_NEAR(trace.at("z").back(), p["water_level"].get<double>(), 0.0025);
}

// Case 3: a dense bed (porosity 0.44) under a sudden load, confined in 1-D. The explicit coupling
// is unstable there (docs/preflight.md §2); the pre-flight guard refuses it and names the implicit
// scheme, which the scene uses.
TEST(Stability, DenseBedConsolidatesWithTheImplicitScheme) {
  TempDir dir;
  const auto r = run_command("QS_COORDINATOR=" + bin("coordinator") + " QS_CONSOLIDATION_SCENES=" +
                             source("configs/stability/dense_bed") + " " + source("tools/consolidation.sh") + " " +
                             dir / "out" + " --journal none");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto k = read_json(dir / "out/permeability/summary.json");
  const auto s = read_json(dir / "out/consolidation/summary.json");
  expect_all_finite(k);
  expect_all_finite(s);
  // The case's premise, as the fluid measures it (geometric 0.444).
  EXPECT_LT(summary_metric(k, "bed_porosity"), 0.45);
  EXPECT_EQ(s["iterations"]["data"], "fluid_force, drag_beta");
  EXPECT_GT(s["iterations"]["mean"].get<double>(), 1.0);  // iterated, not explicit
  // The consolidation benchmark's targets (tests/validation/consolidation_test.cpp); measured
  // 0.016, 0.019 and 1.1%.
  EXPECT_LE(summary_metric(s, "pore_pressure_rms_error"), 0.03);
  EXPECT_LE(summary_metric(s, "degree_of_consolidation_max_error"), 0.03);
  EXPECT_LE(summary_metric(s, "effective_stress_balance_max_error"), 0.02);
  // The target: the pore pressure never above 1.05 p0 (measured 1.032, at the ramp's end;
  // a step at once makes the plate ring to 1.47 p0, see the scene).
  EXPECT_LE(summary_metric(s, "pore_pressure_max_over_p0"), 1.05);
  // The same column with the explicit scheme: the pre-flight guard refuses it before anything
  // starts (exit 2, nothing written), naming its growth factor (1.19 a window for the flow column's
  // porosity 0.457 over its cells and relaxation time 0.085 ms) and the fix.
  std::ifstream in(source("configs/stability/dense_bed/permeability.textproto"));
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string implicit = "  scheme: SERIAL_IMPLICIT\n  implicit { rel_tolerance: 1e-4 anderson { depth: 8 reuse_windows: 3 } }\n";
  ASSERT_NE(text.find(implicit), std::string::npos);
  text.replace(text.find(implicit), implicit.size(), "  scheme: SERIAL_EXPLICIT\n");
  std::ofstream(dir / "explicit.textproto") << text;
  const auto refused = coordinator_run(dir / "explicit.textproto", dir / "refused", "--journal none");
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_FALSE(fs::exists(dir / "refused"));
  for (const char* part : {"explicit.textproto:", "pre-flight guard refuses the scene (explicit_dense_bed)",
                           "grows by 1.19 per window", "rule:", "SERIAL_IMPLICIT", "accept: \"explicit_dense_bed\""})
    EXPECT_NE(refused.output.find(part), std::string::npos) << part << "\n" << refused.output;
  // Accepted, the risk is real: its grains blow up (overlapping by their radius) within 0.2 s.
  std::ofstream(dir / "explicit.textproto", std::ios::app) << "preflight { accept: \"explicit_dense_bed\" }\n";
  const SceneRun e = run_scene(dir, dir / "explicit.textproto", "explicit", "--set time.t_end_s=0.2");
  EXPECT_NE(e.result.exit_code, 0) << e.result.output;
  EXPECT_NE(e.result.output.find("overlap"), std::string::npos) << e.result.output;
  EXPECT_NE(e.result.output.find("accepted risk: explicit_dense_bed"), std::string::npos) << e.result.output;
}

// The guard's accepted risks must name one of its checks: a misspelt one is refused at its line
// with "did you mean", and `validate` prints the guard's numbers for a scene it passes.
TEST(Stability, PreflightNamesItsChecksAndPrintsItsNumbers) {
  TempDir dir;
  std::ifstream in(scene("fine_grain"));
  std::string text((std::istreambuf_iterator<char>(in)), {});
  std::ofstream(dir / "typo.textproto") << text << "preflight { accept: \"explicit_dense_beds\" }\n";
  const auto typo = run_command(bin("coordinator") + " validate " + dir / "typo.textproto");
  EXPECT_EQ(typo.exit_code, 2) << typo.output;
  for (const char* part : {"typo.textproto:", "preflight.accept names 'explicit_dense_beds'", "did you mean 'explicit_dense_bed'?"})
    EXPECT_NE(typo.output.find(part), std::string::npos) << part << "\n" << typo.output;
  // Case 1's grain: tau_p = rho_s d^2 / (18 mu) / 0.96 (Di Felice's creeping limit) = 0.383 ms.
  const auto ok = run_command(bin("coordinator") + " validate " + scene("fine_grain"));
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  for (const char* part : {"# pre-flight", "relaxation time", "(creeping flow)", "exponential update", "cells:",
                           "viscous number of the window", "explicit growth factor per window"})
    EXPECT_NE(ok.output.find(part), std::string::npos) << part << "\n" << ok.output;
}

// Case 4: cells half a grain wide. With the centre mapping cfd_node refuses the scene at the
// mapping's line; with the kernel (the refusal's fix) or the divided mapping the porosity stays in
// [porosity_floor, 1] and the run stays finite.
TEST(Stability, CellsSmallerThanAGrainRefuseTheCentreMappingAndKeepThePorosityBounded) {
  TempDir dir;
  std::ifstream in(scene("small_cells"));
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string kernel = "void_fraction { kernel { bandwidth_m: 0.001 } }";
  ASSERT_NE(text.find(kernel), std::string::npos);
  std::string centre = text;
  centre.replace(centre.find(kernel), kernel.size(), "void_fraction { centre {} }");
  std::ofstream(dir / "centre.textproto") << centre;
  const auto refused = coordinator_run(dir / "centre.textproto", dir / "refused");
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_FALSE(fs::exists(dir / "refused"));  // a config error writes nothing
  for (const char* part : {"centre.textproto:", "centre mapping", "0.5 times the largest grain", "rule:", "kernel { bandwidth_m: 0.001 }",
                           "cfd.grid.nx at most 6"})
    EXPECT_NE(refused.output.find(part), std::string::npos) << part << "\n" << refused.output;
  // The default floor (docs/cfd.md §5).
  const double floor = 0.2;
  for (const char* mapping : {"", "--set cfd.void_fraction.divided={}"}) {
    SCOPED_TRACE(mapping);
    const auto r = run_ok(dir, scene("small_cells"), std::string("out") + (*mapping ? "_divided" : ""), mapping);
    // The kernel measured [0.965, 1], the divided mapping [0.2, 1]: it hits the floor.
    EXPECT_GE(summary_metric(r, "cfd.porosity_min"), floor);
    EXPECT_LE(summary_metric(r, "cfd.porosity_max"), 1.0);
    // Energy bound: nothing here makes the grain faster than the ODE's (measured 0.93 and 0.40).
    EXPECT_LE(summary_metric(r, "kinetic_energy_max_over_reference"), 1.0);
  }
}

// Case 5: a 3 mm steel sphere at a particle Reynolds number near 1000; terminal velocity within 3%.
TEST(Stability, SteelSphereNearReynoldsThousandReachesTheLawsTerminalVelocity) {
  TempDir dir;
  const auto s = run_ok(dir, scene("steel_sphere"), "out", "--check-determinism");
  const auto& p = s["parameters"];
  EXPECT_DOUBLE_EQ(p["particle_diameter"].get<double>(), 0.003);
  EXPECT_DOUBLE_EQ(p["particle_density"].get<double>(), 7800);
  const double v_t = dallavalle_terminal_velocity(p);
  const double re = p["fluid_density"].get<double>() * p["particle_diameter"].get<double>() * v_t / p["fluid_viscosity"].get<double>();
  EXPECT_GT(re, 800);   // "near 1000": 988
  EXPECT_LT(re, 1250);
  // The target, 3%; measured 0.03%, and a kinetic energy 0.9996 of the reference's.
  expect_law_terminal_velocity(s, 0.03);
}

// The largest rise of bulk.csv's total energy above its lowest value so far, and the range, over
// the largest kinetic energy; and the end's loss, likewise.
struct EnergyRecord {
  double rise = 0, range = 0, loss = 0;
  int samples_in_contact = 0;
};
EnergyRecord energy_record(const std::string& bulk) {
  const auto b = read_csv(bulk);
  EnergyRecord e;
  const auto& total = b.at("total_energy_j");
  double k_max = 0, low = total.at(0), lo = total[0], hi = total[0];
  for (std::size_t i = 0; i < total.size(); ++i) {
    k_max = std::max(k_max, b.at("kinetic_translational_j")[i] + b.at("kinetic_rotational_j")[i]);
    e.rise = std::max(e.rise, total[i] - low);
    low = std::min(low, total[i]);
    lo = std::min(lo, total[i]), hi = std::max(hi, total[i]);
    if (b.at("coordination_number")[i] > 0 || b.at("wall_contacts")[i] > 0) ++e.samples_in_contact;
  }
  e.rise /= k_max, e.range = (hi - lo) / k_max, e.loss = (total.front() - total.back()) / k_max;
  return e;
}

// Case 6: glass beads (E = 70 GPa) bouncing in a box at the step the coordinator derives: the
// total energy never rises, and without dissipation it is conserved through the impacts.
TEST(Stability, StiffGrainsKeepTheirEnergyBoundedAtTheDerivedStep) {
  TempDir dir;
  const auto r = run_ok(dir, scene("stiff_grains"), "out");
  // The derived step is 0.2 of the Rayleigh time of the beads (Li, Xu & Thornton 2005),
  // T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)); 1000 of them a window.
  const double rho = 2500, e_mod = 7e10, nu = 0.22, radius = 0.0005;
  const double t_r = std::numbers::pi * radius * std::sqrt(rho / (e_mod / (2 * (1 + nu)))) / (0.1631 * nu + 0.8766);
  EXPECT_EQ(r["dem_substeps"].get<int>(), 1000);
  EXPECT_NEAR(r["parameters"]["window_s"].get<double>(), 1000 * 0.2 * t_r, 1e-9 * 1000 * 0.2 * t_r);
  const EnergyRecord e = energy_record(dir / "out/dem/bulk.csv");
  std::printf("dissipative: rise %.3g, loss %.3g of the largest kinetic energy, %d samples in contact\n", e.rise, e.loss,
              e.samples_in_contact);
  EXPECT_GT(e.samples_in_contact, 100);  // sampled inside the impacts (measured 851)
  // Springs, dashpots and friction only take energy: any rise is the integration's. Measured
  // 2e-12 (round-off of sums of ~1e-7 J); bound 1e-9.
  EXPECT_LT(e.rise, 1e-9);
  EXPECT_GT(e.loss, 0.5);  // the impacts dissipate (restitution 0.9; measured 0.68)
  // Without dissipation (restitution 1, no friction) the energy is conserved: velocity Verlet's
  // error inside a Hertz contact resolved in N = 30 steps is O((pi / N)^2) = 1% of the impact
  // energy, and returns after it. Measured: a range of 0.18% during the impacts, 1.2e-5 at the end.
  run_ok(dir, scene("stiff_grains"), "elastic", "--set dem.materials[0].restitution=1 --set dem.materials[0].friction=0");
  const EnergyRecord ec = energy_record(dir / "elastic/dem/bulk.csv");
  std::printf("elastic: range %.3g, loss %.3g of the largest kinetic energy\n", ec.range, ec.loss);
  EXPECT_LT(ec.range, 0.01);
  EXPECT_LT(std::abs(ec.loss), 1e-4);
}

// Case 7: a grain thrown into the water at 2 m/s does not bounce off the surface and nothing turns
// NaN; it goes on to the law's terminal velocity and reaches the bottom when the ODE does.
TEST(Stability, GrainEnteringTheWaterAtTwoMetresASecondDoesNotBounce) {
  TempDir dir;
  const auto s = run_ok(dir, scene("water_entry"), "out", "--check-determinism");
  EXPECT_DOUBLE_EQ(s["parameters"]["release_velocity"].get<double>(), -2.0);
  // Against the free fall with its release velocity (measured 1.5%: the grain, 2 mm a window,
  // feels the water over the 5 mm interface cell before its lowest point reaches the level).
  EXPECT_LT(summary_metric(s, "entry_time_rel_error"), 0.03);
  // No bounce: moving down at every sample from the release to the bottom, and its speed only
  // falls in the water (a rise above 1% of v_t would be an oscillation; measured 2e-4).
  const auto trace = read_csv(dir / "out/trace.csv");
  const double t_bottom = summary_metric(s, "bottom_time_s");
  int samples = 0;
  for (std::size_t i = 0; i < trace.at("t").size() && trace.at("t")[i] < t_bottom; ++i, ++samples)
    EXPECT_LT(trace.at("vz")[i], 0.0) << "t = " << trace.at("t")[i];
  EXPECT_GT(samples, 150);
  EXPECT_LT(summary_metric(s, "surface_speed_rise_rel"), 0.01);
  // The paper's settling targets (tests/validation/settling_test.cpp); measured 0.09% and 0.12%.
  EXPECT_LT(summary_metric(s, "terminal_velocity_rel_error"), 0.02);
  EXPECT_LT(summary_metric(s, "bottom_time_rel_error"), 0.03);
  // Energy bound: never faster than the ODE's entry speed (measured 0.992).
  EXPECT_LE(summary_metric(s, "kinetic_energy_max_over_reference"), 1.0);
  EXPECT_EQ(summary_metric(s, "bounce_present"), 1.0);  // it does bounce, off the floor
}

// A first-order coupling's error changes at most in proportion to the window; an instability
// jumps by orders of magnitude. From one window to the next of a sweep the error may change by no
// more than the windows' own ratio.
void expect_smooth(const std::vector<double>& windows, const std::vector<double>& errors, const char* what) {
  for (std::size_t k = 1; k < windows.size(); ++k)
    EXPECT_LE(std::abs(std::log(errors[k] / errors[k - 1])), std::log(windows[k] / windows[k - 1]))
        << what << " from window " << windows[k - 1] << " s to " << windows[k] << " s: " << errors[k - 1] << " to " << errors[k];
}

// Case 8: 1000 sub-steps per window; the windows swept. Stokes' transient (closed form) and the
// paper's settling scene (the ODE): every run finishes, and the errors move smoothly.
TEST(Stability, ThousandSubStepsAWindowGiveErrorsSmoothInTheWindow) {
  TempDir dir;
  std::vector<double> windows, l2, terminal;
  const double tau = 7e-5;  // (rho_p + C_m rho) d^2 / (18 mu) of the scene, s
  // tau / 20 to 2 tau, written as the decimals the scene's whole-window check reads exactly.
  for (const char* window : {"3.5e-6", "7e-6", "1.4e-5", "3.5e-5", "7e-5", "1.4e-4"}) {
    const double w = std::stod(window), fraction = w / tau;
    const auto r = run_ok(dir, scene("long_windows"), "stokes_" + std::to_string(windows.size()),
                      std::string("--set time.window_s=") + window);
    EXPECT_EQ(r["dem_substeps"].get<int>(), 1000);
    EXPECT_NEAR(r["parameters"]["relaxation_time"].get<double>(), tau, 0.01 * tau);
    windows.push_back(w);
    l2.push_back(summary_metric(r, "velocity_rel_l2_error"));
    terminal.push_back(summary_metric(r, "terminal_velocity_rel_error"));
    std::printf("stokes, window %.3g s (%.2f tau): L2 %.3g, terminal %.3g\n", w, fraction, l2.back(), terminal.back());
    // The Stokes benchmark's targets (settling_test.cpp); measured 1.2e-4 to 3.9e-4 and 4.5e-5.
    EXPECT_LT(l2.back(), 0.01);
    EXPECT_LT(terminal.back(), 0.005);
    EXPECT_LT(summary_metric(r, "kinetic_energy_max_over_reference"), 1.005 * 1.005);
  }
  expect_smooth(windows, l2, "Stokes v(t) L2");
  // The paper's scene from 0.5 to 5 ms windows (a DEM step of 0.5 to 5 us). Longer windows step
  // over the bounce and the analysis cannot time the bottom (at 20 ms its last sample before the
  // floor is inside the bounce).
  std::vector<double> pw, bottom;
  for (const char* window : {"0.0005", "0.001", "0.002", "0.005"}) {
    const double w = std::stod(window);
    const auto r = run_ok(dir, source("configs/settling/paper.textproto"), "paper_" + std::to_string(pw.size()),
                      std::string("--set time.dem_substeps=1000 --set time.window_s=") + window);
    pw.push_back(w);
    bottom.push_back(summary_metric(r, "bottom_time_rel_error"));
    std::printf("paper, window %.3g s: bottom time %.3g\n", w, bottom.back());
    // The paper's targets (settling_test.cpp); measured 3.5e-4 to 9.9e-4 for the bottom time.
    EXPECT_LT(bottom.back(), 0.03);
    EXPECT_LT(summary_metric(r, "terminal_velocity_rel_error"), 0.02);
    EXPECT_LE(summary_metric(r, "kinetic_energy_max_over_reference"), 1.0);
  }
  expect_smooth(pw, bottom, "paper bottom time");
  // Here the error grows with the window, as a first-order coupling's does.
  for (std::size_t k = 1; k < bottom.size(); ++k) EXPECT_GT(bottom[k], bottom[k - 1]);
}

}  // namespace
