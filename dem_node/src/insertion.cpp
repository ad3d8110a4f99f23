// Particle insertion: config checks, the particle-file reader, deterministic random numbers and
// random sequential addition with overlap checks on the spatial hash (see insertion.hpp for the rules).
#include "insertion.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <locale>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include <fmt/format.h>

#include "quicksand/bytes.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "spatial_hash.hpp"

// Same bits on every machine: a fused multiply-add (which GCC forms by default wherever the target
// has one, e.g. on aarch64) rounds differently from a multiply then an add, and would move random
// positions and accept/reject decisions between platforms. Contraction is off for this file's
// functions and for the header functions inlined into them.
#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

namespace qs::dem {
namespace cfg = ::quicksand::dem::v1;

namespace {

constexpr double kPi = 3.14159265358979323846;

double sphere_volume(double d) {
  return kPi / 6.0 * d * d * d;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::string vec_str(const Vec3& v) {
  return fmt::format("({}, {}, {})", v.x, v.y, v.z);
}

bool finite3(const Vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

Vec3 from_cfg(const cfg::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

// ---- overlap checks ----------------------------------------------------------------------------
// On the DEM's spatial hash (spatial_hash.hpp), with cells of side h = 2 r_max (r_max: the largest
// radius to be placed) from `lo`. A sphere no larger than r_max is filed under the cell of its
// centre; a larger one under every cell its bounding box touches (within the cells a query can
// reach), or, when that is too many cells, in a short list checked on every query. A query for a
// sphere (x, r <= r_max) visits the 27 cells around x's cell: any sphere overlapping it has either
// its centre within h of x (small) or a point within r_max of x inside its bounding box (large), so
// it is found.
class OverlapGrid {
 public:
  // Grid over the box [lo, hi] that new centres lie in. Existing grains that cannot reach a new
  // sphere in that box are left out. `expected_new`: how many spheres add() may file.
  OverlapGrid(const Vec3& lo, const Vec3& hi, double r_max, const std::vector<Vec3>& ex,
              const std::vector<double>& er, std::size_t expected_new) {
    QS_ASSERT(r_max > 0 && ex.size() == er.size());
    const double inv_h = 1.0 / (2.0 * r_max);
    double clamp_lo[3], clamp_hi[3];
    for (int a = 0; a < 3; ++a) {
      // Every centre in [lo, hi] has a cell in [0, ncell); queries reach one cell further.
      const double n = std::floor(std::max(0.0, hi[a] - lo[a]) * inv_h) + 1.0;
      QS_ASSERT(n < 1e15);
      ncell_[a] = static_cast<std::int64_t>(n);
      // Far-away coordinates are clamped outside the range any query visits (a wrong cell there
      // can only add candidates, which the exact distance check then discards).
      clamp_lo[a] = -3.0;
      clamp_hi[a] = static_cast<double>(ncell_[a]) + 2.0;
    }
    hash_.set_grid(lo, inv_h, clamp_lo, clamp_hi);
    // Which existing grains matter, and how many table entries they need.
    struct Filed {
      std::size_t j;
      std::int64_t c0[3], c1[3];  // cell range (inclusive) for a large grain
      bool large;
    };
    std::vector<Filed> filed;
    std::size_t entries = 0;
    for (std::size_t j = 0; j < ex.size(); ++j) {
      const double rj = er[j];
      if (!(rj > 0)) continue;
      double gap2 = 0;  // squared distance from the centre to the box
      for (int a = 0; a < 3; ++a) {
        const double c = ex[j][a];
        const double e = c < lo[a] ? lo[a] - c : c > hi[a] ? c - hi[a] : 0.0;
        gap2 += e * e;
      }
      const double reach = rj + r_max;
      if (gap2 >= reach * reach) continue;  // cannot overlap (touching is allowed)
      Filed f{j, {0, 0, 0}, {0, 0, 0}, rj > r_max};
      if (f.large) {
        double cells = 1;  // as a double: the product of three cell counts may exceed int64
        for (int a = 0; a < 3; ++a) {
          // Queries visit cells -1 .. ncell (one beyond the centres' range, which rounding may
          // stretch by one more): file the large grain in that range only.
          f.c0[a] = std::max<std::int64_t>(-2, hash_.coord(ex[j][a] - rj, a));
          f.c1[a] = std::min<std::int64_t>(ncell_[a] + 1, hash_.coord(ex[j][a] + rj, a));
          cells *= static_cast<double>(std::max<std::int64_t>(0, f.c1[a] - f.c0[a] + 1));
        }
        if (cells > static_cast<double>(kMaxStampedCells)) {
          large_.push_back(static_cast<std::int32_t>(x_.size()));
          f.c1[0] = f.c0[0] - 1;  // file under no cell
        } else {
          entries += static_cast<std::size_t>(cells);
        }
      } else {
        ++entries;
      }
      filed.push_back(f);
      x_.push_back(ex[j]);
      r_.push_back(rj);
      origin_.push_back(static_cast<std::int64_t>(j));
    }
    hash_.clear(std::max<std::size_t>(1024, 2 * (entries + expected_new)), entries + expected_new);
    x_.reserve(x_.size() + expected_new);
    r_.reserve(r_.size() + expected_new);
    for (std::size_t i = 0; i < filed.size(); ++i) {
      const Filed& f = filed[i];
      const auto item = static_cast<std::int32_t>(i);
      if (!f.large) {
        hash_.file(bucket_of(x_[i]), item);
        continue;
      }
      if (f.c1[0] < f.c0[0]) continue;  // in the list of large grains
      for (std::int64_t k = f.c0[2]; k <= f.c1[2]; ++k)
        for (std::int64_t jj = f.c0[1]; jj <= f.c1[1]; ++jj)
          for (std::int64_t ii = f.c0[0]; ii <= f.c1[0]; ++ii) hash_.file(hash_.bucket(ii, jj, k), item);
    }
  }

  // The index (into the constructor's existing arrays) of a grain that the sphere (x, r) overlaps,
  // -2 for an overlap with a sphere placed by add(), or -1 for none.
  std::int64_t overlap(const Vec3& x, double r) const {
    const std::int64_t ci = hash_.coord(x.x, 0), cj = hash_.coord(x.y, 1), ck = hash_.coord(x.z, 2);
    std::size_t hit = 0;
    const auto overlaps = [&](std::int32_t p) {
      const double s = r + r_[static_cast<std::size_t>(p)];
      hit = static_cast<std::size_t>(p);
      return norm2(x - x_[hit]) < s * s;
    };
    for (std::int64_t k = ck - 1; k <= ck + 1; ++k)
      for (std::int64_t j = cj - 1; j <= cj + 1; ++j)
        for (std::int64_t i = ci - 1; i <= ci + 1; ++i)
          if (hash_.any_of(hash_.bucket(i, j, k), overlaps)) return origin_[hit];
    for (const std::int32_t p : large_)
      if (overlaps(p)) return origin_[hit];
    return -1;
  }

  // Files a new sphere (r <= r_max).
  void add(const Vec3& x, double r) {
    const auto item = static_cast<std::int32_t>(x_.size());
    x_.push_back(x);
    r_.push_back(r);
    origin_.push_back(-2);
    hash_.file(bucket_of(x), item);
  }

 private:
  static constexpr std::int64_t kMaxStampedCells = 512;

  std::size_t bucket_of(const Vec3& x) const {
    return hash_.bucket(hash_.coord(x.x, 0), hash_.coord(x.y, 1), hash_.coord(x.z, 2));
  }

  SpatialHash hash_;
  std::int64_t ncell_[3] = {1, 1, 1};
  std::vector<Vec3> x_;
  std::vector<double> r_;
  std::vector<std::int64_t> origin_;  // existing index, or -2 for an added sphere
  std::vector<std::int32_t> large_;
};

// ---- the saved state ---------------------------------------------------------------------------
constexpr std::uint64_t kStateMagic = 0x000031534E495351ull;  // "QSINS1": insertion state, version 1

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

std::string join_path(const std::string& dir, const std::string& file) {
  const std::filesystem::path p(file);
  if (p.is_absolute() || dir.empty()) return file;
  return (std::filesystem::path(dir) / p).string();
}

}  // namespace

// ---- Rng ----------------------------------------------------------------------------------------
double Rng::uniform(double lo, double hi) {
  return std::min(hi, lo + (hi - lo) * uniform01());
}

std::uint64_t Rng::below(std::uint64_t n) {
  QS_ASSERT(n > 0);
  // Accept draws below the largest multiple of n (2^64 - (2^64 mod n)).
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - (std::numeric_limits<std::uint64_t>::max() % n + 1) % n;
  for (;;) {
    const std::uint64_t v = bits();
    if (v <= limit) return v % n;
  }
}

std::string Rng::state() const {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os << engine_;
  return os.str();
}

void Rng::set_state(const std::string& s) {
  std::istringstream is(s);
  is.imbue(std::locale::classic());
  std::mt19937_64 e;
  is >> e;
  if (is.fail())
    throw RunError("insertion state", "the random generator's state is malformed", "",
                   "use a state file written by this version of dem_node");
  engine_ = e;
}

// ---- SizeSpec -----------------------------------------------------------------------------------
double SizeSpec::sample_diameter(Rng& rng) const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return rng.uniform(min_diameter_m, max_diameter_m);
    case Kind::discrete: {
      QS_ASSERT(!diameters_m.empty() && diameters_m.size() == weights.size());
      double total = 0;
      for (const double w : weights) total += w;
      const double u = rng.uniform01() * total;
      double acc = 0;
      for (std::size_t i = 0; i < weights.size(); ++i) {
        acc += weights[i];
        if (u < acc) return diameters_m[i];
      }
      return diameters_m.back();  // u rounded up to total
    }
  }
  return diameter_m;
}

double SizeSpec::largest_diameter_m() const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return max_diameter_m;
    case Kind::discrete:
      return diameters_m.empty() ? 0.0 : *std::max_element(diameters_m.begin(), diameters_m.end());
  }
  return diameter_m;
}

