#include "output_vti.hpp"

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include <fmt/format.h>

#include "quicksand/output_files.hpp"

namespace qs::cfd {

static_assert(std::endian::native == std::endian::little, "the .vti writer assumes a little-endian machine");

void write_fluid_vti(const std::string& path, const FlowSolver& s, double time_s) {
  const Grid& g = s.grid();
  std::vector<double> uc;
  s.cell_velocity(uc);
  struct Array {
    const char* name;
    int comps;
    const std::vector<double>* v;
  };
  const Array arrays[] = {{"pressure", 1, &s.pressure()},     {"porosity", 1, &s.porosity()}, {"water_fraction", 1, &s.alpha()},
                          {"density", 1, &s.density()},       {"viscosity", 1, &s.viscosity()}, {"velocity", 3, &uc}};
  std::string xml = "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
  xml += fmt::format("  <ImageData WholeExtent=\"0 {} 0 {} 0 {}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\">\n", g.n[0], g.n[1], g.n[2],
                     g.origin[0], g.origin[1], g.origin[2], g.h[0], g.h[1], g.h[2]);
  xml += fmt::format("    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray>\n"
                     "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray>\n    </FieldData>\n",
                     time_s, time_s);
  xml += fmt::format("    <Piece Extent=\"0 {} 0 {} 0 {}\">\n      <CellData>\n", g.n[0], g.n[1], g.n[2]);
  std::uint64_t offset = 0;
  for (const auto& a : arrays) {
    xml += fmt::format("        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>\n", a.name,
                       a.comps, offset);
    offset += 8 + a.v->size() * 8;
  }
  xml += "      </CellData>\n    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _";
  AtomicFile f(path);
  f.write(xml);
  for (const auto& a : arrays) {
    const std::uint64_t bytes = a.v->size() * 8;
    f.write(&bytes, 8);
    f.write(a.v->data(), bytes);
  }
  f.write(std::string("\n  </AppendedData>\n</VTKFile>\n"));
  f.commit();
}

}  // namespace qs::cfd
