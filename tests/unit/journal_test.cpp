// The journal: records survive a crash up to the last complete one; modes; the tail.
#include <gtest/gtest.h>

#include <cstring>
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

// A node's output forwarded to its partner is the same Buffer: FULL stores it once and the
// reader restores both records whole.
TEST(JournalUnit, ForwardedFramesAreStoredOnce) {
  test::TempDir dir;
  const Buffer big(std::vector<std::uint8_t>(1 << 20, 0x5a));
  const Buffer small(std::string("tiny"));
  {
    Writer w(dir / "j", Options{Mode::full, 0}, header());
    w.record(pb::FROM_NODE, 1, 0, 0, Frames{Buffer(std::string("e1")), big, small}, 0);
    w.record(pb::TO_NODE, 2, 0, 0, Frames{Buffer(std::string("e2")), small, big}, 0);
  }
  // Once, not twice: 1 MiB of payload plus the header (about 12 KB of .proto descriptors).
  EXPECT_LT(std::filesystem::file_size(dir / "j"), (1u << 20) + (64u << 10));
  const Contents c = read(dir / "j");
  ASSERT_EQ(c.records.size(), 2u);
  const Frames second = frames_of(c.records[1]);
  ASSERT_EQ(second.size(), 3u);
  EXPECT_EQ(second[1].view(), "tiny");
  ASSERT_EQ(second[2].size(), big.size());
  EXPECT_EQ(std::memcmp(second[2].data(), big.data(), big.size()), 0);
  EXPECT_EQ(c.records[1].frame_refs_size(), 0);  // resolved by the reader
}

TEST(JournalUnit, HeadersModeDigestOfAForwardedFrameIsTheSame) {
  test::TempDir dir;
  std::vector<std::uint8_t> bytes(1 << 16);
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<std::uint8_t>(i * 7);
  const Buffer big(bytes);
  {
    Writer w(dir / "j", Options{Mode::headers, 0}, header());
    w.record(pb::FROM_NODE, 1, 0, 0, Frames{Buffer(std::string("e1")), big}, 0);
    w.record(pb::TO_NODE, 2, 0, 0, Frames{Buffer(std::string("e2")), big}, 0);
  }
  const Contents c = read(dir / "j");
  ASSERT_EQ(c.records.size(), 2u);
  EXPECT_EQ(c.records[0].frame_digests(0), frame_digest(bytes.data(), bytes.size()));
  EXPECT_EQ(c.records[1].frame_digests(0), c.records[0].frame_digests(0));
}

TEST(JournalUnit, AFullDiskIsARunErrorNotASilentLoss) {
  // /dev/full accepts the open and fails every write with ENOSPC.
  EXPECT_THROW(
      {
        Writer w("/dev/full", Options{Mode::full, 0}, header());
        w.record(pb::TO_NODE, 1, 0, 0, msg(1), 0);
      },
      RunError);
}

TEST(JournalUnit, ADamagedFrameReferenceReadsAsTruncated) {
  test::TempDir dir;
  const Buffer big(std::vector<std::uint8_t>(1 << 14, 1));
  {
    Writer w(dir / "j", Options{Mode::full, 0}, header());
    w.record(pb::FROM_NODE, 1, 0, 0, Frames{Buffer(std::string("e1")), big}, 0);
    // A record whose reference points at a frame that does not exist (as a damaged file would).
    pb::Record r;
    r.set_direction(pb::TO_NODE);
    r.add_frame_sizes(big.size());
    auto* ref = r.add_frame_refs();
    ref->set_frame(1);
    ref->set_record(0);
    ref->set_source_frame(0x80000001u);
    std::string bytes;
    r.SerializeToString(&bytes);
    std::FILE* f = std::fopen((dir / "j").c_str(), "ab");
    const std::uint32_t n = static_cast<std::uint32_t>(bytes.size());
    std::fwrite(&n, 4, 1, f);
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  const Contents c = read(dir / "j");
  EXPECT_TRUE(c.truncated);
  EXPECT_EQ(c.records.size(), 1u);
}

TEST(JournalUnit, NotAJournalIsAConfigError) {
  test::TempDir dir;
  std::ofstream(dir / "x") << "hello";
  EXPECT_THROW(read(dir / "x"), ConfigError);
  EXPECT_THROW(read(dir / "missing"), ConfigError);
  EXPECT_THROW(parse_mode("window:0"), ConfigError);
  EXPECT_THROW(parse_mode("everything"), ConfigError);
  EXPECT_EQ(parse_mode("window:3").window_k, 3u);
  EXPECT_THROW(parse_mode("window:4294967296"), ConfigError);
  EXPECT_THROW(parse_mode("window: 3"), ConfigError);
}

}  // namespace
}  // namespace qs::journal
