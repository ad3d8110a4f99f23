// Validation of the porous-medium terms: the pressure drop of a fixed bed against the Ergun
// equation in both equation forms; a time-varying porosity (the d(eps)/dt term of continuity);
// the fluid half of Terzaghi's consolidation (pressure diffusion in a compressing column).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "cfd_helpers.hpp"

namespace qs::cfd {
namespace {

using testing::advance;
using testing::scene_from_text;

struct ErgunCase {
  const char* form;
  double velocity;  // superficial, m/s
};

class CfdErgunValidation : public ::testing::TestWithParam<ErgunCase> {};

// CFDEM's ErgunTestMPI set-up (tutorials/cfdemSolverPiso/ErgunTestMPI): d = 1 mm, eps = 0.451335, rho = 10 kg/m^3,
// nu = 1.5e-4 m^2/s, superficial velocity 0.002-0.02 m/s, in a column with slip side walls: an
// inlet below, an open top, the bed in the middle third.
TEST_P(CfdErgunValidation, BedPressureDropMatchesErgun) {
  const auto [form, U] = GetParam();
  const double d = 1e-3, eps = 0.451335, rho = 10, mu = 1.5e-3;
  const CfdScene s = scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: 0.004 y: 0.004 z: 0.06 }} nx: 4 ny: 4 nz: 60 }}
      phases {{ water {{ density_kg_per_m3: {} viscosity_pa_s: {} }} }}
      boundaries {{
        x_min {{ slip {{}} }} x_max {{ slip {{}} }} y_min {{ slip {{}} }} y_max {{ slip {{}} }}
        z_min {{ velocity {{ velocity_m_per_s {{ z: {} }} }} }} z_max {{ pressure {{ pressure_pa: 0 }} }}
      }}
      equations {{ form: {} gravity_m_per_s2 {{ }} initial_velocity_m_per_s {{ z: {} }} }}
      porous_zones {{ box {{ min_m {{ x: -1 y: -1 z: 0.02 }} max_m {{ x: 1 y: 1 z: 0.04 }} }} porosity: {}
                     ergun {{ particle_diameter_m: {} }} }}
      solver {{ tolerance: 1e-12 }}
    }})", rho, mu, U, form, U, eps, d));
  auto solver = make_solver(s);
  // The flow is set by continuity at once; the Ergun term's |u| lags one step. 0.5 s settles it.
  advance(*solver, s, 0.5, 0.01);
  const Grid& g = solver->grid();
  const auto& p = solver->pressure();
  // Pressure gradient inside the bed, between cells 3 away from its faces (z = 0.02 .. 0.04).
  const int ka = 23, kb = 36;
  const double grad = (p[g.cell(1, 1, ka)] - p[g.cell(1, 1, kb)]) / ((kb - ka) * g.h[2]);
  const double ergun = 150 * mu * (1 - eps) * (1 - eps) * U / (eps * eps * eps * d * d) +
                       1.75 * rho * (1 - eps) * U * U / (eps * eps * eps * d);
  std::printf("%s U=%g: -dp/dz %.6g Pa/m, Ergun %.6g (bed of 0.0156 m: %.4g Pa)\n", form, U, grad, ergun, ergun * 0.0156);
  // Issue #4: within 1%. In a uniform bed the discrete balance is exact, so any factor-of-eps
  // error between the form and the law (docs/cfd.md §2) shows as a 45% error here.
  EXPECT_NEAR(grad / ergun, 1.0, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(FormsAndVelocities, CfdErgunValidation,
                         ::testing::Values(ErgunCase{"MODEL_A", 0.002}, ErgunCase{"MODEL_A", 0.01}, ErgunCase{"MODEL_A", 0.02},
                                           ErgunCase{"MODEL_B", 0.002}, ErgunCase{"MODEL_B", 0.01}, ErgunCase{"MODEL_B", 0.02}));

// The CFDEM reference values themselves (ErgunTestMPI's totalPressureDrop.m): 22.99 / 115.09 / 230.51 Pa over
// L = 0.0156 m. Checks the closure as coded against a second source.
TEST(CfdErgunLaw, ReproducesCfdemReferenceDrops) {
  const double d = 1e-3, eps = 0.451335, rho = 10, mu = 1.5e-3, L = 0.0156;
  const double u[] = {0.002, 0.01, 0.02}, ref[] = {22.99, 115.09, 230.51};
  for (int i = 0; i < 3; ++i) {
    const double dp = L * (150 * mu * (1 - eps) * (1 - eps) * u[i] / (eps * eps * eps * d * d) +
                           1.75 * rho * (1 - eps) * u[i] * u[i] / (eps * eps * eps * d));
    EXPECT_NEAR(dp, ref[i], 0.01) << u[i];  // the reference is printed to 0.01 Pa
  }
}

// A prescribed porosity that changes in time (a bulge that breathes) in a closed box with an open
// top: continuity with d(eps)/dt holds in every cell, and the fluid volume in the box changes by
// exactly what leaves through the top.
TEST(CfdPorosityValidation, TimeVaryingPorosityKeepsVolumeBalance) {
  const CfdScene s = scene_from_text(R"(
    cfd {
      grid { size_m { x: 0.01 y: 0.01 z: 0.02 } nx: 10 ny: 10 nz: 20 }
      phases { water { density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 } }
      boundaries { z_max { pressure { pressure_pa: 0 } } }
      solver { tolerance: 1e-13 }
    })");
  auto solver = make_solver(s);
  const Grid& g = solver->grid();
  auto porosity = [&](double t) {
    std::vector<double> e(g.cells());
    for (std::size_t c = 0; c < g.cells(); ++c) {
      const Real3 x = g.centre(g.cell_ijk(c));
      const double r2 = std::pow(x[0] - 0.005, 2) + std::pow(x[1] - 0.004, 2) + std::pow(x[2] - 0.008, 2);
      e[c] = 0.8 - 0.3 * std::sin(2 * std::numbers::pi * t / 0.05) * std::exp(-r2 / (2 * 0.002 * 0.002));
    }
    return e;
  };
  solver->set_porosity(porosity(0));
  const double dt = 1e-3, vbox = 0.01 * 0.01 * 0.02;
  double worst_balance = 0, worst_div = 0;
  for (int n = 1; n <= 100; ++n) {
    const double before = solver->fluid_volume();
    const StepStats st = solver->step(dt, porosity(n * dt));
    const double after = solver->fluid_volume();
    worst_balance = std::max(worst_balance, std::abs(after - before - dt * solver->boundary_inflow()) / vbox);
    worst_div = std::max(worst_div, st.max_divergence * dt);
  }
  std::printf("porosity pulse: volume balance %.2e of the box per step, max |div(eps u) + deps/dt| dt %.2e\n",
              worst_balance, worst_div);
  // Round-off of sums of 2000 cells (~1e-16 each) plus the solver's residual (1e-13 relative).
  EXPECT_LT(worst_balance, 1e-13);
  EXPECT_LT(worst_div, 1e-11);
}

// Terzaghi's one-way drainage (Terzaghi 1943): p/p0 = sum 4/((2m+1)pi) sin(M z/H) exp(-M^2 Tv),
// M = (2m+1) pi / 2, z from the drained top. The skeleton's motion is prescribed from the
// analytic solution (bottom fixed, v_s(z) = integral of m_v dp/dt from the bottom), the porosity
// follows it, and the fluid solver must produce the pore pressure through Darcy drag
// (K = mu eps / k, MODEL_B) handed in as a particle exchange.
double terzaghi(double zeta, double tv) {  // zeta = depth / H from the drained top
  double s = 0;
  for (int m = 0; m < 200; ++m) {
    const double M = (2 * m + 1) * std::numbers::pi / 2;
    s += 2 / M * std::sin(M * zeta) * std::exp(-M * M * tv);
  }
  return s;
}
double terzaghi_int(double zeta, double tv) {  // integral of d(p/p0)/dTv over depth from zeta to 1 (the bottom), per H
  double s = 0;
  for (int m = 0; m < 200; ++m) {
    const double M = (2 * m + 1) * std::numbers::pi / 2;
    s += -2 * M * std::exp(-M * M * tv) * (std::cos(M * zeta) - std::cos(M)) / M;
  }
  return s;
}

TEST(CfdConsolidationValidation, PorePressureFollowsTerzaghi) {
  const double H = 0.1, k = 1e-10, mu = 1e-3, p0 = 100, eps0 = 0.4, mv = 1e-5;  // m_v in 1/Pa
  const double cv = k / (mu * mv);                                               // m^2/s
  const int nz = 50;
  const CfdScene s = scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: 0.01 y: 0.01 z: {} }} nz: {} }}
      phases {{ water {{ density_kg_per_m3: 1000 viscosity_pa_s: {} }} }}
      boundaries {{ z_max {{ pressure {{ pressure_pa: 0 }} }} }}
      equations {{ gravity_m_per_s2 {{ }} }}
      solver {{ tolerance: 1e-12 }}
    }})", H, nz, mu));
  auto solver = make_solver(s);
  const Grid& g = solver->grid();
  // Skeleton state at time t: volumetric compression e_v = m_v (p0 - p), porosity from solid
  // volume conservation, solid velocity (up positive) from the bottom.
  auto zeta_of = [&](std::size_t c) { return (H - g.centre(g.cell_ijk(c))[2]) / H; };
  auto porosity = [&](double t) {
    std::vector<double> e(g.cells());
    for (std::size_t c = 0; c < g.cells(); ++c) {
      const double ev = mv * p0 * (1 - terzaghi(zeta_of(c), cv * t / (H * H)));
      e[c] = 1 - (1 - eps0) / (1 - ev);
    }
    return e;
  };
  const double t_start = 0.01 * H * H / cv;  // Tv = 0.01: the series converges; start there
  solver->set_porosity(porosity(t_start));
  const double dt = 2e-4 * H * H / cv;
  double t = t_start;
  const double checks[] = {0.05, 0.1, 0.2, 0.5, 0.8};
  int next = 0;
  std::vector<double> force(3 * g.cells()), kd(g.cells()), uc;
  while (next < 5) {
    // Darcy drag with the skeleton's velocity at mid-step: the fluid receives -K (u - v_s).
    const double tm = t + 0.5 * dt;
    solver->cell_velocity(uc);
    const auto eps_now = solver->porosity();
    for (std::size_t c = 0; c < g.cells(); ++c) {
      const double vs = mv * p0 * H * terzaghi_int(zeta_of(c), cv * tm / (H * H)) * cv / (H * H);
      kd[c] = mu * eps_now[c] / k;
      force[3 * c + 2] = -kd[c] * (uc[3 * c + 2] - vs);
    }
    solver->set_exchange_reference();
    solver->set_particle_exchange(force, kd);
    solver->step(dt, porosity(t + dt));
    t += dt;
    const double tv = cv * t / (H * H);
    if (tv >= checks[next] - 1e-9) {
      double se = 0;
      for (std::size_t c = 0; c < g.cells(); ++c) {
        const double e = solver->pressure()[c] / p0 - terzaghi(zeta_of(c), tv);
        se += e * e;
      }
      const double rms = std::sqrt(se / g.cells());
      std::printf("Terzaghi Tv=%.3f: RMS error of p/p0 %.2e\n", tv, rms);
      // Measured 2.6e-4 at Tv = 0.05, falling after: second order in space (the early profile near
      // the drained top is the steepest). 1e-3 leaves room for round-off in a series of 200 terms,
      // and catches an O(h) error such as a boundary face given half its drag (1.3e-2 here).
      EXPECT_LT(rms, 1e-3) << tv;
      ++next;
    }
  }
}

}  // namespace
}  // namespace qs::cfd
