// The fluid forces in dem_node (fluid_coupling.hpp): interpolation of the cell fields, the implicit
// drag and added-mass kick against the closed-form relaxation, its stability far beyond the
// relaxation time, the impulse handed to the fluid, and the two forms' pressure forces.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>

#include "contact/hertz_normal.hpp"
#include "contact/none_models.hpp"
#include "fluid_coupling.hpp"
#include "quicksand/error.hpp"
#include "system.hpp"

namespace qs::dem {
namespace {

constexpr double kRhoW = 1000, kMu = 1e-3, kG = 9.81;

// Cell fields on an nx x ny x nz grid of 1 mm cells from the origin, each field from a function of
// the cell centre.
template <class U>
FieldSet fields(std::int64_t nx, std::int64_t ny, std::int64_t nz, U&& velocity, double rho = kRhoW,
                double eps = 1.0, double g = kG) {
  FieldSet f;
  f.kind = FieldSetKind::cell_fields;
  f.grid = Grid{{0, 0, 0}, {1e-3, 1e-3, 1e-3}, {nx, ny, nz}};
  const std::size_t n = static_cast<std::size_t>(nx * ny * nz);
  std::vector<double> e(n, eps), r(n, rho), mu(n, kMu), u(3 * n), gp(3 * n);
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        const std::size_t c = static_cast<std::size_t>(i + nx * (j + ny * k));
        const Vec3 x{(i + 0.5) * 1e-3, (j + 0.5) * 1e-3, (k + 0.5) * 1e-3};
        const Vec3 v = velocity(x);
        u[3 * c] = v.x, u[3 * c + 1] = v.y, u[3 * c + 2] = v.z;
        gp[3 * c + 2] = -rho * g;  // hydrostatic: grad p = rho g
      }
  f.add_f64("porosity", e);
  f.add_f64("mixture_density", r);
  f.add_f64("viscosity", mu);
  f.add_f64("fluid_velocity", u, 3);
  f.add_f64("pressure_gradient", gp, 3);
  return f;
}

TEST(FluidCoupling, InterpolatesLinearFieldsExactlyAndHoldsTheOuterValue) {
  FluidCoupling c({"stokes", 0});
  c.set_fields(fields(4, 3, 5, [](const Vec3& x) { return Vec3{2 * x.x + 3 * x.y - x.z, 0, 1}; }), "test");
  // Between the outer centres a linear field is reproduced to round-off: values ~1e-3 m/s from a
  // sum of 8 weighted terms, each within a few ulps (2e-19): 4e-18.
  for (const Vec3& x : {Vec3{0.6e-3, 0.7e-3, 1.1e-3}, Vec3{3.4e-3, 2.4e-3, 4.4e-3}, Vec3{2e-3, 1.5e-3, 3e-3}})
    EXPECT_NEAR(c.sample(x).velocity.x, 2 * x.x + 3 * x.y - x.z, 4e-18);
  // Beyond them, the nearest centre's value (here below x = 0.5 mm and above z = 4.5 mm).
  const Vec3 out{0.1e-3, 1.5e-3, 6e-3};
  EXPECT_NEAR(c.sample(out).velocity.x, 2 * 0.5e-3 + 3 * 1.5e-3 - 4.5e-3, 4e-18);
  EXPECT_DOUBLE_EQ(c.sample(out).porosity, 1.0);
  EXPECT_DOUBLE_EQ(c.sample(out).density, kRhoW);
}

TEST(FluidCoupling, MissingFieldIsAPeerError) {
  FluidCoupling c({"stokes", 0});
  FieldSet f = fields(2, 2, 2, [](const Vec3&) { return Vec3{}; });
  f.fields.erase(f.fields.begin() + 3);  // fluid_velocity
  EXPECT_THROW(c.set_fields(f, "test"), PeerError);
}

std::unique_ptr<DemSystem> one_grain(const std::string& law, double cm, double dt, const Vec3& g, const Vec3& v0,
                                     double radius, double rho_p, std::shared_ptr<FluidCoupling>& fluid) {
  ContactLaw cl;
  cl.normal = std::make_unique<HertzNormal>(false, false);
  cl.tangential = std::make_unique<NoTangential>();
  cl.rolling = std::make_unique<NoRolling>();
  std::vector<MaterialSpec> mats{{"grain", rho_p, 1e7, 0.3, 0.5, 0.0, 0.0}};
  auto s = std::make_unique<DemSystem>(std::move(cl), mats, std::vector<PairOverride>{}, std::vector<WallSpec>{}, g,
                                       0.1 * radius, dt);
  fluid = std::make_shared<FluidCoupling>(FluidSpec{law, cm});
  s->set_fluid(fluid);
  s->add_particle(1, 0, radius, {2e-3, 2e-3, 2e-3}, v0);
  s->compute_forces();
  return s;
}

// A grain in a uniform stream with Stokes drag and no gravity relaxes as v = u + (v0 - u) e^(-t/tau),
// tau = (m + C_m rho V) / (3 pi mu d): the kick is exact for constant beta and u, so every step
// matches to round-off, whatever the step (here 0.3 tau and 3 tau).
TEST(FluidCoupling, StokesRelaxationIsExactAtAnyStep) {
  const double r = 1e-4, rho_p = 2650, cm = 0.5;
  const double vol = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double tau = (rho_p + cm * kRhoW) * vol / (3 * std::numbers::pi * kMu * 2 * r);
  for (double step : {0.3 * tau, 3 * tau}) {
    std::shared_ptr<FluidCoupling> fluid;
    auto s = one_grain("stokes", cm, step, {0, 0, 0}, {0, 0, 0}, r, rho_p, fluid);
    const Vec3 u{0.01, -0.02, 0.005};
    fluid->set_fields(fields(4, 4, 4, [&](const Vec3&) { return u; }, kRhoW, 1.0, 0.0), "test");
    s->refresh_fluid();
    const double m = s->particles().mass[0];
    for (int k = 1; k <= 20; ++k) {
      s->step();
      // Velocities ~1e-2 m/s after a product of k exponentials: 1e-15 is ~1e-13 relative.
      const double a = 1 - std::exp(-k * step / tau);
      const Vec3 v = s->particles().v[0];
      EXPECT_NEAR(v.x, u.x * a, 1e-15) << k;
      EXPECT_NEAR(v.y, u.y * a, 1e-15) << k;
      EXPECT_NEAR(v.z, u.z * a, 1e-15) << k;
      // The impulse handed to the fluid is the closed-form drag impulse m u (1 - e^(-t/tau)) (the
      // added mass's share included: the fluid is still), not just the kick's own bookkeeping.
      const Vec3 imp = s->particles().fluid_impulse[0];
      EXPECT_NEAR(imp.y, m * u.y * a, 1e-13 * m * std::abs(u.y)) << k;
    }
  }
}

// The update policy (dem.fluid_forces.update): with a slip-independent law in a uniform stream the
// fluid terms do not change between evaluations, so every policy gives the same bits; with Di
// Felice's slip-dependent beta, evaluating every 10 steps lags beta and moves the trajectory, and
// beta changes only on the evaluation steps.
TEST(FluidCoupling, UpdatePolicyLagsOnlyWhatDependsOnTheSlip) {
  const double r = 1e-4, rho_p = 2650, dt = 1e-5;
  auto run = [&](const std::string& law, std::uint32_t every, std::vector<double>* betas) {
    std::shared_ptr<FluidCoupling> fluid;
    auto s = one_grain(law, 0.5, dt, {0, 0, -9.81}, {0, 0, 0}, r, rho_p, fluid);
    FluidSpec spec{law, 0.5};
    spec.update_every_steps = every;
    fluid = std::make_shared<FluidCoupling>(spec);
    s->set_fluid(fluid);
    fluid->set_fields(fields(4, 4, 4, [](const Vec3&) { return Vec3{0.01, 0, 0}; }, kRhoW, 1.0), "test");
    s->refresh_fluid();
    for (int k = 0; k < 40; ++k) {
      s->step();
      if (betas) betas->push_back(s->particles().fluid_beta[0]);
    }
    return s->particles().v[0];
  };
  for (std::uint32_t every : {10u, 0u}) {
    const Vec3 a = run("stokes", 1, nullptr), b = run("stokes", every, nullptr);
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.z, b.z);
  }
  std::vector<double> b1, b10;
  const Vec3 v1 = run("di_felice", 1, &b1), v10 = run("di_felice", 10, &b10);
  EXPECT_NE(v1.z, v10.z);
  // Small: the grain's speed changes by ~4e-3 m/s over the 40 steps; beta lags by at most 10 steps.
  EXPECT_NEAR(v10.z, v1.z, 1e-3 * std::abs(v1.z));
  for (std::size_t k = 0; k + 1 < b10.size(); ++k) {
    const bool evaluated = (k + 2) % 10 == 0;  // the step after which fluid_age reached 10
    if (!evaluated) EXPECT_EQ(b10[k + 1], b10[k]) << k;
    else EXPECT_NE(b10[k + 1], b10[k]) << k;
    EXPECT_NE(b1[k + 1], b1[k]) << k;  // every step: beta follows the slip
  }
}

