// What every coupling scheme does with the nodes (scheme.hpp): advance a node with an input (only
// the fields the scene sends it), save and restore its state, and, with --check-determinism,
// repeat each advance from saved state and compare the bits. It holds each node's latest accepted
// output and the run's status when an exchange fails.
#pragma once

#include <cstdint>
#include <string>

#include "quicksand/fields.hpp"
#include "scene.hpp"
#include "session.hpp"

namespace qs::coord {

class Exchange {
 public:
  Exchange(const ResolvedScene& s, Session& session, bool check_determinism)
      : s_(s), session_(session), check_determinism_(check_determinism) {}

  // An Advance for `role` over [t0, t1] with `input` (and `input_start`, LINEAR waveform), the
  // input cut to the fields the scene sends `role`; the frames go to `extra`.
  pb::Envelope advance_envelope(Role role, std::uint64_t w, std::uint32_t it, double t0, double t1,
                                const FieldSet* input, const FieldSet* input_start, Frames& extra);
  // Advances `role` and returns its output (checked for determinism when asked).
  FieldSet advance(Role role, std::uint64_t w, std::uint32_t it, double t0, double t1, const FieldSet* input,
                   const FieldSet* input_start);
  // A command answered by Ready.
  void simple(Role role, std::uint64_t w, std::uint32_t it, pb::Envelope env);
  void save(Role role, std::uint64_t w, std::uint32_t it, std::uint32_t slot);
  void restore(Role role, std::uint64_t w, std::uint32_t it, std::uint32_t slot);

  const ResolvedScene& scene() const { return s_; }
  Session& session() { return session_; }
  bool check_determinism() const { return check_determinism_; }

  static constexpr std::uint32_t kIterationSlot = 0, kDeterminismSlot = 1;
  FieldSet last_dem, last_cfd;  // the latest accepted outputs
  std::string status = "ok";    // what failed, for the summary ("diverged", "not_converged", ...)

 private:
  const ResolvedScene& s_;
  Session& session_;
  bool check_determinism_ = false;
};

}  // namespace qs::coord
