#include "file_region.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string_view>
#include <unordered_map>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "no_fma.hpp"  // last: no fused multiply-adds from here on

namespace qs::dem {

bool FileRegion::own_diameters(double& lo, double& hi) const {
  bool from_size = false;
  for (const auto& q : particles_) {
    if (q.radius > 0) {
      lo = std::min(lo, 2 * q.radius);
      hi = std::max(hi, 2 * q.radius);
    } else {
      from_size = true;
    }
  }
  return from_size;
}

std::vector<NewParticle> FileRegion::grains(const SizeSpec& size, Rng& size_rng, const Vec3&) const {
  std::vector<NewParticle> out = particles_;
  for (auto& p : out)
    if (p.radius == 0) p.radius = 0.5 * size.sample_diameter(size_rng);
  return out;
}

std::string FileRegion::name_of(std::size_t, const NewParticle& p) const {
  return fmt::format("particle id {} of {}", p.id, path_);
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

}  // namespace qs::dem
