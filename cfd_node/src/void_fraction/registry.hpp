// The void-fraction mapping registry: the scene's mapping keywords (oneof keyword -> model file)
// in one table. This is the one place a new mapping is listed.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "../grid.hpp"
#include "mapping.hpp"

namespace quicksand::cfd::v1 {
class VoidFraction;
}

namespace qs::cfd {

// Builds the mapping the scene selects (default: divided). `at` gives the location of a settings
// path ("void_fraction.kernel.bandwidth_m") for errors; the kernel's default width is the largest
// cell size of `g` along an axis with more than one cell.
std::unique_ptr<VoidFractionMapping> make_void_fraction_mapping(
    const quicksand::cfd::v1::VoidFraction& cfg, const Grid& g,
    const std::function<std::string(const std::string&)>& at);

}  // namespace qs::cfd
