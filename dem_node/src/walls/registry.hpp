// The wall registry: the scene's wall shapes (oneof keyword -> shape file) in one table.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "wall_shape.hpp"

namespace quicksand::dem::v1 {
class Wall;
}

namespace qs::dem {

// Builds the shape of one wall; throws ConfigError at `where` for bad geometry.
std::unique_ptr<WallShape> make_wall_shape(const quicksand::dem::v1::Wall& w, const std::string& where);
std::vector<std::string> wall_keywords();

}  // namespace qs::dem
