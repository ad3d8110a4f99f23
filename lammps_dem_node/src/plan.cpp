#include "plan.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <array>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>

#include "quicksand/closures/drag.hpp"
#include "quicksand/closures/hertz.hpp"
#include "quicksand/closures/restitution.hpp"
#include "quicksand/error.hpp"

namespace qs::lmp {
namespace fs = std::filesystem;

namespace {

// LAMMPS reads numbers from text: 17 significant digits round-trip a double.
std::string num(double x) { return fmt::format("{:.17g}", x); }

double rayleigh_time(double r, const MaterialPlan& m) {
  const double g = m.youngs_modulus / (2 * (1 + m.poisson_ratio));
  return M_PI * r * std::sqrt(m.density / g) / (0.1631 * m.poisson_ratio + 0.8766);
}

// The damping constant c of the Hertz law for restitution e (the mapping's, as dem_node's).
double damping_constant(cfg::RestitutionMapping mapping, double e) {
  if (mapping == cfg::EXACT) return closures::damping_for_restitution(1.5, e, true);
  return 2.0 * std::sqrt(5.0 / 6.0) * std::fabs(closures::tsuji_beta(e));
}

// E* and G* of two materials (dem_node's pair rules: Hertz, Mindlin).
double e_star(const MaterialPlan& a, const MaterialPlan& b) {
  return closures::hertz_effective_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
}
double g_star(const MaterialPlan& a, const MaterialPlan& b) {
  return 1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus +
                2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus);
}

class Builder {
 public:
  Builder(const cfg::LammpsSettings& s, const SourceMap& map, std::string dir) : s_(s), map_(map), dir_(std::move(dir)) {}

  Plan build(double window_s, std::uint32_t substeps, bool check_step) {
    materials();
    box();
    contact();
    insertion();
    step(window_s, substeps, check_step);
    walls();
    fluid();
    Plan& p = p_;
    if (s_.has_gravity()) {
      const auto& g = s_.gravity().acceleration_m_per_s2();
      p.gravity[0] = g.x(), p.gravity[1] = g.y(), p.gravity[2] = g.z();
    }
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t n = k == 0 ? s_.processors().x() : k == 1 ? s_.processors().y() : s_.processors().z();
      p.processors[k] = n;
    }
    p.dump = !s_.output().no_dump();
    p.echo = s_.output().echo_commands();
    p.untimed_steps = s_.output().untimed_steps();
    return p_;
  }

 private:
  [[noreturn]] void fail(const std::string& path, const std::string& what, const std::string& rule, const std::string& fix) const {
    throw ConfigError(map_.where(path), what, rule, fix);
  }

  int material_index(const std::string& name, const std::string& path) const {
    if (name.empty()) return 0;
    std::vector<std::string> names;
    for (std::size_t k = 0; k < p_.materials.size(); ++k) {
      if (p_.materials[k].name == name) return static_cast<int>(k);
      names.push_back(p_.materials[k].name);
    }
    const std::string near = nearest(name, names);
    fail(path, fmt::format("no material named '{}'", name), "a material is named in materials { name: ... }",
         near.empty() ? fmt::format("name one of: {}", fmt::join(names, ", ")) : fmt::format("did you mean '{}'?", near));
  }

