// DEM insertion: deterministic random numbers, random sequential addition (no overlap, inside the
// region, packing limit), size distributions, lattice and file regions, config checks, continuous
// insertion timing and bit-identical resume from saved progress.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "insertion/box_region.hpp"
#include "insertion/insertion.hpp"
#include "insertion/registry.hpp"
#include "quicksand/config.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "run_helpers.hpp"

namespace qs::dem {
namespace {

namespace cfg = ::quicksand::dem::v1;

constexpr double kPi = 3.14159265358979323846;

cfg::Insertion parse(const std::string& text) {
  cfg::Insertion in;
  parse_textproto(text, "insertion.textproto", &in);
  return in;
}

InsertionSpec spec_of(const std::string& text, const std::string& dir = "") {
  return insertion_from_config(parse(text), "scene.textproto:7:3", dir, 0);
}

ConfigError config_error(const std::string& text, const std::string& dir = "") {
  try {
    spec_of(text, dir);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError for: " << text;
  return ConfigError("", "");
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::uint64_t bits_of(double d) {
  std::uint64_t b;
  std::memcpy(&b, &d, sizeof b);
  return b;
}

// Every number of every particle, as bits.
std::vector<std::uint64_t> bits_of(const std::vector<NewParticle>& ps) {
  std::vector<std::uint64_t> out;
  for (const auto& p : ps) {
    out.push_back(static_cast<std::uint64_t>(p.id));
    for (const double d : {p.radius, p.x.x, p.x.y, p.x.z, p.v.x, p.v.y, p.v.z}) out.push_back(bits_of(d));
  }
  return out;
}

// All pairs: no two spheres overlap. The inserter accepts a sphere when |x_i - x_j|^2 >= (r_i + r_j)^2
// computed exactly this way (the sign of the difference does not change its square), so the check
// here is exact, with no tolerance. Pairs among the first `given` spheres are not checked.
void expect_no_overlap(const std::vector<Vec3>& x, const std::vector<double>& r, std::size_t given = 0) {
  std::size_t bad = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = std::max(i + 1, given); j < x.size(); ++j) {
      const double s = r[i] + r[j];
      if (norm2(x[i] - x[j]) < s * s) ++bad;
    }
  EXPECT_EQ(bad, 0u) << "overlapping pairs among " << x.size();
}

void expect_no_overlap(const std::vector<NewParticle>& ps) {
  std::vector<Vec3> x;
  std::vector<double> r;
  for (const auto& p : ps) {
    x.push_back(p.x);
    r.push_back(p.radius);
  }
  expect_no_overlap(x, r);
}

double solid_volume(const std::vector<NewParticle>& ps) {
  double v = 0;
  for (const auto& p : ps) v += 4.0 / 3.0 * kPi * p.radius * p.radius * p.radius;
  return v;
}

constexpr const char* kBox =
    "size { uniform { min_diameter_m: 0.001 max_diameter_m: 0.002 } }\n"
    "box { min_m { x: 0 y: 0 z: 0 } max_m { x: 0.02 y: 0.02 z: 0.02 } }\n"
    "count: 400 seed: 42 velocity_m_per_s { z: -1 }\n";

// ---- random numbers ---------------------------------------------------------------------------

TEST(InsertionUnit, RngFollowsTheStandardSequence) {
  // C++ [rand.predef]: the 10000th draw of a default-constructed mt19937_64 (seed 5489) is
  // 9981545732273789042 on every conforming library.
  Rng rng(5489);
  for (int i = 0; i < 9999; ++i) rng.bits();
  EXPECT_EQ(rng.bits(), 9981545732273789042ull);
  // uniform01 is the top 53 bits times 2^-53: exact, so compared with ==.
  Rng a(7), b(7);
  const std::uint64_t bits = a.bits();
  EXPECT_EQ(b.uniform01(), static_cast<double>(bits >> 11) * 0x1.0p-53);
  for (int i = 0; i < 1000; ++i) {
    const double u = b.uniform(-2.0, 3.0);
    EXPECT_GE(u, -2.0);
    EXPECT_LE(u, 3.0);
    EXPECT_LT(b.below(6), 6u);
  }
}

TEST(InsertionUnit, RngStateRoundTrips) {
  Rng a(123);
  for (int i = 0; i < 500; ++i) a.bits();
  Rng b(0);
  b.set_state(a.state());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.bits(), b.bits());
  EXPECT_THROW(b.set_state("not a state"), RunError);
}

TEST(InsertionUnit, SameSeedGivesSameBits) {
  const InsertionSpec s = spec_of(kBox);
  Inserter a(s), b(s);
  const auto pa = a.due(0, {}, {}), pb = b.due(0, {}, {});
  ASSERT_EQ(pa.size(), 400u);
  EXPECT_EQ(bits_of(pa), bits_of(pb));
}

TEST(InsertionUnit, DifferentSeedsGiveDifferentPlacements) {
  InsertionSpec s = spec_of(kBox);
  Inserter a(s);
  s.seed = 43;
  Inserter b(s);
  const auto pa = a.due(0, {}, {}), pb = b.due(0, {}, {});
  ASSERT_EQ(pa.size(), pb.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) same += pa[i].x == pb[i].x || pa[i].radius == pb[i].radius;
  EXPECT_EQ(same, 0u);
}

// ---- random placement -------------------------------------------------------------------------

TEST(InsertionUnit, RandomBoxHasNoOverlapsAndStaysInside) {
  const InsertionSpec s = spec_of(kBox);
  const auto ps = Inserter(s).due(0, {}, {});
  ASSERT_EQ(ps.size(), 400u);
  expect_no_overlap(ps);
  for (const auto& p : ps) {
    EXPECT_EQ(p.id, -1);
    EXPECT_GE(p.radius, 0.0005);
    EXPECT_LE(p.radius, 0.001);
    EXPECT_EQ(p.v, Vec3(0, 0, -1));
    // Centres are drawn in [min + r, max - r] and clamped there: exact bounds.
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(p.x[a], 0 + p.radius);
      EXPECT_LE(p.x[a], 0.02 - p.radius);
    }
  }
}

TEST(InsertionUnit, RandomCylinderHasNoOverlapsAndStaysInside) {
  const InsertionSpec s = spec_of(
      "size { discrete { diameter_m: [0.001, 0.002] weight: [3, 1] } }\n"
      "cylinder { base_centre_m { x: 0.1 y: -0.2 z: 0.5 } radius_m: 0.01 height_m: 0.03 }\n"
      "count: 500 seed: 9\n");
  const auto ps = Inserter(s).due(0, {}, {});
  ASSERT_EQ(ps.size(), 500u);
  expect_no_overlap(ps);
  for (const auto& p : ps) {
    // Radial distance: x is computed as centre + rho u, then differenced again, which can move it
    // by a few ulp of the coordinates (~1e-17 m here); 1e-15 m is far below any grain size.
    const double dx = p.x.x - 0.1, dy = p.x.y + 0.2;
    EXPECT_LE(std::sqrt(dx * dx + dy * dy), 0.01 - p.radius + 1e-15);
    EXPECT_GE(p.x.z, 0.5 + p.radius);
    EXPECT_LE(p.x.z, 0.53 - p.radius);
  }
}

TEST(InsertionUnit, ExistingGrainsAreAvoided) {
  // A bed of equal grains plus one grain ten times larger (filed in the hash grid differently).
  std::vector<Vec3> ex;
  std::vector<double> er;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      ex.push_back({0.001 + 0.002 * i, 0.001 + 0.002 * j, 0.001});
      er.push_back(0.001);
    }
  ex.push_back({0.01, 0.01, 0.012});
  er.push_back(0.006);
  ex.push_back({5.0, 5.0, 5.0});  // far away, and a huge one whose bounding box covers the region
  er.push_back(0.5);
  ex.push_back({0.01, 0.01, -1.0});
  er.push_back(1.0005);  // its top reaches z = 0.0005, inside the box (and into the bed)
  InsertionSpec s = spec_of(kBox);
  s.count = 300;
  const auto ps = Inserter(s).due(0, ex, er);
  ASSERT_EQ(ps.size(), 300u);
  std::vector<Vec3> x = ex;
  std::vector<double> r = er;
  for (const auto& p : ps) {
    x.push_back(p.x);
    r.push_back(p.radius);
  }
  expect_no_overlap(x, r, ex.size());
}

