#!/usr/bin/env bash
# Installs what lammps_dem_node needs, if missing: Debian's LAMMPS library (liblammps-dev, with the
# lmp binary of `lammps` for side-by-side runs) and OpenMPI's mpirun (openmpi-bin). The next build
# (tools/build.sh, tools/test.sh) then builds lammps_dem_node and runs its tests (docs/lammps.md).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/tools/deps.sh" liblammps-dev lammps openmpi-bin libopenmpi-dev
# A build folder configured before LAMMPS was there must look again.
if [ -f "$here/build/CMakeCache.txt" ]; then
  (cd "$here" && cmake -U '*LAMMPS*' -U '*MPIC*' --preset default >/dev/null)
fi
