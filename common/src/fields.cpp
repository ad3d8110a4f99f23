#include "quicksand/fields.hpp"

#include <bit>
#include <cstring>

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs {

static_assert(std::endian::native == std::endian::little,
              "the wire format is little-endian; a big-endian port must swap bytes here");

std::vector<double> Field::to_f64() const {
  QS_ASSERT(dtype == DType::f64 && data.size() == values() * sizeof(double));
  std::vector<double> v(values());
  if (!v.empty()) std::memcpy(v.data(), data.data(), data.size());
  return v;
}

std::vector<std::int64_t> Field::to_i64() const {
  QS_ASSERT(dtype == DType::i64 && data.size() == values() * sizeof(std::int64_t));
  std::vector<std::int64_t> v(values());
  if (!v.empty()) std::memcpy(v.data(), data.data(), data.size());
  return v;
}

double Field::f64_at(std::size_t i) const {
  QS_ASSERT(i < values());
  if (dtype == DType::f64) {
    double d;
    std::memcpy(&d, data.data() + i * 8, 8);
    return d;
  }
  std::int64_t x;
  std::memcpy(&x, data.data() + i * 8, 8);
  return static_cast<double>(x);
}

const Field* FieldSet::find(const std::string& name) const {
  for (const auto& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

void FieldSet::add_f64(std::string name, std::span<const double> values, std::uint32_t components) {
  QS_ASSERT(components > 0 && values.size() % components == 0);
  fields.push_back(Field{std::move(name), DType::f64, components, values.size() / components,
                         Buffer::copy_of(values.data(), values.size_bytes())});
}

void FieldSet::add_i64(std::string name, std::span<const std::int64_t> values, std::uint32_t components) {
  QS_ASSERT(components > 0 && values.size() % components == 0);
  fields.push_back(Field{std::move(name), DType::i64, components, values.size() / components,
                         Buffer::copy_of(values.data(), values.size_bytes())});
}

std::size_t FieldSet::f64_size() const {
  std::size_t n = 0;
  for (const auto& f : fields)
    if (f.dtype == DType::f64) n += f.values();
  return n;
}

std::vector<double> FieldSet::flatten_f64() const {
  std::vector<double> out(f64_size());
  std::size_t at = 0;
  for (const auto& f : fields) {
    if (f.dtype != DType::f64) continue;
    if (f.values()) std::memcpy(out.data() + at, f.data.data(), f.values() * sizeof(double));
    at += f.values();
  }
  return out;
}

FieldSet FieldSet::with_f64(std::span<const double> values) const {
  QS_ASSERT(values.size() == f64_size());
  FieldSet out = *this;
  std::size_t at = 0;
  for (auto& f : out.fields) {
    if (f.dtype != DType::f64) continue;
    f.data = Buffer::copy_of(values.data() + at, f.values() * sizeof(double));
    at += f.values();
  }
  return out;
}

std::optional<FieldDifference> first_difference(const FieldSet& a, const FieldSet& b) {
  auto layout = [](std::string detail) {
    FieldDifference d;
    d.field = "<layout>";
    d.detail = std::move(detail);
    return d;
  };
  if (a.fields.size() != b.fields.size())
    return layout(fmt::format("{} fields against {}", a.fields.size(), b.fields.size()));
  if (a.kind != b.kind) return layout("the field-set kinds differ");
  if (a.grid.has_value() != b.grid.has_value() ||
      (a.grid && (std::memcmp(a.grid->origin_m.data(), b.grid->origin_m.data(), 24) != 0 ||
                  std::memcmp(a.grid->spacing_m.data(), b.grid->spacing_m.data(), 24) != 0 ||
                  a.grid->dims != b.grid->dims)))
    return layout("the grids differ");
  if (std::memcmp(&a.t_s, &b.t_s, sizeof(double)) != 0) {
    FieldDifference d;
    d.field = "<time>";
    d.a = a.t_s;
    d.b = b.t_s;
    d.detail = fmt::format("t = {:.17g} against {:.17g}", a.t_s, b.t_s);
    return d;
  }
  for (std::size_t k = 0; k < a.fields.size(); ++k) {
    const Field& fa = a.fields[k];
    const Field& fb = b.fields[k];
    if (fa.name != fb.name || fa.dtype != fb.dtype || fa.components != fb.components || fa.count != fb.count)
      return layout(fmt::format("field {} is '{}' x{} [{}] against '{}' x{} [{}]", k, fa.name, fa.components,
                                fa.count, fb.name, fb.components, fb.count));
    const std::size_t n = fa.values();
    if (n == 0 || std::memcmp(fa.data.data(), fb.data.data(), n * 8) == 0) continue;
    for (std::size_t i = 0; i < n; ++i) {
      if (std::memcmp(fa.data.data() + i * 8, fb.data.data() + i * 8, 8) == 0) continue;
      FieldDifference d;
      d.field = fa.name;
      d.index = i;
      d.a = fa.f64_at(i);
      d.b = fb.f64_at(i);
      const std::size_t item = i / fa.components, comp = i % fa.components;
      d.detail = fmt::format("{}[{}]{} = {:.17g} against {:.17g} (difference {:.3g})", fa.name, item,
                             fa.components > 1 ? fmt::format(".{}", comp) : "", d.a, d.b, d.a - d.b);
      return d;
    }
  }
  return std::nullopt;
}

}  // namespace qs
