// FieldSet: the solver-side view of exchanged data (docs/protocol.md §5). Named, packed arrays of
// double or int64, structure of arrays. Solvers build and read these; they never see protobuf.
// The well-known names of PARTICLE_STATE and CELL_FIELDS are listed in docs/protocol.md.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "quicksand/buffer.hpp"

namespace qs {

enum class DType { f64, i64 };
enum class FieldSetKind { generic, particle_state, cell_fields };

struct Field {
  std::string name;
  DType dtype = DType::f64;
  std::uint32_t components = 1;
  std::uint64_t count = 0;
  Buffer data;  // count * components values, little-endian

  std::size_t values() const { return static_cast<std::size_t>(count) * components; }
  // Copies out the values (the buffer may not be aligned for direct access).
  std::vector<double> to_f64() const;
  std::vector<std::int64_t> to_i64() const;
  double f64_at(std::size_t i) const;
};

struct Grid {
  std::array<double, 3> origin_m{};
  std::array<double, 3> spacing_m{};
  std::array<std::int64_t, 3> dims{};
};

struct FieldSet {
  FieldSetKind kind = FieldSetKind::generic;
  double t_s = 0.0;
  std::optional<Grid> grid;
  std::vector<Field> fields;

  const Field* find(const std::string& name) const;
  // Adds a field by copying the values.
  void add_f64(std::string name, std::span<const double> values, std::uint32_t components = 1);
  void add_i64(std::string name, std::span<const std::int64_t> values, std::uint32_t components = 1);
  // Adds a field that takes ownership of a buffer already laid out.
  void add(Field field) { fields.push_back(std::move(field)); }

  // All f64 values of all fields, concatenated in field order (the coupling data vector).
  std::vector<double> flatten_f64() const;
  // The inverse: a copy of this set whose f64 fields hold `values` (same layout).
  FieldSet with_f64(std::span<const double> values) const;
  std::size_t f64_size() const;
};

// The first place where two field sets differ, bit for bit.
struct FieldDifference {
  std::string field;      // name, or "<layout>" when the sets differ in shape
  std::size_t index = 0;  // value index within the field
  double a = 0, b = 0;    // the two values (as double)
  std::string detail;     // human-readable
};
std::optional<FieldDifference> first_difference(const FieldSet& a, const FieldSet& b);

}  // namespace qs
