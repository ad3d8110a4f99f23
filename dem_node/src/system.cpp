#include "system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "fluid_coupling.hpp"
#include "quicksand/closures/hertz.hpp"
#include "state_io.hpp"

namespace qs::dem {

namespace {

PairParams derive_pair(const MaterialSpec& a, const MaterialSpec& b, const NormalModel& normal,
                       const PairOverride* o) {
  PairParams p;
  p.e_star = closures::hertz_effective_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
  p.g_star = 1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus +
                    2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus);
  p.restitution = std::min(a.restitution, b.restitution);
  p.friction = std::min(a.friction, b.friction);
  p.rolling_friction = std::min(a.rolling_friction, b.rolling_friction);
  if (o) {
    if (o->has_restitution) p.restitution = o->restitution;
    if (o->has_friction) p.friction = o->friction;
    if (o->has_rolling) p.rolling_friction = o->rolling_friction;
  }
  p.damping_c = normal.damping_constant(p.restitution);
  p.mindlin_damping_ratio = std::sqrt(4.0 * p.g_star / p.e_star);
  return p;
}

// Spatial hash of a cell (Teschner et al. 2003 primes), into a power-of-two table.
inline std::uint64_t cell_hash(std::int64_t ix, std::int64_t iy, std::int64_t iz, std::uint64_t mask) {
  return (static_cast<std::uint64_t>(ix) * 73856093ull ^ static_cast<std::uint64_t>(iy) * 19349663ull ^
          static_cast<std::uint64_t>(iz) * 83492791ull) &
         mask;
}

inline double seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The cell index of a coordinate in cell units, clamped so that a grain flown far away (or a
// non-finite position, which the node reports after the window) cannot overflow the conversion.
inline std::int64_t cell_coord(double u) {
  const double f = std::floor(u);
  if (!(f > -1e15)) return -1000000000000000;
  if (!(f < 1e15)) return 1000000000000000;
  return static_cast<std::int64_t>(f);
}

}  // namespace

DemSystem::DemSystem(ContactLaw law, std::vector<MaterialSpec> materials,
                     const std::vector<PairOverride>& overrides, std::vector<WallSpec> walls, Vec3 gravity,
                     double skin_m, double dt_s)
    : law_(std::move(law)),
      materials_(std::move(materials)),
      nmat_(static_cast<int>(materials_.size())),
      walls_(std::move(walls)),
      g_(gravity),
      skin_(skin_m),
      dt_(dt_s) {
  // The damping constant depends only on e (restitution.hpp): compute it once per distinct e.
  pairs_.resize(static_cast<std::size_t>(nmat_) * nmat_);
  for (int a = 0; a < nmat_; ++a)
    for (int b = 0; b < nmat_; ++b) {
      const PairOverride* o = nullptr;
      for (const auto& x : overrides)
        if ((x.a == a && x.b == b) || (x.a == b && x.b == a)) o = &x;
      if (b < a) {
        pairs_[a * nmat_ + b] = pairs_[b * nmat_ + a];
        continue;
      }
      pairs_[a * nmat_ + b] = derive_pair(materials_[a], materials_[b], *law_.normal, o);
    }
  const std::size_t nw = walls_.size();
  wall_disp_.assign(nw, {});
  wall_disp_build_.assign(nw, {});
  wall_active_build_.assign(nw, 0);
  servo_v_.assign(nw, 0.0);
  wall_force_.assign(nw, {});
  sensor_next_.assign(nw, 0.0);
  sensor_acc_.resize(nw);
  sensor_nacc_.assign(nw, 0);
  sensor_samples_.resize(nw);
  for (std::size_t w = 0; w < nw; ++w)
    if (walls_[w].sensor.enabled) sensor_acc_[w].assign(walls_[w].sensor.bins, 0.0);
}

void DemSystem::add_particle(std::int64_t id, int material, double radius, const Vec3& x, const Vec3& v) {
  p_.add(id, material, radius, materials_[material].density, x, v);
  p_.f.back() = g_ * p_.mass.back();
  next_id_ = std::max(next_id_, id + 1);
  max_radius_ = std::max(max_radius_, radius);
  lists_valid_ = false;
}

bool DemSystem::wall_active(std::size_t w) const {
  const auto& s = walls_[w];
  return t_ >= s.active_from_s && (s.active_until_s <= 0 || t_ < s.active_until_s);
}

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

