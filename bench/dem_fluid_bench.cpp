// The cost of the fluid forces in the DEM step (issue #5): a bed of grains in still water with a
// fluid grid of 5 mm cells, stepped with and without fluid forces in the same run, alternating
// chunks. Prints ns per particle-step for each and the ratio, for the drag laws given.
//
//   build/bin/dem_fluid_bench [--n 10000] [--steps 200] [--laws di_felice,stokes] [--every 1,10,0]
//
// --every lists update policies (dem.fluid_forces.update): k evaluates the fluid terms every k
// steps, 0 once a window (here: once per chunk of --steps, refresh_fluid() at its start).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "contact/hertz_normal.hpp"
#include "contact/mindlin_tangential.hpp"
#include "contact/none_models.hpp"
#include "fluid_coupling.hpp"
#include "system.hpp"
#include "walls/plane_wall.hpp"

namespace {

using qs::dem::Vec3;

std::unique_ptr<qs::dem::DemSystem> bed(int n, std::shared_ptr<qs::dem::FluidCoupling> fluid, double& box) {
  using namespace qs::dem;  // NOLINT(google-build-using-namespace)
  ContactLaw law;
  law.normal = std::make_unique<HertzNormal>(false, false);
  law.tangential = std::make_unique<NoTangential>();
  law.rolling = std::make_unique<NoRolling>();
  std::vector<MaterialSpec> mats{{"sand", 2650, 1e7, 0.3, 0.5, 0.0, 0.0}};
  const int side = static_cast<int>(std::ceil(std::cbrt(n)));
  box = side * 1.0e-3;
  std::vector<WallSpec> walls(1);
  walls[0].shape = std::make_unique<PlaneWall>(Vec3{0, 0, 0}, Vec3{0, 0, 1});
  auto s = std::make_unique<DemSystem>(std::move(law), mats, std::vector<PairOverride>{}, std::move(walls),
                                       Vec3{0, 0, -9.81}, 2.5e-4, 1e-5);
  if (fluid) s->set_fluid(fluid);
  // A loose lattice (1.05 d), so that some grains touch as they settle.
  for (int i = 0; i < n; ++i) {
    const int x = i % side, y = (i / side) % side, z = i / (side * side);
    s->add_particle(i + 1, 0, 5e-4, {(x + 0.5) * 1.05e-3, (y + 0.5) * 1.05e-3, (z + 0.5) * 1.05e-3}, {});
  }
  s->compute_forces();
  return s;
}

qs::FieldSet still_water(double box) {
  qs::FieldSet f;
  f.kind = qs::FieldSetKind::cell_fields;
  const double h = 5e-3;
  const std::int64_t nc = static_cast<std::int64_t>(std::ceil(1.1 * box / h)) + 1;
  f.grid = qs::Grid{{0, 0, 0}, {h, h, h}, {nc, nc, nc}};
  const std::size_t cells = static_cast<std::size_t>(nc * nc * nc);
  std::vector<double> one(cells, 1.0), eps(cells, 0.5), rho(cells, 1000), mu(cells, 1e-3), u(3 * cells, 0.0), gp(3 * cells, 0.0);
  for (std::size_t c = 0; c < cells; ++c) gp[3 * c + 2] = -9810;
  f.add_f64("porosity", eps);
  f.add_f64("mixture_density", rho);
  f.add_f64("viscosity", mu);
  f.add_f64("fluid_velocity", u, 3);
  f.add_f64("pressure_gradient", gp, 3);
  return f;
}

double seconds(qs::dem::DemSystem& s, int steps) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < steps; ++k) s.step();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  int n = 10000, steps = 200;
  std::string laws = "di_felice,stokes", every = "1";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--n") n = std::atoi(v.c_str());
    else if (a == "--steps") steps = std::atoi(v.c_str());
    else if (a == "--laws") laws = v;
    else if (a == "--every") every = v;
    else {
      std::fprintf(stderr, "usage: dem_fluid_bench [--n 10000] [--steps 200] [--laws di_felice,stokes] [--every 1,10,0]\n");
      return 2;
    }
  }
  std::stringstream ls(laws);
  for (std::string law; std::getline(ls, law, ',');) {
    std::stringstream es(every);
    for (std::string k; std::getline(es, k, ',');) {
      double box = 0;
      qs::dem::FluidSpec spec{law, 0.5};
      spec.update_every_steps = static_cast<std::uint32_t>(std::atoi(k.c_str()));
      auto fluid = std::make_shared<qs::dem::FluidCoupling>(spec);
      auto dry = bed(n, nullptr, box);
      auto wet = bed(n, fluid, box);
      fluid->set_fields(still_water(box), "bench");
      // Alternating chunks (shared, noisy machine): 5 rounds, the medians' ratio. Each wet chunk is
      // a window: the fluid terms are refreshed at its start, as dem_node does with new fields.
      std::vector<double> td, tw;
      for (int r = 0; r < 5; ++r) {
        td.push_back(seconds(*dry, steps));
        const auto t0 = std::chrono::steady_clock::now();
        wet->refresh_fluid();
        const double t_refresh = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        tw.push_back(t_refresh + seconds(*wet, steps));
      }
      std::sort(td.begin(), td.end());
      std::sort(tw.begin(), tw.end());
      const double nd = 1e9 * td[2] / (static_cast<double>(n) * steps), nw = 1e9 * tw[2] / (static_cast<double>(n) * steps);
      std::printf("law=%s every=%s n=%d dry_ns_per_particle_step=%.1f wet_ns_per_particle_step=%.1f ratio=%.2f\n",
                  law.c_str(), k.c_str(), n, nd, nw, nw / nd);
    }
  }
  return 0;
}
