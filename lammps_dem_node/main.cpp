// lammps_dem_node: quicksand's DEM role on LAMMPS (docs/lammps.md). A separate program: LAMMPS is
// GPL-2 and nothing else of quicksand links it.
//
//   lammps_dem_node --connect ENDPOINT --role dem [--ranks N]
//
// --ranks N (N > 1) starts the node again under `mpirun -np N` (Debian's openmpi-bin); started by
// an mpirun of the user's (across machines, with --attach), it takes that mpirun's ranks. Rank 0
// speaks the protocol; the others run the operations it posts.
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <mpi.h>

#include "quicksand/error.hpp"
#include "quicksand/log.hpp"
#include "src/lammps_node.hpp"

namespace {

qs::lmp::Cluster* g_cluster = nullptr;
qs::lmp::Engine* g_engine = nullptr;

std::unique_ptr<qs::Node> make(const qs::NodeArgs& args) {
  if (!args.extra.empty())
    throw qs::ConfigError("command line", "unknown argument '" + args.extra.front() + "'",
                          "lammps_dem_node takes --connect, --role and --ranks N; its settings come in Configure",
                          "remove it from launch.args");
  return qs::lmp::make_lammps_node(*g_cluster, *g_engine);
}

bool under_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  // --ranks N is ours: take it out of the arguments the SDK parses.
  std::vector<char*> args;
  long ranks = 1;
  for (int k = 0; k < argc; ++k) {
    if (std::strcmp(argv[k], "--ranks") == 0 && k + 1 < argc) {
      char* end = nullptr;
      ranks = std::strtol(argv[k + 1], &end, 10);
      if (*end != '\0' || ranks < 1 || ranks > 4096) {
        std::fprintf(stderr, "[lammps_dem_node] error: --ranks takes a number of MPI ranks (1 or more), not '%s'\n", argv[k + 1]);
        return static_cast<int>(qs::ExitCode::usage);
      }
      ++k;
      continue;
    }
    args.push_back(argv[k]);
  }
  if (ranks > 1 && !under_mpi()) {
    // Start again under mpirun, in place (the coordinator's child stays this process).
    char self[4096];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) {
      std::fprintf(stderr, "[lammps_dem_node] error: cannot find its own executable for mpirun\n");
      return static_cast<int>(qs::ExitCode::run_failed);
    }
    self[n] = '\0';
    const std::string np = std::to_string(ranks);
    std::vector<const char*> cmd = {"mpirun", "-np", np.c_str(), "--bind-to", "none", self};
    for (std::size_t k = 1; k < args.size(); ++k) cmd.push_back(args[k]);
    cmd.push_back(nullptr);
    if (geteuid() == 0) {  // containers run as root; OpenMPI refuses that unless told
      setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
      setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
    }
    execvp("mpirun", const_cast<char* const*>(cmd.data()));
    std::fprintf(stderr, "[lammps_dem_node] error: cannot run mpirun (%s): install openmpi-bin (tools/lammps-deps.sh)\n",
                 std::strerror(errno));
    return static_cast<int>(qs::ExitCode::run_failed);
  }
  MPI_Init(&argc, &argv);
  int rc = 0;
  {
    qs::lmp::Cluster cluster(MPI_COMM_WORLD);
    qs::lmp::Engine engine(cluster);
    g_cluster = &cluster;
    g_engine = &engine;
    if (cluster.rank() == 0) {
      rc = qs::node_main(static_cast<int>(args.size()), args.data(), "lammps_dem_node", &make);
      cluster.post(qs::lmp::Op::quit, {});
    } else {
      std::vector<std::uint8_t> payload;
      for (;;) {
        const qs::lmp::Op op = cluster.wait(payload);
        if (op == qs::lmp::Op::quit) break;
        try {
          qs::lmp::execute(engine, op, payload);
        } catch (const std::exception& e) {
          // Rank 0 runs the same operation on the same inputs and reports the error; this rank
          // waits for the next operation (or quit).
          (void)e;
        }
      }
    }
  }
  MPI_Finalize();
  return rc;
}