  // Cells of the pair cut-off plus the skin.
  const double cell = 2 * max_radius_ + skin_;
  const double inv = 1.0 / cell;
  std::vector<std::int64_t> cx(n), cy(n), cz(n);
  for (std::size_t i = 0; i < n; ++i) {
    cx[i] = cell_coord(p_.x[i].x * inv);
    cy[i] = cell_coord(p_.x[i].y * inv);
    cz[i] = cell_coord(p_.x[i].z * inv);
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
  // Hashed cells (memory O(N) however far a grain flies).
  std::uint64_t buckets = 1;
  while (buckets < 2 * n + 1) buckets <<= 1;
  const std::uint64_t mask = buckets - 1;
  cell_start_.assign(buckets + 1, 0);
  cell_items_.resize(n);
  cell_of_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell_of_[i] = cell_hash(cx[i], cy[i], cz[i], mask);
    ++cell_start_[cell_of_[i] + 1];
  }
  for (std::uint64_t b = 0; b < buckets; ++b) cell_start_[b + 1] += cell_start_[b];
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) cell_items_[fill[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
  }

  start_.assign(n + 1, 0);
  nbr_.clear();
  nbr_.reserve(old_nbr.size() + old_nbr.size() / 8 + 16);
  // Each pair is listed under its larger index, and the grains are now in cell order (z, y, x):
  // a partner j < i lies in i's cell or in one of the 13 neighbour cells before it in that order
  // (the layer below, the row behind, the cell to the left). The other 13 hold only j > i. The
  // buckets of those 14 cells (two cells may share one: visited once) are the same for all the
  // grains of a cell, which follow each other.
  std::uint64_t stencil[14];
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
            const std::uint64_t b = cell_hash(cx[i] + dx, cy[i] + dy, cz[i] + dz, mask);
            bool dup = false;
            for (int s = 0; s < nstencil; ++s) dup |= stencil[s] == b;
            if (!dup) stencil[nstencil++] = b;
          }
    }
    for (int s = 0; s < nstencil; ++s) {
      const std::uint64_t b = stencil[s];
      for (std::uint32_t k = cell_start_[b]; k < cell_start_[b + 1]; ++k) {
        const std::uint32_t j = cell_items_[k];
        if (j >= i) continue;  // each pair once, under its larger index
        const double cut = ri + p_.radius[j] + skin_;
        if (norm2(xi - p_.x[j]) < cut * cut) nbr_.push_back(static_cast<std::int32_t>(j));
      }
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

void DemSystem::flush(Contact* c, int n) {
  if (n == 0) return;
  law_.normal->evaluate(c, n);
  const bool tan = law_.tangential->active(), roll = law_.rolling->active();
  if (tan) law_.tangential->evaluate(c, n, dt_);
  if (roll) law_.rolling->evaluate(c, n, dt_);
  if (want_energy_) {
    elastic_ += law_.normal->elastic_energy(c, n);
    if (tan) elastic_ += law_.tangential->elastic_energy(c, n);
    if (roll) elastic_ += law_.rolling->elastic_energy(c, n);
  }
  if (recording_)
    for (int k = 0; k < n; ++k) {
      const Contact& x = c[k];
      const Vec3 pt = p_.x[x.i] - x.n * (p_.radius[x.i] - (x.j >= 0 ? 0.5 : 1.0) * x.overlap);
      network_.push_back({x.i, x.j, pt, x.fn, tan ? norm(x.ft) : 0.0, x.overlap});
    }
  for (int k = 0; k < n; ++k) {
    const Contact& x = c[k];
    const Vec3 f = tan ? x.n * x.fn + x.ft : x.n * x.fn;
    p_.f[x.i] += f;
    if (x.j >= 0) {
      p_.f[x.j] -= f;
      if (tan) {
        const Vec3 nxft = cross(x.n, x.ft);
        p_.t[x.i] -= nxft * p_.radius[x.i];
        p_.t[x.j] -= nxft * p_.radius[x.j];
      }
      if (roll) {
        p_.t[x.i] += x.mr;
        p_.t[x.j] -= x.mr;
      }
    } else {
      const std::size_t w = static_cast<std::size_t>(-1 - x.j);
      wall_force_[w] -= f;
      if (tan) p_.t[x.i] -= cross(x.n, x.ft) * p_.radius[x.i];
      if (roll) p_.t[x.i] += x.mr;
      if (sensing_ && sensing_w_[w]) {
        const SensorSpec& s = walls_[w].sensor;
        const Vec3 pt = p_.x[x.i] - x.n * p_.radius[x.i];
        double coord;
        if (s.by_radius) {
          const Vec3 a = walls_[w].shape->axis();
          Vec3 d = pt - (s.centre + wall_disp_[w]);
          d -= a * dot(d, a);
          coord = norm(d);
        } else {
          coord = dot(pt, s.axis);
        }
        const int b = static_cast<int>(std::floor((coord - s.min_m) / (s.max_m - s.min_m) * s.bins));
        if (b >= 0 && b < s.bins) sensor_acc_[w][b] += x.fn;
      }
    }
  }
}

void DemSystem::compute_forces() {
  for (std::size_t i = 0; i < p_.size(); ++i) {
    p_.f[i] = g_ * p_.mass[i] + p_.f_ext[i];
    p_.t[i] = {};
  }
  contact_forces();
}

void DemSystem::contact_forces() {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point c0 = Clock::now();
  if (!lists_valid_) build_lists();
  const Clock::time_point c1 = Clock::now();
  const std::size_t n = p_.size();
  for (auto& f : wall_force_) f = {};
  elastic_ = 0;
  n_pair_contacts_ = n_wall_contacts_ = 0;
  max_overlap_ = max_overlap_ratio_ = 0;
  const bool roll = law_.rolling->active();

  Contact batch[kContactBatch];
  Vec3 scratch_roll;  // no rolling model: nobody reads it
  int nb = 0;
  // A list entry moves with its springs; an entry not in contact has none.
  auto move_entry = [&](std::uint32_t to, std::uint32_t from) {
    nbr_[to] = nbr_[from], xi_[to] = xi_[from];
    if (roll) roll_[to] = roll_[from];
  };
  auto set_entry = [&](std::uint32_t k, std::int32_t j) {
    nbr_[k] = j, xi_[k] = {};
    if (roll) roll_[k] = {};
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 xi = p_.x[i], vi = p_.v[i], wi = p_.w[i];
    const double ri = p_.radius[i], mi = p_.mass[i];
    const int mati = p_.material[i];
    // Grain i's entries are its contacts of the last step, in partner order, then the others
    // (their springs are zero). The others first: a new contact joins the contacts where its
    // partner's order puts it (both springs are zero, so only partners move). Then the contacts,
    // in that order: so the forces add up in the order of a list sorted by partner whatever the
    // entries' history (the same bits), and the springs read are together at the front, a line
    // or two per grain rather than every entry's.
    const std::uint32_t b = start_[i], end = start_[i + 1];
    std::uint32_t cend = contact_end_[i];
    for (std::uint32_t k = cend; k < end; ++k) {
      const std::int32_t j = nbr_[k];
      const double rs = ri + p_.radius[j];
      if (norm2(xi - p_.x[j]) >= rs * rs) [[likely]]
        continue;
      nbr_[k] = nbr_[cend];
      std::uint32_t q = cend++;
      for (; q > b && nbr_[q - 1] > j; --q) move_entry(q, q - 1);
      set_entry(q, j);
    }
    // Contacts last many steps, so this loop's distance test almost always agrees and is predicted
    // right: the core goes on to the next partners while a partner's position is still on its way.
    // (The partner j < i was this loop's grain a moment ago, about a layer of cells back, so its
    // data is usually still in L2.)
    for (std::uint32_t k = b; k < cend;) {
      const std::int32_t j = nbr_[k];
      const Vec3 d = xi - p_.x[j];
      const double rj = p_.radius[j];
      const double rs = ri + rj;
      const double r2 = norm2(d);
      if (r2 >= rs * rs) [[unlikely]] {
        // The contact opened: it forgets, and leaves the contacts (those after it, not yet
        // evaluated, move up one).
        for (std::uint32_t q = k + 1; q < cend; ++q) move_entry(q - 1, q);
        set_entry(--cend, j);
        continue;
      }
      Contact& c = batch[nb];
      // The models read the spring and flush() adds to the partner's force and torque up to a
      // batch later: ask for those lines now, so that they are there by then.
      __builtin_prefetch(&xi_[k], 1);
      __builtin_prefetch(&p_.f[j], 1);
      __builtin_prefetch(&p_.t[j], 1);
      const double dist = std::sqrt(r2);
      c.i = static_cast<std::int32_t>(i);
      c.j = j;
      c.n = d * (1.0 / dist);
      c.overlap = rs - dist;
      const Vec3 vr = (vi - p_.v[j]) - cross(wi * ri + p_.w[j] * rj, c.n);
      c.vn = dot(vr, c.n);
      c.vt = vr - c.n * c.vn;
      c.r_star = ri * rj / rs;
      const double mj = p_.mass[j];
      c.m_star = mi * mj / (mi + mj);
      if (roll) {
        const Vec3 w = wi - p_.w[j];
        c.wr = w - c.n * dot(w, c.n);
        const double ii = 1.4 * mi * ri * ri, ij = 1.4 * mj * rj * rj;  // I + m r^2 = 7/5 m r^2
        c.i_roll = ii * ij / (ii + ij);
      }
      c.pair = &pairs_[mati * nmat_ + p_.material[j]];
      c.xi = &xi_[k];
      c.theta_r = roll ? &roll_[k] : &scratch_roll;
      ++n_pair_contacts_;
      if (c.overlap > max_overlap_) max_overlap_ = c.overlap;
      const double rmin = std::min(ri, rj);
      if (c.overlap > max_overlap_ratio_ * rmin) max_overlap_ratio_ = c.overlap / rmin;  // rarely divides
      if (++nb == kContactBatch) {
        flush(batch, nb);
        nb = 0;
      }
      ++k;
    }
    contact_end_[i] = cend;
  }
  const Clock::time_point c2 = Clock::now();
  for (auto& e : wall_list_) {
    const std::size_t w = static_cast<std::size_t>(e.w);
    WallContact wc;
    const std::size_t i = static_cast<std::size_t>(e.i);
    if (!wall_active(w) || !walls_[w].shape->probe(p_.x[i], p_.radius[i], 0.0, wc) || !(wc.overlap > 0)) {
      e.h = ContactHistory{};
      continue;
    }
    Contact& c = batch[nb];
    const double ri = p_.radius[i];
    c.i = e.i;
    c.j = -1 - e.w;
    c.n = wc.normal;
    c.overlap = wc.overlap;
    const Vec3 wall_v = walls_[w].servo.enabled ? walls_[w].shape->axis() * servo_v_[w] : walls_[w].velocity;
    const Vec3 vr = p_.v[i] - cross(p_.w[i] * ri, c.n) - wall_v;
    c.vn = dot(vr, c.n);
    c.vt = vr - c.n * c.vn;
    c.r_star = ri;
    c.m_star = p_.mass[i];
    if (roll) {
      c.wr = p_.w[i] - c.n * dot(p_.w[i], c.n);
      c.i_roll = 1.4 * p_.mass[i] * ri * ri;
    }
    c.pair = &pairs_[p_.material[i] * nmat_ + walls_[w].material];
    c.xi = &e.h.xi;
    c.theta_r = &e.h.theta_r;
    ++n_wall_contacts_;
    if (c.overlap > max_overlap_) max_overlap_ = c.overlap;
    if (c.overlap > max_overlap_ratio_ * ri) max_overlap_ratio_ = c.overlap / ri;
    if (++nb == kContactBatch) {
      flush(batch, nb);
      nb = 0;
    }
  }
  flush(batch, nb);
  const Clock::time_point c3 = Clock::now();
  times_.neighbour += seconds(c0, c1);
  times_.pairs += seconds(c1, c2);
  times_.walls += seconds(c2, c3);
}

void DemSystem::sensor_step() {
  // Decide whether this step's forces are part of a sensor sample (before compute_forces).
  sensing_ = false;
  sensing_w_.assign(walls_.size(), 0);
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const SensorSpec& s = walls_[w].sensor;
    if (!s.enabled) continue;
    if (t_ + 0.5 * dt_ >= sensor_next_[w] - s.average_s) {
      sensing_w_[w] = 1;
      sensing_ = true;
    }
  }
}

