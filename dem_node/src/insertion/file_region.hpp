// The grains of a text file: "id x y z [vx vy vz [diameter]]" per line, ids kept; grains without
// a diameter column draw theirs from the insertion's size.
#pragma once

#include "region.hpp"

namespace qs::dem {

class FileRegion final : public GivenRegion {
 public:
  // `path` as opened (scene folder joined); `particles` as read_particle_file gives them (radius 0:
  // no diameter column).
  FileRegion(std::string path, std::vector<NewParticle> particles)
      : path_(std::move(path)), particles_(std::move(particles)) {}
  Kind kind() const override { return Kind::file; }
  const char* keyword() const override { return "file"; }
  double volume_m3() const override { return 0; }
  bool own_diameters(double& lo, double& hi) const override;
  std::uint64_t places() const override { return particles_.size(); }
  // The file's grains (their velocity is the file's, or the insertion's as read).
  std::vector<NewParticle> grains(const SizeSpec& size, Rng& size_rng, const Vec3& velocity) const override;
  std::string name_of(std::size_t n, const NewParticle& p) const override;
  const std::string& path() const { return path_; }
  const std::vector<NewParticle>& particles() const { return particles_; }

 private:
  std::string path_;
  std::vector<NewParticle> particles_;
};

// Reads a particle file: lines "id x y z [vx vy vz [diameter]]", '#' starts a comment, blank lines
// are skipped, every particle line has the same number of columns. Missing velocities are
// `default_velocity`; a missing diameter leaves radius 0. Throws ConfigError naming path:line:col.
std::vector<NewParticle> read_particle_file(const std::string& path, const Vec3& default_velocity);

}  // namespace qs::dem
