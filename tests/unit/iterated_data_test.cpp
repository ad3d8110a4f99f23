// The implicit scheme's data (coordinator/src/iterated_data.hpp): per-particle values gathered in
// id order, so that the same grains in another memory order (the DEM's spatial sort) give the same
// vector, and scatter puts each value back at its grain; convergence judged per named datum.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "iterated_data.hpp"
#include "quicksand/error.hpp"

namespace qs::coord {
namespace {

// Three grains with ids `ids`; grain i's force is (10 id, 0, -id), its position (id, 0, 0).
FieldSet grains(const std::vector<std::int64_t>& ids) {
  std::vector<double> x, f, beta;
  for (auto id : ids) {
    x.insert(x.end(), {double(id), 0.0, 0.0});
    f.insert(f.end(), {10.0 * double(id), 0.0, -double(id)});
    beta.push_back(0.5 * double(id));
  }
  FieldSet s;
  s.add_i64("ids", ids);
  s.add_f64("positions", x, 3);
  s.add_f64("fluid_force", f, 3);
  s.add_f64("drag_beta", beta);
  return s;
}

const std::vector<DatumMeasure> kForces{{"fluid_force", 0, 1e-6}, {"drag_beta", 0, 1e-6}};

TEST(IteratedDataUnit, AReorderedOutputGivesTheSameVector) {
  const FieldSet a = grains({7, 3, 5}), b = grains({5, 7, 3});
  const IteratedData d(a, kForces, "test");
  EXPECT_TRUE(d.same_layout(b));
  const Eigen::VectorXd va = d.gather(a), vb = d.gather(b);
  ASSERT_EQ(va.size(), 3 * 3 + 3 * 3 + 3);  // every f64 field is accelerated
  EXPECT_EQ(va, vb);
  // Id order: the positions segment starts with the grain of id 3.
  EXPECT_EQ(va[0], 3.0);
  EXPECT_EQ(va[3], 5.0);
}

TEST(IteratedDataUnit, ScatterPutsEachValueBackAtItsGrain) {
  const FieldSet a = grains({7, 3, 5});
  const IteratedData d(a, kForces, "test");
  Eigen::VectorXd v = d.gather(a);
  v *= 2;  // every value doubled, in id order
  const FieldSet b = grains({5, 7, 3});
  const FieldSet out = d.scatter(b, v);
  const std::vector<double> f = out.find("fluid_force")->to_f64();
  const std::vector<std::int64_t> ids = out.find("ids")->to_i64();
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(f[3 * i], 20.0 * double(ids[i])) << "grain " << ids[i];
}

TEST(IteratedDataUnit, AnInsertionIsALayoutChangeAReorderIsNot) {
  const IteratedData d(grains({7, 3, 5}), kForces, "test");
  EXPECT_TRUE(d.same_layout(grains({3, 5, 7})));
  EXPECT_FALSE(d.same_layout(grains({3, 5, 7, 9})));
  EXPECT_FALSE(d.same_layout(grains({3, 5, 8})));  // one grain left, another came
}

TEST(IteratedDataUnit, ConvergenceIsJudgedOnTheNamedDataOnly) {
  const FieldSet a = grains({1, 2, 3});
  const IteratedData d(a, kForces, "test");
  const Eigen::VectorXd x = d.gather(a);
  Eigen::VectorXd g = x;
  g[0] += 1.0;  // a position moves by 1 m: not judged
  auto r = d.residuals(x, g);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_TRUE(r[0].converged && r[1].converged);
  g[9] += 1e-3;  // the first force component of grain 1 (10 N) moves by 1e-3: above 1e-6 of the norm
  r = d.residuals(x, g);
  EXPECT_EQ(r[0].name, "fluid_force");
  EXPECT_FALSE(r[0].converged);
  EXPECT_TRUE(r[1].converged);
  EXPECT_EQ(d.names(), "fluid_force, drag_beta");
}

TEST(IteratedDataUnit, AMissingDatumOrATwiceUsedIdIsRefused) {
  EXPECT_THROW(IteratedData(grains({1, 2}), {{"pressure", 0, 1e-6}}, "test"), PeerError);
  EXPECT_THROW(IteratedData(grains({1, 1}), kForces, "test"), PeerError);
}

TEST(IteratedDataUnit, TheDefaultIsTheFluidForceWhenTheNodeWritesIt) {
  const FieldSet a = grains({1});
  EXPECT_EQ(default_iterated_data({"ids", "positions", "fluid_force", "drag_beta"}, a),
            (std::vector<std::string>{"fluid_force", "drag_beta"}));
  FieldSet osc;
  const double v = 1;
  osc.add_f64("displacement", std::span(&v, 1));
  EXPECT_EQ(default_iterated_data({"displacement"}, osc), (std::vector<std::string>{"displacement"}));
}

}  // namespace
}  // namespace qs::coord
