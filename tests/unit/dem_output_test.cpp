// DEM output files: .vtp snapshots of grains and contacts read back (tags balanced, arrays found,
// appended raw data decoded and compared bit for bit), .pvd collections, CSV round trips, atomic
// writes and the errors for a folder that does not exist.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>

#include "dem_node.hpp"
#include "output_vtk.hpp"
#include "quicksand/error.hpp"
#include "run_helpers.hpp"

namespace qs::dem {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::uint64_t bits(double d) {
  std::uint64_t b;
  std::memcpy(&b, &d, sizeof b);
  return b;
}

std::map<std::string, std::string> attributes(const std::string& tag) {
  std::map<std::string, std::string> a;
  static const std::regex attr(R"re(([A-Za-z_]+)="([^"]*)")re");
  for (auto it = std::sregex_iterator(tag.begin(), tag.end(), attr); it != std::sregex_iterator(); ++it)
    a[(*it)[1]] = (*it)[2];
  return a;
}

// Checks that the elements of `xml` nest properly (every <X ...> closed by </X> in order, or by
// "/>"), skipping the <?xml ?> declaration. Returns the list of element names opened, in order.
std::vector<std::string> check_nesting(const std::string& xml) {
  std::vector<std::string> stack, opened;
  for (std::size_t i = xml.find('<'); i != std::string::npos; i = xml.find('<', i + 1)) {
    const std::size_t end = xml.find('>', i);
    EXPECT_NE(end, std::string::npos);
    if (end == std::string::npos) break;
    const std::string tag = xml.substr(i + 1, end - i - 1);
    if (tag.starts_with("?")) continue;
    if (tag.starts_with("/")) {
      EXPECT_FALSE(stack.empty()) << tag;
      if (stack.empty()) break;
      EXPECT_EQ(stack.back(), tag.substr(1));
      stack.pop_back();
      continue;
    }
    const std::string name = tag.substr(0, tag.find_first_of(" />"));
    opened.push_back(name);
    if (!tag.ends_with("/")) stack.push_back(name);
  }
  EXPECT_TRUE(stack.empty()) << "unclosed: " << (stack.empty() ? "" : stack.back());
  return opened;
}

// A .vtp read back: the DataArrays by "Section/Name" (Section: PointData, CellData, Points, Verts,
// Lines, FieldData), appended ones decoded from the raw block, ASCII ones as text.
struct Vtp {
  std::map<std::string, std::string> piece;                         // Piece attributes
  std::map<std::string, std::map<std::string, std::string>> attrs;  // array attributes
  std::map<std::string, std::string> bytes;                         // appended payload
  std::map<std::string, std::string> ascii;                         // inline text
  std::vector<std::string> elements;

  template <class T>
  std::vector<T> get(const std::string& key) const {
    const auto it = bytes.find(key);
    EXPECT_NE(it, bytes.end()) << key;
    if (it == bytes.end()) return {};
    EXPECT_EQ(it->second.size() % sizeof(T), 0u);
    std::vector<T> v(it->second.size() / sizeof(T));
    if (!v.empty()) std::memcpy(v.data(), it->second.data(), it->second.size());
    return v;
  }
};

Vtp read_vtp(const std::string& path) {
  Vtp out;
  const std::string file = read_all(path);
  const std::string marker = "<AppendedData encoding=\"raw\">";
  const std::size_t app = file.find(marker);
  EXPECT_NE(app, std::string::npos);
  if (app == std::string::npos) return out;
  const std::size_t underscore = file.find('_', app + marker.size());
  EXPECT_NE(underscore, std::string::npos);
  const std::size_t base = underscore + 1;
  const std::string head = file.substr(0, app);
  EXPECT_TRUE(contains(
      head, R"(<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">)"));

  // Walk the raw block: a UInt64 byte count, then that many bytes, per array, in offset order.
  std::size_t end_of_data = base;
  static const std::regex section(
      R"re(<(PointData|CellData|Points|Verts|Lines|FieldData)>([\s\S]*?)</\1>)re");
  static const std::regex array(R"re(<DataArray([^>]*?)(/>|>([^<]*)</DataArray>))re");
  for (auto s = std::sregex_iterator(head.begin(), head.end(), section); s != std::sregex_iterator(); ++s) {
    const std::string sec = (*s)[1], body = (*s)[2];
    for (auto a = std::sregex_iterator(body.begin(), body.end(), array); a != std::sregex_iterator(); ++a) {
      auto at = attributes((*a)[1]);
      const std::string key = sec + "/" + at["Name"];
      out.attrs[key] = at;
      if (at["format"] == "ascii") {
        out.ascii[key] = (*a)[3];
        continue;
      }
      EXPECT_EQ(at["format"], "appended") << key;
      const std::size_t off = base + std::stoull(at["offset"]);
      EXPECT_LE(off + 8, file.size()) << key;
      if (off + 8 > file.size()) continue;
      std::uint64_t n = 0;
      std::memcpy(&n, file.data() + off, 8);  // little-endian host, as the file declares
      EXPECT_LE(off + 8 + n, file.size()) << key;
      out.bytes[key] = file.substr(off + 8, n);
      end_of_data = std::max<std::size_t>(end_of_data, off + 8 + n);
    }
  }
  const std::string tail = file.substr(end_of_data);
  EXPECT_EQ(tail, "\n  </AppendedData>\n</VTKFile>\n");
  out.elements = check_nesting(head + marker + tail);
  static const std::regex piece(R"re(<Piece([^>]*)>)re");
  std::smatch m;
  if (std::regex_search(head, m, piece)) out.piece = attributes(m[1]);
  return out;
}

template <class T>
void expect_bits(const std::vector<T>& got, const std::vector<T>& want, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  EXPECT_EQ(std::memcmp(got.data(), want.data(), want.size() * sizeof(T)), 0) << what;
}

std::vector<double> flat(const std::vector<Vec3>& v) {
  std::vector<double> out;
  for (const auto& a : v) out.insert(out.end(), {a.x, a.y, a.z});
  return out;
}

Particles some_particles() {
  Particles p;
  p.add(7, 0, 0.5e-3, 2500, {0.1, -0.2, 1.0 / 3.0}, {1, 2, 3}, {0.25, -0.5, 4});
  p.add(-12, 3, 1e-300, 1e6, {-0.0, 5e-324, 1e300}, {-1e-9, 0, 7}, {});
  p.add(std::numeric_limits<std::int64_t>::max(), 1, 2.0 / 3.0, 1000, {9, 8, 7}, {0, 0, 0}, {1, 1, 1});
  p.f[0] = {1.5, -2.5, 1e-17};
  p.f[2] = {std::nextafter(1.0, 2.0), 0, -3};
  return p;
}

TEST(VtkOutputUnit, ParticlesReadBackBitForBit) {
  test::TempDir dir;
  const std::string path = dir / "particles_000001.vtp";
  const Particles p = some_particles();
  const double t = 0.1 + 0.2;  // 0.30000000000000004: needs all 17 digits
  write_particles_vtp(path, p, t);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  const Vtp v = read_vtp(path);
  EXPECT_EQ(v.piece.at("NumberOfPoints"), "3");
  EXPECT_EQ(v.piece.at("NumberOfVerts"), "3");
  EXPECT_EQ(v.piece.at("NumberOfLines"), "0");
  EXPECT_EQ(std::strtod(v.ascii.at("FieldData/TIME").c_str(), nullptr), t);
  EXPECT_EQ(v.attrs.at("FieldData/TIME").at("NumberOfTuples"), "1");

  expect_bits(v.get<double>("Points/Points"), flat(p.x), "points");
  EXPECT_EQ(v.attrs.at("Points/Points").at("NumberOfComponents"), "3");
  expect_bits(v.get<std::int64_t>("PointData/id"), p.id, "id");
  EXPECT_EQ(v.attrs.at("PointData/id").at("type"), "Int64");
  expect_bits(v.get<double>("PointData/radius"), p.radius, "radius");
  std::vector<double> d;
  for (const double r : p.radius) d.push_back(2 * r);
  expect_bits(v.get<double>("PointData/diameter"), d, "diameter");
  expect_bits(v.get<double>("PointData/velocity"), flat(p.v), "velocity");
  expect_bits(v.get<double>("PointData/angular_velocity"), flat(p.w), "angular_velocity");
  expect_bits(v.get<double>("PointData/force"), flat(p.f), "force");
  for (const char* name : {"velocity", "angular_velocity", "force"})
    EXPECT_EQ(v.attrs.at(std::string("PointData/") + name).at("NumberOfComponents"), "3") << name;
  expect_bits(v.get<std::int32_t>("PointData/material"), p.material, "material");
  EXPECT_EQ(v.attrs.at("PointData/material").at("type"), "Int32");
  expect_bits(v.get<std::int64_t>("Verts/connectivity"), std::vector<std::int64_t>{0, 1, 2}, "connectivity");
  expect_bits(v.get<std::int64_t>("Verts/offsets"), std::vector<std::int64_t>{1, 2, 3}, "offsets");
}

TEST(VtkOutputUnit, ContactsReadBackBitForBit) {
  test::TempDir dir;
  const std::string path = dir / "contacts.vtp";
  std::vector<ContactRecord> c(2);
  c[0] = {{0, 0, 0}, {0.001, 0, 0}, 1.25, 0.5, 1e-6, 4, 9};
  c[1] = {{1, 2, 3}, {1, 2, 2.999}, 1.0 / 7.0, 0, 2e-7, 5, -1 - 2};  // a wall contact (wall 2)
  write_contacts_vtp(path, c, 2.5);
  const Vtp v = read_vtp(path);
  EXPECT_EQ(v.piece.at("NumberOfPoints"), "4");
  EXPECT_EQ(v.piece.at("NumberOfLines"), "2");
  EXPECT_EQ(v.piece.at("NumberOfVerts"), "0");
  EXPECT_EQ(std::strtod(v.ascii.at("FieldData/TIME").c_str(), nullptr), 2.5);
  expect_bits(v.get<double>("Points/Points"), {0, 0, 0, 0.001, 0, 0, 1, 2, 3, 1, 2, 2.999}, "points");
  expect_bits(v.get<std::int64_t>("Lines/connectivity"), std::vector<std::int64_t>{0, 1, 2, 3},
              "connectivity");
  expect_bits(v.get<std::int64_t>("Lines/offsets"), std::vector<std::int64_t>{2, 4}, "offsets");
  expect_bits(v.get<double>("CellData/normal_force"), {1.25, 1.0 / 7.0}, "normal_force");
  expect_bits(v.get<double>("CellData/tangential_force"), {0.5, 0}, "tangential_force");
  expect_bits(v.get<double>("CellData/overlap"), {1e-6, 2e-7}, "overlap");
  expect_bits(v.get<std::int64_t>("CellData/id_a"), std::vector<std::int64_t>{4, 5}, "id_a");
  expect_bits(v.get<std::int64_t>("CellData/id_b"), std::vector<std::int64_t>{9, -3}, "id_b");
}

TEST(VtkOutputUnit, EmptyContactListGivesAValidFile) {
  test::TempDir dir;
  const std::string path = dir / "contacts.vtp";
  write_contacts_vtp(path, {}, 0);
  const Vtp v = read_vtp(path);
  EXPECT_EQ(v.piece.at("NumberOfPoints"), "0");
  EXPECT_EQ(v.piece.at("NumberOfLines"), "0");
  for (const char* key :
       {"Points/Points", "Lines/connectivity", "Lines/offsets", "CellData/normal_force", "CellData/id_b"}) {
    ASSERT_TRUE(v.bytes.count(key)) << key;
    EXPECT_TRUE(v.bytes.at(key).empty()) << key;
  }
  // No particles either.
  write_particles_vtp(dir / "p.vtp", Particles{}, 0);
  EXPECT_EQ(read_vtp(dir / "p.vtp").piece.at("NumberOfPoints"), "0");
}

TEST(VtkOutputUnit, RewritingReplacesTheFileWholeAndLeavesNoTemporary) {
  test::TempDir dir;
  const std::string path = dir / "p.vtp";
  write_particles_vtp(path, some_particles(), 1);
  write_particles_vtp(path, Particles{}, 2);
  EXPECT_EQ(read_vtp(path).piece.at("NumberOfPoints"), "0");
  EXPECT_EQ(
      std::distance(std::filesystem::directory_iterator(dir.path), std::filesystem::directory_iterator{}), 1);
}

TEST(PvdOutputUnit, ListsEveryEntryWithItsTime) {
  test::TempDir dir;
  PvdSeries pvd(dir / "particles.pvd");
  pvd.add(0, "particles_000000.vtp");
  pvd.add(0.1 + 0.2, "particles_000001.vtp");
  pvd.write();
  pvd.add(1e-7, "a&b \"c\".vtp");
  pvd.write();
  EXPECT_FALSE(std::filesystem::exists(dir / "particles.pvd.tmp"));
  const std::string xml = read_all(dir / "particles.pvd");
  const auto elements = check_nesting(xml);
  EXPECT_EQ(std::count(elements.begin(), elements.end(), "DataSet"), 3);
  EXPECT_TRUE(contains(xml, R"(<VTKFile type="Collection")"));
  static const std::regex ds(R"re(<DataSet([^>]*)/>)re");
  std::vector<std::pair<double, std::string>> got;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), ds); it != std::sregex_iterator(); ++it) {
    auto a = attributes((*it)[1]);
    got.push_back({std::strtod(a["timestep"].c_str(), nullptr), a["file"]});
  }
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0], std::make_pair(0.0, std::string("particles_000000.vtp")));
  EXPECT_EQ(got[1], std::make_pair(0.1 + 0.2, std::string("particles_000001.vtp")));  // exact round trip
  EXPECT_EQ(got[2], std::make_pair(1e-7, std::string("a&amp;b &quot;c&quot;.vtp")));  // escaped in XML
  EXPECT_EQ(pvd.entries().size(), 3u);
}