double SizeSpec::smallest_diameter_m() const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return min_diameter_m;
    case Kind::discrete:
      return diameters_m.empty() ? 0.0 : *std::min_element(diameters_m.begin(), diameters_m.end());
  }
  return diameter_m;
}

double SizeSpec::mean_diameter_m() const {
  switch (kind) {
    case Kind::mono:
      return diameter_m;
    case Kind::uniform:
      return 0.5 * (min_diameter_m + max_diameter_m);
    case Kind::discrete: {
      double sw = 0, swd = 0;
      for (std::size_t i = 0; i < weights.size(); ++i) {
        sw += weights[i];
        swd += weights[i] * diameters_m[i];
      }
      return sw > 0 ? swd / sw : 0.0;
    }
  }
  return diameter_m;
}

// ---- InsertionSpec ------------------------------------------------------------------------------
std::uint64_t InsertionSpec::total() const {
  switch (region) {
    case Region::lattice:
      return static_cast<std::uint64_t>(lattice.nx) * lattice.ny * lattice.nz;
    case Region::file:
      return file.particles.size();
    case Region::box:
    case Region::cylinder:
      return count;
  }
  return count;
}

double InsertionSpec::region_volume_m3() const {
  switch (region) {
    case Region::box: {
      const Vec3 e = box.max_m - box.min_m;
      return e.x * e.y * e.z;
    }
    case Region::cylinder:
      return kPi * cylinder.radius_m * cylinder.radius_m * cylinder.height_m;
    case Region::lattice: {
      const double s = lattice.spacing_m;
      return s * s * s * static_cast<double>(total());
    }
    case Region::file:
      return 0;
  }
  return 0;
}

