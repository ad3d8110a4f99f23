#include "registry.hpp"

#include <stdexcept>

#include "cone_wall.hpp"
#include "cylinder_wall.hpp"
#include "disk_wall.hpp"
#include "plane_wall.hpp"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "rectangle_wall.hpp"

namespace qs::dem {
namespace cfg = ::quicksand::dem::v1;

namespace {

Vec3 v(const cfg::Vec3& a) { return {a.x(), a.y(), a.z()}; }
Vec3 axis_or_z(const cfg::Vec3& a) {
  const Vec3 x = v(a);
  return x == Vec3{} ? Vec3{0, 0, 1} : x;
}

struct Entry {
  int oneof_case;
  const char* keyword;
  std::unique_ptr<WallShape> (*make)(const cfg::Wall&);
};

const Entry kWalls[] = {
    {cfg::Wall::kPlane, "plane",
     [](const cfg::Wall& w) -> std::unique_ptr<WallShape> {
       return std::make_unique<PlaneWall>(v(w.plane().point_m()), v(w.plane().normal()));
     }},
    {cfg::Wall::kRectangle, "rectangle",
     [](const cfg::Wall& w) -> std::unique_ptr<WallShape> {
       const auto& r = w.rectangle();
       return std::make_unique<RectangleWall>(v(r.centre_m()), v(r.normal()), v(r.u_axis()), r.half_u_m(),
                                              r.half_v_m());
     }},
    {cfg::Wall::kCylinder, "cylinder",
     [](const cfg::Wall& w) -> std::unique_ptr<WallShape> {
       const auto& c = w.cylinder();
       return std::make_unique<CylinderWall>(v(c.base_centre_m()), axis_or_z(c.axis()), c.radius_m(), c.height_m(),
                                             c.outside());
     }},
    {cfg::Wall::kCone, "cone",
     [](const cfg::Wall& w) -> std::unique_ptr<WallShape> {
       const auto& c = w.cone();
       return std::make_unique<ConeWall>(v(c.base_centre_m()), axis_or_z(c.axis()), c.radius_bottom_m(),
                                         c.radius_top_m(), c.height_m(), c.outside());
     }},
    {cfg::Wall::kDisk, "disk",
     [](const cfg::Wall& w) -> std::unique_ptr<WallShape> {
       const auto& d = w.disk();
       return std::make_unique<DiskWall>(v(d.centre_m()), v(d.normal()), d.radius_m(), d.inner_radius_m(),
                                         d.two_sided());
     }},
};

}  // namespace

std::unique_ptr<WallShape> make_wall_shape(const cfg::Wall& w, const std::string& where) {
  for (const auto& e : kWalls)
    if (e.oneof_case == w.shape_case()) {
      try {
        return e.make(w);
      } catch (const std::invalid_argument& ex) {
        throw ConfigError(where, std::string("wall '") + w.name() + "' (" + e.keyword + "): " + ex.what(),
                          "a wall's geometry must be well defined", "fix the shape's parameters");
      }
    }
  throw ConfigError(where, std::string("wall '") + w.name() + "' has no shape",
                    "each wall has exactly one of plane, rectangle, cylinder, cone, disk", "add one of them");
}

std::vector<std::string> wall_keywords() {
  std::vector<std::string> out;
  for (const auto& e : kWalls) out.push_back(e.keyword);
  return out;
}

}  // namespace qs::dem