  void materials() {
    if (s_.materials_size() == 0)
      fail("materials", "no materials", "lammps_dem_node needs the grains' material", "add materials { name: ... density_kg_per_m3: ... }");
    for (int k = 0; k < s_.materials_size(); ++k) {
      const auto& m = s_.materials(k);
      const std::string at = fmt::format("materials[{}]", k);
      MaterialPlan mp;
      mp.name = m.name().empty() ? fmt::format("material{}", k) : m.name();
      for (const auto& other : p_.materials)
        if (other.name == mp.name) fail(at + ".name", fmt::format("two materials are named '{}'", mp.name), "names are unique", "rename one");
      mp.density = m.density_kg_per_m3();
      mp.youngs_modulus = m.youngs_modulus_pa();
      mp.poisson_ratio = m.poisson_ratio();
      mp.restitution = m.restitution();
      mp.friction = m.friction();
      mp.rolling_friction = m.rolling_friction();
      if (!(mp.density > 0)) fail(at + ".density_kg_per_m3", "the density must be positive", "grains have mass", "set density_kg_per_m3");
      if (!(mp.youngs_modulus > 0)) fail(at + ".youngs_modulus_pa", "Young's modulus must be positive", "hertz/material needs E > 0", "set youngs_modulus_pa");
      if (!(mp.poisson_ratio >= 0 && mp.poisson_ratio < 0.5))
        fail(at + ".poisson_ratio", fmt::format("Poisson's ratio {} is outside [0, 0.5)", mp.poisson_ratio),
             "LAMMPS's hertz/material and Mindlin stiffness take 0 <= nu < 0.5", "set poisson_ratio");
      if (!(mp.restitution > 0 && mp.restitution <= 1))
        fail(at + ".restitution", fmt::format("restitution {} is outside (0, 1]", mp.restitution),
             "the damping is set from a restitution coefficient", "set restitution (0.5 for sand)");
      if (!(mp.friction >= 0)) fail(at + ".friction", "friction must be >= 0", "a Coulomb coefficient", "set friction");
      if (!(mp.rolling_friction >= 0)) fail(at + ".rolling_friction", "rolling_friction must be >= 0", "a rolling coefficient", "set it");
      p_.materials.push_back(mp);
    }
  }

  void box() {
    if (!s_.has_box_min_m() || !s_.has_box_max_m())
      fail("box_min_m", "no simulation box", "LAMMPS simulates grains inside a box with fixed boundaries (grains leaving it are lost)",
           "set box_min_m { x: .. y: .. z: .. } and box_max_m { ... } around the walls");
    const auto& a = s_.box_min_m();
    const auto& b = s_.box_max_m();
    p_.box_lo[0] = a.x(), p_.box_lo[1] = a.y(), p_.box_lo[2] = a.z();
    p_.box_hi[0] = b.x(), p_.box_hi[1] = b.y(), p_.box_hi[2] = b.z();
    for (int k = 0; k < 3; ++k)
      if (!(p_.box_hi[k] > p_.box_lo[k]))
        fail("box_max_m", fmt::format("the box is empty along {}", "xyz"[k]), "box_max_m exceeds box_min_m in every direction", "widen the box");
  }

  void contact() {
    const auto& c = s_.contact();
    if (c.normal().model_case() != cfg::NormalModel::kHertz)
      fail("contact.normal", "no normal contact model", "lammps_dem_node runs pair_style granular with hertz/material",
           "set contact { normal { hertz {} } tangential { mindlin {} } }");
    if (c.tangential().model_case() == cfg::TangentialModel::MODEL_NOT_SET)
      fail("contact.tangential", "no tangential contact model", "pair_style granular needs one (mindlin, or none for frictionless grains)",
           "set tangential { mindlin {} } or tangential { none {} }");
    mapping_ = c.normal().hertz().restitution_mapping();
    mindlin_ = c.tangential().model_case() == cfg::TangentialModel::kMindlin;
    sds_ = c.rolling().model_case() == cfg::RollingModel::kSds;
    if (sds_) {
      if (!(c.rolling().sds().stiffness_n_per_m() > 0))
        fail("contact.rolling.sds.stiffness_n_per_m", "the sds rolling stiffness must be positive", "LAMMPS's rolling sds k_roll", "set it");
      if (!(c.rolling().sds().damping_n_s_per_m() >= 0))
        fail("contact.rolling.sds.damping_n_s_per_m", "the sds rolling damping must be >= 0", "LAMMPS's rolling sds gamma_roll", "set it");
    }
    for (int k = 0; k < s_.materials_size(); ++k)
      if (!sds_ && s_.materials(k).rolling_friction() > 0)
        fail(fmt::format("materials[{}].rolling_friction", k), "rolling_friction is set but no rolling model is",
             "the coefficient is the cap of LAMMPS's rolling sds", "add contact.rolling { sds { ... } }, or remove it");
    if (!mindlin_)
      for (int k = 0; k < s_.materials_size(); ++k)
        if (s_.materials(k).friction() > 0)
          fail(fmt::format("materials[{}].friction", k), "friction is set but the tangential model is none",
               "tangential none is frictionless", "use tangential { mindlin {} }, or remove friction");
  }