// ---- the particle file --------------------------------------------------------------------------
std::vector<NewParticle> read_particle_file(const std::string& path, const Vec3& default_velocity) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw ConfigError(path, fmt::format("cannot open the particle file: {}", std::strerror(err)),
                      "a file region's path is relative to the scene file's folder",
                      "check the path in insertion.file.path");
  }
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.size() >= 2 && static_cast<unsigned char>(text[0]) == 0x1f &&
      static_cast<unsigned char>(text[1]) == 0x8b)
    throw ConfigError(path + ":1:1", "the particle file is gzip-compressed",
                      "particle files are plain text: id x y z [vx vy vz [diameter]] per line",
                      fmt::format("decompress it with gunzip ({})", path));

  static constexpr const char* kColumn[] = {"id", "x", "y", "z", "vx", "vy", "vz", "diameter"};
  const std::string format_rule =
      "a particle line is 'id x y z [vx vy vz [diameter]]' (4, 7 or 8 numbers), "
      "the same number on every line; '#' starts a comment";
  std::vector<NewParticle> out;
  std::unordered_map<std::int64_t, std::size_t> first_line;  // id -> line
  std::size_t columns = 0, columns_line = 0;
  std::size_t line_no = 0, pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    struct Token {
      std::string_view s;
      std::size_t col;
    };
    std::vector<Token> tok;
    for (std::size_t i = 0; i < line.size();) {
      const auto space = [](char ch) {
        return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f';
      };
      if (space(line[i])) {
        ++i;
        continue;
      }
      std::size_t j = i;
      while (j < line.size() && !space(line[j])) ++j;
      tok.push_back({line.substr(i, j - i), i + 1});
      i = j;
    }
    if (tok.empty()) continue;
    const auto at = [&](std::size_t col) { return fmt::format("{}:{}:{}", path, line_no, col); };
    const std::size_t n = tok.size();
    if (n != 4 && n != 7 && n != 8)
      throw ConfigError(at(n > 8 ? tok[8].col : tok[0].col), fmt::format("{} columns on a particle line", n),
                        format_rule,
                        n > 8 ? "remove the extra columns" : "write all of x y z, or of vx vy vz");
    if (columns == 0) {
      columns = n;
      columns_line = line_no;
    } else if (n != columns) {
      throw ConfigError(
          at(tok[std::min(n, columns) - 1].col),
          fmt::format("{} columns, but the first particle (line {}) has {}", n, columns_line, columns),
          format_rule, "give every particle the same columns");
    }
    NewParticle p;
    {
      std::string_view s = tok[0].s;
      std::int64_t id = 0;
      const auto r = std::from_chars(s.data(), s.data() + s.size(), id);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size())
        throw ConfigError(at(tok[0].col), fmt::format("id '{}' is not a whole number", s), format_rule,
                          "the first column is the particle's integer id");
      if (id < 0)
        throw ConfigError(at(tok[0].col), fmt::format("id {} is negative", id), "particle ids are >= 0",
                          "renumber the particles from 0");
      if (const auto [it, fresh] = first_line.emplace(id, line_no); !fresh)
        throw ConfigError(at(tok[0].col), fmt::format("duplicate id {} (first at line {})", id, it->second),
                          "each particle has its own id", "renumber one of them");
      p.id = id;
    }
    double v[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (std::size_t c = 1; c < n; ++c) {
      std::string_view s = tok[c].s;
      if (s.size() > 1 && s[0] == '+') s.remove_prefix(1);
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v[c]);
      if (r.ec == std::errc::result_out_of_range)
        throw ConfigError(at(tok[c].col), fmt::format("{} '{}' is out of range", kColumn[c], tok[c].s),
                          format_rule, "give a value in SI units");
      if (r.ec != std::errc() || r.ptr != s.data() + s.size())
        throw ConfigError(at(tok[c].col), fmt::format("{} '{}' is not a number", kColumn[c], tok[c].s),
                          format_rule, "write a decimal number, e.g. 0.0125 or 1.25e-2");
      if (!std::isfinite(v[c]))
        throw ConfigError(at(tok[c].col), fmt::format("{} '{}' is not finite", kColumn[c], tok[c].s),
                          format_rule, "give a finite number");
    }
    p.x = {v[1], v[2], v[3]};
    p.v = n >= 7 ? Vec3{v[4], v[5], v[6]} : default_velocity;
    if (n == 8) {
      if (!(v[7] > 0))
        throw ConfigError(at(tok[7].col), fmt::format("diameter {} is not positive", v[7]),
                          "a diameter is a length > 0 in m", "give the particle's diameter in m");
      p.radius = 0.5 * v[7];
    }
    out.push_back(p);
  }
  if (out.empty())
    throw ConfigError(path, "the particle file has no particles", format_rule,
                      "add particle lines, or remove this insertion");
  return out;
}

