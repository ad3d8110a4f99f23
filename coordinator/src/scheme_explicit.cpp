// The explicit coupling schemes (scheme.hpp): the DEM node alone (a dry scene), serial (CFD with
// the DEM output of the window's start, then DEM with the CFD output of its end: Gauss-Seidel) and
// parallel (both with the other's output of the window's start: Jacobi, the two nodes at once).
#include <memory>

#include "scheme.hpp"

namespace qs::coord {

namespace {

class DemAlone final : public CouplingScheme {
 public:
  std::uint32_t window(Exchange& ex, std::uint64_t w, double t0, double t1) override {
    ex.last_dem = ex.advance(Role::dem, w, 0, t0, t1, nullptr, nullptr);
    return 1;
  }
};

class SerialExplicit final : public CouplingScheme {
 public:
  std::uint32_t window(Exchange& ex, std::uint64_t w, double t0, double t1) override {
    FieldSet cfd = ex.advance(Role::cfd, w, 0, t0, t1, &ex.last_dem, nullptr);
    ex.last_dem = ex.advance(Role::dem, w, 0, t0, t1, &cfd, nullptr);
    ex.last_cfd = std::move(cfd);
    return 1;
  }
};

class ParallelExplicit final : public CouplingScheme {
 public:
  std::uint32_t window(Exchange& ex, std::uint64_t w, double t0, double t1) override {
    if (ex.check_determinism()) {
      FieldSet cfd = ex.advance(Role::cfd, w, 0, t0, t1, &ex.last_dem, nullptr);
      ex.last_dem = ex.advance(Role::dem, w, 0, t0, t1, &ex.last_cfd, nullptr);
      ex.last_cfd = std::move(cfd);
      return 1;
    }
    Frames ec, ed;
    pb::Envelope c = ex.advance_envelope(Role::cfd, w, 0, t0, t1, &ex.last_dem, nullptr, ec);
    pb::Envelope d = ex.advance_envelope(Role::dem, w, 0, t0, t1, &ex.last_cfd, nullptr, ed);
    ex.session().send(Role::cfd, c, ec);
    ex.session().send(Role::dem, d, ed);
    Reply rc = ex.session().wait(Role::cfd, pb::Envelope::kAdvanced);
    Reply rd = ex.session().wait(Role::dem, pb::Envelope::kAdvanced);
    ex.last_cfd = std::move(rc.fields);
    ex.last_dem = std::move(rd.fields);
    return 1;
  }
};

}  // namespace

std::unique_ptr<CouplingScheme> make_dem_alone() { return std::make_unique<DemAlone>(); }
std::unique_ptr<CouplingScheme> make_serial_explicit() { return std::make_unique<SerialExplicit>(); }
std::unique_ptr<CouplingScheme> make_parallel_explicit() { return std::make_unique<ParallelExplicit>(); }

}  // namespace qs::coord
