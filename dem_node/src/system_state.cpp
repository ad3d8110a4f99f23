// DemSystem's state (system.hpp): the bytes that let a restore continue bit for bit.
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "system.hpp"

namespace qs::dem {

// The DEM state's layout. 3: each grain's entries in contact first, their end per grain (2, at
// 679fcc8: a contact flag per entry); 2 and 3: the half list holds each pair under its larger
// index (1, before 2026-12-14: under the smaller, whose history a restore would have misfiled at
// the next build).
constexpr std::uint32_t kStateFormat = 0x51534403;  // "QSD" 3

ByteReader dem_state_reader(const std::uint8_t* cur, const std::uint8_t* end) {
  return ByteReader(cur, end, [] { throw std::runtime_error("state: truncated"); });
}

void DemSystem::save(std::vector<std::uint8_t>& out) const {
  ByteWriter w(out);
  w.pod(kStateFormat);
  w.pod(t_);
  w.pod(steps_);
  w.pod(next_id_);
  w.pod(max_radius_);
  w.pod(static_cast<std::uint8_t>(p_.fluid));
  p_.for_each_array([&](const auto& v) { w.vec(v); });
  w.pod(static_cast<std::uint8_t>(lists_valid_));
  w.vec(start_);
  w.vec(nbr_);
  w.vec(xi_);
  w.vec(roll_);
  w.vec(contact_end_);
  w.vec(wall_list_);
  w.vec(x_build_);
  w.vec(wall_disp_);
  for (const auto& wl : walls_) w.pod(wl.shape->origin());
  w.vec(wall_disp_build_);
  w.vec(wall_active_build_);
  w.vec(servo_v_);
  w.vec(wall_force_);
  w.pod(builds_);
  w.pod(reorders_);
  w.pod(elastic_);
  w.pod(n_pair_contacts_);
  w.pod(n_wall_contacts_);
  w.pod(max_overlap_);
  w.pod(max_overlap_ratio_);
  w.vec(sensor_next_);
  w.vec(sensor_nacc_);
  for (const auto& a : sensor_acc_) w.vec(a);
}

void DemSystem::restore(const std::uint8_t*& cur, const std::uint8_t* end) {
  ByteReader r = dem_state_reader(cur, end);
  std::uint32_t format = 0;
  r.pod(format);
  if (format != kStateFormat)
    throw std::runtime_error(
        "the DEM state was written by another version of dem_node (an older layout of its neighbour "
        "lists); restart from a state written by this version, or run the scene from its start");
  r.pod(t_);
  r.pod(steps_);
  r.pod(next_id_);
  r.pod(max_radius_);
  std::uint8_t fluid = 0;
  r.pod(fluid);
  if ((fluid != 0) != p_.fluid)
    throw std::runtime_error(fluid ? "the state has fluid forces and this scene has none"
                                   : "the state has no fluid forces and this scene has them");
  p_.for_each_array([&](auto& v) { r.vec(v); });
  std::uint8_t valid = 0;
  r.pod(valid);
  lists_valid_ = valid != 0;
  r.vec(start_);
  r.vec(nbr_);
  r.vec(xi_);
  r.vec(roll_);
  r.vec(contact_end_);
  r.vec(wall_list_);
  r.vec(x_build_);
  r.vec(wall_disp_);
  // Walls go back to where they were, bit for bit (a translation by the difference of the
  // displacements would round differently from the steps that moved them).
  for (auto& wl : walls_) {
    Vec3 o;
    r.pod(o);
    wl.shape->set_origin(o);
  }
  r.vec(wall_disp_build_);
  r.vec(wall_active_build_);
  r.vec(servo_v_);
  r.vec(wall_force_);
  r.pod(builds_);
  r.pod(reorders_);
  r.pod(elastic_);
  r.pod(n_pair_contacts_);
  r.pod(n_wall_contacts_);
  r.pod(max_overlap_);
  r.pod(max_overlap_ratio_);
  r.vec(sensor_next_);
  r.vec(sensor_nacc_);
  for (auto& a : sensor_acc_) r.vec(a);
  // Samples not yet taken by the caller from steps after the restored time were undone with
  // them; the steps that follow will take them again.
  for (auto& samples : sensor_samples_)
    while (!samples.empty() && samples.back().t_s > t_) samples.pop_back();
  cur = r.position();
}

}  // namespace qs::dem