  // The contact keywords after the normal model, for a pair of materials (a pair or a wall).
  std::string law_of(const MaterialPlan& a, const MaterialPlan& b) const {
    const double es = e_star(a, b), gs = g_star(a, b);
    const double mu = std::min(a.friction, b.friction);
    std::string out = " tangential ";
    // Mindlin with k_t = 8 G* given (LAMMPS multiplies it by the contact radius); its damping is
    // x_gamma_t times the normal one: sqrt(4 G*/E*) reproduces dem_node's sqrt(S_t m*) scaling.
    if (mindlin_)
      out += fmt::format("mindlin {} {} {}", num(8 * gs), num(std::sqrt(4 * gs / es)), num(mu));
    else
      out += "linear_nohistory 0 0";
    if (sds_) {
      const auto& r = s_.contact().rolling().sds();
      out += fmt::format(" rolling sds {} {} {}", num(r.stiffness_n_per_m()), num(r.damping_n_s_per_m()),
                         num(std::min(a.rolling_friction, b.rolling_friction)));
    }
    out += " damping tsuji limit_damping";
    return out;
  }

  double coefficient_for(double e, const std::string& path) const {
    const double c = damping_constant(mapping_, e);
    try {
      return lammps_tsuji_coefficient(c);
    } catch (const std::domain_error&) {
      fail(path, fmt::format("restitution {} needs more damping than LAMMPS's tsuji fit reaches", e),
           fmt::format("the damping constant {:.4g} is above {:.4g}, the largest LAMMPS's polynomial gives", c,
                       lammps_tsuji_alpha(0.0) / std::sqrt(1.5)),
           "use a larger restitution");
    }
  }

