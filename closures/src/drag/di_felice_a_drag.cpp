// Di Felice (1994) in the MODEL_A form: eps^(2 - chi) instead of the paper's eps^(1 - chi), for
// use with the pressure-gradient force (CFDEM's DiFeliceDrag, modelType A).
#include "quicksand/closures/drag.hpp"

namespace qs::closures {

double di_felice_beta(const DragInput& in, double exponent_offset);

namespace {
class DiFeliceADrag final : public DragLaw {
 public:
  const char* name() const override { return "di_felice_a"; }
  DragForm form() const override { return DragForm::model_a; }
  double beta(const DragInput& in) const override { return di_felice_beta(in, 2.0); }
};
}  // namespace
std::unique_ptr<DragLaw> make_di_felice_a_drag() { return std::make_unique<DiFeliceADrag>(); }
}  // namespace qs::closures
