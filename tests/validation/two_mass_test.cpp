// The exact solution the oscillator nodes are measured against must itself be right: it must
// satisfy the initial conditions, the equations of motion and energy conservation.
#include <gtest/gtest.h>

#include <cmath>

#include "two_mass.hpp"

namespace qs::oscillator {
namespace {

TEST(TwoMassValidation, SatisfiesInitialConditions) {
  const TwoMass p{1.0, 4.0, 2.0, 2.0, 1.0, 0.5, 0.1, -0.2, 0.3};
  const TwoMassExact ex(p);
  const auto x = ex.position(0.0);
  EXPECT_NEAR(x[0], 0.5, 1e-14);
  EXPECT_NEAR(x[1], -0.2, 1e-14);
  EXPECT_NEAR(ex.velocity(0.0)[0], 0.1, 1e-14);
  EXPECT_NEAR(ex.velocity(0.0)[1], 0.3, 1e-14);
  // velocity() is the derivative of position(): central difference, h = 1e-5, error
  // O(h^2 w^3 |x|) ~ 1e-9.
  const double h = 1e-5;
  for (double t : {0.7, 3.1}) {
    const auto xp = ex.position(t + h), xm = ex.position(t - h), v = ex.velocity(t);
    EXPECT_NEAR((xp[0] - xm[0]) / (2 * h), v[0], 1e-8);
    EXPECT_NEAR((xp[1] - xm[1]) / (2 * h), v[1], 1e-8);
  }
}

TEST(TwoMassValidation, SatisfiesTheEquationsOfMotion) {
  const TwoMass p{0.01, 1.0, 1.0, 1.0, 10.0, 0.1, 0.0, 0.0, 0.0};  // the strongly coupled scene
  const TwoMassExact ex(p);
  // Second derivative by central differences with h = 1e-4: truncation error h^2/12 x'''' ~
  // 1e-9 * w^4 * |x| ~ 1e-9 * 1.2e6 * 0.1 ~ 1e-4 of an acceleration ~ 1e2: relative 1e-6;
  // round-off eps*|x|/h^2 ~ 2e-10.
  const double h = 1e-4;
  for (double t : {0.0, 0.3, 1.7, 5.0}) {
    const auto x = ex.position(t), xp = ex.position(t + h), xm = ex.position(t - h);
    const double a1 = (xp[0] - 2 * x[0] + xm[0]) / (h * h);
    const double a2 = (xp[1] - 2 * x[1] + xm[1]) / (h * h);
    const double f1 = (-p.k1 * x[0] + p.kc * (x[1] - x[0])) / p.m1;
    const double f2 = (-p.k2 * x[1] + p.kc * (x[0] - x[1])) / p.m2;
    EXPECT_NEAR(a1, f1, 1e-5 * (std::abs(f1) + 1.0)) << "t = " << t;
    EXPECT_NEAR(a2, f2, 1e-5 * (std::abs(f2) + 1.0)) << "t = " << t;
  }
}

TEST(TwoMassValidation, ConservesEnergy) {
  const TwoMass p{1.0, 4.0, 2.0, 2.0, 1.0, 0.5, 0.0, 0.0, 0.0};
  const TwoMassExact ex(p);
  auto energy = [&](double t) {
    const auto x = ex.position(t), v = ex.velocity(t);
    const double v1 = v[0], v2 = v[1];
    return 0.5 * p.m1 * v1 * v1 + 0.5 * p.m2 * v2 * v2 + 0.5 * p.k1 * x[0] * x[0] + 0.5 * p.k2 * x[1] * x[1] +
           0.5 * p.kc * (x[0] - x[1]) * (x[0] - x[1]);
  };
  const double e0 = energy(0.0);
  // Closed-form positions and velocities: only round-off, a few ulps of each term (~1e-15
  // relative, growing with w t through the trigonometric arguments): 1e-12 relative.
  for (double t : {0.5, 2.0, 10.0, 100.0}) EXPECT_NEAR(energy(t), e0, 1e-12 * e0) << "t = " << t;
}

TEST(TwoMassValidation, UncoupledMassesOscillateAtTheirOwnFrequencies) {
  const TwoMass p{1.0, 4.0, 2.0, 8.0, 0.0, 1.0, 0.0, 1.0, 0.0};
  const TwoMassExact ex(p);
  for (double t : {0.1, 1.0, 3.0}) {
    EXPECT_NEAR(ex.position(t)[0], std::cos(2.0 * t), 1e-13);
    EXPECT_NEAR(ex.position(t)[1], std::cos(2.0 * t), 1e-13);
  }
}

TEST(TwoMassValidation, RejectsANonOscillatorySystem) {
  EXPECT_THROW(TwoMassExact(TwoMass{1, 0, 1, 0, 0, 1, 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(TwoMassExact(TwoMass{0, 1, 1, 1, 1, 1, 0, 0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace qs::oscillator