  void insertion() {
    if (s_.insertion_size() == 0)
      fail("insertion", "no grains", "lammps_dem_node creates its grains from insertion { ... }", "add insertion { size {...} lattice {...} }");
    double dmin = INFINITY, dmax = 0;
    for (int k = 0; k < s_.insertion_size(); ++k) {
      const auto& in = s_.insertion(k);
      const std::string at = fmt::format("insertion[{}]", k);
      InsertPlan ip;
      const int type = material_index(in.material(), at + ".material") + 1;
      if (k == 0) p_.grain_material = type - 1;
      else if (type - 1 != p_.grain_material)
        fail(at + ".material", "a second grain material",
             "lammps_dem_node gives the grains one material (LAMMPS's mixing of two grain materials is not dem_node's)",
             "use one material for the grains (walls may have their own)");
      double d = 0;
      if (in.size().kind_case() == cfg::SizeDistribution::kMonodisperse) {
        d = in.size().monodisperse().diameter_m();
        if (!(d > 0)) fail(at + ".size.monodisperse.diameter_m", "the diameter must be positive", "grains have a size", "set diameter_m");
      } else if (in.region_case() != cfg::Insertion::kFile) {
        fail(at + ".size", "no size", "lattice and box insertions take size { monodisperse { diameter_m: ... } }", "add it");
      }
      const auto& v = in.velocity_m_per_s();
      auto grain = [&](double id, double x, double y, double z, double diameter) {
        GrainPlan g;
        g.id = static_cast<std::int64_t>(id);
        g.type = type;
        g.x[0] = x, g.x[1] = y, g.x[2] = z;
        g.v[0] = v.x(), g.v[1] = v.y(), g.v[2] = v.z();
        g.diameter = diameter;
        // LAMMPS keeps an atom by its centre: a grain pressing into a wall at the box's face is in.
        for (int c = 0; c < 3; ++c)
          if (!(g.x[c] >= p_.box_lo[c] && g.x[c] < p_.box_hi[c]))
            fail(at, fmt::format("a grain at ({:.6g}, {:.6g}, {:.6g}) is not inside the box", x, y, z),
                 "grains start with their centres inside the simulation box", "move the insertion or widen box_min_m/box_max_m");
        ip.grains.push_back(g);
        dmin = std::min(dmin, diameter), dmax = std::max(dmax, diameter);
      };
      switch (in.region_case()) {
        case cfg::Insertion::kLattice: {
          const auto& l = in.lattice();
          if (l.nx() == 0 || l.ny() == 0 || l.nz() == 0 || !(l.spacing_m() > 0))
            fail(at + ".lattice", "an empty lattice", "nx, ny, nz >= 1 and spacing_m > 0", "set them");
          for (std::uint32_t kz = 0; kz < l.nz(); ++kz)
            for (std::uint32_t j = 0; j < l.ny(); ++j)
              for (std::uint32_t i = 0; i < l.nx(); ++i)
                grain(0, l.origin_m().x() + l.spacing_m() * i, l.origin_m().y() + l.spacing_m() * j,
                      l.origin_m().z() + l.spacing_m() * kz, d);
          break;
        }
        case cfg::Insertion::kFile: {
          // dem_node's particle file: id x y z [vx vy vz [diameter]] per line (SI, '#' comments),
          // the same number of columns on every line, ids positive and unique.
          const fs::path path = fs::path(in.file().path()).is_absolute() ? fs::path(in.file().path()) : fs::path(dir_) / in.file().path();
          std::ifstream f(path);
          if (!f) fail(at + ".file.path", fmt::format("cannot read {}", path.string()), "a file of id x y z [vx vy vz [diameter]] lines", "check the path");
          std::string line;
          int lineno = 0;
          std::size_t columns = 0;
          while (std::getline(f, line)) {
            ++lineno;
            const auto hash = line.find('#');
            if (hash != std::string::npos) line.resize(hash);
            std::istringstream ls(line);
            std::vector<double> vals;
            std::string word;
            while (ls >> word) {
              char* end = nullptr;
              const double x = std::strtod(word.c_str(), &end);
              if (*end != '\0')
                throw ConfigError(fmt::format("{}:{}:{}", path.string(), lineno, line.find(word) + 1), fmt::format("'{}' is not a number", word),
                                  "lines hold id x y z [vx vy vz [diameter]] in SI units", "fix the line");
              vals.push_back(x);
            }
            if (vals.empty()) continue;
            const auto where = fmt::format("{}:{}:1", path.string(), lineno);
            if (vals.size() != 4 && vals.size() != 7 && vals.size() != 8)
              throw ConfigError(where, fmt::format("{} columns on a particle line", vals.size()),
                                "lines hold id x y z [vx vy vz [diameter]]", "write 4, 7 or 8 columns");
            if (columns == 0) columns = vals.size();
            if (vals.size() != columns)
              throw ConfigError(where, fmt::format("{} columns, the first line had {}", vals.size(), columns), "every line has the same columns",
                                "fix the line");
            const double id = vals[0];
            if (!(id >= 1 && id <= 2147483647.0 && id == std::floor(id)))
              throw ConfigError(where, fmt::format("id {} is not a whole number from 1 to 2^31 - 1", id), "LAMMPS's ids are 32-bit",
                                "renumber the grains");
            const double dd = vals.size() == 8 ? vals[7] : d;
            if (!(dd > 0))
              throw ConfigError(where, "no positive diameter", "a line without a diameter takes the insertion's size",
                                "add a diameter column or size { monodisperse {...} }");
            grain(vals[0], vals[1], vals[2], vals[3], dd);
            if (vals.size() >= 7) {
              GrainPlan& g = ip.grains.back();
              g.v[0] = vals[4], g.v[1] = vals[5], g.v[2] = vals[6];
            }
          }
          break;
        }
        case cfg::Insertion::kBox: {
          // LAMMPS 2021's create_atoms random has no overlap check: the node draws the places
          // (uniform in the box, a place overlapping an earlier grain drawn again), then creates
          // them as it creates a lattice's. Same seed, same places.
          const auto& b = in.box();
          if (in.count() == 0) fail(at + ".count", "no count", "a box insertion places count grains at random", "set count");
          const double lo[3] = {b.min_m().x() + 0.5 * d, b.min_m().y() + 0.5 * d, b.min_m().z() + 0.5 * d};
          const double hi[3] = {b.max_m().x() - 0.5 * d, b.max_m().y() - 0.5 * d, b.max_m().z() - 0.5 * d};
          for (int c = 0; c < 3; ++c)
            if (!(hi[c] >= lo[c]))
              fail(at + ".box", "the insertion box is narrower than a grain", "grains are placed whole inside the box", "widen it");
          std::vector<const GrainPlan*> placed;
          for (const auto& prev : p_.inserts)
            for (const auto& g : prev.grains) placed.push_back(&g);
          std::mt19937_64 rng(in.seed());
          std::uniform_real_distribution<double> u01(0.0, 1.0);
          const std::uint32_t tries = in.max_attempts() > 0 ? in.max_attempts() : 1000;
          // Earlier grains and this insertion's, in a hash of cells of the largest diameter.
          const double cell = std::max(d, dmax > 0 ? dmax : d);
          std::map<std::array<std::int64_t, 3>, std::vector<std::array<double, 4>>> hash;
          auto key = [&](const double* x) {
            return std::array<std::int64_t, 3>{static_cast<std::int64_t>(std::floor(x[0] / cell)),
                                               static_cast<std::int64_t>(std::floor(x[1] / cell)),
                                               static_cast<std::int64_t>(std::floor(x[2] / cell))};
          };
          for (const GrainPlan* g : placed) hash[key(g->x)].push_back({g->x[0], g->x[1], g->x[2], 0.5 * g->diameter});
          for (std::uint64_t n = 0; n < in.count(); ++n) {
            bool ok = false;
            double x[3];
            for (std::uint32_t t = 0; t < tries && !ok; ++t) {
              for (int c = 0; c < 3; ++c) x[c] = lo[c] + (hi[c] - lo[c]) * u01(rng);
              ok = true;
              const auto k0 = key(x);
              for (int dx = -1; dx <= 1 && ok; ++dx)
                for (int dy = -1; dy <= 1 && ok; ++dy)
                  for (int dz = -1; dz <= 1 && ok; ++dz) {
                    const auto it = hash.find({k0[0] + dx, k0[1] + dy, k0[2] + dz});
                    if (it == hash.end()) continue;
                    for (const auto& q : it->second) {
                      const double ex = x[0] - q[0], ey = x[1] - q[1], ez = x[2] - q[2], rr = 0.5 * d + q[3];
                      if (ex * ex + ey * ey + ez * ez < rr * rr) {
                        ok = false;
                        break;
                      }
                    }
                  }
            }
            if (!ok)
              fail(at + ".count", fmt::format("placed {} of {} grains in {} tries each", n, in.count(), tries),
                   "grains are placed without overlap", "enlarge the box, lower count or raise max_attempts");
            grain(0, x[0], x[1], x[2], d);
            hash[key(x)].push_back({x[0], x[1], x[2], 0.5 * d});
          }
          break;
        }
        default:
          fail(at, "no region", "an insertion has a lattice, box or file", "add one");
      }
      // Ids: a file's own; the others the next free ones, in order (dem_node's rule).
      for (auto& g : ip.grains) {
        if (g.id == 0) g.id = ++next_id_;
        else next_id_ = std::max(next_id_, g.id);
        if (!ids_.insert(g.id).second)
          fail(at, fmt::format("grain id {} twice", g.id), "ids are unique across insertions", "renumber the grains");
      }
      p_.grains += ip.grains.size();
      p_.inserts.push_back(std::move(ip));
    }
    p_.smallest_diameter = dmin, p_.largest_diameter = dmax;
  }

