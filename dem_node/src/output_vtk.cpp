// VTK XML PolyData snapshots (appended raw binary), ParaView .pvd collections and CSV time series,
// written atomically where the format allows it (see output_vtk.hpp).
#include "output_vtk.hpp"

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <type_traits>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "quicksand/output_files.hpp"

namespace qs::dem {

static_assert(std::endian::native == std::endian::little,
              "the .vtp writer copies arrays as they are in memory and declares them LittleEndian");
static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_standard_layout_v<Vec3>,
              "Vec3 arrays are written as 3-component Float64 arrays");

namespace {


// One DataArray of the appended block: its bytes are written where they are (no copy).
struct Array {
  const char* name;
  const char* type;  // Float64, Int64, Int32
  int components;
  const void* data;
  std::size_t bytes;
};

template <class T>
Array array(const char* name, const char* type, int components, const std::vector<T>& v) {
  return {name, type, components, v.data(), v.size() * sizeof(T)};
}

// <DataArray .../> lines for `arrays`, with their offsets into the appended block counted from
// `offset` (which is advanced).
void declare(std::string& xml, const std::vector<Array>& arrays, std::uint64_t& offset, const char* indent) {
  for (const Array& a : arrays) {
    fmt::format_to(std::back_inserter(xml), "{}<DataArray type=\"{}\" Name=\"{}\"", indent, a.type, a.name);
    if (a.components != 1)
      fmt::format_to(std::back_inserter(xml), " NumberOfComponents=\"{}\"", a.components);
    fmt::format_to(std::back_inserter(xml), " format=\"appended\" offset=\"{}\"/>\n", offset);
    offset += sizeof(std::uint64_t) + a.bytes;
  }
}

std::string field_data(double time_s) {
  // Shortest round-trip text: reads back to the same double.
  return fmt::format(
      "    <FieldData>\n"
      "      <DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" "
      "format=\"ascii\">{0}</DataArray>\n"
      "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
      "format=\"ascii\">{0}</DataArray>\n"
      "    </FieldData>\n",
      time_s);
}

// The whole file: header, the piece's sections in order, and the appended block.
struct Section {
  const char* tag;  // PointData, CellData, Points, Verts, Lines
  std::vector<Array> arrays;
};

void write_polydata(const std::string& path, double time_s, std::size_t points, std::size_t verts,
                    std::size_t lines, const std::vector<Section>& sections) {
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      "  <PolyData>\n";
  xml += field_data(time_s);
  fmt::format_to(
      std::back_inserter(xml),
      "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" "
      "NumberOfPolys=\"0\">\n",
      points, verts, lines);
  std::uint64_t offset = 0;
  for (const Section& s : sections) {
    fmt::format_to(std::back_inserter(xml), "      <{}>\n", s.tag);
    declare(xml, s.arrays, offset, "        ");
    fmt::format_to(std::back_inserter(xml), "      </{}>\n", s.tag);
  }
  xml +=
      "    </Piece>\n"
      "  </PolyData>\n"
      "  <AppendedData encoding=\"raw\">\n"
      "   _";
  AtomicFile f(path);
  f.write(xml);
  for (const Section& s : sections)
    for (const Array& a : s.arrays) {
      const std::uint64_t n = a.bytes;  // little-endian on this host (static_assert above)
      f.write(&n, sizeof n);
      f.write(a.data, a.bytes);
    }
  f.write(std::string("\n  </AppendedData>\n</VTKFile>\n"));
  f.commit();
}

std::vector<std::int64_t> iota64(std::size_t n, std::int64_t first, std::int64_t step) {
  std::vector<std::int64_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = first + step * static_cast<std::int64_t>(i);
  return v;
}

}  // namespace

void write_particles_vtp(const std::string& path, const Particles& p, double time_s) {
  const std::size_t n = p.size();
  QS_ASSERT(p.material.size() == n && p.radius.size() == n && p.x.size() == n && p.v.size() == n &&
            p.w.size() == n && p.f.size() == n);
  std::vector<double> diameter(n);
  for (std::size_t i = 0; i < n; ++i) diameter[i] = 2.0 * p.radius[i];
  const std::vector<std::int64_t> connectivity = iota64(n, 0, 1), offsets = iota64(n, 1, 1);
  write_polydata(
      path, time_s, n, n, 0,
      {{"PointData",
        {array("id", "Int64", 1, p.id), array("radius", "Float64", 1, p.radius),
         array("diameter", "Float64", 1, diameter), array("velocity", "Float64", 3, p.v),
         array("angular_velocity", "Float64", 3, p.w), array("force", "Float64", 3, p.f),
         array("material", "Int32", 1, p.material)}},
       {"Points", {array("Points", "Float64", 3, p.x)}},
       {"Verts", {array("connectivity", "Int64", 1, connectivity), array("offsets", "Int64", 1, offsets)}}});
}

void write_contacts_vtp(const std::string& path, const std::vector<ContactRecord>& contacts, double time_s) {
  const std::size_t n = contacts.size();
  std::vector<Vec3> points(2 * n);
  std::vector<double> fn(n), ft(n), overlap(n);
  std::vector<std::int64_t> id_a(n), id_b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const ContactRecord& c = contacts[i];
    points[2 * i] = c.a;
    points[2 * i + 1] = c.b;
    fn[i] = c.normal_force;
    ft[i] = c.tangential_force;
    overlap[i] = c.overlap;
    id_a[i] = c.id_a;
    id_b[i] = c.id_b;
  }
  const std::vector<std::int64_t> connectivity = iota64(2 * n, 0, 1), offsets = iota64(n, 2, 2);
  write_polydata(
      path, time_s, 2 * n, 0, n,
      {{"CellData",
        {array("normal_force", "Float64", 1, fn), array("tangential_force", "Float64", 1, ft),
         array("overlap", "Float64", 1, overlap), array("id_a", "Int64", 1, id_a),
         array("id_b", "Int64", 1, id_b)}},
       {"Points", {array("Points", "Float64", 3, points)}},
       {"Lines", {array("connectivity", "Int64", 1, connectivity), array("offsets", "Int64", 1, offsets)}}});
}

}  // namespace qs::dem
