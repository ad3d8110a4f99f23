// The Inserter (insertion.hpp): when batches are due, placing their grains (given places checked
// against the grains already there, random ones by random sequential addition), and the progress
// as bytes.
#include "insertion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "overlap_grid.hpp"
#include "quicksand/bytes.hpp"
#include "quicksand/error.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

constexpr std::uint64_t kStateMagic = 0x000031534E495351ull;  // "QSINS1": insertion state, version 1

}  // namespace

std::string vec_str(const Vec3& v) {
  return fmt::format("({}, {}, {})", v.x, v.y, v.z);
}

// ---- InsertionSpec ------------------------------------------------------------------------------
std::uint64_t InsertionSpec::total() const {
  const GivenRegion* g = region->given();
  return g ? g->places() : count;
}

std::pair<double, double> InsertionSpec::diameter_range() const {
  double lo = INFINITY, hi = 0;
  const bool from_size = region->own_diameters(lo, hi) || has_size;  // the region's first: it widens [lo, hi]
  if (from_size) {
    lo = std::min(lo, size.smallest_diameter_m());
    hi = std::max(hi, size.largest_diameter_m());
  }
  return {lo, hi};
}

// ---- Inserter -----------------------------------------------------------------------------------
Inserter::Inserter(InsertionSpec spec)
    : spec_(std::move(spec)),
      size_rng_(splitmix64(spec_.seed)),
      place_rng_(splitmix64(spec_.seed ^ 0x5DEECE66Dull)) {
  QS_ASSERT(!spec_.is_continuous() || spec_.interval_s > 0);  // the caller replaces 0 by its window
  QS_ASSERT(spec_.max_attempts > 0);
}

std::uint64_t Inserter::batches_by(double t_s) const {
  if (!spec_.is_continuous()) {
    // A window end accumulated in floating point may miss start_s by a rounding: 1e-9 relative slack.
    const double slack = 1e-9 * std::max({std::abs(t_s), std::abs(spec_.start_s), 1e-300});
    return t_s >= spec_.start_s - slack ? 1 : 0;
  }
  const double k = (t_s - spec_.start_s) / spec_.interval_s;  // batch times start + k interval
  if (k < -1e-9) return 0;
  const double n = std::floor(k + 1e-9) + 1.0;
  return n >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(n);
}

std::uint64_t Inserter::due_after(std::uint64_t batches) const {
  const std::uint64_t total = spec_.total();
  if (batches == 0) return 0;
  if (!spec_.is_continuous()) return total;
  // 1e-9 of a particle: rate * interval * k computed as, e.g., 0.99999999999999989 still gives 1.
  const double n = std::floor(spec_.rate_per_s * spec_.interval_s * static_cast<double>(batches) + 1e-9);
  return n >= static_cast<double>(total) ? total : static_cast<std::uint64_t>(n);
}

std::vector<NewParticle> Inserter::due(double t_s, const std::vector<Vec3>& existing_x,
                                       const std::vector<double>& existing_r) {
  QS_ASSERT(existing_x.size() == existing_r.size());
  if (done()) return {};
  const std::uint64_t batches = batches_by(t_s);
  if (batches <= batches_done_) return {};
  batches_done_ = batches;
  if (!spec_.is_random()) return place_given(existing_x, existing_r);
  const std::uint64_t target = due_after(batches);
  if (target <= inserted_) return {};
  return place_random(target - inserted_, existing_x, existing_r);
}

std::vector<NewParticle> Inserter::place_given(const std::vector<Vec3>& existing_x,
                                               const std::vector<double>& existing_r) {
  const GivenRegion& region = *spec_.region->given();
  std::vector<NewParticle> out = region.grains(spec_.size, size_rng_, spec_.velocity_m_per_s);
  if (!existing_x.empty() && !out.empty()) {
    Vec3 lo = out[0].x, hi = out[0].x;
    double r_max = 0;
    for (const auto& p : out) {
      lo = {std::min(lo.x, p.x.x), std::min(lo.y, p.x.y), std::min(lo.z, p.x.z)};
      hi = {std::max(hi.x, p.x.x), std::max(hi.y, p.x.y), std::max(hi.z, p.x.z)};
      r_max = std::max(r_max, p.radius);
    }
    const OverlapGrid grid(lo, hi, r_max, existing_x, existing_r, 0);
    for (std::size_t n = 0; n < out.size(); ++n) {
      const std::int64_t j = grid.overlap(out[n].x, out[n].radius);
      if (j < 0) continue;
      const auto& p = out[n];
      const std::string who = region.name_of(n, p);
      throw RunError(spec_.where,
                     fmt::format("{} at {} (radius {}) overlaps an existing grain at {} (radius {})", who,
                                 vec_str(p.x), p.radius, vec_str(existing_x[static_cast<std::size_t>(j)]),
                                 existing_r[static_cast<std::size_t>(j)]),
                     "inserted grains must not overlap grains already in the domain",
                     "move this insertion, or start it after the others have moved away (start_s)");
    }
  }
  inserted_ = out.size();
  return out;
}

