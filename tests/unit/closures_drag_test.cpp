// The drag laws against hand-computed values (the published laws: Stokes 1851, Schiller & Naumann 1933, Dallavalle 1948, Di Felice 1994, Ergun 1952 / Wen & Yu 1966, Beetstra et al. 2007; computed once with the laws written
// in their drag-coefficient form, F = (pi/8) Cd rho d^2 |w| w, in double precision), at several
// (Re, eps) points including the regime switches, and against check values worked from the papers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "quicksand/closures/drag.hpp"

namespace qs::closures {
namespace {

constexpr double kD = 1e-3, kRho = 1000, kMu = 1e-3;

double beta(const char* law, double re0, double eps) {
  const auto l = make_drag_law(law);
  EXPECT_NE(l, nullptr) << law;
  return l->beta({kD, eps, kRho, kMu, re0 * kMu / (kRho * kD)});
}

struct Point {
  const char* law;
  double re0, eps, beta;  // beta in N s/m
};

class DragUnit : public ::testing::TestWithParam<Point> {};

// The code writes Cd |w| expanded (finite at zero slip); the oracle used Cd itself and is printed
// to 11 significant digits, so they agree to 1e-10 relative (the literals' rounding, 5e-11).
TEST_P(DragUnit, MatchesHandComputedValue) {
  const Point p = GetParam();
  EXPECT_NEAR(beta(p.law, p.re0, p.eps) / p.beta, 1.0, 1e-10) << p.law << " Re0=" << p.re0 << " eps=" << p.eps;
}

INSTANTIATE_TEST_SUITE_P(
    Laws, DragUnit,
    ::testing::Values(
        // Schiller-Naumann, across its switch at Re0 = 1000 (0.44 above).
        Point{"schiller_naumann", 0.01, 1, 9.4845313284e-06}, Point{"schiller_naumann", 1, 1, 1.0838494655e-05},
        Point{"schiller_naumann", 10, 1, 1.6301197829e-05}, Point{"schiller_naumann", 100, 1, 4.2872179693e-05},
        Point{"schiller_naumann", 1000, 1, 1.7211535011e-04}, Point{"schiller_naumann", 1500, 1, 2.5918139392e-04},
        // Dallavalle.
        Point{"dallavalle", 0.01, 1, 9.2868498696e-06}, Point{"dallavalle", 1, 1, 1.1578693154e-05},
        Point{"dallavalle", 100, 1, 4.8384453856e-05}, Point{"dallavalle", 1500, 1, 3.3482624550e-04},
        // Di Felice, the paper's form (B) and A, Re0 = 0.01 .. 1000 (through chi's minimum), eps 1 .. 0.4.
        Point{"di_felice", 0.01, 1, 9.2868498696e-06}, Point{"di_felice", 0.01, 0.6, 6.1098021143e-05},
        Point{"di_felice", 0.01, 0.4, 2.7287951205e-04}, Point{"di_felice", 1, 0.6, 6.7411629267e-05},
        Point{"di_felice", 31.6, 0.4, 3.3313547700e-04}, Point{"di_felice", 1000, 0.6, 9.1887488043e-04},
        Point{"di_felice", 1000, 0.4, 2.5503997530e-03}, Point{"di_felice_a", 0.01, 0.4, 1.0915180482e-04},
        Point{"di_felice_a", 1, 0.6, 4.0446977560e-05}, Point{"di_felice_a", 31.6, 0.6, 6.4191532606e-05},
        Point{"di_felice_a", 1000, 0.4, 1.0201599012e-03}, Point{"di_felice_a", 1000, 1, 2.4001553966e-04},
        // Gidaspow: Ergun below eps = 0.8, Wen-Yu at and above (with its own switch at eps Re0 = 1000).
        Point{"ergun_wen_yu", 0.1, 0.4, 1.1790135430e-04}, Point{"ergun_wen_yu", 0.1, 0.79, 2.0969302484e-05},
        Point{"ergun_wen_yu", 0.1, 0.8, 1.7475223512e-05}, Point{"ergun_wen_yu", 0.1, 0.95, 1.1118445096e-05},
        Point{"ergun_wen_yu", 10, 0.79, 3.0040651271e-05}, Point{"ergun_wen_yu", 10, 0.8, 2.7680887295e-05},
        Point{"ergun_wen_yu", 2000, 0.79, 1.8534733873e-03}, Point{"ergun_wen_yu", 2000, 0.8, 4.9939487292e-04},
        Point{"ergun_wen_yu", 2000, 0.95, 3.7609590877e-04},
        // Stokes: 3 pi mu d whatever the slip.
        Point{"stokes", 0.01, 1, 9.4247779608e-06}, Point{"stokes", 100, 0.5, 9.4247779608e-06},
        // Beetstra et al. (2007), beta = 3 pi mu d eps F(1 - eps, eps Re0), Re0 = 0 .. 1000, eps 0.4 .. 1.
        // The oracle evaluated the correlation as printed (Re^-0.343, Re^-(1+4phi)/2) for Re0 > 0 and
        // its creeping limit 10 phi/eps^2 + eps^2 (1 + 1.5 sqrt(phi)) at Re0 = 0; the code uses the
        // rewritten form with positive powers of Re, equal to it up to rounding (~1e-15).
        Point{"beetstra", 0, 0.4, 1.4267569376e-04}, Point{"beetstra", 0, 0.7, 4.6280537502e-05},
        Point{"beetstra", 0, 1, 9.4247779608e-06}, Point{"beetstra", 0.01, 0.4, 1.4267569388e-04},
        Point{"beetstra", 0.01, 1, 9.4309357068e-06}, Point{"beetstra", 1, 0.6, 6.6862127556e-05},
        Point{"beetstra", 1, 1, 1.0187046148e-05}, Point{"beetstra", 10, 0.8, 3.7504192657e-05},
        Point{"beetstra", 100, 0.4, 2.2367862769e-04}, Point{"beetstra", 100, 0.95, 5.9669263451e-05},
        Point{"beetstra", 1000, 0.5, 7.0260722992e-04}, Point{"beetstra", 1000, 1, 2.9016680311e-04}));

// Di Felice (1994)'s chi values (printed to 3 decimals), through beta's ratio of two porosities:
// beta(eps) / beta(1) = eps^(1 - chi) at the same Re (the Re of Di Felice contains eps, so the
// slip is scaled by 1/eps to hold Re).
TEST(DragUnit, DiFeliceChiMatchesFormulasCheckValues) {
  const auto l = make_drag_law("di_felice");
  const double res[] = {0.01, 1, 10, 31.6, 100, 1000}, chis[] = {3.699, 3.489, 3.126, 3.050, 3.126, 3.489};
  for (int i = 0; i < 6; ++i) {
    const double w = res[i] * kMu / (kRho * kD);
    const double eps = 0.5;
    const double ratio = l->beta({kD, eps, kRho, kMu, w / eps}) / l->beta({kD, 1, kRho, kMu, w});
    // At equal Re the Cd |w| factor scales with the slip: beta(eps) carries |w|/eps = 1/eps more.
    const double chi = 1 - std::log(ratio * eps) / std::log(eps);
    EXPECT_NEAR(chi, chis[i], 6e-4) << res[i];  // printed to 3 decimals
  }
  // eps^(1 - chi) = 11.9 at eps = 0.4 and 15.8 at eps = 0.36, Re = 0.01.
  const double chi001 = 3.7 - 0.65 * std::exp(-std::pow(1.5 - std::log10(0.01), 2) / 2);
  EXPECT_NEAR(std::pow(0.4, 1 - chi001), 11.9, 0.05);
  EXPECT_NEAR(std::pow(0.36, 1 - chi001), 15.8, 0.05);
}

// Dallavalle (1948) / Stokes = 0.985 at Re0 = 0.01 and 1.041 at Re0 = 0.1 (3 digits).
TEST(DragUnit, DallavalleAgainstStokesAtLowReynolds) {
  EXPECT_NEAR(beta("dallavalle", 0.01, 1) / beta("stokes", 0.01, 1), 0.985, 5e-4);
  EXPECT_NEAR(beta("dallavalle", 0.1, 1) / beta("stokes", 0.1, 1), 1.041, 5e-4);
  // Zero slip is the creeping limit, finite: 0.96 of Stokes.
  EXPECT_NEAR(beta("dallavalle", 0, 1) / beta("stokes", 0, 1), 0.96, 1e-12);
}

// The permeability a bed of the paper's drag implies at Re -> 0,
// K = mu eps V / ((1 - eps) beta): K/d^2 = 7.43e-4, 1.30e-3, 2.47e-3, 4.45e-3 at eps = 0.36 .. 0.5.
TEST(DragUnit, DiFelicePermeabilityMatchesFormulas) {
  const auto l = make_drag_law("di_felice");
  const double eps[] = {0.36, 0.40, 0.45, 0.50}, k[] = {7.43e-4, 1.30e-3, 2.47e-3, 4.45e-3};
  const double v = std::numbers::pi * kD * kD * kD / 6;
  for (int i = 0; i < 4; ++i) {
    const double b = l->beta({kD, eps[i], kRho, kMu, 0.0});
    const double kd2 = kMu * eps[i] * v / ((1 - eps[i]) * b) / (kD * kD);
    EXPECT_NEAR(kd2 / k[i], 1.0, 2e-3) << eps[i];  // printed to 3 significant digits
  }
}

// Beetstra's last term is 0 * inf at zero slip as printed; the law takes the limit analytically.
// At zero slip beta is the creeping value 3 pi mu d eps (10 phi/eps^2 + eps^2 (1 + 1.5 sqrt(phi))),
// finite, and beta approaches it continuously and from above as the slip goes to 0: the inertial
// term is O(Re^(1.157 + 2 phi)), below 2e-8 of the creeping value at Re0 = 1e-6 (oracle: 1.65e-8 at
// eps = 1, the slowest) and below 1e-11 at Re0 = 1e-9 (5.6e-12).
TEST(DragUnit, BeetstraFiniteAndContinuousAtZeroSlip) {
  const auto l = make_drag_law("beetstra");
  for (const double eps : {0.36, 0.4, 0.5, 0.6, 0.8, 0.95, 1.0}) {
    const double phi = 1 - eps;
    const double creeping = 3 * std::numbers::pi * kMu * kD * eps *
                            (10 * phi / (eps * eps) + eps * eps * (1 + 1.5 * std::sqrt(phi)));
    const double b0 = l->beta({kD, eps, kRho, kMu, 0.0});
    ASSERT_TRUE(std::isfinite(b0)) << eps;
    EXPECT_NEAR(b0 / creeping, 1.0, 1e-14) << eps;  // the same expression, up to rounding
    double prev = b0;
    for (const double re0 : {1e-12, 1e-9, 1e-6, 1e-3, 1.0}) {
      const double b = beta("beetstra", re0, eps);
      ASSERT_TRUE(std::isfinite(b)) << eps << " " << re0;
      EXPECT_GE(b, prev) << eps << " " << re0;  // increasing with the slip (oracle: monotone)
      prev = b;
    }
    EXPECT_LT(beta("beetstra", 1e-9, eps) / b0 - 1, 1e-11) << eps;
    EXPECT_LT(beta("beetstra", 1e-6, eps) / b0 - 1, 2e-8) << eps;
  }
  // A porosity a rounding error above 1 is read as 1 (no sqrt of a negative solid fraction).
  EXPECT_EQ(l->beta({kD, 1 + 1e-12, kRho, kMu, 0.0}), l->beta({kD, 1, kRho, kMu, 0.0}));
  EXPECT_TRUE(std::isfinite(beta("beetstra", 10, 1 + 1e-12)));
}

// Each law declares the pressure force it goes with; the paper's is the B form.
TEST(DragUnit, FormsAndRegistry) {
  EXPECT_EQ(make_drag_law("di_felice")->form(), DragForm::model_b);
  for (const char* a :
       {"stokes", "schiller_naumann", "dallavalle", "di_felice_a", "ergun_wen_yu", "beetstra"})
    EXPECT_EQ(make_drag_law(a)->form(), DragForm::model_a) << a;
  EXPECT_EQ(make_drag_law("di_fellice"), nullptr);
  EXPECT_EQ(drag_law_names().size(), 7u);
  for (const auto& n : drag_law_names()) EXPECT_EQ(make_drag_law(n)->name(), n);
}

}  // namespace
}  // namespace qs::closures
