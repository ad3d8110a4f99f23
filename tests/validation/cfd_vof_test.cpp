// Validation of the two-phase (water/air) terms: still water under air stays still with a
// hydrostatic pressure (both the static and the VOF surface), and a water blob carried by a
// uniform flow keeps its volume to round-off with alpha in [0, 1].
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "cfd_helpers.hpp"

namespace qs::cfd {
namespace {

using testing::scene_from_text;

class CfdStillWaterValidation : public ::testing::TestWithParam<const char*> {};

// The paper's settling container (20 x 10 x 50 mm, half full), open at the top, 1000 steps.
TEST_P(CfdStillWaterValidation, HydrostaticAndStillAfterThousandSteps) {
  const std::string surface = GetParam();
  const CfdScene s = scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: 0.02 y: 0.01 z: 0.05 }} nx: 20 ny: 10 nz: 50 }}
      phases {{ water {{ density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 }}
               air {{ density_kg_per_m3: 1.2 viscosity_pa_s: 1.8e-5 }}
               {} {{ level_m: 0.0253 }} }}
      boundaries {{ z_max {{ pressure {{ pressure_pa: 0 }} }} }}
      solver {{ tolerance: 1e-12 }}
    }})", surface));
  auto solver = make_solver(s);
  const Grid& g = solver->grid();
  const double dt = 1e-3;
  for (int n = 0; n < 1000; ++n) solver->step(dt, solver->porosity());
  double umax = 0;
  for (int d = 0; d < 3; ++d)
    for (double u : solver->velocity(d)) umax = std::max(umax, std::abs(u));
  // The discrete hydrostatic pressure: from the open top down, rho_face g h per face (half a cell
  // with the top cell's density at the top).
  const auto& rho = solver->density();
  const auto& p = solver->pressure();
  double worst = 0;
  for (int j = 0; j < g.n[1]; ++j)
    for (int i = 0; i < g.n[0]; ++i) {
      double ph = 9.81 * rho[g.cell(i, j, g.n[2] - 1)] * 0.5 * g.h[2];
      for (int k = g.n[2] - 1; k >= 0; --k) {
        if (k < g.n[2] - 1) ph += 9.81 * 0.5 * (rho[g.cell(i, j, k)] + rho[g.cell(i, j, k + 1)]) * g.h[2];
        worst = std::max(worst, std::abs(p[g.cell(i, j, k)] - ph));
      }
    }
  const double bottom = 1000 * 9.81 * 0.0253;
  std::printf("%s surface: max |u| %.2e m/s, max |p - hydrostatic| %.2e Pa (bottom %.1f Pa, p at the bottom cell %.3f)\n",
              surface.c_str(), umax, worst, bottom, p[g.cell(0, 0, 0)]);
  // Issue #4: spurious velocities below 1e-6 m/s after 1000 steps; hydrostatic to solver tolerance
  // (1e-12 of the pressure scale).
  EXPECT_LT(umax, 1e-6);
  EXPECT_LT(worst, 1e-9 * bottom);
  // And the water level stays where it was put: the bottom pressure is rho_w g level within the
  // half cell that mixes air and water.
  EXPECT_NEAR(p[g.cell(0, 0, 0)] + 1000 * 9.81 * 0.5 * g.h[2], bottom, 1000 * 9.81 * g.h[2]);
}

INSTANTIATE_TEST_SUITE_P(Surfaces, CfdStillWaterValidation, ::testing::Values("static", "vof"));

