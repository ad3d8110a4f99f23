// From particles to cells (docs/cfd.md §5): a mapping
// splits one sphere into weights over the cells, summing to 1 over the cells inside the box. The
// same weights deposit the particle's volume (the void fraction) and its fluid force and drag
// coefficient (the momentum source), so the momentum the fluid receives is exactly minus what the
// particles lost. One model per file, listed in registry.cpp:
//   centre   all of the sphere in the cell of its centre (CFDEM's "centre")
//   divided  the sphere cut into n^3 parts of equal volume, each in the cell of its centroid
//            (CFDEM's "divided" uses 29 fixed points; this is the same idea with a regular cut)
//   kernel   Gaussian weights of the cell centres' distances, standard deviation sigma, cut at 3 sigma
//            (a smoothed mapping for grains near or above the cell size)
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "grid.hpp"

namespace qs::cfd {

struct CellWeight {
  std::size_t cell;
  double w;
};

class VoidFractionMapping {
 public:
  virtual ~VoidFractionMapping() = default;
  virtual const char* name() const = 0;
  // Appends the weights of a sphere at x (radius r) to out; they sum to 1 (to round-off) over the
  // cells of the box. Appends nothing when no part of the sphere's weight falls inside.
  virtual void weights(const Grid& g, const Real3& x, double r, std::vector<CellWeight>& out) const = 0;
};

std::unique_ptr<VoidFractionMapping> make_centre_mapping();
std::unique_ptr<VoidFractionMapping> make_divided_mapping(unsigned subdivisions);
std::unique_ptr<VoidFractionMapping> make_kernel_mapping(double sigma_m);

// Merges repeated cells (summing their weights) and renormalises to 1, in a fixed order.
void normalise(std::vector<CellWeight>& w, std::size_t first);

}  // namespace qs::cfd
