#!/usr/bin/env bash
# Installs the Debian packages the CFD benchmark (bench/cfd_bench) compares quicksand's fluid solver
# with, if any is missing: OpenFOAM (icoFoam, blockMesh) and its tutorials (the lid-driven cavity that
# bench/cfd_bench/icofoam.py copies). Everything comes from Debian's archive.
set -euo pipefail
exec "$(dirname "$0")/deps.sh" openfoam openfoam-examples
