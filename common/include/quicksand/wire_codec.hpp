// The edge between quicksand's own types and the generated wire protobuf types. Used by the node
// SDK and the coordinator; solvers never include this.
#pragma once

#include "quicksand/buffer.hpp"
#include "quicksand/fields.hpp"
#include "quicksand/node.hpp"
#include "quicksand/wire/v1/messages.pb.h"

namespace qs::wire {

namespace pb = ::quicksand::wire::v1;

// Describes `set` into `desc` and appends its arrays to `raw` (zero copy). `raw` holds the raw
// frames that follow the Envelope, so the k-th of them is frame k + 1 of the message.
void encode_fields(const FieldSet& set, pb::FieldSet* desc, Frames& raw);
// Builds a FieldSet from a description and the message's frames (zero copy). Throws PeerError
// when the description does not match the frames.
FieldSet decode_fields(const pb::FieldSet& desc, const Frames& frames, const std::string& who);

// The output a reply carries: Advanced.output, or Ready.output (the reply to Init); empty otherwise.
FieldSet reply_fields(const pb::Envelope& env, const Frames& frames, const std::string& who);

// Roles on the wire. An unspecified role reads as DEM; callers that care check for it first.
inline pb::Role to_wire(Role r) {
  return r == Role::dem ? pb::DEM : pb::CFD;
}
inline Role from_wire(pb::Role r) {
  return r == pb::CFD ? Role::cfd : Role::dem;
}

// A node's report (Configured, and the partner's in Configure and Init) to and from the wire.
void report_to_wire(const NodeReport& r, pb::NodeReport* w);
NodeReport report_from_wire(const pb::NodeReport& w);

// Frame 0 of a message.
Buffer encode_envelope(const pb::Envelope& env);
pb::Envelope decode_envelope(const Frames& frames, const std::string& who);

const char* body_name(const pb::Envelope& env);

}  // namespace qs::wire