// A very light grain (relaxation time 1e-4 of the step) settles at its terminal velocity from the
// first step, with no overshoot or oscillation: an explicit drag would blow up at h/tau > 2.
TEST(FluidCoupling, StiffDragIsStable) {
  const double r = 5e-6, rho_p = 1100;
  const double dt = 1e-2;
  std::shared_ptr<FluidCoupling> fluid;
  auto s = one_grain("stokes", 0.5, dt, {0, 0, -kG}, {0, 0, 0.5}, r, rho_p, fluid);
  fluid->set_fields(fields(4, 4, 4, [](const Vec3&) { return Vec3{}; }), "test");
  s->refresh_fluid();
  const double vt = (rho_p - kRhoW) * kG * 4 * r * r / (18 * kMu);  // Stokes, with -V grad p buoyancy
  for (int k = 0; k < 10; ++k) s->step();
  EXPECT_NEAR(s->particles().v[0].z, -vt, 1e-12 * vt);
}

// A light grain (a bubble-like 50 kg/m^3 in water) rising from rest: the added mass C_m rho V is
// ten times the grain's own, and an explicit -C_m rho V dv/dt would be unstable at once (its
// coefficient exceeds the mass). In the implicit kick the grain rises to the Stokes terminal
// velocity (rho_p - rho) g d^2 / (18 mu) monotonically, at a step of 2 relaxation times.
TEST(FluidCoupling, LightGrainWithAddedMassIsStable) {
  const double r = 2e-5, rho_p = 50, cm = 0.5;
  const double tau = (rho_p + cm * kRhoW) * 4 * r * r / (18 * kMu);
  std::shared_ptr<FluidCoupling> fluid;
  auto s = one_grain("stokes", cm, 2 * tau, {0, 0, -kG}, {0, 0, 0}, r, rho_p, fluid);
  fluid->set_fields(fields(4, 4, 4, [](const Vec3&) { return Vec3{}; }), "test");
  s->refresh_fluid();
  const double vt = (kRhoW - rho_p) * kG * 4 * r * r / (18 * kMu);  // upward
  double last = 0;
  for (int k = 0; k < 30; ++k) {
    s->step();
    const double v = s->particles().v[0].z;
    EXPECT_GE(v, last - 1e-14 * vt) << k;  // rises monotonically (to round-off at the end): no oscillation
    EXPECT_LE(v, vt * (1 + 1e-12)) << k;
    last = v;
  }
  EXPECT_NEAR(last, vt, 1e-9 * vt);  // e^-60 of the start left
}

