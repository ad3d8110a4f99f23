#include "quicksand/closures/cell_fields.hpp"

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs::closures {

void CellFields::set(const FieldSet& cells, bool needs_pressure_gradient, const std::string& law, const std::string& where) {
  if (!cells.grid)
    throw PeerError(where, "the fluid's CELL_FIELDS carry no grid", "the DEM node interpolates the cell fields to the grains",
                    "send the grid (origin, spacing, dims) with CELL_FIELDS");
  need_grad_p_ = needs_pressure_gradient;
  grid_ = *cells.grid;
  const std::size_t n = static_cast<std::size_t>(grid_.dims[0] * grid_.dims[1] * grid_.dims[2]);
  std::vector<double> eps, rho, mu, u, gp;
  auto take = [&](const char* name, std::uint32_t comps, std::vector<double>& out) {
    const Field* f = cells.find(name);
    if (!f || f->components != comps || f->count != n)
      throw PeerError(where,
                      f ? fmt::format("CELL_FIELDS {} has {} x {} values, the grid has {} cells", name, f->count,
                                      f->components, n)
                        : fmt::format("CELL_FIELDS has no {}", name),
                      fmt::format("the drag law {} needs {} ({} per cell)", law, name, comps),
                      "send it from the fluid node (docs/protocol.md §5)");
    out = f->to_f64();
  };
  take("porosity", 1, eps);
  take("mixture_density", 1, rho);
  take("viscosity", 1, mu);
  take("fluid_velocity", 3, u);
  if (need_grad_p_) take("pressure_gradient", 3, gp);
  cells_.resize(n);
  for (std::size_t c = 0; c < n; ++c) {
    Cell& k = cells_[c];
    k.eps = eps[c], k.rho = rho[c], k.mu = mu[c];
    for (int d = 0; d < 3; ++d) {
      k.u[d] = u[3 * c + d];
      k.gp[d] = need_grad_p_ ? gp[3 * c + d] : 0.0;
    }
  }
  have_ = true;
}

}  // namespace qs::closures
