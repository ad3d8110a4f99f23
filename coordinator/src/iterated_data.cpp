#include "iterated_data.hpp"

#include <algorithm>
#include <numeric>

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs::coord {

namespace {

std::vector<std::int64_t> ids_of(const FieldSet& out) {
  const Field* f = out.find("ids");
  if (!f || f->dtype != DType::i64 || f->components != 1) return {};
  return f->to_i64();
}

}  // namespace

IteratedData::IteratedData(const FieldSet& output, std::vector<DatumMeasure> measured, const std::string& where) {
  const std::vector<std::int64_t> ids = ids_of(output);
  order_ = order_for(output);
  sorted_ids_.resize(ids.size());
  for (std::size_t k = 0; k < order_.size(); ++k) sorted_ids_[k] = ids[order_[k]];
  for (std::size_t k = 1; k < sorted_ids_.size(); ++k)
    if (sorted_ids_[k] == sorted_ids_[k - 1])
      throw PeerError(where, fmt::format("the DEM output holds id {} twice", sorted_ids_[k]),
                      "particle data are matched by id", "give each particle its own id");
  for (const auto& f : output.fields) {
    if (f.dtype != DType::f64) continue;
    Segment s;
    s.name = f.name;
    s.offset = size_;
    s.components = f.components;
    s.count = f.count;
    s.per_particle = !ids.empty() && f.count == ids.size();
    size_ += f.values();
    segments_.push_back(std::move(s));
  }
  for (auto& m : measured) {
    const Field* f = output.find(m.name);
    if (!f)
      throw PeerError(where, fmt::format("the DEM output has no field '{}' to judge convergence on", m.name),
                      "coupling.implicit.data names fields of the DEM node's output",
                      "name a field the DEM node writes (its Configured report lists them)");
    if (f->dtype != DType::f64)
      throw PeerError(where, fmt::format("field '{}' is not f64", m.name), "the acceleration works on f64 data",
                      "name an f64 field");
    std::size_t seg = 0;
    while (segments_[seg].name != m.name) ++seg;
    measured_.push_back({std::move(m), seg});
  }
}

std::vector<std::size_t> IteratedData::order_for(const FieldSet& output) const {
  const std::vector<std::int64_t> ids = ids_of(output);
  std::vector<std::size_t> order(ids.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ids[a] < ids[b]; });
  return order;
}

bool IteratedData::same_layout(const FieldSet& output) const {
  const std::vector<std::int64_t> ids = ids_of(output);
  if (ids.size() != sorted_ids_.size()) return false;
  std::vector<std::int64_t> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  if (sorted != sorted_ids_) return false;
  std::size_t n = 0;
  for (const auto& f : output.fields)
    if (f.dtype == DType::f64) {
      if (n >= segments_.size() || f.name != segments_[n].name || f.count != segments_[n].count ||
          f.components != segments_[n].components)
        return false;
      ++n;
    }
  return n == segments_.size();
}

Eigen::VectorXd IteratedData::gather(const FieldSet& output) const {
  Eigen::VectorXd v(static_cast<Eigen::Index>(size_));
  const std::vector<std::size_t> order = order_for(output);
  for (const auto& s : segments_) {
    const std::vector<double> vals = output.find(s.name)->to_f64();
    const std::size_t c = s.components;
    for (std::size_t k = 0; k < s.count; ++k) {
      const std::size_t src = s.per_particle ? order[k] : k;
      for (std::size_t j = 0; j < c; ++j) v[static_cast<Eigen::Index>(s.offset + k * c + j)] = vals[src * c + j];
    }
  }
  return v;
}

FieldSet IteratedData::scatter(const FieldSet& base, const Eigen::VectorXd& v) const {
  FieldSet out = base;
  const std::vector<std::size_t> order = order_for(base);
  for (const auto& s : segments_) {
    const std::size_t c = s.components;
    std::vector<double> vals(s.count * c);
    for (std::size_t k = 0; k < s.count; ++k) {
      const std::size_t dst = s.per_particle ? order[k] : k;
      for (std::size_t j = 0; j < c; ++j) vals[dst * c + j] = v[static_cast<Eigen::Index>(s.offset + k * c + j)];
    }
    for (auto& f : out.fields)
      if (f.name == s.name) f.data = Buffer::copy_of(vals.data(), vals.size() * sizeof(double));
  }
  return out;
}

std::vector<DatumResidual> IteratedData::residuals(const Eigen::VectorXd& x, const Eigen::VectorXd& gx) const {
  std::vector<DatumResidual> out;
  for (const auto& [m, seg] : measured_) {
    const Segment& s = segments_[seg];
    const auto n = static_cast<Eigen::Index>(s.count * s.components);
    const auto off = static_cast<Eigen::Index>(s.offset);
    DatumResidual r;
    r.name = m.name;
    r.norm = (gx.segment(off, n) - x.segment(off, n)).norm();
    r.value_norm = gx.segment(off, n).norm();
    const bool abs_ok = m.abs_tolerance <= 0 || r.norm <= m.abs_tolerance;
    const bool rel_ok = m.rel_tolerance <= 0 || r.norm <= m.rel_tolerance * r.value_norm;
    r.converged = abs_ok && rel_ok;
    out.push_back(r);
  }
  return out;
}

std::string IteratedData::names() const {
  std::string s;
  for (const auto& [m, seg] : measured_) s += (s.empty() ? "" : ", ") + m.name;
  return s;
}

std::vector<std::string> default_iterated_data(const std::vector<std::string>& dem_writes, const FieldSet& dem_output) {
  const bool fluid_force = std::find(dem_writes.begin(), dem_writes.end(), "fluid_force") != dem_writes.end();
  const bool beta = std::find(dem_writes.begin(), dem_writes.end(), "drag_beta") != dem_writes.end();
  if (fluid_force) {
    std::vector<std::string> d{"fluid_force"};
    if (beta) d.push_back("drag_beta");
    return d;
  }
  std::vector<std::string> d;
  for (const auto& f : dem_output.fields)
    if (f.dtype == DType::f64) d.push_back(f.name);
  return d;
}

}  // namespace qs::coord
