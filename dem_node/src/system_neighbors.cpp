// DemSystem's neighbour lists (system.hpp): cell binning, the spatial sort, the half Verlet list
// with its contact history carried across rebuilds, and the grain-wall candidates.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "spatial_hash.hpp"
#include "system.hpp"

namespace qs::dem {

namespace {

// Cell coordinates are clamped to +-1e15 so that a grain flown far away (or a non-finite
// position, which the node reports after the window) cannot overflow the conversion.
constexpr double kLow[3] = {-1e15, -1e15, -1e15}, kHigh[3] = {1e15, 1e15, 1e15};

}  // namespace

void DemSystem::build_lists() {
  const std::size_t n = p_.size();
  ++builds_;
  // Keep the old lists for the history transfer.
  std::vector<std::uint32_t> old_start, old_end;
  std::vector<std::int32_t> old_nbr;
  std::vector<Vec3> old_xi, old_roll;
  old_start.swap(start_);
  old_end.swap(contact_end_);
  old_nbr.swap(nbr_);
  old_xi.swap(xi_);
  old_roll.swap(roll_);
  const bool roll = law_.rolling->active();
  std::vector<WallEntry> old_walls;
  old_walls.swap(wall_list_);
  const std::size_t n_old = old_start.empty() ? 0 : old_start.size() - 1;

  // Cells of the pair cut-off plus the skin, from the origin; a table of about 2N buckets (memory
  // O(N) however far a grain flies).
  const double cell = 2 * max_radius_ + skin_;
  cells_.set_grid(Vec3{}, 1.0 / cell, kLow, kHigh);
  cells_.clear(2 * n + 1, n);
  std::vector<std::int64_t> cx(n), cy(n), cz(n);
  for (std::size_t i = 0; i < n; ++i) {
    cx[i] = cells_.coord(p_.x[i].x, 0);
    cy[i] = cells_.coord(p_.x[i].y, 1);
    cz[i] = cells_.coord(p_.x[i].z, 2);
  }
  // Spatial sort (as LAMMPS' atom_modify sort): grains in cell order (z, y, x), so that
  // neighbours are near in memory. `perm[new] = old`; the old lists are read through it.
  std::vector<std::uint32_t> perm(n);
  for (std::size_t i = 0; i < n; ++i) perm[i] = static_cast<std::uint32_t>(i);
  std::sort(perm.begin(), perm.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (cz[a] != cz[b]) return cz[a] < cz[b];
    if (cy[a] != cy[b]) return cy[a] < cy[b];
    if (cx[a] != cx[b]) return cx[a] < cx[b];
    return a < b;
  });
  bool moved = false;
  for (std::size_t i = 0; i < n && !moved; ++i) moved = perm[i] != i;
  std::vector<std::uint32_t> inv_perm;
  if (moved) {
    ++reorders_;
    auto apply = [&](auto& v) {
      std::remove_reference_t<decltype(v)> out(v.size());
      for (std::size_t i = 0; i < n; ++i) out[i] = v[perm[i]];
      v.swap(out);
    };
    p_.for_each_array(apply);
    apply(cx), apply(cy), apply(cz);
    inv_perm.resize(n);
    for (std::size_t i = 0; i < n; ++i) inv_perm[perm[i]] = static_cast<std::uint32_t>(i);
    for (auto& e : old_walls)
      if (static_cast<std::size_t>(e.i) < n) e.i = static_cast<std::int32_t>(inv_perm[e.i]);
    std::sort(old_walls.begin(), old_walls.end(),
              [](const WallEntry& a, const WallEntry& b) { return a.i != b.i ? a.i < b.i : a.w < b.w; });
  }
  for (std::size_t i = 0; i < n; ++i) cells_.put(cells_.bucket(cx[i], cy[i], cz[i]), static_cast<std::uint32_t>(i));
  cells_.seal();

