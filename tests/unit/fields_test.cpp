// FieldSet: flattening for the coupling vector, bitwise comparison, and the wire encoding.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "quicksand/error.hpp"
#include "quicksand/fields.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/wire_codec.hpp"

namespace qs {
namespace {

FieldSet particles() {
  FieldSet f;
  f.kind = FieldSetKind::particle_state;
  f.t_s = 0.25;
  const std::vector<std::int64_t> ids{7, 8};
  const std::vector<double> pos{1, 2, 3, 4, 5, 6}, r{0.1, 0.2};
  f.add_i64("ids", ids);
  f.add_f64("positions", pos, 3);
  f.add_f64("radii", r);
  return f;
}

TEST(FieldsUnit, FlattenSkipsIntegersAndRoundTrips) {
  const FieldSet f = particles();
  const auto v = f.flatten_f64();
  ASSERT_EQ(v.size(), 8u);
  EXPECT_EQ(v[0], 1);
  EXPECT_EQ(v[6], 0.1);
  std::vector<double> w(v);
  w[7] = 9;
  const FieldSet g = f.with_f64(w);
  EXPECT_EQ(g.find("radii")->f64_at(1), 9);
  EXPECT_EQ(g.find("ids")->to_i64()[1], 8);
  EXPECT_EQ(f.find("radii")->f64_at(1), 0.2);  // the original is untouched
}

TEST(FieldsUnit, FirstDifferenceIsBitwise) {
  const FieldSet a = particles();
  EXPECT_FALSE(first_difference(a, a));
  auto v = a.flatten_f64();
  v[4] = std::nextafter(v[4], 10.0);  // one ulp
  const auto d = first_difference(a, a.with_f64(v));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->field, "positions");
  EXPECT_EQ(d->index, 4u);
  // -0.0 and 0.0 compare equal as numbers but not as bits.
  FieldSet z1, z2;
  const double p = 0.0, m = -0.0;
  z1.add_f64("x", std::span(&p, 1));
  z2.add_f64("x", std::span(&m, 1));
  EXPECT_TRUE(first_difference(z1, z2));
  // Layout differences are reported as such.
  FieldSet b = a;
  b.fields.pop_back();
  EXPECT_EQ(first_difference(a, b)->field, "<layout>");
}

TEST(FieldsUnit, WireRoundTripIsZeroCopyAndExact) {
  const FieldSet a = particles();
  wire::pb::FieldSet desc;
  Frames frames{Buffer(std::string("envelope"))};
  Frames raw;
  wire::encode_fields(a, &desc, raw);
  ASSERT_EQ(raw.size(), 3u);
  EXPECT_EQ(desc.fields(1).frame(), 2u);              // frame 0 is the envelope
  EXPECT_EQ(raw[1].data(), a.fields[1].data.data());  // the same bytes, not a copy
  for (auto& f : raw) frames.push_back(f);
  const FieldSet b = wire::decode_fields(desc, frames, "test");
  EXPECT_FALSE(first_difference(a, b));
  EXPECT_EQ(b.kind, FieldSetKind::particle_state);
}

TEST(FieldsUnit, MalformedDescriptionIsAPeerError) {
  const FieldSet a = particles();
  wire::pb::FieldSet desc;
  Frames frames{Buffer(std::string("envelope"))}, raw;
  wire::encode_fields(a, &desc, raw);
  for (auto& f : raw) frames.push_back(f);
  EXPECT_NO_THROW(wire::decode_fields(desc, frames, "test"));
  desc.mutable_fields(1)->set_count(3);  // claims 3 x 3 values, the frame has 2 x 3
  EXPECT_THROW(wire::decode_fields(desc, frames, "test"), PeerError);
  desc.mutable_fields(1)->set_count(2);
  desc.mutable_fields(1)->set_frame(9);
  EXPECT_THROW(wire::decode_fields(desc, frames, "test"), PeerError);
}

TEST(FieldsUnit, OverflowingCountIsAPeerError) {
  wire::pb::FieldSet desc;
  auto* d = desc.add_fields();
  d->set_name("x");
  d->set_dtype(wire::pb::F64);
  d->set_components(1);
  d->set_count((1ULL << 61) + 1);  // count * 8 wraps to 8
  d->set_frame(1);
  Frames frames{Buffer(std::string("envelope")), Buffer(std::string(8, '\0'))};
  EXPECT_THROW(wire::decode_fields(desc, frames, "test"), PeerError);
}

TEST(FieldsUnit, AnOversizedEnvelopeIsAPeerError) {
  Frames frames{Buffer(std::vector<std::uint8_t>((64u << 20) + 1, 0))};
  EXPECT_THROW(wire::decode_envelope(frames, "test"), PeerError);
}

TEST(FieldsUnit, GridsAndKindsAreComparedToo) {
  FieldSet a = particles(), b = particles();
  b.kind = FieldSetKind::generic;
  EXPECT_EQ(first_difference(a, b)->field, "<layout>");
  FieldSet c = particles(), d = particles();
  c.grid = Grid{};
  d.grid = Grid{};
  d.grid->spacing_m[2] = 1e-3;
  EXPECT_EQ(first_difference(c, d)->field, "<layout>");
}

TEST(FieldsUnit, AMovedFromBufferIsEmpty) {
  Buffer a(std::string("bytes"));
  Buffer b(std::move(a));
  EXPECT_EQ(b.view(), "bytes");
  EXPECT_TRUE(a.empty());  // NOLINT(bugprone-use-after-move): the state after a move is the point
  EXPECT_EQ(a.data(), nullptr);
}

TEST(HashUnit, KnownValues) {
  // FNV-1a 64 reference values (Fowler/Noll/Vo test vectors).
  EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(config_hash_string("a"), "fnv1a64:af63dc4c8601ec8c");
  // The frame digest sees every byte, including a tail shorter than 8 bytes.
  const char x[] = "0123456789abc", y[] = "0123456789abd";
  EXPECT_NE(frame_digest(x, 13), frame_digest(y, 13));
  EXPECT_NE(frame_digest(x, 12), frame_digest(x, 13));
}

}  // namespace
}  // namespace qs