TEST(CsvOutputUnit, DoublesRoundTripExactly) {
  test::TempDir dir;
  const std::string path = dir / "bulk.csv";
  const std::vector<std::vector<double>> rows = {
      {0.1 + 0.2, 1.0 / 3.0, -0.0},
      {5e-324, std::numeric_limits<double>::max(), -std::numeric_limits<double>::min()},
      {std::nextafter(1.0, 0.0), 123456789012345678.0, -2.5e-300},
      {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
       std::numeric_limits<double>::quiet_NaN()}};
  {
    CsvWriter csv(path, {"t_s", "kinetic_energy_j", "a,b"});
    // Created with its header at construction.
    EXPECT_EQ(read_all(path), "t_s,kinetic_energy_j,\"a,b\"\n");
    csv.row(rows[0]);
    csv.row(rows[1]);
    csv.flush();
    std::istringstream partial(read_all(path));
    std::string line;
    int lines = 0;
    while (std::getline(partial, line)) ++lines;
    EXPECT_EQ(lines, 3);
    csv.row(rows[2]);
    csv.row(rows[3]);
  }  // the destructor flushes the last rows
  std::istringstream in(read_all(path));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_s,kinetic_energy_j,\"a,b\"");
  for (const auto& want : rows) {
    ASSERT_TRUE(std::getline(in, line));
    std::vector<double> got;
    std::istringstream fields(line);
    for (std::string f; std::getline(fields, f, ',');) got.push_back(std::strtod(f.c_str(), nullptr));
    ASSERT_EQ(got.size(), want.size()) << line;
    for (std::size_t i = 0; i < want.size(); ++i) {
      if (std::isnan(want[i])) {
        EXPECT_TRUE(std::isnan(got[i])) << line;
      } else {
        // Bits, not values: -0 must come back as -0.
        EXPECT_EQ(bits(got[i]), bits(want[i])) << line << " column " << i;
      }
    }
  }
  EXPECT_FALSE(std::getline(in, line));
}

