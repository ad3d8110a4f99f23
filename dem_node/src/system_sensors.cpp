// DemSystem's wall sensors (system.hpp): which steps' forces a sample takes, and the samples
// themselves. The contact loop bins each wall contact's normal force (flush() in
// system_contacts.cpp); the node writes the samples as CSV series (dem_node.cpp).
#include <algorithm>
#include <utility>

#include "system.hpp"

namespace qs::dem {

void DemSystem::sensor_step() {
  // Decide whether this step's forces are part of a sensor sample (before compute_forces).
  sensing_ = false;
  sensing_w_.assign(walls_.size(), 0);
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const SensorSpec& s = walls_[w].sensor;
    if (!s.enabled) continue;
    if (t_ + 0.5 * dt_ >= sensor_next_[w] - s.average_s) {
      sensing_w_[w] = 1;
      sensing_ = true;
    }
  }
}

void DemSystem::sensor_sample() {
  // Count the step into the running sample, emit when due.
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const SensorSpec& s = walls_[w].sensor;
    if (!s.enabled || !sensing_ || !sensing_w_[w]) continue;
    if (t_ + 0.5 * dt_ >= sensor_next_[w] - s.average_s) ++sensor_nacc_[w];
    if (t_ + 0.5 * dt_ >= sensor_next_[w]) {
      SensorSample smp{t_, sensor_acc_[w]};
      const double k = sensor_nacc_[w] > 0 ? 1.0 / sensor_nacc_[w] : 0.0;
      for (double& f : smp.force) f *= k;
      sensor_samples_[w].push_back(std::move(smp));
      std::fill(sensor_acc_[w].begin(), sensor_acc_[w].end(), 0.0);
      sensor_nacc_[w] = 0;
      sensor_next_[w] += s.every_s > 0 ? s.every_s : dt_;
      while (sensor_next_[w] <= t_) sensor_next_[w] += s.every_s > 0 ? s.every_s : dt_;
    }
  }
}

}  // namespace qs::dem