// What the fluid is handed over a window is what the grain got from the fluid: m dv minus the
// impulse of gravity, to round-off (200 half-kicks, each exact to a few ulps of its terms, which
// are up to ~10 times the net change: 1e-13 relative). In MODEL_A the -V grad p force is not handed over (the fluid's
// own -eps grad p carries its reaction); in MODEL_B the buoyancy is.
TEST(FluidCoupling, ImpulseHandedToTheFluidIsWhatTheGrainGot) {
  const double r = 5e-4, rho_p = 2650, dt = 1e-5;
  const double vol = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  for (const char* law : {"dallavalle", "di_felice"}) {
    std::shared_ptr<FluidCoupling> fluid;
    auto s = one_grain(law, 0.5, dt, {0, 0, -kG}, {0.01, 0, -0.3}, r, rho_p, fluid);
    fluid->set_fields(fields(4, 4, 4, [](const Vec3& x) { return Vec3{0.02 * x.z / 4e-3, 0, 0.01}; }, kRhoW, 0.9),
                      "test");
    auto& p = s->particles();
    p.fluid_impulse[0] = {};
    s->refresh_fluid();
    const Vec3 v0 = p.v[0];
    const int n = 100;
    for (int k = 0; k < n; ++k) s->step();
    const double m = p.mass[0];
    const Vec3 gained = (p.v[0] - v0) * m - Vec3{0, 0, -kG} * (m * n * dt);
    const Vec3 pressure = std::string(law) == "dallavalle" ? Vec3{0, 0, kRhoW * kG * vol * n * dt} : Vec3{};
    const Vec3 handed = p.fluid_impulse[0] + pressure;
    EXPECT_NEAR(handed.x, gained.x, 1e-13 * norm(gained)) << law;
    EXPECT_NEAR(handed.z, gained.z, 1e-13 * norm(gained)) << law;
  }
}

// Still water: MODEL_A's -V grad p and MODEL_B's -rho V g are the same buoyancy.
TEST(FluidCoupling, BothFormsGiveArchimedesInStillWater) {
  const double r = 5e-4;
  const double vol = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  for (const char* law : {"dallavalle", "di_felice"}) {
    std::shared_ptr<FluidCoupling> fluid;
    auto s = one_grain(law, 0, 1e-5, {0, 0, -kG}, {0, 0, 0}, r, 2650, fluid);
    fluid->set_fields(fields(4, 4, 4, [](const Vec3&) { return Vec3{}; }), "test");
    s->refresh_fluid();
    EXPECT_NEAR(s->particles().fluid_f[0].z, kRhoW * vol * kG, 1e-15) << law;
  }
}

}  // namespace
}  // namespace qs::dem