void DemSystem::set_fluid(std::shared_ptr<const FluidCoupling> fluid) {
  fluid_ = std::move(fluid);
  if (fluid_) p_.enable_fluid();
}

void DemSystem::refresh_fluid() {
  if (fluid_) fluid_->evaluate(p_, g_, 0.5 * dt_);
}

void DemSystem::fluid_kick(std::size_t i, double h) {
  // (m + m_a) dv/dt = F + F_fluid + beta (u - v), solved exactly over h for frozen F, beta, u
  // (fluid_coupling.hpp): v += h phi (a + k (u - v)), with 1/(m + m_a) and phi from the last
  // evaluation.
  const double m = p_.mass[i];
  const double inv_me = p_.fluid_inv_me[i];
  const double k = p_.fluid_beta[i] * inv_me;
  const Vec3 acc = (p_.f[i] + p_.fluid_f[i]) * inv_me + (p_.fluid_u[i] - p_.v[i]) * k;
  const Vec3 dv = acc * (p_.fluid_phi[i] * h);
  p_.v[i] += dv;
  // What the fluid forces gave the grain, less the part the fluid's own equations carry.
  p_.fluid_impulse[i] += dv * m - (p_.f[i] + p_.fluid_fp[i]) * h;
  p_.fluid_beta_dt[i] += p_.fluid_beta[i] * h;
}