// A square blob of water in air, carried by a uniform flow from an inlet to an open outlet,
// between slip walls; no gravity, so the uniform flow is exact whatever the density.
TEST(CfdVofValidation, BlobInUniformFlowConservesVolumeAndStaysBounded) {
  const double U = 0.01;
  const CfdScene s = scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: 0.096 y: 0.001 z: 0.032 }} nx: 96 ny: 1 nz: 32 }}
      phases {{ water {{ density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 }}
               air {{ density_kg_per_m3: 1.2 viscosity_pa_s: 1.8e-5 }}
               vof {{ level_m: -1 water_boxes {{ min_m {{ x: 0.0103 y: -1 z: 0.0107 }} max_m {{ x: 0.0203 y: 1 z: 0.0207 }} }} }} }}
      boundaries {{ x_min {{ velocity {{ velocity_m_per_s {{ x: {0} }} }} }} x_max {{ pressure {{ pressure_pa: 0 }} }}
                   z_min {{ slip {{}} }} z_max {{ slip {{}} }} }}
      equations {{ gravity_m_per_s2 {{ }} initial_velocity_m_per_s {{ x: {0} }} }}
      solver {{ tolerance: 1e-12 }}
    }})", U));
  auto solver = make_solver(s);
  const Grid& g = solver->grid();
  const double w0 = solver->total_water();
  EXPECT_NEAR(w0, 0.01 * 0.01 * 0.001, 1e-15);
  auto centroid = [&] {
    double sx = 0, sw = 0;
    for (std::size_t c = 0; c < g.cells(); ++c) {
      sx += solver->water_volume()[c] * g.centre(g.cell_ijk(c))[0];
      sw += solver->water_volume()[c];
    }
    return sx / sw;
  };
  const double x0 = centroid();
  // The air's viscous limit (0.35 h^2 / (2 nu), 0.0117 s) is shorter than Courant 0.4 (0.04 s).
  const double dt = std::min(0.4 * g.h[0] / U, solver->stable_step(s.max_courant, s.max_viscous_number));
  double amin = 1, amax = 0, drift = 0;
  const int steps = static_cast<int>(std::round(0.03 / U / dt));
  for (int n = 0; n < steps; ++n) {
    solver->step(dt, solver->porosity());
    for (double a : solver->alpha()) {
      amin = std::min(amin, a);
      amax = std::max(amax, a);
    }
    drift = std::max(drift, std::abs(solver->total_water() - w0) / w0);
  }
  const double moved = centroid() - x0;
  std::printf("blob: water volume drift %.2e, alpha in [%.3e, 1 + %.3e], centroid moved %.5f m (U t = %.5f)\n", drift, amin,
              amax - 1, moved, U * steps * dt);
  // Issue #4: volume to 1e-10 (relative) and alpha in [0, 1]. Water volume is the conserved
  // variable (flux form), alpha = W / (eps V) with eps = 1 here, so both hold to round-off.
  EXPECT_LT(drift, 1e-10);
  EXPECT_GE(amin, -1e-12);
  EXPECT_LE(amax, 1 + 1e-12);
  // The blob travels with the flow (centroid to a tenth of a cell).
  EXPECT_NEAR(moved, U * steps * dt, 0.1 * g.h[0]);
}

}  // namespace
}  // namespace qs::cfd

