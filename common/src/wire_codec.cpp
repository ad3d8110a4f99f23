#include "quicksand/wire_codec.hpp"

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs::wire {

void encode_fields(const FieldSet& set, pb::FieldSet* desc, Frames& raw) {
  desc->set_kind(static_cast<pb::FieldSetKind>(static_cast<int>(set.kind)));
  desc->set_t_s(set.t_s);
  if (set.grid) {
    auto* g = desc->mutable_grid();
    for (int i = 0; i < 3; ++i) {
      g->add_origin_m(set.grid->origin_m[i]);
      g->add_spacing_m(set.grid->spacing_m[i]);
      g->add_dims(set.grid->dims[i]);
    }
  }
  for (const auto& f : set.fields) {
    auto* d = desc->add_fields();
    d->set_name(f.name);
    d->set_dtype(f.dtype == DType::f64 ? pb::F64 : pb::I64);
    d->set_components(f.components);
    d->set_count(f.count);
    d->set_frame(static_cast<std::uint32_t>(raw.size() + 1));  // frame 0 is the Envelope
    raw.push_back(f.data);
  }
}

FieldSet decode_fields(const pb::FieldSet& desc, const Frames& frames, const std::string& who) {
  FieldSet set;
  set.kind = static_cast<FieldSetKind>(static_cast<int>(desc.kind()));
  set.t_s = desc.t_s();
  if (desc.has_grid()) {
    const auto& g = desc.grid();
    if (g.origin_m_size() != 3 || g.spacing_m_size() != 3 || g.dims_size() != 3)
      throw PeerError(who, "a grid description needs 3 values each of origin, spacing and dims",
                      "docs/protocol.md, FieldSet", "fix the sending node");
    Grid grid;
    for (int i = 0; i < 3; ++i) {
      grid.origin_m[i] = g.origin_m(i);
      grid.spacing_m[i] = g.spacing_m(i);
      grid.dims[i] = g.dims(i);
    }
    set.grid = grid;
  }
  for (const auto& d : desc.fields()) {
    if (d.dtype() != pb::F64 && d.dtype() != pb::I64)
      throw PeerError(who, fmt::format("field '{}' has no dtype", d.name()), "dtype is F64 or I64",
                      "fix the sending node");
    if (d.frame() == 0 || d.frame() >= frames.size())
      throw PeerError(who,
                      fmt::format("field '{}' names frame {}, but the message has {} frames", d.name(),
                                  d.frame(), frames.size()),
                      "frames are counted from 1 after the envelope", "fix the sending node");
    const Buffer& b = frames[d.frame()];
    const std::uint32_t comps = d.components() == 0 ? 1 : d.components();
    std::uint64_t values = 0, expect = 0;
    const bool overflow = __builtin_mul_overflow(d.count(), static_cast<std::uint64_t>(comps), &values) ||
                          __builtin_mul_overflow(values, std::uint64_t{8}, &expect);
    if (overflow || b.size() != expect)
      throw PeerError(who,
                      fmt::format("field '{}' ({} x {} values) needs {} bytes, its frame has {}", d.name(),
                                  d.count(), comps, expect, b.size()),
                      "a frame holds count * components packed 8-byte values", "fix the sending node");
    set.fields.push_back(
        Field{d.name(), d.dtype() == pb::F64 ? DType::f64 : DType::i64, comps, d.count(), b});
  }
  return set;
}

FieldSet reply_fields(const pb::Envelope& env, const Frames& frames, const std::string& who) {
  if (env.has_advanced()) return decode_fields(env.advanced().output(), frames, who);
  if (env.has_ready() && env.ready().has_output()) return decode_fields(env.ready().output(), frames, who);
  return {};
}

Buffer encode_envelope(const pb::Envelope& env) {
  std::string bytes;
  env.SerializeToString(&bytes);
  return Buffer(std::move(bytes));
}

pb::Envelope decode_envelope(const Frames& frames, const std::string& who) {
  pb::Envelope env;
  // An envelope describes data, it does not carry them: anything near protobuf's 2 GiB limit is
  // not a quicksand message (and would abort the parser).
  constexpr std::size_t kMaxEnvelope = 64u << 20;
  if (!frames.empty() && frames[0].size() > kMaxEnvelope)
    throw PeerError(who, fmt::format("sent a first frame of {} bytes", frames[0].size()),
                    "an Envelope is at most 64 MiB; arrays travel in the raw frames after it",
                    "check that the node speaks the quicksand protocol (docs/protocol.md)");
  if (frames.empty() || !env.ParseFromArray(frames[0].data(), static_cast<int>(frames[0].size())))
    throw PeerError(who, "sent a message whose first frame is not a quicksand Envelope",
                    "every message starts with a serialized quicksand.wire.v1.Envelope",
                    "check that the node speaks the quicksand protocol (docs/protocol.md)");
  return env;
}

const char* body_name(const pb::Envelope& env) {
  switch (env.body_case()) {
    case pb::Envelope::kHello:
      return "Hello";
    case pb::Envelope::kConfigure:
      return "Configure";
    case pb::Envelope::kConfigured:
      return "Configured";
    case pb::Envelope::kInit:
      return "Init";
    case pb::Envelope::kAdvance:
      return "Advance";
    case pb::Envelope::kSaveState:
      return "SaveState";
    case pb::Envelope::kRestoreState:
      return "RestoreState";
    case pb::Envelope::kWriteOutput:
      return "WriteOutput";
    case pb::Envelope::kShutdown:
      return "Shutdown";
    case pb::Envelope::kReady:
      return "Ready";
    case pb::Envelope::kAdvanced:
      return "Advanced";
    case pb::Envelope::kFinished:
      return "Finished";
    case pb::Envelope::kError:
      return "Error";
    case pb::Envelope::BODY_NOT_SET:
      return "(empty)";
  }
  return "?";
}

}  // namespace qs::wire