void DemSystem::step() {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point s0 = Clock::now();
  const std::size_t n = p_.size();
  const double h = 0.5 * dt_;
  double max_d2 = 0;
  const bool track = lists_valid_;
  // One pass: half-kick, drift, and the body forces of the new
  // step (contacts are added to them below).
  for (std::size_t i = 0; i < n; ++i) {
    if (p_.fluid)
      fluid_kick(i, h);
    else
      p_.v[i] += p_.f[i] * (h * p_.inv_mass[i]);
    p_.w[i] += p_.t[i] * (h * p_.inv_inertia[i]);
    p_.x[i] += p_.v[i] * dt_;
    if (track) max_d2 = std::max(max_d2, norm2(p_.x[i] - x_build_[i]));
    p_.f[i] = g_ * p_.mass[i] + p_.f_ext[i];
    p_.t[i] = {};
  }
  // Walls: prescribed translation, or the servo plate's own motion (with last step's grain force).
  double max_wall = 0;
  bool activity_changed = false;
  t_ += dt_;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    WallSpec& s = walls_[w];
    Vec3 d;
    if (s.servo.enabled) {
      if (t_ >= s.servo.start_s) {
        const Vec3 a = s.shape->axis();
        const double f_grains = -dot(wall_force_[w], a);  // grains push the plate along -axis
        const double target = s.servo.force_n + (t_ >= s.servo.step_at_s ? s.servo.step_force_n : 0.0);
        const double acc = (target - f_grains - s.servo.damping_n_s_per_m * servo_v_[w]) / s.servo.mass_kg;
        servo_v_[w] += acc * dt_;
        d = a * (servo_v_[w] * dt_);
      }
    } else {
      d = s.velocity * dt_;
    }
    if (d.x != 0 || d.y != 0 || d.z != 0) {
      s.shape->translate(d);
      wall_disp_[w] += d;
    }
    max_wall = std::max(max_wall, norm(wall_disp_[w] - wall_disp_build_[w]));
    activity_changed |= (wall_active(w) ? 1 : 0) != wall_active_build_[w];
  }
  if (!lists_valid_ || activity_changed || std::sqrt(max_d2) + max_wall > 0.5 * skin_) lists_valid_ = false;
  const Clock::time_point s1 = Clock::now();
  if (fluid_) fluid_->evaluate(p_, g_, 0.5 * dt_);
  const Clock::time_point s2 = Clock::now();
  sensor_step();
  contact_forces();
  const Clock::time_point s3 = Clock::now();
  if (p_.fluid) {
    for (std::size_t i = 0; i < n; ++i) {
      fluid_kick(i, h);
      p_.w[i] += p_.t[i] * (h * p_.inv_inertia[i]);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      p_.v[i] += p_.f[i] * (h * p_.inv_mass[i]);
      p_.w[i] += p_.t[i] * (h * p_.inv_inertia[i]);
    }
  }
  times_.integrate += seconds(s0, s1) + seconds(s3, Clock::now());
  if (fluid_) times_.fluid += seconds(s1, s2);
  ++steps_;
  // Sensors: count the step into the running sample, emit when due.
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const SensorSpec& s = walls_[w].sensor;
    if (!s.enabled || !sensing_ || !sensing_w_[w]) continue;
    if (t_ + 0.5 * dt_ >= sensor_next_[w] - s.average_s) ++sensor_nacc_[w];
    if (t_ + 0.5 * dt_ >= sensor_next_[w]) {
      SensorSample smp{t_, sensor_acc_[w]};
      const double k = sensor_nacc_[w] > 0 ? 1.0 / sensor_nacc_[w] : 0.0;
      for (double& f : smp.force) f *= k;
      sensor_samples_[w].push_back(std::move(smp));
      std::fill(sensor_acc_[w].begin(), sensor_acc_[w].end(), 0.0);
      sensor_nacc_[w] = 0;
      sensor_next_[w] += s.every_s > 0 ? s.every_s : dt_;
      while (sensor_next_[w] <= t_) sensor_next_[w] += s.every_s > 0 ? s.every_s : dt_;
    }
  }
}