TEST(InsertionUnit, RandomPackingReachesAQuarterSolidFractionAndMoreWithMoreTries) {
  // RSA of equal spheres jams at a solid fraction of ~0.38 (Talbot, Tarjus & Viot 2000) only in the
  // limit of unlimited tries; with a bounded number of tries per grain and the wall layer of a box
  // 20 diameters wide, placement stops earlier: seeds 5, 6, 7 stop at 0.259-0.262 with the default
  // 1000 tries and at 0.305-0.311 with 10000. So 0.25 must succeed with 1000 and 0.30 with 10000.
  const double d = 0.001, side = 20 * d;
  for (const auto& [fraction, tries] : {std::pair{0.25, 1000u}, std::pair{0.30, 10000u}}) {
    InsertionSpec s = spec_of(
        "size { monodisperse { diameter_m: 0.001 } }\n"
        "box { max_m { x: 0.02 y: 0.02 z: 0.02 } }\ncount: 1 seed: 5\n");
    s.max_attempts = tries;
    s.count = static_cast<std::uint64_t>(fraction * side * side * side / (kPi / 6 * d * d * d));
    const auto ps = Inserter(s).due(0, {}, {});
    ASSERT_EQ(ps.size(), s.count);
    // The count is rounded down to whole grains: at most one grain (1.3e-4 of the volume) short.
    EXPECT_GE(solid_volume(ps) / (side * side * side), fraction - 1e-3);
    expect_no_overlap(ps);
  }
}

