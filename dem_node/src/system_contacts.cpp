// DemSystem's contact loop (system.hpp): the grain-grain pairs of the neighbour list and the
// grain-wall candidates, filled into batches that the contact models evaluate (flush), with the
// forces, torques, wall forces and sensor bins scattered from there. flush() and wall_active() are
// defined here, beside the loop that calls them, so that the loop can inline them.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "system.hpp"
#include "system_internal.hpp"

namespace qs::dem {

using detail::seconds;

bool DemSystem::wall_active(std::size_t w) const {
  const auto& s = walls_[w];
  return t_ >= s.active_from_s && (s.active_until_s <= 0 || t_ < s.active_until_s);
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

}  // namespace qs::dem