// ---- from the config ----------------------------------------------------------------------------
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

  const char* region_name = "";
  switch (in.region_case()) {
    case cfg::Insertion::kLattice:
      s.region = InsertionSpec::Region::lattice;
      region_name = "lattice";
      break;
    case cfg::Insertion::kBox:
      s.region = InsertionSpec::Region::box;
      region_name = "box";
      break;
    case cfg::Insertion::kCylinder:
      s.region = InsertionSpec::Region::cylinder;
      region_name = "cylinder";
      break;
    case cfg::Insertion::kFile:
      s.region = InsertionSpec::Region::file;
      region_name = "file";
      break;
    case cfg::Insertion::REGION_NOT_SET:
      c.require(false, "insertion has no region", "an insertion names where the grains go",
                "add one of lattice { ... }, box { ... }, cylinder { ... }, file { path: ... }");
  }

  if (!s.is_random()) {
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

  switch (s.region) {
    case InsertionSpec::Region::lattice: {
      const auto& l = in.lattice();
      s.lattice = {from_cfg(l.origin_m()), l.spacing_m(), l.nx(), l.ny(), l.nz()};
      c.require(s.has_size, "insertion with a lattice has no size",
                "a lattice's grains take their diameter from size",
                "add size { monodisperse { diameter_m: ... } }");
      c.require(finite3(s.lattice.origin_m),
                fmt::format("insertion.lattice.origin_m is {}", vec_str(s.lattice.origin_m)),
                "a position is finite", "give the first centre in m");
      c.positive(s.lattice.spacing_m, "lattice.spacing_m",
                 "give the distance between neighbouring centres in m");
      c.require(s.lattice.nx > 0 && s.lattice.ny > 0 && s.lattice.nz > 0,
                fmt::format("insertion.lattice has nx, ny, nz = {}, {}, {}", s.lattice.nx, s.lattice.ny,
                            s.lattice.nz),
                "a lattice has at least one site along each axis", "set nx, ny and nz to 1 or more");
      c.require(s.lattice.spacing_m >= s.size.largest_diameter_m(),
                fmt::format("insertion.lattice.spacing_m ({}) is less than the largest diameter ({})",
                            s.lattice.spacing_m, s.size.largest_diameter_m()),
                "neighbouring lattice grains must not overlap: spacing >= diameter",
                fmt::format("set spacing_m to at least {}", s.size.largest_diameter_m()));
      c.require(s.count == 0 || s.count == s.total(),
                fmt::format("insertion.count is {} but the lattice has {} sites", s.count, s.total()),
                "a lattice inserts one grain per site (nx * ny * nz)", "remove count, or change nx, ny, nz");
      break;
    }
    case InsertionSpec::Region::box: {
      s.box = {from_cfg(in.box().min_m()), from_cfg(in.box().max_m())};
      c.require(finite3(s.box.min_m) && finite3(s.box.max_m),
                fmt::format("insertion.box is {} .. {}", vec_str(s.box.min_m), vec_str(s.box.max_m)),
                "a box's corners are finite", "give min_m and max_m in m");
      static constexpr const char* kAxis[] = {"x", "y", "z"};
      for (int a = 0; a < 3; ++a)
        c.require(s.box.max_m[a] > s.box.min_m[a],
                  fmt::format("insertion.box: max_m.{} ({}) is not above min_m.{} ({})", kAxis[a],
                              s.box.max_m[a], kAxis[a], s.box.min_m[a]),
                  "a box region has a positive extent along each axis",
                  "make max_m greater than min_m on every axis");
      break;
    }
    case InsertionSpec::Region::cylinder: {
      const auto& y = in.cylinder();
      s.cylinder = {from_cfg(y.base_centre_m()), y.radius_m(), y.height_m()};
      c.require(finite3(s.cylinder.base_centre_m),
                fmt::format("insertion.cylinder.base_centre_m is {}", vec_str(s.cylinder.base_centre_m)),
                "a position is finite", "give the centre of the cylinder's bottom in m");
      c.positive(s.cylinder.radius_m, "cylinder.radius_m", "give the region's radius in m");
      c.positive(s.cylinder.height_m, "cylinder.height_m", "give the region's height (along +z) in m");
      break;
    }
    case InsertionSpec::Region::file: {
      c.require(!in.file().path().empty(), "insertion.file.path is empty",
                "a file region reads a particle file",
                "give the file's path, relative to the scene file's folder");
      s.file.path = join_path(scene_dir, in.file().path());
      // An unreadable file is reported at the insertion; what is wrong inside it at path:line:col.
      {
        std::ifstream probe(s.file.path);
        if (!probe) {
          const int err = errno;
          c.require(false,
                    fmt::format("cannot open the particle file '{}': {}", s.file.path, std::strerror(err)),
                    "a file region's path is relative to the scene file's folder",
                    "check insertion.file.path and that the file exists");
        }
      }
      s.file.particles = read_particle_file(s.file.path, s.velocity_m_per_s);
      const bool has_diameters = s.file.particles.front().radius > 0;
      c.require(has_diameters || s.has_size,
                fmt::format("the particle file '{}' has no diameter column and the insertion has no size",
                            s.file.path),
                "file grains take their diameter from the 8th column, or else from size",
                "add size { monodisperse { diameter_m: ... } } or a diameter column");
      c.require(
          !(has_diameters && s.has_size),
          fmt::format("the particle file '{}' has a diameter column and the insertion also gives a size",
                      s.file.path),
          "size is not for a file with diameters (dem.proto): the file's diameters would be used",
          "remove size, or the diameter column");
      c.require(s.count == 0 || s.count == s.total(),
                fmt::format("insertion.count is {} but the file has {} particles", s.count, s.total()),
                "a file inserts each of its particles", "remove count");
      break;
    }
  }

  if (s.is_random()) {
    c.require(s.has_size, fmt::format("insertion with a {} region has no size", region_name),
              "random placement needs the grains' diameter", "add size { monodisperse { diameter_m: ... } }");
    c.require(s.count > 0, fmt::format("insertion.count is 0 for a {} region", region_name),
              "a random region inserts `count` grains", "set count to the number of grains to insert");
    const double d = s.size.largest_diameter_m();
    if (s.region == InsertionSpec::Region::box) {
      const Vec3 e = s.box.max_m - s.box.min_m;
      const double smallest = std::min({e.x, e.y, e.z});
      c.require(d <= smallest,
                fmt::format("the largest diameter ({}) does not fit the box (smallest side {})", d, smallest),
                "a grain lies fully inside its region", "enlarge the box or use smaller grains");
    } else {
      c.require(d <= 2 * s.cylinder.radius_m && d <= s.cylinder.height_m,
                fmt::format("the largest diameter ({}) does not fit the cylinder (radius {}, height {})", d,
                            s.cylinder.radius_m, s.cylinder.height_m),
                "a grain lies fully inside its region", "enlarge the cylinder or use smaller grains");
    }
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
  std::vector<NewParticle> out;
  out.reserve(spec_.total());
  if (spec_.region == InsertionSpec::Region::lattice) {
    const auto& l = spec_.lattice;
    for (std::uint32_t k = 0; k < l.nz; ++k)
      for (std::uint32_t j = 0; j < l.ny; ++j)
        for (std::uint32_t i = 0; i < l.nx; ++i) {
          NewParticle p;
          p.radius = 0.5 * spec_.size.sample_diameter(size_rng_);
          p.x = {l.origin_m.x + l.spacing_m * i, l.origin_m.y + l.spacing_m * j,
                 l.origin_m.z + l.spacing_m * k};
          p.v = spec_.velocity_m_per_s;
          out.push_back(p);
        }
  } else {
    out = spec_.file.particles;
    for (auto& p : out)
      if (p.radius == 0) p.radius = 0.5 * spec_.size.sample_diameter(size_rng_);
  }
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
      const std::string who = spec_.region == InsertionSpec::Region::lattice
                                  ? fmt::format("lattice site {}", n)
                                  : fmt::format("particle id {} of {}", p.id, spec_.file.path);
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
  const bool is_box = spec_.region == InsertionSpec::Region::box;
  const auto& b = spec_.box;
  const auto& cyl = spec_.cylinder;
  const Vec3 lo = is_box ? b.min_m : cyl.base_centre_m - Vec3{cyl.radius_m, cyl.radius_m, 0};
  const Vec3 hi = is_box ? b.max_m : cyl.base_centre_m + Vec3{cyl.radius_m, cyl.radius_m, cyl.height_m};
  const double r_max = 0.5 * spec_.size.largest_diameter_m();
  OverlapGrid grid(lo, hi, r_max, existing_x, existing_r, static_cast<std::size_t>(n));

  // A uniformly random centre for radius r inside the region, or false when rounding put it outside.
  const auto candidate = [&](double r, Vec3& x) {
    if (is_box) {
      x.x = place_rng_.uniform(b.min_m.x + r, b.max_m.x - r);
      x.y = place_rng_.uniform(b.min_m.y + r, b.max_m.y - r);
      x.z = place_rng_.uniform(b.min_m.z + r, b.max_m.z - r);
      return true;
    }
    // Uniform in the disk of radius R - r by rejection from the square (no sin/cos: libm differs).
    const double rho = cyl.radius_m - r;
    double u, v;
    do {
      u = 2.0 * place_rng_.uniform01() - 1.0;
      v = 2.0 * place_rng_.uniform01() - 1.0;
    } while (u * u + v * v > 1.0);
    x.x = cyl.base_centre_m.x + rho * u;
    x.y = cyl.base_centre_m.y + rho * v;
    x.z = place_rng_.uniform(cyl.base_centre_m.z + r, cyl.base_centre_m.z + cyl.height_m - r);
    const double dx = x.x - cyl.base_centre_m.x, dy = x.y - cyl.base_centre_m.y;
    return dx * dx + dy * dy <= rho * rho;
  };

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
      placed = candidate(r, x) && grid.overlap(x, r) == -1;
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
  for (std::size_t j = 0; j < existing_x.size(); ++j) {
    const Vec3& c = existing_x[j];
    bool in = c.z >= lo.z && c.z <= hi.z;
    if (is_box) {
      in = in && c.x >= lo.x && c.x <= hi.x && c.y >= lo.y && c.y <= hi.y;
    } else {
      const double dx = c.x - cyl.base_centre_m.x, dy = c.y - cyl.base_centre_m.y;
      in = in && dx * dx + dy * dy <= cyl.radius_m * cyl.radius_m;
    }
    if (in) solid += sphere_volume(2 * existing_r[j]);
  }
  const double fraction = solid / spec_.region_volume_m3();
  throw RunError(
      spec_.where,
      fmt::format("only {} of {} grains fit in the {} region: grain {} found no free place in {} tries; "
                  "the solid fraction reached is {:.3f}",
                  out.size(), n, is_box ? "box" : "cylinder", out.size() + 1, spec_.max_attempts, fraction),
      "random sequential addition of equal spheres stops near a solid fraction of 0.26 with 1000 tries per "
      "grain and 0.31 with 10000 (0.38 only with unlimited tries)",
      "enlarge the region or reduce count (or raise max_attempts, or insert continuously with rate_per_s so "
      "that grains settle between batches)");
}

std::uint64_t Inserter::fingerprint() const {
  std::uint64_t h = splitmix64(spec_.seed);
  h = splitmix64(h ^ spec_.total());
  h = splitmix64(h ^ static_cast<std::uint64_t>(spec_.region));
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
