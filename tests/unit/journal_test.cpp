// The journal: records survive a crash up to the last complete one; modes; the tail.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "quicksand/error.hpp"
#include "quicksand/hash.hpp"
#include "quicksand/journal.hpp"
#include "run_helpers.hpp"

namespace qs::journal {
namespace {

Frames msg(int i) {
  Frames f;
  f.push_back(Buffer(std::string("env") + std::to_string(i)));
  f.push_back(Buffer(std::vector<std::uint8_t>(100 + i, static_cast<std::uint8_t>(i))));
  return f;
}

pb::Header header() {
  pb::Header h;
  h.set_scene_text("name: \"t\"\n");
  add_descriptors(&h);
  return h;
}

TEST(JournalUnit, WritesAndReadsEveryRecord) {
  test::TempDir dir;
  {
    Writer w(dir / "j", Options{Mode::full, 0}, header());
    for (int i = 0; i < 5; ++i) w.record(pb::TO_NODE, 1, i, 0, msg(i), 0.1 * i);
    w.finish("ok", 5);
  }
  const Contents c = read(dir / "j");
  EXPECT_EQ(c.header.scene_text(), "name: \"t\"\n");
  EXPECT_GE(c.header.descriptors().file_size(), 3);
  ASSERT_EQ(c.records.size(), 5u);
  EXPECT_TRUE(c.finished);
  EXPECT_EQ(c.status, "ok");
  EXPECT_FALSE(c.truncated);
  const Frames f = frames_of(c.records[3]);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].view(), "env3");
  EXPECT_EQ(f[1].size(), 103u);
}

TEST(JournalUnit, ATornLastRecordIsDroppedAndTheRestRead) {
  test::TempDir dir;
  {
    Writer w(dir / "j", Options{Mode::full, 0}, header());
    for (int i = 0; i < 4; ++i) w.record(pb::FROM_NODE, 2, i, 0, msg(i), 0);
  }
  // Simulate a crash in the middle of the last record: cut 10 bytes off the end.
  const auto size = std::filesystem::file_size(dir / "j");
  std::filesystem::resize_file(dir / "j", size - 10);
  const Contents c = read(dir / "j");
  EXPECT_EQ(c.records.size(), 3u);
  EXPECT_TRUE(c.truncated);
  EXPECT_FALSE(c.finished);
}

TEST(JournalUnit, HeadersModeKeepsDigestsNotPayloads) {
  test::TempDir dir;
  {
    Writer w(dir / "j", Options{Mode::headers, 0}, header());
    w.record(pb::TO_NODE, 1, 0, 0, msg(1), 0);
  }
  const Contents c = read(dir / "j");
  ASSERT_EQ(c.records.size(), 1u);
  EXPECT_EQ(c.records[0].frames_size(), 0);
  ASSERT_EQ(c.records[0].frame_digests_size(), 1);
  EXPECT_EQ(c.records[0].frame_sizes(0), 101u);
  const Frames m = msg(1);
  EXPECT_EQ(c.records[0].frame_digests(0), frame_digest(m[1].data(), m[1].size()));
}

TEST(JournalUnit, WindowModeWritesTheLastKWindowsOnFailure) {
  test::TempDir dir;
  {
    Writer w(dir / "j", Options{Mode::window, 2}, header());
    for (int i = 0; i < 6; ++i) w.record(pb::TO_NODE, 1, i, 0, msg(i), 0);
    w.flush_tail();
    w.finish("node_failed", 6);
  }
  const Contents c = read(dir / "j");
  int tail = 0;
  for (const auto& r : c.records)
    if (r.replayed_tail()) {
      ++tail;
      EXPECT_GE(r.window(), 4u);
      EXPECT_EQ(r.frames_size(), 1);
    }
  EXPECT_EQ(tail, 2);
  EXPECT_EQ(c.records.size(), 8u);
}

TEST(JournalUnit, NotAJournalIsAConfigError) {
  test::TempDir dir;
  std::ofstream(dir / "x") << "hello";
  EXPECT_THROW(read(dir / "x"), ConfigError);
  EXPECT_THROW(read(dir / "missing"), ConfigError);
  EXPECT_THROW(parse_mode("window:0"), ConfigError);
  EXPECT_THROW(parse_mode("everything"), ConfigError);
  EXPECT_EQ(parse_mode("window:3").window_k, 3u);
}

}  // namespace
}  // namespace qs::journal
