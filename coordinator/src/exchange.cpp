#include "exchange.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs::coord {

pb::Envelope Exchange::advance_envelope(Role role, std::uint64_t w, std::uint32_t it, double t0, double t1,
                                        const FieldSet* input, const FieldSet* input_start, Frames& extra) {
  pb::Envelope env;
  env.set_window(w);
  env.set_iteration(it);
  env.set_t_start_s(t0);
  env.set_t_end_s(t1);
  auto* a = env.mutable_advance();
  if (role == Role::dem) a->set_substeps(s_.dem_substeps);
  extra.clear();
  // Only the fields the scene sends to this node (coupling.dem_sends / cfd_sends): the buffers
  // are shared, not copied.
  const auto sent_by = s_.sends.find(role == Role::dem ? Role::cfd : Role::dem);
  const std::vector<std::string>* only = sent_by != s_.sends.end() && sent_by->second ? &*sent_by->second : nullptr;
  auto put = [&](const FieldSet& f, pb::FieldSet* out) {
    if (!only) return wire::encode_fields(f, out, extra);
    FieldSet sent;
    sent.kind = f.kind;
    sent.t_s = f.t_s;
    sent.grid = f.grid;
    for (const auto& field : f.fields)
      if (std::find(only->begin(), only->end(), field.name) != only->end()) sent.fields.push_back(field);
    wire::encode_fields(sent, out, extra);
  };
  if (input) put(*input, a->mutable_input());
  if (input_start) put(*input_start, a->mutable_input_start());
  return env;
}

void Exchange::simple(Role role, std::uint64_t w, std::uint32_t it, pb::Envelope env) {
  env.set_window(w);
  env.set_iteration(it);
  session_.call(role, std::move(env), pb::Envelope::kReady);
}

void Exchange::save(Role role, std::uint64_t w, std::uint32_t it, std::uint32_t slot) {
  pb::Envelope e;
  e.mutable_save_state()->set_slot(slot);
  simple(role, w, it, e);
}

void Exchange::restore(Role role, std::uint64_t w, std::uint32_t it, std::uint32_t slot) {
  pb::Envelope e;
  e.mutable_restore_state()->set_slot(slot);
  simple(role, w, it, e);
}

FieldSet Exchange::advance(Role role, std::uint64_t w, std::uint32_t it, double t0, double t1, const FieldSet* input,
                           const FieldSet* input_start) {
  Frames extra;
  pb::Envelope env = advance_envelope(role, w, it, t0, t1, input, input_start, extra);
  if (!check_determinism_) return session_.call(role, env, pb::Envelope::kAdvanced, extra).fields;
  // Determinism check: advance, go back, advance again, compare bit for bit.
  save(role, w, it, kDeterminismSlot);
  Reply a = session_.call(role, env, pb::Envelope::kAdvanced, extra);
  restore(role, w, it, kDeterminismSlot);
  Reply b = session_.call(role, env, pb::Envelope::kAdvanced, extra);
  if (auto d = first_difference(a.fields, b.fields)) {
    status = "not_deterministic";
    throw RunError(fmt::format("{} node, window {}, iteration {}", role_name(role), w, it),
                   fmt::format("the window repeated from saved state gave other bits: {}", d->detail),
                   "a node gives the same output for the same state and inputs (replay and "
                   "implicit coupling rely on it)",
                   "look for state that save_state misses, uninitialised memory, or "
                   "order-dependent reductions");
  }
  return std::move(b.fields);
}

}  // namespace qs::coord