TEST(InsertionUnit, TooFullBoxThrowsRunErrorWithTheFractionReached) {
  InsertionSpec s = spec_of(
      "size { monodisperse { diameter_m: 0.001 } }\n"
      "box { max_m { x: 0.01 y: 0.01 z: 0.01 } }\ncount: 1 seed: 5 max_attempts: 200\n");
  s.count = 1100;  // a solid fraction of 0.58: beyond what RSA reaches
  try {
    Inserter(s).due(0, {}, {});
    FAIL() << "no RunError";
  } catch (const RunError& e) {
    EXPECT_EQ(e.where(), "scene.textproto:7:3");
    EXPECT_TRUE(contains(e.what_part(), "of 1100 grains fit")) << e.what_part();
    EXPECT_TRUE(contains(e.what_part(), "solid fraction reached is 0.")) << e.what_part();
    EXPECT_TRUE(contains(e.fix(), "enlarge the region or reduce count")) << e.fix();
  }
}

// ---- sizes ------------------------------------------------------------------------------------

TEST(InsertionUnit, UniformDiameterHasTheMeanAndVarianceOfTheDistribution) {
  // d uniform in [1, 3] mm: mean 2 mm, variance (b - a)^2 / 12 = 1/3 mm^2. With N = 1e5 draws the
  // standard error of the mean is sqrt(1/3 / N) = 1.8e-3 mm and of the variance
  // sqrt((mu4 - sigma^4) / N) = sqrt((16/80 - 1/9) / N) = 9.4e-4 mm^2; bounds are 5 sigma.
  SizeSpec s;
  s.kind = SizeSpec::Kind::uniform;
  s.min_diameter_m = 1e-3;
  s.max_diameter_m = 3e-3;
  Rng rng(2024);
  const int n = 100000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double d = s.sample_diameter(rng) * 1e3;  // mm
    ASSERT_GE(d, 1.0 - 1e-12);
    ASSERT_LE(d, 3.0 + 1e-12);
    sum += d;
    sum2 += d * d;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 2.0, 5 * 1.83e-3);
  EXPECT_NEAR(var, 1.0 / 3.0, 5 * 9.4e-4);
  EXPECT_DOUBLE_EQ(s.mean_diameter_m(), 2e-3);
}