std::vector<NewParticle> Inserter::place_random(std::uint64_t n, const std::vector<Vec3>& existing_x,
                                                const std::vector<double>& existing_r) {
  const RandomRegion& region = *spec_.region->random();
  Vec3 lo, hi;
  region.bounds(lo, hi);
  const double r_max = 0.5 * spec_.size.largest_diameter_m();
  OverlapGrid grid(lo, hi, r_max, existing_x, existing_r, static_cast<std::size_t>(n));

  std::vector<NewParticle> out;
  out.reserve(static_cast<std::size_t>(n));
  for (std::uint64_t k = 0; k < n; ++k) {
    if (!has_pending_diameter_) {
      pending_diameter_m_ = spec_.size.sample_diameter(size_rng_);
      has_pending_diameter_ = true;
    }
    const double r = 0.5 * pending_diameter_m_;
    bool placed = false;
    Vec3 x;
    for (std::uint32_t attempt = 0; attempt < spec_.max_attempts && !placed; ++attempt)
      placed = region.candidate(place_rng_, r, x) && grid.overlap(x, r) == -1;
    if (!placed) break;
    grid.add(x, r);
    out.push_back({-1, r, x, spec_.velocity_m_per_s});
    has_pending_diameter_ = false;
  }
  inserted_ += out.size();
  if (out.size() == n || spec_.is_continuous()) return out;  // continuous: the rest waits for the next batch

  // One-shot and full: report the solid fraction reached (new grains plus existing grains whose
  // centre is in the region, whole spheres, over the region's volume).
  double solid = 0;
  for (const auto& p : out) solid += sphere_volume(2 * p.radius);
  for (std::size_t j = 0; j < existing_x.size(); ++j)
    if (region.holds(existing_x[j])) solid += sphere_volume(2 * existing_r[j]);
  const double fraction = solid / spec_.region_volume_m3();
  throw RunError(
      spec_.where,
      fmt::format("only {} of {} grains fit in the {} region: grain {} found no free place in {} tries; "
                  "the solid fraction reached is {:.3f}",
                  out.size(), n, region.keyword(), out.size() + 1, spec_.max_attempts, fraction),
      "random sequential addition of equal spheres stops near a solid fraction of 0.26 with 1000 tries per "
      "grain and 0.31 with 10000 (0.38 only with unlimited tries)",
      "enlarge the region or reduce count (or raise max_attempts, or insert continuously with rate_per_s so "
      "that grains settle between batches)");
}

std::uint64_t Inserter::fingerprint() const {
  std::uint64_t h = splitmix64(spec_.seed);
  h = splitmix64(h ^ spec_.total());
  h = splitmix64(h ^ static_cast<std::uint64_t>(spec_.region->kind()));
  return h;
}

std::vector<std::uint8_t> Inserter::save() const {
  std::vector<std::uint8_t> b;
  ByteWriter w(b);
  w.pod(kStateMagic);
  w.pod(fingerprint());
  w.pod(inserted_);
  w.pod(batches_done_);
  w.pod(std::uint64_t{has_pending_diameter_ ? 1u : 0u});
  w.pod(pending_diameter_m_);
  w.str(size_rng_.state());
  w.str(place_rng_.state());
  return b;
}

void Inserter::restore(const std::vector<std::uint8_t>& bytes) {
  ByteReader r(bytes);  // a short read gives 0 and !ok(): checked below
  const auto fail = [&](const std::string& what) {
    throw RunError(spec_.where, what, "an insertion resumes only from the state it saved itself",
                   "restart from a state file written by this scene with this version of dem_node");
  };
  if (r.pod<std::uint64_t>() != kStateMagic || !r.ok())
    fail("the saved insertion state is not an insertion state (bad magic)");
  if (r.pod<std::uint64_t>() != fingerprint())
    fail("the saved insertion state belongs to a different insertion (seed, count or region)");
  const auto inserted = r.pod<std::uint64_t>();
  const auto batches = r.pod<std::uint64_t>();
  const auto pending = r.pod<std::uint64_t>();
  const auto d = r.pod<double>();
  const std::string size_state = r.str();
  const std::string place_state = r.str();
  if (!r.ok() || r.remaining() != 0 || pending > 1 || inserted > spec_.total())
    fail("the saved insertion state is truncated or malformed");
  Rng size_rng = size_rng_, place_rng = place_rng_;
  size_rng.set_state(size_state);
  place_rng.set_state(place_state);
  inserted_ = inserted;
  batches_done_ = batches;
  has_pending_diameter_ = pending == 1;
  pending_diameter_m_ = d;
  size_rng_ = size_rng;
  place_rng_ = place_rng;
}

}  // namespace qs::dem
