// The fluid grid: uniform Cartesian cells, a staggered (MAC) arrangement. Scalars (pressure,
// porosity, water fraction, density, viscosity) live at cell centres; the velocity component d
// lives on the faces normal to d. Cell (i, j, k) has index i + nx (j + ny k) (x fastest, the order
// of CELL_FIELDS on the wire); the faces normal to d form an array with one more entry along d.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace qs::cfd {

using Int3 = std::array<int, 3>;
using Real3 = std::array<double, 3>;

// The six boundaries of the box, in the order of the config (x_min, x_max, y_min, ...).
enum class Side { x_min = 0, x_max, y_min, y_max, z_min, z_max };
constexpr int side_index(int d, bool high) { return 2 * d + (high ? 1 : 0); }

struct Grid {
  Real3 origin{};  // m, the corner with the smallest coordinates
  Real3 h{};       // m, cell size per direction
  Int3 n{1, 1, 1}; // cells per direction

  std::size_t cells() const { return static_cast<std::size_t>(n[0]) * n[1] * n[2]; }
  double cell_volume() const { return h[0] * h[1] * h[2]; }
  std::size_t cell(int i, int j, int k) const {
    return static_cast<std::size_t>(i) + static_cast<std::size_t>(n[0]) * (j + static_cast<std::size_t>(n[1]) * k);
  }
  std::size_t cell(const Int3& c) const { return cell(c[0], c[1], c[2]); }
  Int3 cell_ijk(std::size_t c) const {
    const int i = static_cast<int>(c % n[0]);
    const std::size_t r = c / n[0];
    return {i, static_cast<int>(r % n[1]), static_cast<int>(r / n[1])};
  }
  // Faces normal to d: dimensions and index.
  Int3 face_dims(int d) const {
    Int3 f = n;
    f[d] += 1;
    return f;
  }
  std::size_t faces(int d) const {
    const Int3 f = face_dims(d);
    return static_cast<std::size_t>(f[0]) * f[1] * f[2];
  }
  std::size_t face(int d, const Int3& f) const {
    const Int3 fd = face_dims(d);
    return static_cast<std::size_t>(f[0]) + static_cast<std::size_t>(fd[0]) * (f[1] + static_cast<std::size_t>(fd[1]) * f[2]);
  }
  // Calls fn(f, ix) for every face normal to d, boundary faces included, in index order.
  template <class Fn>
  void for_each_face(int d, Fn&& fn) const {
    const Int3 fd = face_dims(d);
    for (int k = 0; k < fd[2]; ++k)
      for (int j = 0; j < fd[1]; ++j)
        for (int i = 0; i < fd[0]; ++i) {
          const Int3 f{i, j, k};
          fn(f, face(d, f));
        }
  }
  // Calls fn(f, ix) for every interior face normal to d (not on the box's boundary), in index order.
  template <class Fn>
  void for_each_interior_face(int d, Fn&& fn) const {
    if (n[d] < 2) return;
    for_each_face(d, [&](const Int3& f, std::size_t ix) {
      if (f[d] != 0 && f[d] != n[d]) fn(f, ix);
    });
  }
  // Calls fn(c, ic) for every cell, in index order.
  template <class Fn>
  void for_each_cell_ijk(Fn&& fn) const {
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          const Int3 c{i, j, k};
          fn(c, cell(c));
        }
  }
  Real3 centre(const Int3& c) const {
    return {origin[0] + (c[0] + 0.5) * h[0], origin[1] + (c[1] + 0.5) * h[1], origin[2] + (c[2] + 0.5) * h[2]};
  }
  // The cell that holds point x, or false when x is outside the box (a point on the upper
  // boundary belongs to the last cell).
  bool locate(const Real3& x, Int3& c) const {
    for (int d = 0; d < 3; ++d) {
      const double s = (x[d] - origin[d]) / h[d];
      if (!(s >= 0) || s > n[d]) return false;
      c[d] = s >= n[d] ? n[d] - 1 : static_cast<int>(s);
    }
    return true;
  }
};

inline Int3 shifted(Int3 a, int d, int by) {
  a[d] += by;
  return a;
}

}  // namespace qs::cfd
