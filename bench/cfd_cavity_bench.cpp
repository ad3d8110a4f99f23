// The lid-driven cavity (64 x 64, Re = 100) on cfd_node's solver with the set-up of the icoFoam
// reference run (bench/cfd_bench/icofoam.py): L = 0.1 m, lid 1 m/s, nu = U L / Re, a fixed step of
// courant * dx / U, endTime in L/U. Prints one line
//   code=quicksand cells=.. steps=.. seconds=.. cell_steps_per_s=.. p_iterations_per_step=..
// (seconds: the solver's steps only, as icoFoam's ExecutionTime) and writes the centre-line
// velocities (the staggered nodes on the centre lines) to --lines CSV for the
// comparison with Ghia in cfd_bench.py.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <fmt/format.h>

#include "cfd_scene.hpp"
#include "quicksand/config.hpp"
#include "quicksand/cfd/v1/cfd.pb.h"

int main(int argc, char** argv) {
  int n = 64;
  double re = 100, times = 50, courant = 0.5, tol = 1e-6;
  std::string lines = "cavity_lines.csv", advection = "LIMITED";
  int bx = 0, by = 0, bz = 0;  // --box NX,NY,NZ: a 3D water box with a slow lid instead (cost per cell-step)
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--n") n = std::atoi(v.c_str());
    else if (a == "--re") re = std::atof(v.c_str());
    else if (a == "--convective-times") times = std::atof(v.c_str());
    else if (a == "--courant") courant = std::atof(v.c_str());
    else if (a == "--tolerance") tol = std::atof(v.c_str());
    else if (a == "--lines") lines = v;
    else if (a == "--advection") advection = v;
    else if (a == "--box") std::sscanf(v.c_str(), "%d,%d,%d", &bx, &by, &bz);
    else {
      std::fprintf(stderr, "usage: cfd_cavity_bench [--n 64] [--re 100] [--convective-times 50] [--courant 0.5] [--tolerance 1e-6] [--advection LIMITED|CENTRAL] [--lines F]\n");
      return 2;
    }
  }
  if (bx > 0) {
    // Water in a box of 1 mm cells (the paper's settling grid is 20 x 10 x 50) driven by a lid at
    // 0.01 m/s, gravity on, 100 fluid steps at Courant 0.5 of the lid, implicit viscosity.
    quicksand::cfd::v1::CfdSettings settings;
    qs::SourceMap map;
    const double h = 1e-3;
    qs::parse_textproto(fmt::format(R"(
      grid {{ size_m {{ x: {} y: {} z: {} }} nx: {} ny: {} nz: {} }}
        phases {{ water {{ density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 }} }}
        boundaries {{ z_max {{ velocity {{ velocity_m_per_s {{ x: 0.01 }} }} }} }}
        equations {{ implicit_viscosity: true }} solver {{ tolerance: {} }})",
                                    bx * h, by * h, bz * h, bx, by, bz, tol),
                        "box", &settings, &map);
    const qs::cfd::CfdScene s = qs::cfd::build_cfd_scene(settings, map, {});
    auto solver = qs::cfd::make_solver(s);
    const std::vector<double> eps = solver->porosity();
    const double dt = 0.5 * h / 0.01;
    unsigned long long iters = 0;
    const int steps = 100;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < steps; ++k) iters += solver->step(dt, eps).pressure_iterations;
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("code=quicksand box=%dx%dx%d cells=%zu steps=%d seconds=%.3f cell_steps_per_s=%.4g p_iterations_per_step=%.2f\n", bx, by,
                bz, solver->grid().cells(), steps, sec, double(solver->grid().cells()) * steps / sec, double(iters) / steps);
    return 0;
  }
  const double L = 0.1, U = 1.0, nu = U * L / re, dx = L / n;
  quicksand::cfd::v1::CfdSettings settings;  // cfd_node's settings (a scene's cfd section)
  qs::SourceMap map;
  const std::string text = fmt::format(R"(
      grid {{ size_m {{ x: {0} y: {1} z: {0} }} nx: {2} ny: 1 nz: {2} }}
      phases {{ water {{ density_kg_per_m3: 1 viscosity_pa_s: {3} }} }}
      boundaries {{ z_max {{ velocity {{ velocity_m_per_s {{ x: {4} }} }} }} }}
      equations {{ gravity_m_per_s2 {{ }} advection: {6} implicit_viscosity: true }}
      solver {{ tolerance: {5} }}
    )", L, dx, n, nu, U, tol, advection);
  qs::parse_textproto(text, "cavity", &settings, &map);
  const qs::cfd::CfdScene s = qs::cfd::build_cfd_scene(settings, map, {});
  auto solver = qs::cfd::make_solver(s);
  // icoFoam's step (Courant 0.5 as U dt / dx), or shorter if the solver's limits need it (with
  // the default implicit viscosity they do not: a closed cavity has no outlet face).
  const double dt_req = courant * dx / U;
  const double dt_visc = solver->stable_step(1e300, s.max_viscous_number);
  const double end = times * L / U;
  const auto steps = static_cast<long>(std::ceil(end / std::min(dt_req, dt_visc) - 1e-9));
  const double dt = end / static_cast<double>(steps);
  const std::vector<double> eps = solver->porosity();
  unsigned long long iters = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < steps; ++k) iters += solver->step(dt, eps).pressure_iterations;
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const qs::cfd::Grid& g = solver->grid();
  std::printf("code=quicksand cells=%zu steps=%ld seconds=%.3f cell_steps_per_s=%.4g p_iterations_per_step=%.2f dt=%.6g\n", g.cells(),
              steps, sec, double(g.cells()) * steps / sec, double(iters) / steps, dt);
  // On the staggered grid the centre lines carry velocity nodes: the x-faces at i = n/2 lie on
  // x = L/2 and the z-faces at k = n/2 on z = L/2, so the profiles are read there, at the cell
  // centres' heights, with no averaging.
  const auto& u = solver->velocity(0);
  const auto& w = solver->velocity(2);
  std::FILE* f = std::fopen(lines.c_str(), "w");
  if (!f) return 1;
  std::fprintf(f, "coord,u_over_U_at_x_half,v_over_U_at_y_half\n");
  for (int k = 0; k < n; ++k)
    std::fprintf(f, "%.17g,%.17g,%.17g\n", (k + 0.5) / n, u[g.face(0, {n / 2, 0, k})] / U, w[g.face(2, {k, 0, n / 2})] / U);
  std::fclose(f);
  return 0;
}
