// Stokes drag, F = 3 pi mu d w (creeping flow, Re0 << 1). MODEL_A (with -V grad p).
#include <numbers>

#include "quicksand/closures/drag.hpp"

namespace qs::closures {
namespace {
class StokesDrag final : public DragLaw {
 public:
  const char* name() const override { return "stokes"; }
  DragForm form() const override { return DragForm::model_a; }
  double beta(const DragInput& in) const override { return 3 * std::numbers::pi * in.viscosity * in.diameter_m; }
};
}  // namespace
std::unique_ptr<DragLaw> make_stokes_drag() { return std::make_unique<StokesDrag>(); }
}  // namespace qs::closures