  void step(double window_s, std::uint32_t substeps, bool check_step) {
    const MaterialPlan& m = p_.materials[static_cast<std::size_t>(p_.grain_material)];
    p_.rayleigh_s = rayleigh_time(0.5 * p_.smallest_diameter, m);
    const double frac = s_.time_step().max_rayleigh_fraction() > 0 ? s_.time_step().max_rayleigh_fraction() : 0.5;
    const double pf = s_.time_step().rayleigh_fraction() > 0 ? s_.time_step().rayleigh_fraction() : 0.2;
    p_.step_limit_s = frac * p_.rayleigh_s;
    p_.preferred_step_s = pf * p_.rayleigh_s;
    p_.substeps = substeps > 0 ? substeps : 100;
    p_.window_s = window_s > 0 ? window_s : p_.preferred_step_s * p_.substeps;
    p_.dt = p_.window_s / p_.substeps;
    // Hertz contact time of two equal smallest grains at 1 m/s (Johnson 1985).
    const double r = 0.5 * p_.smallest_diameter;
    const double mass = m.density * 4.0 / 3.0 * M_PI * r * r * r;
    const double ms = 0.5 * mass, rs = 0.5 * r, es = e_star(m, m);
    p_.contact_time_s = 2.87 * std::pow(ms * ms / (rs * es * es * 1.0), 0.2);
    if (check_step && p_.dt > p_.step_limit_s)
      throw ConfigError(map_.where("time_step"),
                        fmt::format("the DEM step {:.4g} s (window {:.4g} s / {} sub-steps) is {:.3g} times the Rayleigh time {:.4g} s",
                                    p_.dt, p_.window_s, p_.substeps, p_.dt / p_.rayleigh_s, p_.rayleigh_s),
                        fmt::format("the step must not exceed {:.3g} of it (time_step.max_rayleigh_fraction)", frac),
                        fmt::format("use a window of at most {:.4g} s or more sub-steps", p_.step_limit_s * p_.substeps));
    const double skin = s_.neighbor().skin_m() > 0 ? s_.neighbor().skin_m() : 0.25 * p_.largest_diameter;
    const MaterialPlan& g = p_.materials[static_cast<std::size_t>(p_.grain_material)];
    const double coeff = coefficient_for(g.restitution, fmt::format("materials[{}].restitution", p_.grain_material));
    p_.model = {
        "pair_style granular",
        fmt::format("pair_coeff * * hertz/material {} {} {}{}", num(g.youngs_modulus), num(coeff), num(g.poisson_ratio),
                    law_of(g, g)),
        "comm_modify vel yes",
        fmt::format("neighbor {} bin", num(skin)),
        neigh_modify(skin),
        fmt::format("timestep {}", num(p_.dt)),
        "thermo_modify lost ignore flush no",
        "thermo 0",
    };
    p_.lines.push_back(fmt::format("lammps: pair_style granular, hertz/material, {} tangential, {} rolling, damping tsuji (limit_damping)",
                                   mindlin_ ? "mindlin" : "no", sds_ ? "sds" : "no"));
    p_.lines.push_back(fmt::format(
        "lammps grains {}: E* {:.4g} Pa, G* {:.4g} Pa, restitution {} (realised {:.4f}; tsuji coefficient {:.6g}), friction {}",
        g.name, e_star(g, g), g_star(g, g), g.restitution,
        closures::restitution_of_damping(1.5, damping_constant(mapping_, g.restitution), true), coeff, g.friction));
    p_.lines.push_back(fmt::format("lammps step {:.4g} s = {:.3g} x Rayleigh time {:.4g} s (limit {:.4g} s; preferred step {:.4g} s); "
                                   "contact time {:.4g} s ({:.0f} steps)",
                                   p_.dt, p_.dt / p_.rayleigh_s, p_.rayleigh_s, p_.step_limit_s, p_.preferred_step_s,
                                   p_.contact_time_s, p_.contact_time_s / p_.dt));
    p_.lines.push_back(fmt::format("lammps grains: {} ({} insertion(s)), diameters {:.4g} .. {:.4g} m, neighbour skin {:.4g} m", p_.grains,
                                   p_.inserts.size(), p_.smallest_diameter, p_.largest_diameter, skin));
  }

