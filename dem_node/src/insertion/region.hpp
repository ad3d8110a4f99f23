// Where an insertion's grains go. One kind per file pair, named after its settings keyword
// (lattice, box, cylinder, file); insertion/registry.cpp builds them from the scene. Two families:
// - a GivenRegion (lattice, file) lists its grains' places, inserted as they are;
// - a RandomRegion (box, cylinder) is a volume in which the Inserter places `count` grains by
//   random sequential addition, asking the region for random candidate centres.
// A region is immutable once built; copies of an InsertionSpec share it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "../vec3.hpp"
#include "rng.hpp"
#include "size_distribution.hpp"

namespace qs::dem {

struct NewParticle {
  std::int64_t id = -1;  // -1: the caller assigns the next free id; file insertion keeps the file's ids
  double radius = 0;     // m
  Vec3 x, v;             // m, m/s
};

class GivenRegion;
class RandomRegion;

class InsertionRegion {
 public:
  // The kinds. Their numbers are part of a saved insertion state (its fingerprint): a new kind
  // takes the next number.
  enum class Kind : std::uint64_t { lattice = 0, box = 1, cylinder = 2, file = 3 };

  virtual ~InsertionRegion() = default;
  virtual Kind kind() const = 0;
  virtual const char* keyword() const = 0;
  // Volume of the region, m^3: the one the centres and spheres must lie in (box, cylinder), the
  // lattice's spacing^3 per site, 0 for a file.
  virtual double volume_m3() const = 0;
  // Widens [lo, hi] to the diameters the region gives its grains itself (a file's diameter
  // column); true when some of its grains take theirs from the insertion's size instead.
  virtual bool own_diameters(double& /*lo*/, double& /*hi*/) const { return false; }

  // Exactly one of these is not null.
  virtual const GivenRegion* given() const { return nullptr; }
  virtual const RandomRegion* random() const { return nullptr; }
};

class GivenRegion : public InsertionRegion {
 public:
  const GivenRegion* given() const final { return this; }
  // The number of grains (lattice sites, file lines).
  virtual std::uint64_t places() const = 0;
  // The grains, in order, with `velocity` unless the region gives its own; a grain whose diameter
  // the region does not give draws it from `size` with `size_rng`.
  virtual std::vector<NewParticle> grains(const SizeSpec& size, Rng& size_rng, const Vec3& velocity) const = 0;
  // Grain n of grains() as an error names it ("lattice site 3").
  virtual std::string name_of(std::size_t n, const NewParticle& p) const = 0;
};

class RandomRegion : public InsertionRegion {
 public:
  const RandomRegion* random() const final { return this; }
  // The box [lo, hi] around the region.
  virtual void bounds(Vec3& lo, Vec3& hi) const = 0;
  // A uniformly random centre x for a sphere of radius r that lies fully inside the region (centre
  // at least r from the boundary), drawn from `rng`; false when rounding put it outside.
  virtual bool candidate(Rng& rng, double r, Vec3& x) const = 0;
  // Whether the centre c is in the region (for the solid fraction a full region reports).
  virtual bool holds(const Vec3& c) const = 0;
};

}  // namespace qs::dem
