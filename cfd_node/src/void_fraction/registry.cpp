#include "registry.hpp"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "quicksand/cfd/v1/cfd.pb.h"
#include "quicksand/error.hpp"

namespace qs::cfd {
namespace cfg = ::quicksand::cfd::v1;

namespace {

using Locate = std::function<std::string(const std::string&)>;

struct Entry {
  int oneof_case;  // the proto oneof case number
  const char* keyword;
  std::unique_ptr<VoidFractionMapping> (*make)(const cfg::VoidFraction&, const Grid&, const Locate& at);
};

const Entry kMappings[] = {
    {cfg::VoidFraction::kCentre, "centre",
     [](const cfg::VoidFraction&, const Grid&, const Locate&) { return make_centre_mapping(); }},
    {cfg::VoidFraction::kDivided, "divided",
     [](const cfg::VoidFraction& vf, const Grid&, const Locate& at) {
       const unsigned n = vf.has_divided() && vf.divided().subdivisions() != 0 ? vf.divided().subdivisions() : 3;
       if (n > 12)
         throw ConfigError(at("void_fraction.divided.subdivisions"), fmt::format("subdivisions is {}", n),
                           "a sphere is cut into n^3 parts, n at most 12", "use 3 to 6");
       return make_divided_mapping(n);
     }},
    {cfg::VoidFraction::kKernel, "kernel",
     [](const cfg::VoidFraction& vf, const Grid& g, const Locate& at) {
       double hmax = 0;
       for (int d = 0; d < 3; ++d)
         if (g.n[d] > 1) hmax = std::max(hmax, g.h[d]);
       const double sigma = vf.kernel().bandwidth_m() == 0 ? hmax : vf.kernel().bandwidth_m();
       if (!(sigma > 0))
         throw ConfigError(at("void_fraction.kernel.bandwidth_m"), fmt::format("bandwidth_m is {}", sigma),
                           "the kernel's width is positive", "leave it out (the cell size) or set it > 0");
       return make_kernel_mapping(sigma);
     }},
};

}  // namespace

std::unique_ptr<VoidFractionMapping> make_void_fraction_mapping(const cfg::VoidFraction& vf, const Grid& g,
                                                                const Locate& at) {
  const int c = vf.mapping_case() == cfg::VoidFraction::MAPPING_NOT_SET ? cfg::VoidFraction::kDivided
                                                                        : vf.mapping_case();
  for (const auto& e : kMappings)
    if (e.oneof_case == c) return e.make(vf, g, at);
  throw std::logic_error("void-fraction registry: a mapping in the schema is missing from its table");
}

}  // namespace qs::cfd
