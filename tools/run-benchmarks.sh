#!/usr/bin/env bash
# The paper's two coupled benchmarks (issue #5), end to end: builds, runs the settling scenes and
# the consolidation study (tools/consolidation.sh: two measurement runs, then the scene), and plots each against
# its reference. Results in out/benchmarks/<scene>/ (summary.json, trace.csv or pore_pressure.csv,
# and a PNG). About 15 s after the build.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/tools/build.sh" default
cd "$here"
out="${1:-out/benchmarks}"
for scene in paper stokes; do
  build/bin/coordinator run "configs/settling/$scene.textproto" --out "$out/settling_$scene" --no-progress
  /usr/bin/python3 tools/plot_settling.py "$out/settling_$scene"
done
tools/consolidation.sh "$out/consolidation"
/usr/bin/python3 tools/plot_consolidation.py "$out/consolidation/consolidation"
echo "quicksand: benchmark results in $out/" >&2
