// The serial implicit scheme (scheme.hpp; docs/coupling.md §7): each window repeated from saved
// state, CFD then DEM, until the DEM output is a fixed point, with an acceleration (constant
// relaxation, Aitken, Anderson) on the whole DEM output in id order and convergence judged per
// named datum (iterated_data.hpp; docs/coupling.md §7).
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "acceleration.hpp"
#include "iterated_data.hpp"
#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "scheme.hpp"

namespace qs::coord {

namespace {

class SerialImplicit final : public CouplingScheme {
 public:
  SerialImplicit(const ResolvedScene& s, const RecordedIterations* recorded)
      : s_(s), recorded_(recorded), accel_(make_acceleration(s)) {}

  // The data the scheme iterates on, with their measures: the scene's coupling.implicit.data, or
  // the default from the DEM node's report (iterated_data.hpp).
  std::vector<DatumMeasure> measures(const FieldSet& dem) const {
    const auto& im = s_.scene.coupling().implicit();
    std::vector<DatumMeasure> out;
    if (im.data_size() > 0) {
      for (const auto& d : im.data())
        out.push_back({d.name(), d.abs_tolerance() != 0 ? d.abs_tolerance() : im.abs_tolerance(),
                       d.rel_tolerance() != 0 ? d.rel_tolerance() : im.rel_tolerance()});
      return out;
    }
    const auto it = s_.reports.find(Role::dem);
    for (const auto& name : default_iterated_data(it == s_.reports.end() ? std::vector<std::string>{}
                                                                           : it->second.capabilities.writes,
                                                  dem))
      out.push_back({name, im.abs_tolerance(), im.rel_tolerance()});
    return out;
  }

  // (Re)builds the layout of the iterated data for a DEM output, and forgets the acceleration's
  // history when the particles changed (ids in id order: a reorder in memory is no change).
  void layout_for(const FieldSet& dem, Acceleration& accel, std::uint64_t w) {
    if (iter_ && iter_->same_layout(dem)) return;
    iter_.emplace(dem, measures(dem), fmt::format("coupling, window {}", w));
    accel.reset();
    if (iterated_names_.empty()) iterated_names_ = iter_->names();
  }

