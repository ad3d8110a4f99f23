#include "mapping.hpp"

namespace qs::cfd {
namespace {

class CentreMapping final : public VoidFractionMapping {
 public:
  const char* name() const override { return "centre"; }
  void weights(const Grid& g, const Real3& x, double /*r*/, std::vector<CellWeight>& out) const override {
    Int3 c;
    if (g.locate(x, c)) out.push_back({g.cell(c), 1.0});
  }
};

}  // namespace

std::unique_ptr<VoidFractionMapping> make_centre_mapping() { return std::make_unique<CentreMapping>(); }

}  // namespace qs::cfd