  // LAMMPS bins the box at half the neighbour cutoff (d_max + skin). A few grains in a large box
  // (a settling column: one 20 um grain in 10 x 10 x 50 mm) then make billions of bins, which
  // every neighbour build walks (measured: 20 s for the Stokes twin's first `run 0`). The bins
  // are widened so that there are at most max(8 per grain, 1e5); the neighbour lists hold the
  // same pairs, and a dense bed keeps LAMMPS's own bins.
  std::string neigh_modify(double skin) const {
    const double cutoff_bin = 0.5 * (p_.largest_diameter + skin);
    const double volume = (p_.box_hi[0] - p_.box_lo[0]) * (p_.box_hi[1] - p_.box_lo[1]) * (p_.box_hi[2] - p_.box_lo[2]);
    const double max_bins = std::max(8.0 * static_cast<double>(p_.grains), 1e5);
    const double wide = std::cbrt(volume / max_bins);
    if (wide <= cutoff_bin) return "neigh_modify delay 0 every 1 check yes";
    return fmt::format("neigh_modify delay 0 every 1 check yes binsize {}", num(wide));
  }

  void walls() {
    const MaterialPlan& g = p_.materials[static_cast<std::size_t>(p_.grain_material)];
    for (int k = 0; k < s_.walls_size(); ++k) {
      const auto& w = s_.walls(k);
      const std::string at = fmt::format("walls[{}]", k);
      const std::string name = w.name().empty() ? fmt::format("wall{}", k) : w.name();
      for (const auto& n : p_.wall_names)
        if (n == name) fail(at + ".name", fmt::format("two walls are named '{}'", name), "names are unique", "rename one");
      p_.wall_names.push_back(name);
      const MaterialPlan& m = p_.materials[static_cast<std::size_t>(material_index(w.material(), at + ".material"))];
      const double es = e_star(g, m);
      const double coeff = coefficient_for(std::min(g.restitution, m.restitution), at + ".material");
      // LAMMPS 2021's wall takes one (E, nu) and uses 4/3 E / (2 (1 - nu)) (fix_wall_gran.cpp), not
      // the pair's E*: E = 2 (1 - nu) E* gives the Hertz stiffness 4/3 E* of this grain-wall pair.
      const double nu = g.poisson_ratio;
      const std::string law = fmt::format("granular hertz/material {} {} {}{}", num(2 * (1 - nu) * es), num(coeff), num(nu), law_of(g, m));
      const std::string fix = fmt::format("qswall{}", k);
      if (w.shape_case() == cfg::Wall::kPlane) {
        const auto& pl = w.plane();
        const double n[3] = {pl.normal().x(), pl.normal().y(), pl.normal().z()};
        int axis = -1;
        for (int c = 0; c < 3; ++c)
          if (n[c] != 0) axis = axis < 0 ? c : 3;
        if (axis < 0 || axis == 3)
          fail(at + ".plane.normal", "the plane's normal is not along x, y or z",
               "LAMMPS's fix wall/gran planes are xplane, yplane and zplane", "turn the scene so the wall is normal to an axis");
        const double sign = n[axis] > 0 ? 1.0 : -1.0;
        const double pos = axis == 0 ? pl.point_m().x() : axis == 1 ? pl.point_m().y() : pl.point_m().z();
        if (!(pos >= p_.box_lo[axis] && pos <= p_.box_hi[axis]))
          fail(at + ".plane.point_m", "the wall is outside the box", "walls are inside the simulation box", "widen the box");
        if (w.has_servo()) {
          const auto& sv = w.servo();
          if (p_.servo.on) fail(at + ".servo", "a second servo wall", "lammps_dem_node moves one plate", "keep one");
          if (!(sv.mass_kg() > 0)) fail(at + ".servo.mass_kg", "the plate's mass must be positive", "the plate is a body the node integrates", "set mass_kg");
          if (!(sv.area_m2() > 0)) fail(at + ".servo.area_m2", "the plate's area must be positive", "the pressure acts on it", "set area_m2");
          if (!(sv.damping_n_s_per_m() >= 0)) fail(at + ".servo.damping_n_s_per_m", "the damping must be >= 0", "a damper", "set it");
          ServoPlan& s = p_.servo;
          s.on = true, s.wall = name, s.fix_id = fix, s.axis = axis, s.sign = sign, s.position0 = pos;
          s.pressure = sv.pressure_pa(), s.step_pressure = sv.step_pressure_pa(), s.step_at = sv.step_at_s(), s.start = sv.start_s();
          s.area = sv.area_m2(), s.mass = sv.mass_kg(), s.damping = sv.damping_n_s_per_m();
          // The region is written by the engine at each build (at the plate's position then).
          p_.walls.push_back(fmt::format("SERVO {}", law));
        } else {
          const char* style = axis == 0 ? "xplane" : axis == 1 ? "yplane" : "zplane";
          p_.walls.push_back(fmt::format("fix {} all wall/gran {} {} {} {}", fix, law, style, sign > 0 ? num(pos) : "NULL",
                                         sign > 0 ? "NULL" : num(pos)));
        }
        p_.lines.push_back(fmt::format("lammps wall {}: {} plane at {} = {:.6g} m{}, E* {:.4g} Pa", name, sign > 0 ? "+" : "-", "xyz"[axis], pos,
                                       w.has_servo() ? " (servo plate)" : "", es));
      } else if (w.shape_case() == cfg::Wall::kCylinder) {
        const auto& c = w.cylinder();
        if (c.axis().x() != 0 || c.axis().y() != 0 || c.axis().z() < 0)
          fail(at + ".cylinder.axis", "the cylinder's axis is not +z", "LAMMPS's fix wall/gran zcylinder is about z", "use axis { z: 1 }");
        if (c.base_centre_m().x() != 0 || c.base_centre_m().y() != 0)
          fail(at + ".cylinder.base_centre_m", "the cylinder's axis is not x = y = 0", "LAMMPS's zcylinder is centred on the z axis",
               "put the scene's axis at x = y = 0");
        if (!(c.radius_m() > 0)) fail(at + ".cylinder.radius_m", "the radius must be positive", "a container", "set radius_m");
        if (w.has_servo()) fail(at + ".servo", "a servo on a cylinder", "only a plane plate moves", "remove servo");
        p_.walls.push_back(fmt::format("fix {} all wall/gran {} zcylinder {}", fix, law, num(c.radius_m())));
        p_.lines.push_back(fmt::format("lammps wall {}: cylinder about z, radius {:.6g} m, E* {:.4g} Pa", name, c.radius_m(), es));
      } else {
        fail(at, "a wall without a shape", "lammps_dem_node's walls are plane or cylinder", "add plane { ... } or cylinder { ... }");
      }
    }
  }

