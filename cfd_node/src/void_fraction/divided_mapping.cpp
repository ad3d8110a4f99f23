#include <algorithm>
#include <cmath>
#include <numbers>

#include "mapping.hpp"

namespace qs::cfd {
namespace {

// n^3 parts of equal volume: n shells of equal volume (radii r (k/n)^(1/3)), each cut into n bands
// of equal area in cos(theta) and n sectors in phi. A part's point is at the middle of its shell
// in volume (r ((k + 1/2)/n)^(1/3)), of its band in cos(theta) and of its sector in phi. Parts
// whose point is outside the box are dropped and the rest renormalised, so the weights sum to 1.
class DividedMapping final : public VoidFractionMapping {
 public:
  explicit DividedMapping(unsigned n) : n_(n) {
    const double pi = std::numbers::pi;
    for (unsigned a = 0; a < n; ++a) {
      const double rho = std::cbrt((a + 0.5) / n);
      for (unsigned b = 0; b < n; ++b) {
        const double ct = 1 - 2 * (b + 0.5) / n, st = std::sqrt(std::max(0.0, 1 - ct * ct));
        for (unsigned c = 0; c < n; ++c) {
          // Successive shells are turned by half a sector so the points do not line up radially.
          const double phi = 2 * pi * (c + 0.5 * (1 + a % 2)) / n;
          offsets_.push_back({rho * st * std::cos(phi), rho * st * std::sin(phi), rho * ct});
        }
      }
    }
  }
  const char* name() const override { return "divided"; }
  void weights(const Grid& g, const Real3& x, double r, std::vector<CellWeight>& out) const override {
    const std::size_t first = out.size();
    const double w = 1.0 / static_cast<double>(offsets_.size());
    for (const auto& o : offsets_) {
      const Real3 p{x[0] + r * o[0], x[1] + r * o[1], x[2] + r * o[2]};
      Int3 c;
      if (g.locate(p, c)) out.push_back({g.cell(c), w});
    }
    normalise(out, first);
  }

 private:
  unsigned n_;
  std::vector<Real3> offsets_;
};

}  // namespace

std::unique_ptr<VoidFractionMapping> make_divided_mapping(unsigned subdivisions) {
  return std::make_unique<DividedMapping>(subdivisions);
}

void normalise(std::vector<CellWeight>& w, std::size_t first) {
  if (w.size() <= first) return;
  std::sort(w.begin() + static_cast<std::ptrdiff_t>(first), w.end(),
            [](const CellWeight& a, const CellWeight& b) { return a.cell < b.cell; });
  std::size_t o = first;
  for (std::size_t i = first; i < w.size(); ++i) {
    if (o > first && w[o - 1].cell == w[i].cell)
      w[o - 1].w += w[i].w;
    else
      w[o++] = w[i];
  }
  w.resize(o);
  double s = 0;
  for (std::size_t i = first; i < w.size(); ++i) s += w[i].w;
  for (std::size_t i = first; i < w.size(); ++i) w[i].w /= s;
}

}  // namespace qs::cfd