TEST(InsertionUnit, DiscreteDiametersFollowTheWeights) {
  // Weights 1 : 2 : 7 -> p = 0.1, 0.2, 0.7. With N = 1e5 the binomial standard error of a
  // proportion is sqrt(p (1 - p) / N) <= 1.45e-3; bounds are 5 sigma.
  SizeSpec s;
  s.kind = SizeSpec::Kind::discrete;
  s.diameters_m = {1e-3, 2e-3, 4e-3};
  s.weights = {1, 2, 7};
  Rng rng(77);
  const int n = 100000;
  int c[3] = {0, 0, 0};
  for (int i = 0; i < n; ++i) {
    const double d = s.sample_diameter(rng);
    c[d == 1e-3 ? 0 : d == 2e-3 ? 1 : d == 4e-3 ? 2 : (ADD_FAILURE() << d, 0)]++;
  }
  const double p[3] = {0.1, 0.2, 0.7};
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(static_cast<double>(c[k]) / n, p[k], 5 * std::sqrt(p[k] * (1 - p[k]) / n)) << k;
  EXPECT_EQ(s.largest_diameter_m(), 4e-3);
  EXPECT_EQ(s.smallest_diameter_m(), 1e-3);
}

TEST(InsertionUnit, DiametersDoNotDependOnPlacement) {
  // Sizes come from their own stream: the same seed gives the same diameters in a roomy box and
  // in a crowded one where placements need many more tries.
  InsertionSpec roomy = spec_of(kBox), crowded = spec_of(kBox);
  roomy.region = std::make_shared<BoxRegion>(Vec3{0, 0, 0}, Vec3{1, 1, 1});
  roomy.count = crowded.count = 200;
  const auto a = Inserter(roomy).due(0, {}, {}), b = Inserter(crowded).due(0, {}, {});
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].radius, b[i].radius);
}

// ---- lattice ----------------------------------------------------------------------------------

TEST(InsertionUnit, LatticeIsSimpleCubicWithIFastest) {
  const InsertionSpec s = spec_of(
      "size { monodisperse { diameter_m: 0.01 } }\n"
      "lattice { origin_m { x: 1 y: 2 z: 3 } spacing_m: 0.01 nx: 3 ny: 2 nz: 2 }\n"
      "velocity_m_per_s { x: 0.5 }\n");
  EXPECT_EQ(s.total(), 12u);
  Inserter ins(s);
  const auto ps = ins.due(0, {}, {});
  ASSERT_EQ(ps.size(), 12u);
  EXPECT_TRUE(ins.done());
  std::size_t n = 0;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 3; ++i, ++n) {
        EXPECT_EQ(ps[n].id, -1);
        EXPECT_EQ(ps[n].radius, 0.005);
        // The same formula as the lattice's definition, origin + spacing * index: exact.
        EXPECT_EQ(ps[n].x, Vec3(1 + 0.01 * i, 2 + 0.01 * j, 3 + 0.01 * k)) << n;
        EXPECT_EQ(ps[n].v, Vec3(0.5, 0, 0));
      }
  EXPECT_TRUE(ins.due(1, {}, {}).empty());
}

TEST(InsertionUnit, LatticeSpacingBelowTheDiameterIsRefused) {
  const auto e = config_error(
      "size { monodisperse { diameter_m: 0.02 } }\n"
      "lattice { spacing_m: 0.01 nx: 2 ny: 2 nz: 2 }\n");
  EXPECT_EQ(e.where(), "scene.textproto:7:3");
  EXPECT_TRUE(contains(e.what_part(), "spacing_m (0.01) is less than the largest diameter (0.02)"))
      << e.what_part();
  EXPECT_TRUE(contains(e.fix(), "at least 0.02")) << e.fix();
}

TEST(InsertionUnit, LatticeOverlappingAnExistingGrainThrowsRunError) {
  Inserter ins(
      spec_of("size { monodisperse { diameter_m: 0.01 } }\n"
              "lattice { spacing_m: 0.01 nx: 2 ny: 2 nz: 2 }\n"));
  EXPECT_THROW(ins.due(0, {{0.01, 0.01, 0.015}}, {0.006}), RunError);
}

// ---- files ------------------------------------------------------------------------------------