  void fluid() {
    const auto& ff = s_.fluid_forces();
    if (ff.drag().law_case() == cfg::DragModel::LAW_NOT_SET) {
      if (ff.added_mass_coefficient() != 0)
        fail("fluid_forces.added_mass_coefficient", "an added mass without a drag law", "fluid forces come with a drag law", "add drag { ... }");
      return;
    }
    p_.fluid = true;
    p_.drag_law = ff.drag().GetDescriptor()->FindFieldByNumber(static_cast<int>(ff.drag().law_case()))->name();
    const auto law = closures::make_drag_law(p_.drag_law);
    if (!law) fail("fluid_forces.drag", fmt::format("no drag law {}", p_.drag_law), "the closures library lists the laws", "pick one");
    p_.model_a = law->form() == closures::DragForm::model_a;
    p_.added_mass_coefficient = ff.added_mass_coefficient();
    if (!(p_.added_mass_coefficient >= 0))
      fail("fluid_forces.added_mass_coefficient", "the added-mass coefficient must be >= 0", "C_m of C_m rho V (du/dt - dv/dt)", "set 0.5 or 0");
    p_.lines.push_back(fmt::format("lammps fluid forces: drag {} ({}), added mass C_m {}, through fix external pf/callback", p_.drag_law,
                                   p_.model_a ? "MODEL_A" : "MODEL_B", p_.added_mass_coefficient));
  }