TEST(CsvOutputUnit, MovedWriterKeepsWriting) {
  test::TempDir dir;
  CsvWriter a(dir / "x.csv", {"t"});
  a.row({1});
  CsvWriter b(std::move(a));
  b.row({2});
  b.flush();
  EXPECT_EQ(read_all(dir / "x.csv"), "t\n1\n2\n");
}

// Every writer, aimed into a folder that does not exist, throws RunError naming the path.
TEST(OutputUnit, MissingFolderThrowsRunErrorNamingThePath) {
  test::TempDir dir;
  const std::string missing = dir / "no/such/folder";
  const auto expect_error = [&](const std::string& file, const auto& write) {
    const std::string path = missing + "/" + file;
    try {
      write(path);
      ADD_FAILURE() << "no RunError for " << path;
    } catch (const RunError& e) {
      EXPECT_EQ(e.where(), path);
      EXPECT_TRUE(contains(e.what(), path)) << e.what();
      EXPECT_TRUE(contains(e.what_part(), std::strerror(ENOENT))) << e.what_part();
      EXPECT_EQ(e.code(), ExitCode::run_failed);
      EXPECT_FALSE(e.fix().empty());
    }
  };
  expect_error("p.vtp", [](const std::string& p) { write_particles_vtp(p, some_particles(), 0); });
  expect_error("c.vtp", [](const std::string& p) { write_contacts_vtp(p, {}, 0); });
  expect_error("s.pvd", [](const std::string& p) {
    PvdSeries s(p);
    s.add(0, "a.vtp");
    s.write();
  });
  expect_error("b.csv", [](const std::string& p) { CsvWriter w(p, {"t"}); });
  EXPECT_FALSE(std::filesystem::exists(missing));
}

