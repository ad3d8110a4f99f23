#!/usr/bin/env bash
# The main job of the README: installs what is missing, builds, and runs the main coupled scene.
# Until the settling benchmark lands this is the two-oscillator coupled scene (implicit, Anderson).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/tools/build.sh" default
cd "$here"
scene="${1:-configs/oscillators/scene.textproto}"
out="${2:-out/main}"
build/bin/coordinator run "$scene" --out "$out"
echo "quicksand: results in $out/summary.json" >&2