Stats DemSystem::stats(bool with_energy) const {
  Stats s;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    s.kinetic_translational += 0.5 * p_.mass[i] * norm2(p_.v[i]);
    s.kinetic_rotational += 0.5 / p_.inv_inertia[i] * norm2(p_.w[i]);
    s.potential_gravity -= p_.mass[i] * dot(g_, p_.x[i]);
  }
  if (with_energy) s.elastic = elastic_;
  s.pair_contacts = n_pair_contacts_;
  s.wall_contacts = n_wall_contacts_;
  s.max_overlap_m = max_overlap_;
  s.max_overlap_ratio = max_overlap_ratio_;
  return s;
}

std::vector<ContactInfo> DemSystem::contact_network() {
  // Re-evaluate the contacts of the current state with recording on, on copies of everything the
  // evaluation changes, then put it all back: the run continues with the same bits.
  const auto f = p_.f, t = p_.t;
  const auto xi = xi_;
  const auto rl = roll_;
  const auto nbr = nbr_;
  const auto contact_end = contact_end_;
  const auto walls = wall_list_;
  const auto wall_force = wall_force_;
  const double elastic = elastic_;
  const StepTimes times = times_;  // output work, not the steps'
  const bool sensing = sensing_;
  sensing_ = false;
  network_.clear();
  recording_ = true;
  compute_forces();
  recording_ = false;
  p_.f = f;
  p_.t = t;
  xi_ = xi;
  roll_ = rl;
  nbr_ = nbr;
  contact_end_ = contact_end;
  wall_list_ = walls;
  wall_force_ = wall_force;
  elastic_ = elastic;
  times_ = times;
  sensing_ = sensing;
  return std::move(network_);
}