namespace qs::cfd {
namespace {

// A column of air filled from below through a velocity inlet that brings water (water_fraction
// 1), out through a pressure outlet at the top that would bring air: the water that enters is
// the inlet's, U A t, to round-off. Fails if a boundary face takes the water fraction of the
// opposite side (no water would enter).
TEST(CfdVofValidation, AnInletBringsItsOwnWaterFraction) {
  const double U = 1e-3, A = 1e-3 * 1e-3;
  const CfdScene s = testing::scene_from_text(fmt::format(R"(
    cfd {{
      grid {{ size_m {{ x: 0.001 y: 0.001 z: 0.02 }} nx: 1 ny: 1 nz: 20 }}
      phases {{ water {{ density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 }}
               air {{ density_kg_per_m3: 1.2 viscosity_pa_s: 1.8e-5 }}
               vof {{ level_m: -1 }} }}
      boundaries {{ z_min {{ velocity {{ velocity_m_per_s {{ z: {0} }} water_fraction: 1 }} }}
                   z_max {{ pressure {{ pressure_pa: 0 water_fraction: 0 }} }} }}
      equations {{ gravity_m_per_s2 {{ }} initial_velocity_m_per_s {{ z: {0} }} }}
      solver {{ tolerance: 1e-12 }}
    }})", U));
  auto solver = make_solver(s);
  const Grid& g = solver->grid();
  EXPECT_EQ(solver->total_water(), 0.0);
  const double dt = std::min(0.4 * g.h[2] / U, solver->stable_step(s.max_courant, s.max_viscous_number));
  const int steps = 100;
  for (int n = 0; n < steps; ++n) solver->step(dt, solver->porosity());
  // 100 steps of 0.4 cell: 40 cells' worth would be the whole column; this is 2 cells of 20.
  const double expected = U * A * steps * dt;
  EXPECT_NEAR(solver->total_water(), expected, 1e-9 * expected);
  // The front is smeared over a few cells (no interface compression: 0.91, 0.83, 0.41, 0.14 from
  // the bottom), but the water is at the bottom and the top is still air.
  const auto& a = solver->alpha();
  for (int k = 0; k + 1 < 20; ++k) EXPECT_GE(a[static_cast<std::size_t>(k)], a[static_cast<std::size_t>(k + 1)]) << "cell " << k;
  EXPECT_GT(a[0], 0.5);
  EXPECT_LT(a[19], 1e-12);
}

// A bump of water one cell wide and 5 mm high sloshes under a layer of air one cell deep, open
// at the top (the water-entry scene of configs/stability/ without its grain: the surface at
// 40 mm in a 50 mm box). The outlet faces once took the explicit force density of their interior
// neighbours, so the air cell under the outlet above the bump got the acceleration of a face half
// in water (a density 400 times its own): air jets through the outlet doubled every 1.5 ms and
// the fluid step failed on its Courant number within 15 ms. The outlet face now takes its
// neighbour's acceleration.
TEST(CfdVofValidation, ASloshingSurfaceUnderAnOutletStaysBounded) {
  const CfdScene s = testing::scene_from_text(R"(
    cfd {
      grid { size_m { x: 0.02 y: 0.01 z: 0.05 } nx: 4 ny: 2 nz: 10 }
      phases { water { density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 }
               air { density_kg_per_m3: 1.2 viscosity_pa_s: 1.8e-5 }
               vof { level_m: 0.04 water_boxes { min_m { x: 0 y: 0 z: 0.04 } max_m { x: 0.005 y: 0.01 z: 0.045 } } } }
      boundaries { z_max { pressure { pressure_pa: 0 } } }
    })");
  auto solver = make_solver(s);
  const double water0 = solver->total_water();
  double t = 0, air_max = 0, water_max = 0;
  int steps = 0;
  while (t < 0.3 && steps < 3000) {
    const double dt = std::min(1e-3, solver->stable_step(s.max_courant, s.max_viscous_number));
    const StepStats st = solver->step(dt, solver->porosity());
    ASSERT_LT(st.courant, 1.0) << "t = " << t;
    std::vector<double> u;
    solver->cell_velocity(u);
    for (std::size_t c = 0; c < solver->alpha().size(); ++c) {
      const double speed = std::hypot(u[3 * c], u[3 * c + 1], u[3 * c + 2]);
      (solver->alpha()[c] > 0.5 ? water_max : air_max) = std::max(solver->alpha()[c] > 0.5 ? water_max : air_max, speed);
    }
    t += dt;
    ++steps;
  }
  std::printf("sloshing under an outlet: %d steps to %.3f s; largest speed in the water %.3g m/s, in the air %.3g m/s\n",
              steps, t, water_max, air_max);
  EXPECT_GE(t, 0.3);
  // The bump's potential energy, m g h/2 with h = 5 mm, bounds the water's speed by
  // sqrt(g h) = 0.22 m/s; measured 0.13 m/s. The air is dragged along faster than the water (it
  // is 800 times lighter, and the mixed cells at the surface push it: measured 0.28 m/s, an open
  // item in docs/cfd.md §4), but a blow-up runs through 1 m/s within 15 ms.
  EXPECT_LT(water_max, 0.22);
  EXPECT_LT(air_max, 1.0);
  // The same air currents carry the smeared surface's traces of water (alpha ~ 1e-3 in the top
  // cells) out through the outlet: measured 1.3% of the water in 0.3 s, the open item's other
  // face. Bounded here so that it cannot grow unseen; a blow-up empties the box.
  const double lost = 1 - solver->total_water() / water0;
  std::printf("water lost through the outlet: %.3g of it\n", lost);
  EXPECT_GE(lost, -1e-12);
  EXPECT_LT(lost, 0.03);
}

// The balanced pressure of the first particle state between two pressure boundaries, with no
// gravity and no flow forces: linear from the bottom's 100 Pa to the top's 0, so the cell centres
// hold 100 (1 - (k + 1/2) / n). Fails if a boundary face takes the opposite side's pressure.
TEST(CfdFlowValidation, TheInitialPressureTakesEachOutletsOwnPressure) {
  const CfdScene s = testing::scene_from_text(R"(
    cfd {
      grid { size_m { x: 0.001 y: 0.001 z: 0.01 } nx: 1 ny: 1 nz: 10 }
      phases { water { density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 } }
      boundaries { z_min { pressure { pressure_pa: 100 } } z_max { pressure { pressure_pa: 0 } } }
      equations { gravity_m_per_s2 { } }
      solver { tolerance: 1e-12 }
    })");
  auto solver = make_solver(s);
  solver->initialize_pressure();
  const auto& p = solver->pressure();
  ASSERT_EQ(p.size(), 10u);
  for (int k = 0; k < 10; ++k) EXPECT_NEAR(p[static_cast<std::size_t>(k)], 100 * (1 - (k + 0.5) / 10), 1e-8) << "cell " << k;
}

}  // namespace
}  // namespace qs::cfd