TEST(InsertionUnit, ParticleFileKeepsIdsVelocitiesAndDiameters) {
  test::TempDir dir;
  std::ofstream(dir / "grains.txt") << "# id x y z vx vy vz diameter\n"
                                       "\n"
                                       "7 0.1 0.2 0.3 1 2 3 0.004   # trailing comment\n"
                                       "  3\t-1e-2 +0.5 0 0 0 -1.5 2.5e-3\r\n";
  const InsertionSpec s =
      spec_of("file { path: \"grains.txt\" }\nvelocity_m_per_s { x: 9 }\n", dir.path.string());
  EXPECT_FALSE(s.has_size);
  Inserter ins(s);
  const auto ps = ins.due(0, {}, {});
  ASSERT_EQ(ps.size(), 2u);
  EXPECT_EQ(ps[0].id, 7);
  EXPECT_EQ(ps[0].x, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(ps[0].v, Vec3(1, 2, 3));
  EXPECT_EQ(ps[0].radius, 0.002);
  EXPECT_EQ(ps[1].id, 3);
  EXPECT_EQ(ps[1].x, Vec3(-1e-2, 0.5, 0));
  EXPECT_EQ(ps[1].v, Vec3(0, 0, -1.5));
  EXPECT_EQ(ps[1].radius, 1.25e-3);
  EXPECT_TRUE(ins.done());
}

TEST(InsertionUnit, ParticleFileWithoutDiametersTakesSizeAndVelocity) {
  test::TempDir dir;
  std::ofstream(dir / "g.txt") << "1 0 0 0\n2 1 0 0\n";
  const InsertionSpec s = spec_of(
      "file { path: \"g.txt\" }\nsize { monodisperse { diameter_m: 0.5 } }\n"
      "velocity_m_per_s { y: -2 }\n",
      dir.path.string());
  const auto ps = Inserter(s).due(0, {}, {});
  ASSERT_EQ(ps.size(), 2u);
  for (const auto& p : ps) {
    EXPECT_EQ(p.radius, 0.25);
    EXPECT_EQ(p.v, Vec3(0, -2, 0));
  }
  EXPECT_EQ(ps[1].x, Vec3(1, 0, 0));
  // Neither a diameter column nor a size: refused.
  const auto e = config_error("file { path: \"g.txt\" }\n", dir.path.string());
  EXPECT_TRUE(contains(e.what_part(), "no diameter column")) << e.what_part();
}

struct FileCase {
  const char* name;
  std::string content;
  std::string where;  // after "<path>:"
  std::string what;   // part of what()
  std::string fix;    // part of fix()
};

class InsertionFileErrors : public testing::TestWithParam<FileCase> {};

TEST_P(InsertionFileErrors, NameLineAndColumn) {
  const FileCase& c = GetParam();
  test::TempDir dir;
  std::ofstream(dir / "p.txt", std::ios::binary) << c.content;
  const auto e = config_error("file { path: \"p.txt\" }\n", dir.path.string());
  EXPECT_EQ(e.where(), dir / "p.txt" + c.where);
  EXPECT_TRUE(contains(e.what_part(), c.what)) << e.what_part();
  EXPECT_TRUE(contains(e.fix(), c.fix)) << e.fix();
  EXPECT_EQ(e.code(), ExitCode::usage);
}

INSTANTIATE_TEST_SUITE_P(
    InsertionUnit, InsertionFileErrors,
    testing::Values(
        FileCase{"NotANumber", "1 0 0 0 0 0 0 1\n2 0 abc 0 0 0 0 1\n", ":2:5", "y 'abc' is not a number",
                 "decimal"},
        FileCase{"WrongColumnCount", "# header\n1 0 0 0 1 1\n", ":2:1", "6 columns", "vx vy vz"},
        FileCase{"TooManyColumns", "1 0 0 0 0 0 0 1 9\n", ":1:17", "9 columns", "remove the extra"},
        FileCase{"ColumnsChange", "1 0 0 0 0 0 0 1\n2 0 0 0\n", ":2:7", "the first particle (line 1) has 8",
                 "same columns"},
        FileCase{"DuplicateId", "5 0 0 0\n\n5 1 1 1\n", ":3:1", "duplicate id 5 (first at line 1)",
                 "renumber"},
        FileCase{"NonPositiveDiameter", "1 0 0 0 0 0 0 0.001\n2 1 0 0 0 0 0 -0.5\n", ":2:15",
                 "diameter -0.5 is not positive", "diameter"},
        FileCase{"FractionalId", "1.5 0 0 0\n", ":1:1", "id '1.5' is not a whole number", "integer id"},
        FileCase{"NegativeId", "-3 0 0 0\n", ":1:1", "id -3 is negative", "renumber"},
        FileCase{"NotFinite", "1 0 0 inf\n", ":1:7", "z 'inf' is not finite", "finite"},
        FileCase{"Gzip", std::string("\x1f\x8b\x08\x00\x00\x00", 6), ":1:1", "gzip-compressed",
                 "decompress it with gunzip"},
        FileCase{"Empty", "# nothing\n\n", "", "no particles", "add particle lines"}),
    [](const testing::TestParamInfo<FileCase>& i) { return std::string(i.param.name); });

TEST(InsertionUnit, MissingParticleFileIsAConfigErrorAtTheInsertion) {
  const auto e = config_error("file { path: \"nowhere/p.txt\" }\n", "/nonexistent-dir");
  EXPECT_EQ(e.where(), "scene.textproto:7:3");
  EXPECT_TRUE(contains(e.what_part(), "/nonexistent-dir/nowhere/p.txt")) << e.what_part();
  EXPECT_TRUE(contains(e.what_part(), "No such file")) << e.what_part();
}

// ---- config checks ----------------------------------------------------------------------------

struct ConfigCase {
  const char* name;
  std::string text;
  std::string what;
};

class InsertionConfigErrors : public testing::TestWithParam<ConfigCase> {};

TEST_P(InsertionConfigErrors, AreRefusedWithWhereWhatRuleAndFix) {
  const auto e = config_error(GetParam().text);
  EXPECT_EQ(e.where(), "scene.textproto:7:3");
  EXPECT_TRUE(contains(e.what_part(), GetParam().what)) << e.what_part();
  EXPECT_FALSE(e.rule().empty());
  EXPECT_FALSE(e.fix().empty());
}

const std::string mono_size = "size { monodisperse { diameter_m: 0.001 } }\n";
const std::string small_box = "box { max_m { x: 0.01 y: 0.01 z: 0.01 } }\n";

INSTANTIATE_TEST_SUITE_P(
    InsertionUnit, InsertionConfigErrors,
    testing::Values(
        ConfigCase{"NoRegion", mono_size + "count: 1\n", "no region"},
        ConfigCase{"NoSize", small_box + "count: 1\n", "has no size"},
        ConfigCase{"ZeroDiameter", "size { monodisperse { }}\n" + small_box + "count: 1\n",
                   "diameter_m is 0"},
        ConfigCase{
            "UniformReversed",
            "size { uniform { min_diameter_m: 0.002 max_diameter_m: 0.001 } }\n" + small_box + "count: 1\n",
            "max_diameter_m (0.001) is below min_diameter_m (0.002)"},
        ConfigCase{
            "WeightsMissing",
            "size { discrete { diameter_m: [0.001, 0.002] weight: [1] } }\n" + small_box + "count: 1\n",
            "2 diameter_m but 1 weight"},
        ConfigCase{
            "WeightZero",
            "size { discrete { diameter_m: [0.001, 0.002] weight: [1, 0] } }\n" + small_box + "count: 1\n",
            "weight[1] is 0"},
        ConfigCase{"CountZero", mono_size + small_box, "count is 0"},
        ConfigCase{"BoxInverted", mono_size + "box { min_m { y: 1 } max_m { x: 1 y: 0 z: 1 } }\ncount: 1\n",
                   "max_m.y (0) is not above min_m.y (1)"},
        ConfigCase{"GrainTooBigForBox",
                   "size { monodisperse { diameter_m: 0.02 } }\n" + small_box + "count: 1\n",
                   "does not fit the box"},
        ConfigCase{"GrainTooBigForCylinder",
                   mono_size + "cylinder { radius_m: 0.0004 height_m: 1 }\ncount: 1\n",
                   "does not fit the cylinder"},
        ConfigCase{"CylinderNoHeight", mono_size + "cylinder { radius_m: 0.01 }\ncount: 1\n",
                   "height_m is 0"},
        ConfigCase{"NegativeRate", mono_size + small_box + "count: 1 rate_per_s: -1\n", "rate_per_s is -1"},
        ConfigCase{"NegativeStart", mono_size + small_box + "count: 1 start_s: -1\n", "start_s is -1"},
        ConfigCase{"IntervalWithoutRate", mono_size + small_box + "count: 1 interval_s: 0.1\n",
                   "rate_per_s is 0"},
        ConfigCase{"RateOnLattice",
                   mono_size + "lattice { spacing_m: 0.01 nx: 1 ny: 1 nz: 1 }\nrate_per_s: 5\n",
                   "for a lattice region"},
        ConfigCase{"LatticeEmpty", mono_size + "lattice { spacing_m: 0.01 nx: 1 ny: 0 nz: 1 }\n",
                   "nx, ny, nz = 1, 0, 1"},
        ConfigCase{"LatticeCountDiffers",
                   mono_size + "lattice { spacing_m: 0.01 nx: 2 ny: 1 nz: 1 }\ncount: 3\n",
                   "the lattice has 2 sites"},
        ConfigCase{"MoreSolidThanTheRegion", mono_size + small_box + "count: 2000000\n",
                   "more than the box region's"},
        ConfigCase{"NonFiniteVelocity", mono_size + small_box + "count: 1 velocity_m_per_s { x: nan }\n",
                   "velocity_m_per_s is (nan, 0, 0)"}),
    [](const testing::TestParamInfo<ConfigCase>& i) { return std::string(i.param.name); });

TEST(InsertionUnit, ConfigDefaultsAreApplied) {
  const InsertionSpec s = spec_of(mono_size + small_box + "count: 3 seed: 11 start_s: 0.5\n");
  EXPECT_EQ(s.max_attempts, 1000u);
  EXPECT_EQ(s.region->kind(), InsertionRegion::Kind::box);
  EXPECT_EQ(s.size.kind, SizeSpec::Kind::mono);
  EXPECT_EQ(s.where, "scene.textproto:7:3");
  EXPECT_FALSE(s.is_continuous());
  EXPECT_EQ(s.total(), 3u);
}

// ---- timing -----------------------------------------------------------------------------------

TEST(InsertionUnit, OneShotInsertionWaitsForStart) {
  Inserter ins(spec_of(mono_size + small_box + "count: 20 start_s: 0.3\n"));
  EXPECT_TRUE(ins.due(0.2, {}, {}).empty());
  // 0.1 + 0.2 = 0.30000000000000004 and 3 * 0.1 - 1e-17 both count as the start time.
  EXPECT_EQ(ins.due(0.3 - 1e-17, {}, {}).size(), 20u);
  EXPECT_TRUE(ins.done());
  EXPECT_TRUE(ins.due(1.0, {}, {}).empty());
}

TEST(InsertionUnit, ContinuousInsertionReleasesBatchesAtTheRate) {
  // 1000 grains/s in batches every 0.01 s from 0.1 s: 10 a batch, 95 in all (the last batch 5).
  InsertionSpec s = spec_of(mono_size +
                            "box { max_m { x: 0.1 y: 0.1 z: 0.1 } }\n"
                            "count: 95 rate_per_s: 1000 interval_s: 0.01 start_s: 0.1\n");
  Inserter ins(s);
  std::vector<Vec3> x;
  std::vector<double> r;
  const auto step = [&](double t) {
    const auto ps = ins.due(t, x, r);
    for (const auto& p : ps) {
      x.push_back(p.x);
      r.push_back(p.radius);
    }
    return ps.size();
  };
  EXPECT_EQ(step(0.05), 0u);
  EXPECT_EQ(step(0.1), 10u);    // batch 0 at start_s
  EXPECT_EQ(step(0.105), 0u);   // between batches
  EXPECT_EQ(step(0.11), 10u);   // batch 1
  EXPECT_EQ(step(0.135), 20u);  // batches 2 and 3 in one call
  EXPECT_EQ(ins.inserted(), 40u);
  EXPECT_FALSE(ins.done());
  EXPECT_EQ(step(0.18), 50u);  // batches 4..8: cumulative 90
  EXPECT_EQ(step(0.19), 5u);   // batch 9: the last 5
  EXPECT_TRUE(ins.done());
  EXPECT_EQ(step(0.5), 0u);
  expect_no_overlap(x, r);
}

TEST(InsertionUnit, ContinuousInsertionCarriesWhatDidNotFit) {
  // A box that holds only a handful of 1 mm grains per batch (2 x 2 x 1 mm): 10 a batch do not
  // fit, the rest waits; once the grains have "left" (not passed as existing) more go in.
  InsertionSpec s = spec_of(mono_size +
                            "box { max_m { x: 0.002 y: 0.002 z: 0.001 } }\n"
                            "count: 12 rate_per_s: 100 interval_s: 0.1 max_attempts: 100\n");
  Inserter ins(s);
  const auto first = ins.due(0, {}, {});
  EXPECT_GE(first.size(), 1u);
  EXPECT_LE(first.size(), 4u);  // at most 4 unit spheres in a 2 x 2 x 1 box
  std::vector<Vec3> x;
  std::vector<double> r;
  for (const auto& p : first) {
    x.push_back(p.x);
    r.push_back(p.radius);
  }
  EXPECT_TRUE(ins.due(0.05, {}, {}).empty());  // no new batch yet: no retry
  EXPECT_TRUE(ins.due(0.1, x, r).empty());     // still full: nothing fits, nothing lost
  std::uint64_t total = first.size();
  for (int k = 2; k < 40 && !ins.done(); ++k) total += ins.due(0.1 * k, {}, {}).size();
  EXPECT_EQ(total, 12u);
  EXPECT_TRUE(ins.done());
}

TEST(InsertionUnit, SaveAndRestoreMidInsertionGivesIdenticalOutput) {
  // Continuous, polydisperse, into a region whose earlier grains are still partly there (moved
  // down by 1 mm per batch), so that placements depend on the existing grains.
  InsertionSpec s = spec_of(
      "size { uniform { min_diameter_m: 0.001 max_diameter_m: 0.003 } }\n"
      "box { max_m { x: 0.01 y: 0.01 z: 0.01 } }\n"
      "count: 300 seed: 3 rate_per_s: 2000 interval_s: 0.01 max_attempts: 50\n");
  struct World {
    std::vector<Vec3> x;
    std::vector<double> r;
    std::vector<std::uint64_t> out;
    void run(Inserter& ins, int from, int to) {
      for (int k = from; k < to; ++k) {
        for (auto& p : x) p.z -= 0.001;
        const auto ps = ins.due(0.01 * k, x, r);
        const auto b = bits_of(ps);
        out.insert(out.end(), b.begin(), b.end());
        for (const auto& p : ps) {
          x.push_back(p.x);
          r.push_back(p.radius);
        }
      }
    }
  };
  World a, b;
  Inserter ia(s);
  a.run(ia, 0, 30);
  Inserter ib(s);
  b.run(ib, 0, 12);
  const std::vector<std::uint8_t> state = ib.save();
  Inserter ic(s);
  ic.restore(state);
  EXPECT_EQ(ic.inserted(), ib.inserted());
  b.run(ic, 12, 30);
  EXPECT_GT(ia.inserted(), ib.inserted());
  EXPECT_EQ(ic.inserted(), ia.inserted());
  EXPECT_EQ(a.out, b.out);
  EXPECT_EQ(ic.save(), ia.save());
}

TEST(InsertionUnit, RestoreRefusesAnotherInsertionsState) {
  InsertionSpec s = spec_of(mono_size + small_box + "count: 5 seed: 1\n");
  Inserter a(s);
  s.seed = 2;
  Inserter b(s);
  EXPECT_THROW(b.restore(a.save()), RunError);
  auto bytes = a.save();
  bytes.pop_back();
  EXPECT_THROW(a.restore(bytes), RunError);
  EXPECT_THROW(a.restore({1, 2, 3}), RunError);
}

}  // namespace
}  // namespace qs::dem