// The contact network as dem_node writes it: two grains stacked on a floor, settled. One cell runs
// from the lower grain's centre to the upper one's and carries the upper grain's weight; the other
// runs from the lower grain to its contact point on the floor (wall 0: id -1) and carries both.
TEST(VtkOutputUnit, NodeWritesTheContactNetworkWithIdsAndForces) {
  const char* scene = R"(
name: "two grains on a floor"
time { window_s: 1e-3 t_end_s: 0.2 dem_substeps: 100 }
dem {
  launch { program: "dem_node" }
  materials { name: "sand" density_kg_per_m3: 2650 youngs_modulus_pa: 1e7 poisson_ratio: 0.3 restitution: 0.5 friction: 0.5 }
  insertion { lattice { origin_m { x: 0 y: 0 z: 5e-4 } spacing_m: 1e-3 nx: 1 ny: 1 nz: 2 } size { monodisperse { diameter_m: 1e-3 } } }
  walls { name: "floor" plane { point_m { z: 0 } normal { z: 1 } } }
  output { no_bulk: true }
}
)";
  test::TempDir dir;
  NodeArgs args;
  args.role = "dem";
  auto node = make_dem_node(args);
  ConfigureRequest request = configure_request_for(scene, "dem", dir / "scene.textproto");
  request.scene_dir = dir.path.string();
  node->configure(request);
  InitInfo init;
  init.t_end_s = 0.2;
  init.window_s = 1e-3;
  init.dem_substeps = 100;
  init.output_dir = dir.path.string();
  const FieldSet f0 = node->init(init);
  const std::vector<std::int64_t> ids = f0.find("ids")->to_i64();
  ASSERT_EQ(ids.size(), 2u);
  AdvanceRequest r;
  r.substeps = 100;
  for (std::uint64_t w = 0; w < 200; ++w) {  // 0.2 s: e = 0.5, contact time ~1e-4 s; at rest
    r.window = w;
    r.t_start_s = w * 1e-3;
    r.t_end_s = (w + 1) * 1e-3;
    node->advance(r);
  }
  node->write_output(dir.path.string(), 199);
  const Vtp v = read_vtp(dir / "contacts_000199.vtp");
  EXPECT_EQ(v.piece.at("NumberOfLines"), "2");
  const auto id_a = v.get<std::int64_t>("CellData/id_a"), id_b = v.get<std::int64_t>("CellData/id_b");
  const auto fn = v.get<double>("CellData/normal_force");
  const auto pts = v.get<double>("Points/Points");
  ASSERT_EQ(id_a.size(), 2u);
  ASSERT_EQ(pts.size(), 12u);
  const double weight = 2650 * M_PI / 6 * 1e-9 * 9.81;
  // Lattice ids: 1 at the bottom, 2 on top.
  bool pair = false, wall = false;
  for (int c = 0; c < 2; ++c) {
    const double za = pts[6 * c + 2], zb = pts[6 * c + 5];
    if (id_b[c] == -1) {  // the floor
      wall = true;
      EXPECT_EQ(id_a[c], 1);
      EXPECT_NEAR(fn[c] / (2 * weight), 1.0, 1e-6);
      EXPECT_NEAR(za, 5e-4, 1e-5);  // the lower grain's centre, sunk by its overlap
      EXPECT_NEAR(zb, 0.0, 1e-5);   // to the contact point on the floor
    } else {
      pair = true;
      EXPECT_EQ(std::min(id_a[c], id_b[c]), 1);
      EXPECT_EQ(std::max(id_a[c], id_b[c]), 2);
      EXPECT_NEAR(fn[c] / weight, 1.0, 1e-6);
      EXPECT_NEAR(std::fabs(za - zb), 1e-3, 1e-5);  // centre to centre
    }
  }
  EXPECT_TRUE(pair);
  EXPECT_TRUE(wall);
}

}  // namespace
}  // namespace qs::dem
