// Validation of the single-phase flow solver against closed-form and published solutions:
// plane Poiseuille flow, the lid-driven cavity at Re = 100 (Ghia, Ghia & Shin 1982).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "cfd_helpers.hpp"

namespace qs::cfd {
namespace {

using testing::advance;
using testing::scene_from_text;

// Plane Poiseuille flow between walls at z = 0 and z = H, driven by a pressure difference between
// two open ends (x = 0 and x = L). The fully developed profile u(z) = G z (H - z) / (2 mu),
// G = dp / L, is invariant along x, so the outlets' zero-gradient rule is exact.
TEST(CfdFlowValidation, PlanePoiseuilleProfileAtSixteenCells) {
  const double H = 0.01, L = 0.02, mu = 1e-3, rho = 1000, dp = 0.02;
  const CfdScene s = scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: {} y: 0.001 z: {} }} nx: 8 ny: 1 nz: 16 }}
      phases {{ water {{ density_kg_per_m3: {} viscosity_pa_s: {} }} }}
      boundaries {{ x_min {{ pressure {{ pressure_pa: {} }} }} x_max {{ pressure {{ pressure_pa: 0 }} }} }}
      equations {{ gravity_m_per_s2 {{ }} }}
    }})", L, H, rho, mu, dp));
  auto solver = make_solver(s);
  // Viscous time H^2 / nu = 100 s; 8 of them bring the transient below 1e-12.
  const auto r = advance(*solver, s, 800.0);
  std::vector<double> uc;
  solver->cell_velocity(uc);
  const Grid& g = solver->grid();
  const double G = dp / L;
  double num = 0, den = 0;
  for (int k = 0; k < g.n[2]; ++k) {
    const double z = (k + 0.5) * g.h[2];
    const double exact = G * z * (H - z) / (2 * mu);
    for (int i = 0; i < g.n[0]; ++i) {
      const double u = uc[3 * g.cell(i, 0, k)];
      num += (u - exact) * (u - exact);
      den += exact * exact;
    }
  }
  const double l2 = std::sqrt(num / den);
  std::printf("Poiseuille: relative L2 error %.3e after %llu steps\n", l2, static_cast<unsigned long long>(r.steps));
  // Issue #4: 0.5% at 16 cells. The second-order wall stencil makes the discrete profile exact for a
  // parabola, so what is left is the transient and the solver tolerance.
  EXPECT_LT(l2, 5e-3);
  EXPECT_LT(l2, 1e-6);
}

struct GhiaPoint {
  std::string line;
  double coord, value;
};

std::vector<GhiaPoint> read_ghia() {
  std::ifstream in(std::string(QS_SOURCE_DIR) + "/tests/data/ghia1982_re100.csv");
  std::vector<GhiaPoint> pts;
  std::string row;
  while (std::getline(in, row)) {
    if (row.empty() || row[0] == '#' || row.rfind("line", 0) == 0) continue;
    std::stringstream ss(row);
    GhiaPoint p;
    std::string a, b, c;
    std::getline(ss, a, ',');
    std::getline(ss, b, ',');
    std::getline(ss, c, ',');
    p.line = a;
    p.coord = std::stod(b);
    p.value = std::stod(c);
    pts.push_back(p);
  }
  return pts;
}

// Lid-driven cavity, Re = U L / nu = 100, in the x-z plane (y empty), 64 x 64: the centre-line
// velocities against Ghia, Ghia & Shin (1982), Tables I and II. Both viscous treatments: explicit
// (the step within the viscous limit) and implicit (icoFoam's step, Courant 0.5 of the lid).
class CfdCavityValidation : public ::testing::TestWithParam<const char*> {};

TEST_P(CfdCavityValidation, LidDrivenCavityReynolds100MatchesGhia) {
  const std::string implicit = GetParam();
  const double L = 0.1, U = 1.0, nu = 1e-3;
  const CfdScene s = scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: {0} y: 0.01 z: {0} }} nx: 64 ny: 1 nz: 64 }}
      phases {{ water {{ density_kg_per_m3: 1 viscosity_pa_s: {1} }} }}
      boundaries {{ z_max {{ velocity {{ velocity_m_per_s {{ x: {2} }} }} }} }}
      equations {{ gravity_m_per_s2 {{ }} implicit_viscosity: {3} }}
      solver {{ tolerance: 1e-8 }}
    }})", L, nu, U, implicit));
  auto solver = make_solver(s);
  const auto run = advance(*solver, s, 30 * L / U);  // steady to 1e-5 by 30 L/U (icoFoam's history, bench/cfd_bench)
  const Grid& g = solver->grid();
  const auto pts = read_ghia();
  ASSERT_EQ(pts.size(), 34u);
  double max_u = 0, max_v = 0;
  const int n = g.n[0];
  for (const auto& p : pts) {
    if (p.coord <= 0 || p.coord >= 1) continue;
    double v;
    if (p.line == "u_vs_y") {
      // u on the vertical centre line x = L/2: the x-faces at i = n/2, interpolated in z.
      const double zc = p.coord * n - 0.5;
      const int k0 = std::clamp(static_cast<int>(std::floor(zc)), 0, n - 2);
      const double t = zc - k0;
      const auto& u = solver->velocity(0);
      v = (1 - t) * u[g.face(0, {n / 2, 0, k0})] + t * u[g.face(0, {n / 2, 0, k0 + 1})];
      max_u = std::max(max_u, std::abs(v / U - p.value));
    } else {
      const double xc = p.coord * n - 0.5;
      const int i0 = std::clamp(static_cast<int>(std::floor(xc)), 0, n - 2);
      const double t = xc - i0;
      const auto& w = solver->velocity(2);
      v = (1 - t) * w[g.face(2, {i0, 0, n / 2})] + t * w[g.face(2, {i0 + 1, 0, n / 2})];
      max_v = std::max(max_v, std::abs(v / U - p.value));
    }
  }
  std::printf("cavity Re 100, 64x64, implicit viscosity %s: max |u/U - Ghia| %.4f, max |v/U - Ghia| %.4f; %llu steps, %.1f CG iterations per step\n",
              implicit.c_str(), max_u, max_v, static_cast<unsigned long long>(run.steps), double(run.total_iterations) / run.steps);
  // Issue #4: within 2% (of U) at 64 x 64.
  EXPECT_LT(max_u, 0.02);
  EXPECT_LT(max_v, 0.02);
}

INSTANTIATE_TEST_SUITE_P(ViscousTreatments, CfdCavityValidation, ::testing::Values("false", "true"));

}  // namespace
}  // namespace qs::cfd
