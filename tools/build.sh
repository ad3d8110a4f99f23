#!/usr/bin/env bash
# Installs what is missing, configures (once) and builds quicksand with a CMake preset.
# usage: tools/build.sh [default|asan]      binaries land in build/bin (asan: build-asan/bin)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
preset="${1:-default}"
"$here/tools/deps.sh"
cd "$here"
bindir=build
[ "$preset" = default ] || bindir="build-$preset"
[ -f "$bindir/build.ninja" ] || cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset"
