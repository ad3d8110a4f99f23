// Drag laws (the closures library, shared by dem_node and the analyses): the fluid's drag on one
// sphere, F_d = beta (u - v), with u the interstitial fluid velocity at the grain and v the grain's. A law
// returns beta (N s/m), which the DEM node uses to integrate the drag semi-implicitly on every
// sub-step and hands to the fluid (drag_beta) for its implicit exchange.
//
// Each law is written for one form of the averaged momentum equations (cfd.proto EquationForm;
// Zhou, Kuang, Chu & Yu 2010, J. Fluid Mech. 661:482, "model A" and "model B"): MODEL_A laws go with the pressure-gradient force -V grad p on the grain,
// MODEL_B laws with static buoyancy only. The form is a property of the law, so a scene cannot
// pair a law with the wrong pressure force. One law per file in closures/src/drag/, listed in
// its registry.cpp:
//   stokes            3 pi mu d                                                   MODEL_A
//   schiller_naumann  Cd = 24/Re0 (1 + 0.15 Re0^0.687), 0.44 above Re0 = 1000    MODEL_A
//   dallavalle        Cd = (0.63 + 4.8/sqrt(Re0))^2                              MODEL_A
//   di_felice         the paper's eqs (1)-(3): Dallavalle Cd on Re = rho d eps |w| / mu, times
//                     eps^(1 - chi), chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2)   MODEL_B
//   di_felice_a       the same with eps^(2 - chi)                               MODEL_A
//   ergun_wen_yu      Gidaspow: Ergun below eps = 0.8, Wen & Yu above            MODEL_A
//   beetstra          Beetstra et al. 2007: 3 pi mu d eps F(1 - eps, eps Re0)    MODEL_A
// (The references are in each file.)
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace qs::closures {

enum class DragForm { model_a, model_b };

struct DragInput {
  double diameter_m = 0;
  double porosity = 1;       // eps at the grain
  double fluid_density = 0;  // kg/m^3 (the mixture's, at the grain)
  double viscosity = 0;      // Pa s
  double slip_speed = 0;     // |u - v|, m/s (interstitial)
};

class DragLaw {
 public:
  virtual ~DragLaw() = default;
  virtual const char* name() const = 0;
  virtual DragForm form() const = 0;
  // beta >= 0, N s/m; finite at zero slip (the creeping-flow limit).
  virtual double beta(const DragInput& in) const = 0;
};

// The law called `name`, or null. names() lists them in the registry's order.
std::unique_ptr<DragLaw> make_drag_law(const std::string& name);
std::vector<std::string> drag_law_names();

}  // namespace qs::closures