  std::uint32_t window(Exchange& ex, std::uint64_t w, double t0, double t1) override {
    Acceleration& accel = *accel_;
    const auto& im = s_.scene.coupling().implicit();
    // Replay: the recorded number of iterations, which ends the window whatever the test says.
    const std::uint32_t recorded = recorded_ && w < recorded_->size() ? (*recorded_)[w] : 0;
    bool otherwise = false;  // the test would have ended the window at another iteration
    for (Role r : roles(s_)) ex.save(r, w, 0, Exchange::kIterationSlot);
    layout_for(ex.last_dem, accel, w);
    accel.begin_window();
    FieldSet x = ex.last_dem;  // the first guess: the DEM output at t_start
    Eigen::VectorXd xv = iter_->gather(x);
    double r0 = 0;
    bool first_residual = true;
    const FieldSet* dem_start = s_.linear_waveform ? &ex.last_dem : nullptr;
    const FieldSet* cfd_start = s_.linear_waveform ? &ex.last_cfd : nullptr;
    auto accept = [&](std::uint32_t k, FieldSet& dem, FieldSet& cfd) {
      ex.last_dem = std::move(dem);
      ex.last_cfd = std::move(cfd);
      accel.end_window();
      if (otherwise) ++windows_converged_otherwise_;
      return k + 1;
    };
    for (std::uint32_t k = 0;; ++k) {
      if (k > 0)
        for (Role r : roles(s_)) ex.restore(r, w, k, Exchange::kIterationSlot);
      FieldSet cfd = ex.advance(Role::cfd, w, k, t0, t1, &x, dem_start);
      FieldSet dem = ex.advance(Role::dem, w, k, t0, t1, &cfd, cfd_start);
      if (!iter_->same_layout(dem)) {
        if (k == 0 || recorded) {
          // Particles were inserted or removed in this window: the previous window's output is no
          // guess. Take this output as the first one and iterate on. (A replayed window goes on
          // as recorded whatever the live node's particles do.)
          layout_for(dem, accel, w);
          accel.begin_window();
          x = dem;
          xv = iter_->gather(x);
          first_residual = true;
          if (recorded && k + 1 >= recorded) return accept(k, dem, cfd);
          continue;
        }
        ex.status = "node_failed";
        throw PeerError(fmt::format("dem node, window {}, iteration {}", w, k),
                        fmt::format("its particles or the sizes of {} changed within the window", iter_->names()),
                        "after the window's first iteration the exchanged data keep their layout",
                        "make the node's output depend only on its state at the window's start and "
                        "its input");
      }
      const Eigen::VectorXd gx = iter_->gather(dem);
      const std::vector<DatumResidual> res = iter_->residuals(xv, gx);
      double rn = 0;  // the measured data's residual, for the divergence test
      for (const auto& d : res) rn = std::hypot(rn, d.norm);
      if (first_residual) r0 = rn;
      first_residual = false;
      const bool converged = std::all_of(res.begin(), res.end(), [](const DatumResidual& d) { return d.converged; });
      if (recorded) {
        // Replay follows the recording; the test only notes where it would have ended the window.
        const bool last = k + 1 >= recorded;
        if ((converged && k + 1 >= s_.min_iterations) != last) otherwise = true;
        if (last) return accept(k, dem, cfd);
        xv = accel.next(xv, gx);
        x = iter_->scatter(dem, xv);
        continue;
      }
      if (converged && k + 1 >= s_.min_iterations) return accept(k, dem, cfd);
      if (!std::isfinite(rn) || rn > s_.divergence_factor * std::max(r0, 1e-300)) {
        ex.status = "diverged";
        throw RunError(fmt::format("coupling, window {}, iteration {}", w, k),
                       fmt::format("the implicit iteration diverges: residual {:.3g} is {:.3g} times the "
                                   "window's first ({:.3g})",
                                   rn, rn / std::max(r0, 1e-300), r0),
                       fmt::format("a residual above divergence_factor ({:g}) times the first is divergence",
                                   s_.divergence_factor),
                       "use aitken or anderson acceleration, a smaller constant omega, or a shorter window");
      }
      if (k + 1 >= s_.max_iterations) {
        std::string each;
        for (const auto& d : res)
          each += fmt::format("{}{} {:.3g} (of {:.3g}){}", each.empty() ? "" : ", ", d.name, d.norm, d.value_norm,
                              d.converged ? "" : " not converged");
        if (im.continue_unconverged()) {
          log::warn("window {}: not converged after {} iterations ({}); going on", w, k + 1, each);
          return accept(k, dem, cfd);
        }
        ex.status = "not_converged";
        throw RunError(fmt::format("coupling, window {}", w),
                       fmt::format("not converged after {} iterations: residuals {}", k + 1, each),
                       "each window converges within coupling.implicit.max_iterations",
                       "raise max_iterations, loosen the tolerances, use anderson, or set "
                       "continue_unconverged: true");
      }
      xv = accel.next(xv, gx);
      x = iter_->scatter(dem, xv);  // the latest DEM output with the accelerated data
    }
  }

  std::string iterated_data() const override { return iterated_names_; }
  std::uint64_t windows_converged_otherwise() const override { return windows_converged_otherwise_; }

 private:
  static std::unique_ptr<Acceleration> make_acceleration(const ResolvedScene& s_) {
    const auto& im = s_.scene.coupling().implicit();
    switch (im.acceleration_case()) {
      case cfg::Implicit::kAitken:
        return std::make_unique<Aitken>(im.aitken().initial_omega() == 0 ? 0.5 : im.aitken().initial_omega(),
                                        im.aitken().max_omega());
      case cfg::Implicit::kAnderson:
        return std::make_unique<Anderson>(
            im.anderson().depth() == 0 ? 10 : static_cast<int>(im.anderson().depth()),
            im.anderson().initial_omega() == 0 ? 0.5 : im.anderson().initial_omega(),
            static_cast<int>(im.anderson().reuse_windows()));
      case cfg::Implicit::kConstant:
        return std::make_unique<ConstantRelaxation>(im.constant().omega() == 0 ? 1.0 : im.constant().omega());
      default:
        return std::make_unique<ConstantRelaxation>(1.0);
    }
  }

  const ResolvedScene& s_;
  const RecordedIterations* recorded_;  // replay: the iterations to follow (null: decide)
  std::unique_ptr<Acceleration> accel_;
  std::optional<IteratedData> iter_;  // the layout of the iterated data
  std::string iterated_names_;        // the data convergence is judged on (for the summary)
  std::uint64_t windows_converged_otherwise_ = 0;
};

}  // namespace

std::unique_ptr<CouplingScheme> make_serial_implicit(const ResolvedScene& s, const RecordedIterations* recorded) {
  return std::make_unique<SerialImplicit>(s, recorded);
}

}  // namespace qs::coord