// The DEM state's layout. 3: each grain's entries in contact first, their end per grain (2, at
// 679fcc8: a contact flag per entry); 2 and 3: the half list holds each pair under its larger
// index (1, before 2026-12-14: under the smaller, whose history a restore would have misfiled at
// the next build).
constexpr std::uint32_t kStateFormat = 0x51534403;  // "QSD" 3

void DemSystem::save(std::vector<std::uint8_t>& out) const {
  StateWriter w(out);
  w.pod(kStateFormat);
  w.pod(t_);
  w.pod(steps_);
  w.pod(next_id_);
  w.pod(max_radius_);
  w.pod(static_cast<std::uint8_t>(p_.fluid));
  p_.for_each_array([&](const auto& v) { w.vec(v); });
  w.pod(static_cast<std::uint8_t>(lists_valid_));
  w.vec(start_);
  w.vec(nbr_);
  w.vec(xi_);
  w.vec(roll_);
  w.vec(contact_end_);
  w.vec(wall_list_);
  w.vec(x_build_);
  w.vec(wall_disp_);
  for (const auto& wl : walls_) w.pod(wl.shape->origin());
  w.vec(wall_disp_build_);
  w.vec(wall_active_build_);
  w.vec(servo_v_);
  w.vec(wall_force_);
  w.pod(builds_);
  w.pod(reorders_);
  w.pod(elastic_);
  w.pod(n_pair_contacts_);
  w.pod(n_wall_contacts_);
  w.pod(max_overlap_);
  w.pod(max_overlap_ratio_);
  w.vec(sensor_next_);
  w.vec(sensor_nacc_);
  for (const auto& a : sensor_acc_) w.vec(a);
}