  const cfg::LammpsSettings& s_;
  const SourceMap& map_;
  std::string dir_;
  Plan p_;
  cfg::RestitutionMapping mapping_ = cfg::RESTITUTION_MAPPING_UNSPECIFIED;
  bool mindlin_ = false, sds_ = false;
  std::int64_t next_id_ = 0;
  std::set<std::int64_t> ids_;
};

}  // namespace

double lammps_tsuji_alpha(double e) {
  // LAMMPS's fit (pair_granular.cpp, fix_wall_gran.cpp), evaluated as it does (powers of e).
  return 1.2728 - 4.2783 * e + 11.087 * std::pow(e, 2) - 22.348 * std::pow(e, 3) + 27.467 * std::pow(e, 4) -
         18.022 * std::pow(e, 5) + 4.8218 * std::pow(e, 6);
}

double lammps_tsuji_coefficient(double c) {
  const double alpha = c * std::sqrt(1.5);
  // P falls monotonically from 1.2728 at 0 to 3e-4 at 1 (checked on a fine grid in lammps_plan_test).
  if (alpha > lammps_tsuji_alpha(0.0)) throw std::domain_error("beyond the fit");
  if (alpha <= lammps_tsuji_alpha(1.0)) return 1.0;
  double lo = 0, hi = 1;
  for (int k = 0; k < 200 && hi - lo > 1e-16; ++k) {
    const double mid = 0.5 * (lo + hi);
    (lammps_tsuji_alpha(mid) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Plan make_plan(const cfg::LammpsSettings& s, const SourceMap& map, const std::string& scene_dir, double window_s,
               std::uint32_t substeps, bool check_step) {
  return Builder(s, map, scene_dir).build(window_s, substeps, check_step);
}

}  // namespace qs::lmp
