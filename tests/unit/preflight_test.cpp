// The pre-flight guard (preflight/preflight.hpp, docs/preflight.md): the explicit coupling's growth
// factor against its closed forms, and each refusal made (and not made) from reports shaped like
// dem_node's and cfd_node's.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "preflight/preflight.hpp"

namespace qs::preflight {
namespace {

bool has_line(const Result& r, const std::string& part) {
  for (const auto& l : r.lines)
    if (l.find(part) != std::string::npos) return true;
  return false;
}
std::string all_lines(const Result& r) {
  std::string s;
  for (const auto& l : r.lines) s += l + "\n";
  return s;
}

TEST(GrowthFactor, SerialMatchesItsLimitsAndItsRoot) {
  const double eps = 0.44, a = (1 - eps) / eps, tau = 1e-4;
  // A window much longer than the relaxation time: the grains take the fluid's velocity, -a v.
  EXPECT_NEAR(growth_factor(eps, tau, 100 * tau, false), a, 1e-12);
  // A window much shorter: the grains keep their velocity (factor 1, from below).
  EXPECT_LT(growth_factor(eps, tau, 1e-6 * tau, false), 1.0);
  EXPECT_NEAR(growth_factor(eps, tau, 1e-6 * tau, false), 1.0, 1e-5);
  // The largest stable window, tau ln((a + 1) / (a - 1)), is where the factor is 1.
  const double w = largest_stable_window(eps, tau, false);
  EXPECT_NEAR(w, tau * std::log((a + 1) / (a - 1)), 1e-15);
  EXPECT_NEAR(growth_factor(eps, tau, w, false), 1.0, 1e-12);
  EXPECT_GT(growth_factor(eps, tau, 1.01 * w, false), 1.0);
  // A loose bed (eps > 0.5, a < 1) is stable at any window.
  EXPECT_TRUE(std::isinf(largest_stable_window(0.6, tau, false)));
  EXPECT_LT(growth_factor(0.6, tau, 1e3 * tau, false), 1.0);
}

TEST(GrowthFactor, ParallelIsTheDelayTwoRecurrence) {
  const double eps = 0.44, a = (1 - eps) / eps, tau = 1e-4;
  // Long windows: lambda^2 = -a, so |lambda| = sqrt(a).
  EXPECT_NEAR(growth_factor(eps, tau, 100 * tau, true), std::sqrt(a), 1e-9);
  // Iterating v_{n+1} = e v_n - a (1 - e) v_{n-1} grows at the reported rate: over N steps the
  // state's norm grows as |lambda|^N times a bounded factor (the eigenvectors' conditioning), so
  // the mean log rate is log |lambda| to O(1/N) (1e-2 at N = 400 is a wide margin for it).
  const double W = 2 * tau, e = std::exp(-W / tau);
  double v0 = 1, v1 = 0.3;
  const double n0 = std::hypot(v0, v1);
  const int N = 400;
  for (int n = 0; n < N; ++n) {
    const double v2 = e * v1 - a * (1 - e) * v0;
    v0 = v1;
    v1 = v2;
  }
  EXPECT_NEAR(std::log(std::hypot(v0, v1) / n0) / N, std::log(growth_factor(eps, tau, W, true)), 1e-2);
  const double w = largest_stable_window(eps, tau, true);
  EXPECT_NEAR(growth_factor(eps, tau, w, true), 1.0, 1e-6);
  EXPECT_GT(growth_factor(eps, tau, 1.01 * w, true), 1.0);
  EXPECT_LT(w, largest_stable_window(eps, tau, false));  // the older fluid is the less stable
}

// Reports like dem_node's and cfd_node's for a column of 50 grains of 1 mm in a duct of 0.97 mm
// (configs/stability/dense_bed): porosity 0.444 over its cells.
std::map<Role, NodeReport> column(double viscosity, double duct_m = 0.00097) {
  NodeReport dem, cfd;
  dem.names["drag_law"] = "di_felice";
  dem.names["fluid_force_update"] = "exponential";
  dem.values["gravity_z_m_per_s2"] = -9.81;
  dem.values["added_mass_coefficient"] = 0;
  dem.values["class.0.density_kg_per_m3"] = 2650;
  dem.values["class.0.diameter_min_m"] = 0.001;
  dem.values["class.0.diameter_max_m"] = 0.001;
  dem.values["largest_grain_diameter_m"] = 0.001;
  dem.values["bed.grains"] = 50;
  dem.values["bed.solid_volume_m3"] = 50 * M_PI / 6 * 1e-9;
  dem.values["bed.min_x_m"] = -1.5e-5;
  dem.values["bed.max_x_m"] = 0.000985;
  dem.values["bed.min_y_m"] = -1.5e-5;
  dem.values["bed.max_y_m"] = 0.000985;
  dem.values["bed.min_z_m"] = 0;
  dem.values["bed.max_z_m"] = 0.05;
  cfd.values["phase.water.density_kg_per_m3"] = 1000;
  cfd.values["phase.water.viscosity_pa_s"] = viscosity;
  for (const char* ax : {"x", "y"}) {
    cfd.values[std::string("grid.origin_") + ax + "_m"] = 0;
    cfd.values[std::string("grid.size_") + ax + "_m"] = duct_m;
    cfd.values[std::string("grid.n") + ax] = 1;
  }
  cfd.values["grid.origin_z_m"] = 0;
  cfd.values["grid.size_z_m"] = 0.055;
  cfd.values["grid.nz"] = 44;
  cfd.values["grid.min_spacing_m"] = std::min(duct_m, 0.055 / 44);
  cfd.values["time_step.max_courant"] = 0.5;
  cfd.values["time_step.max_viscous_number"] = 0.35;
  cfd.names["void_fraction_mapping"] = "kernel";
  return {{Role::dem, dem}, {Role::cfd, cfd}};
}

Result guard(const std::map<Role, NodeReport>& reports, Scheme scheme, double window_s = 1e-3) {
  Input in;
  in.scheme = scheme;
  in.window_s = window_s;
  in.dem_substeps = 100;
  in.reports = &reports;
  return check(in);
}

TEST(Preflight, RefusesTheExplicitSchemesOnADenseColumn) {
  const auto reports = column(0.1);
  for (Scheme s : {Scheme::serial_explicit, Scheme::parallel_explicit}) {
    const Result r = guard(reports, s);
    ASSERT_EQ(r.refusals.size(), 1u) << all_lines(r);
    EXPECT_EQ(r.refusals[0].check, "explicit_dense_bed");
    EXPECT_NE(r.refusals[0].what.find("porosity 0.444"), std::string::npos) << r.refusals[0].what;
    EXPECT_NE(r.refusals[0].fix.find("SERIAL_IMPLICIT"), std::string::npos);
    EXPECT_NE(r.refusals[0].fix.find("accept: \"explicit_dense_bed\""), std::string::npos);
    EXPECT_TRUE(has_line(r, "spans the fluid's cross-section")) << all_lines(r);
  }
  // The implicit scheme iterates the window: no refusal, the factor said not to apply.
  const Result imp = guard(reports, Scheme::serial_implicit);
  EXPECT_TRUE(imp.refusals.empty());
  EXPECT_TRUE(has_line(imp, "not applicable (SERIAL_IMPLICIT")) << all_lines(imp);
  // A window below the largest stable one (its fix) is not refused.
  const double w = largest_stable_window(0.4437, 7.57e-5, false);
  EXPECT_TRUE(guard(reports, Scheme::serial_explicit, 0.9 * w).refusals.empty());
}

TEST(Preflight, WarnsOfTheImplicitSchemeWithAMappingThatJumps) {
  // The centre and divided mappings make the window's fixed point discontinuous in the grains'
  // positions: a warning with SERIAL_IMPLICIT, none with the kernel or an explicit scheme.
  auto reports = column(0.1);
  EXPECT_TRUE(guard(reports, Scheme::serial_implicit).warnings.empty());  // kernel
  for (const char* m : {"centre", "divided"}) {
    reports[Role::cfd].names["void_fraction_mapping"] = m;
    const Result r = guard(reports, Scheme::serial_implicit);
    ASSERT_EQ(r.warnings.size(), 1u) << m;
    EXPECT_NE(r.warnings[0].find(std::string("with the ") + m + " mapping"), std::string::npos) << r.warnings[0];
    EXPECT_NE(r.warnings[0].find("cfd.void_fraction.kernel"), std::string::npos) << r.warnings[0];
    EXPECT_TRUE(r.refusals.empty());
    EXPECT_TRUE(guard(reports, Scheme::serial_explicit, 1e-5).warnings.empty()) << m;
  }
}

TEST(Preflight, LeavesLooseAndOpenBedsAlone) {
  // A column like the shipped consolidation scene's: 1 mm grains in a 1.1 mm duct, porosity
  // 1 - (pi/6) / 1.21 = 0.567 over the cells (not the 0.476 of the box round the spheres): stable.
  auto loose = column(0.1, 0.0011);
  loose.at(Role::dem).values["bed.max_x_m"] = 0.00105;
  loose.at(Role::dem).values["bed.max_y_m"] = 0.00105;
  const Result r = guard(loose, Scheme::serial_explicit);
  EXPECT_TRUE(r.refusals.empty()) << all_lines(r);
  EXPECT_TRUE(has_line(r, "porosity 0.567")) << all_lines(r);
  // The dense column in a grid 10 cells across that it does not fill: the fluid can go round it.
  auto open = column(0.1);
  for (const char* ax : {"x", "y"}) {
    open.at(Role::cfd).values[std::string("grid.size_") + ax + "_m"] = 0.0097;
    open.at(Role::cfd).values[std::string("grid.n") + ax] = 10;
  }
  const Result o = guard(open, Scheme::serial_explicit);
  EXPECT_TRUE(o.refusals.empty()) << all_lines(o);
  EXPECT_TRUE(has_line(o, "the fluid can flow round it")) << all_lines(o);
  EXPECT_TRUE(has_line(o, "upper bound")) << all_lines(o);
}

TEST(Preflight, RefusesAnExplicitDragUpdateAboveTwiceTheRelaxationTime) {
  auto reports = column(0.1);
  auto& dem = reports.at(Role::dem);
  dem.names["fluid_force_update"] = "explicit";
  dem.values.erase("bed.grains");  // no bed: only the step's check
  // 50 um grains: a relaxation time of 0.37 ms in water; the 1 ms window's DEM step of 10 us is
  // under it, 1 ms in one step is not.
  dem.values["class.0.diameter_min_m"] = 50e-6;
  dem.values["class.0.diameter_max_m"] = 50e-6;
  reports.at(Role::cfd).values["phase.water.viscosity_pa_s"] = 1e-3;
  Input in;
  in.scheme = Scheme::serial_explicit;
  in.window_s = 1e-3;
  in.reports = &reports;
  in.dem_substeps = 100;
  EXPECT_TRUE(check(in).refusals.empty()) << all_lines(check(in));
  in.dem_substeps = 1;
  const Result r = check(in);
  ASSERT_EQ(r.refusals.size(), 1u) << all_lines(r);
  EXPECT_EQ(r.refusals[0].check, "explicit_drag_step");
  EXPECT_NE(r.refusals[0].fix.find("time.dem_substeps"), std::string::npos);
  // The exact exponential update (dem_node's, lammps_dem_node's) is stable at any step.
  dem.names["fluid_force_update"] = "exponential";
  EXPECT_TRUE(check(in).refusals.empty());
  EXPECT_TRUE(has_line(check(in), "exponential update"));
}

TEST(Preflight, SaysWhatItCannotCompute) {
  // A dry scene.
  auto dry = column(0.1);
  dry.erase(Role::cfd);
  const Result d = guard(dry, Scheme::serial_explicit);
  EXPECT_TRUE(d.refusals.empty());
  EXPECT_TRUE(has_line(d, "dry scene")) << all_lines(d);
  // A DEM node that reports a drag law the closures library does not have, and no bed.
  auto other = column(0.1);
  other.at(Role::dem).names["drag_law"] = "my_law";
  other.at(Role::dem).values.erase("bed.grains");
  const Result o = guard(other, Scheme::serial_explicit);
  EXPECT_TRUE(o.refusals.empty());
  EXPECT_TRUE(has_line(o, "'my_law' is not one of the closures library's")) << all_lines(o);
  EXPECT_TRUE(has_line(o, "bed at the start: not known")) << all_lines(o);
  // The relaxation time of a 1 mm sand grain in the creeping limit is Stokes': rho d^2 / (18 mu).
  const Result c = guard(column(0.1), Scheme::serial_implicit);
  // Di Felice's creeping limit at eps = 1 is Dallavalle's C_d -> 4.8^2 / Re = 0.96 of Stokes' drag:
  // 2650 x 1e-6 / (18 x 0.1) / 0.96 = 1.533e-3 s.
  EXPECT_TRUE(has_line(c, "relaxation time 0.00153 s (creeping flow)")) << all_lines(c);
}

}  // namespace
}  // namespace qs::preflight
