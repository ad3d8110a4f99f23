#include "registry.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>

#include "box_region.hpp"
#include "cylinder_region.hpp"
#include "file_region.hpp"
#include "lattice_region.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {
namespace cfg = ::quicksand::dem::v1;

namespace {

bool finite3(const Vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

Vec3 from_cfg(const cfg::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

std::string join_path(const std::string& dir, const std::string& file) {
  const std::filesystem::path p(file);
  if (p.is_absolute() || dir.empty()) return file;
  return (std::filesystem::path(dir) / p).string();
}

// ---- config checks ------------------------------------------------------------------------------
struct Checker {
  const std::string& where;
  void require(bool ok, const std::string& what, const std::string& rule, const std::string& fix) const {
    if (!ok) throw ConfigError(where, what, rule, fix);
  }
  void positive(double v, const std::string& name, const std::string& fix) const {
    require(std::isfinite(v) && v > 0, fmt::format("insertion.{} is {}", name, v),
            "it must be a finite length > 0", fix);
  }
};

SizeSpec size_from_config(const cfg::SizeDistribution& s, const Checker& c) {
  SizeSpec out;
  switch (s.kind_case()) {
    case cfg::SizeDistribution::kMonodisperse:
      out.kind = SizeSpec::Kind::mono;
      out.diameter_m = s.monodisperse().diameter_m();
      c.positive(out.diameter_m, "size.monodisperse.diameter_m",
                 "set the grains' diameter, e.g. diameter_m: 0.002");
      break;
    case cfg::SizeDistribution::kUniform:
      out.kind = SizeSpec::Kind::uniform;
      out.min_diameter_m = s.uniform().min_diameter_m();
      out.max_diameter_m = s.uniform().max_diameter_m();
      c.positive(out.min_diameter_m, "size.uniform.min_diameter_m", "set the smallest diameter");
      c.positive(out.max_diameter_m, "size.uniform.max_diameter_m", "set the largest diameter");
      c.require(out.max_diameter_m >= out.min_diameter_m,
                fmt::format("insertion.size.uniform: max_diameter_m ({}) is below min_diameter_m ({})",
                            out.max_diameter_m, out.min_diameter_m),
                "the diameter is uniform in [min_diameter_m, max_diameter_m]", "swap the two values");
      break;
    case cfg::SizeDistribution::kDiscrete: {
      out.kind = SizeSpec::Kind::discrete;
      const auto& d = s.discrete();
      c.require(d.diameter_m_size() > 0, "insertion.size.discrete has no diameter_m",
                "a discrete distribution lists diameters and one weight each",
                "add diameter_m: [0.001, 0.002] and weight: [1, 1]");
      c.require(d.weight_size() == d.diameter_m_size(),
                fmt::format("insertion.size.discrete has {} diameter_m but {} weight", d.diameter_m_size(),
                            d.weight_size()),
                "each diameter has one weight (relative number of grains)",
                "give as many weights as diameters, e.g. all 1 for equal numbers");
      for (int i = 0; i < d.diameter_m_size(); ++i) {
        c.positive(d.diameter_m(i), fmt::format("size.discrete.diameter_m[{}]", i), "give a diameter > 0");
        c.require(std::isfinite(d.weight(i)) && d.weight(i) > 0,
                  fmt::format("insertion.size.discrete.weight[{}] is {}", i, d.weight(i)),
                  "a weight is a finite number > 0 (a diameter that is never wanted is left out)",
                  "remove that diameter or give it a positive weight");
        out.diameters_m.push_back(d.diameter_m(i));
        out.weights.push_back(d.weight(i));
      }
      break;
    }
    case cfg::SizeDistribution::KIND_NOT_SET:
      c.require(false, "insertion.size has no distribution", "size is one of monodisperse, uniform, discrete",
                "write e.g. size { monodisperse { diameter_m: 0.002 } }");
  }
  return out;
}

// ---- the regions --------------------------------------------------------------------------------
using RegionPtr = std::shared_ptr<const InsertionRegion>;

struct Entry {
  int oneof_case;  // the proto oneof case number
  const char* keyword;
  bool random;  // random placement of `count` grains (continuous insertion allowed)
  // Reads and checks the region's settings; `s` holds the insertion's other settings (sizes,
  // count, velocity) so far.
  RegionPtr (*make)(const cfg::Insertion& in, const InsertionSpec& s, const Checker& c, const std::string& scene_dir);
  // Random regions: checks that a grain of the largest diameter d fits.
  void (*fits)(const InsertionRegion& r, double d, const Checker& c);
};

const Entry kRegions[] = {
    {cfg::Insertion::kLattice, "lattice", false,
     [](const cfg::Insertion& in, const InsertionSpec& s, const Checker& c, const std::string&) -> RegionPtr {
       const auto& l = in.lattice();
       const Vec3 origin = from_cfg(l.origin_m());
       const double spacing = l.spacing_m();
       c.require(s.has_size, "insertion with a lattice has no size",
                 "a lattice's grains take their diameter from size",
                 "add size { monodisperse { diameter_m: ... } }");
       c.require(finite3(origin), fmt::format("insertion.lattice.origin_m is {}", vec_str(origin)),
                 "a position is finite", "give the first centre in m");
       c.positive(spacing, "lattice.spacing_m", "give the distance between neighbouring centres in m");
       c.require(l.nx() > 0 && l.ny() > 0 && l.nz() > 0,
                 fmt::format("insertion.lattice has nx, ny, nz = {}, {}, {}", l.nx(), l.ny(), l.nz()),
                 "a lattice has at least one site along each axis", "set nx, ny and nz to 1 or more");
       c.require(spacing >= s.size.largest_diameter_m(),
                 fmt::format("insertion.lattice.spacing_m ({}) is less than the largest diameter ({})", spacing,
                             s.size.largest_diameter_m()),
                 "neighbouring lattice grains must not overlap: spacing >= diameter",
                 fmt::format("set spacing_m to at least {}", s.size.largest_diameter_m()));
       auto r = std::make_shared<LatticeRegion>(origin, spacing, l.nx(), l.ny(), l.nz());
       c.require(s.count == 0 || s.count == r->places(),
                 fmt::format("insertion.count is {} but the lattice has {} sites", s.count, r->places()),
                 "a lattice inserts one grain per site (nx * ny * nz)", "remove count, or change nx, ny, nz");
       return r;
     },
     nullptr},
    {cfg::Insertion::kBox, "box", true,
     [](const cfg::Insertion& in, const InsertionSpec&, const Checker& c, const std::string&) -> RegionPtr {
       const Vec3 lo = from_cfg(in.box().min_m()), hi = from_cfg(in.box().max_m());
       c.require(finite3(lo) && finite3(hi), fmt::format("insertion.box is {} .. {}", vec_str(lo), vec_str(hi)),
                 "a box's corners are finite", "give min_m and max_m in m");
       static constexpr const char* kAxis[] = {"x", "y", "z"};
       for (int a = 0; a < 3; ++a)
         c.require(hi[a] > lo[a],
                   fmt::format("insertion.box: max_m.{} ({}) is not above min_m.{} ({})", kAxis[a], hi[a],
                               kAxis[a], lo[a]),
                   "a box region has a positive extent along each axis",
                   "make max_m greater than min_m on every axis");
       return std::make_shared<BoxRegion>(lo, hi);
     },
     [](const InsertionRegion& r, double d, const Checker& c) {
       const auto& b = static_cast<const BoxRegion&>(r);
       const Vec3 e = b.max_m() - b.min_m();
       const double smallest = std::min({e.x, e.y, e.z});
       c.require(d <= smallest,
                 fmt::format("the largest diameter ({}) does not fit the box (smallest side {})", d, smallest),
                 "a grain lies fully inside its region", "enlarge the box or use smaller grains");
     }},
    {cfg::Insertion::kCylinder, "cylinder", true,
     [](const cfg::Insertion& in, const InsertionSpec&, const Checker& c, const std::string&) -> RegionPtr {
       const auto& y = in.cylinder();
       const Vec3 base = from_cfg(y.base_centre_m());
       c.require(finite3(base), fmt::format("insertion.cylinder.base_centre_m is {}", vec_str(base)),
                 "a position is finite", "give the centre of the cylinder's bottom in m");
       c.positive(y.radius_m(), "cylinder.radius_m", "give the region's radius in m");
       c.positive(y.height_m(), "cylinder.height_m", "give the region's height (along +z) in m");
       return std::make_shared<CylinderRegion>(base, y.radius_m(), y.height_m());
     },
     [](const InsertionRegion& r, double d, const Checker& c) {
       const auto& y = static_cast<const CylinderRegion&>(r);
       c.require(d <= 2 * y.radius_m() && d <= y.height_m(),
                 fmt::format("the largest diameter ({}) does not fit the cylinder (radius {}, height {})", d,
                             y.radius_m(), y.height_m()),
                 "a grain lies fully inside its region", "enlarge the cylinder or use smaller grains");
     }},
    {cfg::Insertion::kFile, "file", false,
     [](const cfg::Insertion& in, const InsertionSpec& s, const Checker& c, const std::string& scene_dir) -> RegionPtr {
       c.require(!in.file().path().empty(), "insertion.file.path is empty", "a file region reads a particle file",
                 "give the file's path, relative to the scene file's folder");
       const std::string path = join_path(scene_dir, in.file().path());
       // An unreadable file is reported at the insertion; what is wrong inside it at path:line:col.
       {
         std::ifstream probe(path);
         if (!probe) {
           const int err = errno;
           c.require(false, fmt::format("cannot open the particle file '{}': {}", path, std::strerror(err)),
                     "a file region's path is relative to the scene file's folder",
                     "check insertion.file.path and that the file exists");
         }
       }
       auto r = std::make_shared<FileRegion>(path, read_particle_file(path, s.velocity_m_per_s));
       const bool has_diameters = r->particles().front().radius > 0;
       c.require(has_diameters || s.has_size,
                 fmt::format("the particle file '{}' has no diameter column and the insertion has no size", path),
                 "file grains take their diameter from the 8th column, or else from size",
                 "add size { monodisperse { diameter_m: ... } } or a diameter column");
       c.require(!(has_diameters && s.has_size),
                 fmt::format("the particle file '{}' has a diameter column and the insertion also gives a size", path),
                 "size is not for a file with diameters (dem.proto): the file's diameters would be used",
                 "remove size, or the diameter column");
       c.require(s.count == 0 || s.count == r->places(),
                 fmt::format("insertion.count is {} but the file has {} particles", s.count, r->places()),
                 "a file inserts each of its particles", "remove count");
       return r;
     },
     nullptr},
};

}  // namespace

InsertionSpec insertion_from_config(const cfg::Insertion& in, const std::string& where_prefix,
                                    const std::string& scene_dir, int material_index) {
  const Checker c{where_prefix};
  InsertionSpec s;
  s.where = where_prefix;
  s.material_index = material_index;
  s.count = in.count();
  s.seed = in.seed();
  s.rate_per_s = in.rate_per_s();
  s.interval_s = in.interval_s();
  s.start_s = in.start_s();
  s.max_attempts = in.max_attempts() == 0 ? 1000 : in.max_attempts();
  s.velocity_m_per_s = from_cfg(in.velocity_m_per_s());

  c.require(finite3(s.velocity_m_per_s),
            fmt::format("insertion.velocity_m_per_s is {}", vec_str(s.velocity_m_per_s)),
            "a velocity is finite", "give a finite initial velocity in m/s");
  c.require(std::isfinite(s.rate_per_s) && s.rate_per_s >= 0,
            fmt::format("insertion.rate_per_s is {}", s.rate_per_s),
            "rate_per_s is >= 0 (0: all particles at once at start_s)",
            "give a rate in particles per second");
  c.require(std::isfinite(s.interval_s) && s.interval_s >= 0,
            fmt::format("insertion.interval_s is {}", s.interval_s), "interval_s is >= 0 (0: one window)",
            "give the batch period in s");
  c.require(std::isfinite(s.start_s) && s.start_s >= 0, fmt::format("insertion.start_s is {}", s.start_s),
            "start_s is a time >= 0", "give the time of the first insertion in s");
  c.require(s.rate_per_s > 0 || s.interval_s == 0,
            fmt::format("insertion.interval_s is {} but rate_per_s is 0", s.interval_s),
            "interval_s is the batch period of continuous insertion (rate_per_s > 0)",
            "set rate_per_s, or remove interval_s to insert everything at start_s");

  const Entry* kind = nullptr;
  for (const auto& e : kRegions)
    if (e.oneof_case == in.region_case()) kind = &e;
  if (kind == nullptr)
    throw ConfigError(where_prefix, "insertion has no region", "an insertion names where the grains go",
                      "add one of lattice { ... }, box { ... }, cylinder { ... }, file { path: ... }");
  const char* region_name = kind->keyword;

  if (!kind->random) {
    c.require(s.rate_per_s == 0,
              fmt::format("insertion.rate_per_s is {} for a {} region", s.rate_per_s, region_name),
              "continuous insertion is for box and cylinder regions only",
              "remove rate_per_s (a lattice or file is inserted at once at start_s)");
  }

  // Sizes: needed everywhere except for a file that has its own diameters.
  if (in.has_size()) {
    s.size = size_from_config(in.size(), c);
    s.has_size = true;
  }

  s.region = kind->make(in, s, c, scene_dir);

  if (kind->random) {
    c.require(s.has_size, fmt::format("insertion with a {} region has no size", region_name),
              "random placement needs the grains' diameter", "add size { monodisperse { diameter_m: ... } }");
    c.require(s.count > 0, fmt::format("insertion.count is 0 for a {} region", region_name),
              "a random region inserts `count` grains", "set count to the number of grains to insert");
    kind->fits(*s.region, s.size.largest_diameter_m(), c);
    if (!s.is_continuous()) {
      // Even the smallest grains could not fit: the solid would be more than the region.
      const double solid = static_cast<double>(s.count) * sphere_volume(s.size.smallest_diameter_m());
      const double volume = s.region_volume_m3();
      c.require(
          solid <= volume,
          fmt::format("{} grains of at least {} m need {} m^3, more than the {} region's {} m^3", s.count,
                      s.size.smallest_diameter_m(), solid, region_name, volume),
          "one-shot random insertion places all grains at once without overlap (in practice up to a solid "
          "fraction of about 0.26 with 1000 tries per grain, 0.31 with 10000)",
          "enlarge the region, reduce count, or insert continuously (rate_per_s)");
    }
  }
  return s;
}

}  // namespace qs::dem