  start_.assign(n + 1, 0);
  nbr_.clear();
  nbr_.reserve(old_nbr.size() + old_nbr.size() / 8 + 16);
  // Each pair is listed under its larger index, and the grains are now in cell order (z, y, x):
  // a partner j < i lies in i's cell or in one of the 13 neighbour cells before it in that order
  // (the layer below, the row behind, the cell to the left). The other 13 hold only j > i. The
  // buckets of those 14 cells (two cells may share one: visited once) are the same for all the
  // grains of a cell, which follow each other.
  std::size_t stencil[14];
  int nstencil = 0;
  for (std::size_t i = 0; i < n; ++i) {
    start_[i] = static_cast<std::uint32_t>(nbr_.size());
    const Vec3 xi = p_.x[i];
    const double ri = p_.radius[i];
    if (i == 0 || cx[i] != cx[i - 1] || cy[i] != cy[i - 1] || cz[i] != cz[i - 1]) {
      nstencil = 0;
      for (int dz = -1; dz <= 0; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if (dz == 0 && (dy > 0 || (dy == 0 && dx > 0))) continue;
            const std::size_t b = cells_.bucket(cx[i] + dx, cy[i] + dy, cz[i] + dz);
            bool dup = false;
            for (int s = 0; s < nstencil; ++s) dup |= stencil[s] == b;
            if (!dup) stencil[nstencil++] = b;
          }
    }
    for (int s = 0; s < nstencil; ++s)
      for (const std::uint32_t j : cells_.sealed(stencil[s])) {
        if (j >= i) continue;  // each pair once, under its larger index
        const double cut = ri + p_.radius[j] + skin_;
        if (norm2(xi - p_.x[j]) < cut * cut) nbr_.push_back(static_cast<std::int32_t>(j));
      }
    std::sort(nbr_.begin() + start_[i], nbr_.end());  // deterministic order, by index
  }
  start_[n] = static_cast<std::uint32_t>(nbr_.size());
  // The history of the pairs that were in contact, from the old list, where grain a's contacts
  // are its first entries, in partner order (a binary search finds a pair).
  const std::size_t m = nbr_.size();
  xi_.assign(m, Vec3{});
  if (roll) roll_.assign(m, Vec3{});
  contact_end_.assign(n, 0);
  std::vector<std::int32_t> tmp_nbr;
  std::vector<Vec3> tmp_xi, tmp_roll;
  std::vector<std::uint8_t> had;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t b0 = start_[i], b1 = start_[i + 1];
    had.assign(b1 - b0, 0);
    std::uint32_t nc = 0;
    // The old half list holds pair (a, b), a > b, under a, in old indices.
    const std::uint32_t io = moved ? perm[i] : static_cast<std::uint32_t>(i);
    for (std::uint32_t k = b0; k < b1; ++k) {
      const std::uint32_t jo = moved ? perm[static_cast<std::size_t>(nbr_[k])] : static_cast<std::uint32_t>(nbr_[k]);
      const std::uint32_t a = std::max(io, jo), b = std::min(io, jo);
      if (a >= n_old) continue;
      const auto first = old_nbr.begin() + old_start[a], last = old_nbr.begin() + old_end[a];
      const auto it = std::lower_bound(first, last, static_cast<std::int32_t>(b));
      if (it == last || *it != static_cast<std::int32_t>(b)) continue;
      const std::size_t q = static_cast<std::size_t>(it - old_nbr.begin());
      // The tangential displacement is the same vector for both partners' view: xi is the
      // displacement of i relative to j, so it flips sign when i and j swap roles.
      const double sgn = io > jo ? 1.0 : -1.0;
      xi_[k] = old_xi[q] * sgn;
      if (roll) roll_[k] = old_roll[q] * sgn;
      had[k - b0] = 1;
      ++nc;
    }
    // The contacts first, each part in partner order.
    if (nc > 0 && nc < b1 - b0) {
      tmp_nbr.clear(), tmp_xi.clear(), tmp_roll.clear();
      for (int pass = 1; pass >= 0; --pass)
        for (std::uint32_t k = b0; k < b1; ++k)
          if (had[k - b0] == pass) {
            tmp_nbr.push_back(nbr_[k]), tmp_xi.push_back(xi_[k]);
            if (roll) tmp_roll.push_back(roll_[k]);
          }
      std::copy(tmp_nbr.begin(), tmp_nbr.end(), nbr_.begin() + b0);
      std::copy(tmp_xi.begin(), tmp_xi.end(), xi_.begin() + b0);
      if (roll) std::copy(tmp_roll.begin(), tmp_roll.end(), roll_.begin() + b0);
    }
    contact_end_[i] = b0 + nc;
  }
  // Grain-wall candidates, in (i, w) order; history carried by (i, w).
  std::size_t q = 0;
  for (std::size_t w = 0; w < walls_.size(); ++w) wall_active_build_[w] = wall_active(w) ? 1 : 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      if (!wall_active_build_[w]) continue;
      WallContact wc;
      if (!walls_[w].shape->probe(p_.x[i], p_.radius[i], skin_, wc)) continue;
      WallEntry e{static_cast<std::int32_t>(i), static_cast<std::int32_t>(w), {}};
      while (q < old_walls.size() &&
             (old_walls[q].i < e.i || (old_walls[q].i == e.i && old_walls[q].w < e.w)))
        ++q;
      if (q < old_walls.size() && old_walls[q].i == e.i && old_walls[q].w == e.w) e.h = old_walls[q].h;
      wall_list_.push_back(e);
    }
  x_build_ = p_.x;
  wall_disp_build_ = wall_disp_;
  lists_valid_ = true;
}

}  // namespace qs::dem