void DemSystem::restore(const std::uint8_t*& cur, const std::uint8_t* end) {
  StateReader r(cur, end);
  std::uint32_t format = 0;
  r.pod(format);
  if (format != kStateFormat)
    throw std::runtime_error(
        "the DEM state was written by another version of dem_node (an older layout of its neighbour "
        "lists); restart from a state written by this version, or run the scene from its start");
  r.pod(t_);
  r.pod(steps_);
  r.pod(next_id_);
  r.pod(max_radius_);
  std::uint8_t fluid = 0;
  r.pod(fluid);
  if ((fluid != 0) != p_.fluid)
    throw std::runtime_error(fluid ? "the state has fluid forces and this scene has none"
                                   : "the state has no fluid forces and this scene has them");
  p_.for_each_array([&](auto& v) { r.vec(v); });
  std::uint8_t valid = 0;
  r.pod(valid);
  lists_valid_ = valid != 0;
  r.vec(start_);
  r.vec(nbr_);
  r.vec(xi_);
  r.vec(roll_);
  r.vec(contact_end_);
  r.vec(wall_list_);
  r.vec(x_build_);
  r.vec(wall_disp_);
  // Walls go back to where they were, bit for bit (a translation by the difference of the
  // displacements would round differently from the steps that moved them).
  for (auto& wl : walls_) {
    Vec3 o;
    r.pod(o);
    wl.shape->set_origin(o);
  }
  r.vec(wall_disp_build_);
  r.vec(wall_active_build_);
  r.vec(servo_v_);
  r.vec(wall_force_);
  r.pod(builds_);
  r.pod(reorders_);
  r.pod(elastic_);
  r.pod(n_pair_contacts_);
  r.pod(n_wall_contacts_);
  r.pod(max_overlap_);
  r.pod(max_overlap_ratio_);
  r.vec(sensor_next_);
  r.vec(sensor_nacc_);
  for (auto& a : sensor_acc_) r.vec(a);
  // Samples not yet taken by the caller from steps after the restored time were undone with
  // them; the steps that follow will take them again.
  for (auto& samples : sensor_samples_)
    while (!samples.empty() && samples.back().t_s > t_) samples.pop_back();
  cur = r.position();
}

}  // namespace qs::dem
