// The data an implicit scheme iterates on (docs/coupling.md §7). The fixed point
// is the DEM node's output: the acceleration works on all its f64 fields (positions and velocities
// too: the fluid's porosity follows them, and leaving them out makes the iteration lag one step,
// 9.2 against 6.1 iterations per window on the consolidation scene), and convergence is judged
// per named datum, each with its own measure, as preCICE's per-data convergence measures.
// Per-particle fields are gathered in ascending id order (the DEM node's "ids"), so that a reorder
// of grains in memory (the DEM's spatial sort) or an insertion cannot mix two grains in the
// acceleration's vectors or in the columns it keeps across windows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "quicksand/fields.hpp"

namespace qs::coord {

struct DatumMeasure {
  std::string name;
  double abs_tolerance = 0;  // ||g - x||_2 <= abs (0: off)
  double rel_tolerance = 0;  // ||g - x||_2 <= rel ||g||_2 (0: off)
};

struct DatumResidual {
  std::string name;
  double norm = 0, value_norm = 0;
  bool converged = false;
};

class IteratedData {
 public:
  // The layout of `output`: its f64 fields, their sizes, and the id order; `measured`: the data
  // convergence is judged on. Throws PeerError when a measured datum is missing from the output
  // or is not f64 (`where` names the window).
  IteratedData(const FieldSet& output, std::vector<DatumMeasure> measured, const std::string& where);

  // Whether `output` has this layout: the same ids (as a set and count) and field sizes.
  bool same_layout(const FieldSet& output) const;
  // The iterated values of `output`, concatenated datum by datum, each in id order.
  Eigen::VectorXd gather(const FieldSet& output) const;
  // `base` with the iterated fields replaced by `v` (in gather's order), back in base's order.
  FieldSet scatter(const FieldSet& base, const Eigen::VectorXd& v) const;
  // Each measured datum's residual ||gx - x|| and whether its measure holds.
  std::vector<DatumResidual> residuals(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) const;
  // The measured data's names, for messages ("fluid_force, drag_beta").
  std::string names() const;

 private:
  struct Segment {
    std::string name;
    std::size_t offset = 0;     // in the gathered vector
    std::uint32_t components = 1;
    std::uint64_t count = 0;
    bool per_particle = false;  // count equals the number of ids: gathered in id order
  };
  // order_[k]: the position in the output of the grain with the k-th smallest id.
  std::vector<std::size_t> order_for(const FieldSet& output) const;
  std::vector<Segment> segments_;               // every f64 field, in output order
  std::vector<std::pair<DatumMeasure, std::size_t>> measured_;  // measure, segment
  std::vector<std::int64_t> sorted_ids_;
  std::vector<std::size_t> order_;
  std::size_t size_ = 0;
};

// The data convergence is judged on by default, from what the DEM node reports it writes
// (Configured): the fluid force and drag coefficient when it writes them (CFD-DEM: the data the
// fluid acts on the grains through; a norm over positions in metres and forces in newtons would
// be the positions'), otherwise every f64 field of its output (e.g. the oscillator's displacement).
std::vector<std::string> default_iterated_data(const std::vector<std::string>& dem_writes, const FieldSet& dem_output);

}  // namespace qs::coord
