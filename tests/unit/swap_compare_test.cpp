// replay --swap's field comparison (coordinator/src/swap_compare.hpp): items matched by ids, the
// figures per field, and what is reported instead of compared.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "swap_compare.hpp"

namespace qs::coord {
namespace {

FieldSet particles(std::vector<std::int64_t> ids, std::vector<double> xyz) {
  FieldSet s;
  s.kind = FieldSetKind::particle_state;
  s.add_i64("ids", ids);
  s.add_f64("positions", xyz, 3);
  return s;
}

const FieldDifferences& row(const ReplyDifferences& d, const std::string& field) {
  for (const auto& f : d.fields)
    if (f.field == field) return f;
  ADD_FAILURE() << "no row for " << field;
  return d.fields.front();
}

TEST(SwapCompareUnit, ItemsAreMatchedByIdWhateverTheirOrder) {
  // The same three grains, the live node holding them in another order, one coordinate off by 0.5.
  const FieldSet rec = particles({1, 2, 3}, {1, 0, 0, 2, 0, 0, 3, 0, 0});
  const FieldSet live = particles({3, 1, 2}, {3, 0, 0, 1, 0, 0, 2.5, 0, 0});
  const ReplyDifferences d = field_differences(live, rec);
  EXPECT_TRUE(d.by_id);
  EXPECT_EQ(d.live_only, 0u);
  EXPECT_EQ(d.recorded_only, 0u);
  ASSERT_EQ(d.fields.size(), 1u);  // the ids are the key, not a row
  const auto& p = row(d, "positions");
  EXPECT_EQ(p.count, 9u);
  EXPECT_EQ(p.max_abs, 0.5);
  // RMS over the 9 values: sqrt(0.25 / 9) against sqrt((1 + 4 + 9) / 9): exact up to rounding.
  EXPECT_NEAR(p.rms_diff(), std::sqrt(0.25 / 9), 1e-15);
  EXPECT_NEAR(p.rms_recorded(), std::sqrt(14.0 / 9), 1e-15);
  EXPECT_NEAR(p.rel_rms(), 0.5 / std::sqrt(14.0), 1e-15);
  EXPECT_TRUE(p.note.empty());
}

TEST(SwapCompareUnit, AnotherIdSetIsCountedAndTheCommonGrainsCompared) {
  const FieldSet rec = particles({1, 2, 3}, {1, 0, 0, 2, 0, 0, 3, 0, 0});
  const FieldSet live = particles({1, 2, 4}, {1, 0, 0, 2, 0, 0, 9, 9, 9});
  const ReplyDifferences d = field_differences(live, rec);
  EXPECT_EQ(d.live_only, 1u);
  EXPECT_EQ(d.recorded_only, 1u);
  const auto& p = row(d, "positions");
  EXPECT_EQ(p.count, 6u);  // grains 1 and 2
  EXPECT_EQ(p.max_abs, 0.0);
  EXPECT_EQ(p.rel_rms(), 0.0);
}

TEST(SwapCompareUnit, WithoutIdsValuesArePairedByPositionWhenTheSizesAgree) {
  FieldSet rec, live, other;
  rec.add_f64("pressure", std::vector<double>{1, 2, 3, 4});
  live.add_f64("pressure", std::vector<double>{1, 2, 3, 5});
  other.add_f64("pressure", std::vector<double>{1, 2, 3});
  const auto& p = row(field_differences(live, rec), "pressure");
  EXPECT_FALSE(field_differences(live, rec).by_id);
  EXPECT_EQ(p.count, 4u);
  EXPECT_EQ(p.max_abs, 1.0);
  const ReplyDifferences sized = field_differences(other, rec);
  EXPECT_EQ(sized.fields[0].count, 0u);
  EXPECT_EQ(sized.fields[0].note, "sizes 3 (live) against 4 (recorded)");
}

TEST(SwapCompareUnit, AFieldOnOneSideOnlyOrOfOtherComponentsIsNotedNotCompared) {
  FieldSet rec = particles({1}, {1, 2, 3});
  FieldSet live = particles({1}, {1, 2, 3});
  rec.add_f64("drag_beta", std::vector<double>{1});
  live.add_f64("fluid_force", std::vector<double>{1, 2, 3}, 3);
  live.add_f64("radii", std::vector<double>{1, 2, 3}, 3);
  rec.add_f64("radii", std::vector<double>{1});
  const ReplyDifferences d = field_differences(live, rec);
  EXPECT_EQ(row(d, "drag_beta").note, "recorded only");
  EXPECT_EQ(row(d, "fluid_force").note, "live only");
  EXPECT_EQ(row(d, "radii").note, "components 3 (live) against 1 (recorded)");
  EXPECT_EQ(row(d, "positions").count, 3u);
}

TEST(SwapCompareUnit, ZeroRecordedValuesGiveZeroOrInfiniteRelativeRms) {
  FieldSet rec, same, off;
  rec.add_f64("f", std::vector<double>{0, 0});
  same.add_f64("f", std::vector<double>{0, 0});
  off.add_f64("f", std::vector<double>{0, 1e-3});
  EXPECT_EQ(field_differences(same, rec).fields[0].rel_rms(), 0.0);
  EXPECT_TRUE(std::isinf(field_differences(off, rec).fields[0].rel_rms()));
  FieldSet nan;
  nan.add_f64("f", std::vector<double>{std::numeric_limits<double>::quiet_NaN(), 0});
  EXPECT_TRUE(std::isnan(field_differences(nan, rec).fields[0].max_abs));  // a NaN is not hidden by max
}

}  // namespace
}  // namespace qs::coord
