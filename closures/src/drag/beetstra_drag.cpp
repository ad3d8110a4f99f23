// Beetstra, van der Hoef & Kuipers (2007), "Drag force of intermediate Reynolds number flow past mono-
// and bidisperse arrays of spheres", AIChE J. 53:489, the monodisperse correlation. With phi = 1 - eps
// the solid fraction and Re = eps rho d |w| / mu (superficial slip, |w| = |u - v| interstitial):
//   F(phi, Re) = 10 phi / eps^2 + eps^2 (1 + 1.5 sqrt(phi))
//              + 0.413 Re / (24 eps^2) (1/eps + 3 eps phi + 8.4 Re^-0.343)
//                / (1 + 10^(3 phi) Re^(-(1 + 4 phi)/2))
//   F_d = 3 pi mu d eps F (u - v),  i.e. beta = 3 pi mu d eps F.
// The constants are those of MFiX's DRAG_BVK (drag_gs: F_STOKES = 18 mu eps / d^2, beta_V =
// F_STOKES F phi), OpenFOAM's dragModels::Beetstra (CdRe = 24 alpha_c (F0 + F1), Res = alpha_c Re),
// Lethe's VANSAssemblerBeetstra (beta = 3 pi nu d eps F, times rho) and CFDEM's
// multiphaseFlowBasic::F_Beetstra, which agree with each other term for term. The table of drag
// models in Lethe's documentation is NOT a valid source for this law: its Cd line prints 1.15 for 1.5, closes a
// bracket after "1 - eps + 8.4 Re^-0.343" instead of after "1 - eps", and drops the minus sign of
// the exponent -(1 + 4 phi)/2.
//
// Form: MODEL_A. F is the drag without the mean-pressure-gradient share: normalised by Stokes with
// the superficial velocity U = eps |w|, it is eps times the total fluid force on the grain (van der
// Hoef et al. 2005, J. Fluid Mech. 528:233, which the 2007 paper extends; the total is F / eps).
// Check: at Re -> 0 the dense term 10 phi / eps^2 is Carman-Kozeny, whose total force per grain,
// (-grad p) / n = 180 mu U phi^2 / (eps^3 d^2) * pi d^3 / (6 phi), is 3 pi mu d U (10 phi / eps^3),
// one factor eps more than F. So 3 pi mu d eps F (u - v) pairs with -V grad p on the grain, as in
// MFiX's Model A (F_gs = DgA EP_s; Model B divides by eps), OpenFOAM's multiphaseEuler (-alpha grad p
// per phase) and Lethe's model A assembler; the B form would be 3 pi mu d F. (Reading F as the total
// force, pressure-gradient share included, would make a bed's Re -> 0 resistance 10 phi / eps^2 in
// total, eps times less than Carman-Kozeny's 10 phi / eps^3.)
//
// Zero slip: the printed last term is 0 * inf at Re = 0 (Re^-0.343, Re^-(1+4phi)/2). Multiplying its
// numerator and denominator by Re^p, p = (1 + 4 phi)/2, gives
//   0.413 / (24 eps^2) (a Re^(1+p) + 8.4 Re^(1+p-0.343)) / (Re^p + 10^(3 phi)),  a = 1/eps + 3 eps phi,
// every exponent positive (1 + p - 0.343 >= 1.157), the denominator >= 1: finite, continuous, and
// 0 at Re = 0, where beta is the creeping limit 3 pi mu d eps (10 phi / eps^2 + eps^2 (1 + 1.5 sqrt(phi))).
//
// Single sphere (phi -> 0): F -> 1 + 0.413 Re/24 (1 + 8.4 Re^-0.343) / (1 + Re^-1/2), against
// Schiller-Naumann's 1 + 0.15 Re^0.687: 0.994 of it at Re = 0.01, 0.94 at Re = 1 and 10, 1.16 at
// Re = 100, 1.69 at Re = 1000. The fit was made to dense arrays (phi >= 0.1 as usually cited), so
// the dilute end is an extrapolation; use schiller_naumann or di_felice_a for dilute grains.
//
// A porosity above 1 (round-off in the interpolation to the grain) is read as 1, so sqrt(phi) is real.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "quicksand/closures/drag.hpp"

namespace qs::closures {
namespace {
class BeetstraDrag final : public DragLaw {
 public:
  const char* name() const override { return "beetstra"; }
  DragForm form() const override { return DragForm::model_a; }
  double beta(const DragInput& in) const override {
    const double eps = std::min(in.porosity, 1.0), phi = 1 - eps;
    const double re = eps * in.fluid_density * in.diameter_m * in.slip_speed / in.viscosity;
    const double eps2 = eps * eps;
    const double f_creeping = 10 * phi / eps2 + eps2 * (1 + 1.5 * std::sqrt(phi));
    // The inertial term, rewritten with non-negative powers of Re (header).
    const double p = (1 + 4 * phi) / 2;
    const double re_p = std::pow(re, p);
    const double a = 1 / eps + 3 * eps * phi;
    const double f_inertial = 0.413 / (24 * eps2) * (a * re * re_p + 8.4 * std::pow(re, 1 + p - 0.343)) /
                              (re_p + std::pow(10.0, 3 * phi));
    return 3 * std::numbers::pi * in.viscosity * in.diameter_m * eps * (f_creeping + f_inertial);
  }
};
}  // namespace
std::unique_ptr<DragLaw> make_beetstra_drag() { return std::make_unique<BeetstraDrag>(); }
}  // namespace qs::closures
