#!/usr/bin/env bash
# Benchmark 2's study (docs/benchmarks.md): Terzaghi consolidation with c_v = K M / mu measured
# by two runs made first, each an ordinary scene with its own analysis:
#   1. configs/consolidation/permeability.textproto: steady seepage through the fixed column ->
#      metrics permeability_m2 and bed_porosity;
#   2. configs/consolidation/dry_load.textproto: the same load step without fluid ->
#      metric constrained_modulus_pa;
#   3. configs/consolidation/scene.textproto with both passed by --set.
# Usage: tools/consolidation.sh [OUT] [coordinator run options...]   (OUT: out/consolidation)
# QS_CONSOLIDATION_SUFFIX=_lammps runs the three scenes' LAMMPS twins (*_lammps.textproto).
# Results: OUT/permeability/, OUT/dry_load/, OUT/consolidation/ (each with summary.json). Needs a
# build (tools/build.sh); QS_COORDINATOR and QS_CONSOLIDATION_SCENES override the binary and the scenes'
# folder. Exit code: the first failing run's (docs/user-guide.md, exit codes).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
coordinator="${QS_COORDINATOR:-$here/build/bin/coordinator}"
out="${1:-out/consolidation}"
shift || true
scenes="${QS_CONSOLIDATION_SCENES:-$here/configs/consolidation}"  # a folder with the three scenes
sfx="${QS_CONSOLIDATION_SUFFIX:-}"
metric() {  # metric SUMMARY NAME: a number from summary.json's metrics, or exit 1 with a message
  /usr/bin/python3 - "$1" "$2" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
v = s.get("metrics", {}).get(sys.argv[2])
if not isinstance(v, (int, float)):
    sys.exit(f"consolidation.sh: {sys.argv[1]} has no metric {sys.argv[2]}")
print(repr(float(v)))
PY
}
"$coordinator" run "$scenes/permeability$sfx.textproto" --out "$out/permeability" --no-progress "$@"
"$coordinator" run "$scenes/dry_load$sfx.textproto" --out "$out/dry_load" --no-progress "$@"
k="$(metric "$out/permeability/summary.json" permeability_m2)"
eps="$(metric "$out/permeability/summary.json" bed_porosity)"
m="$(metric "$out/dry_load/summary.json" constrained_modulus_pa)"
echo "consolidation.sh: K = $k m^2, bed porosity $eps, M = $m Pa" >&2
"$coordinator" run "$scenes/scene$sfx.textproto" --out "$out/consolidation" --no-progress \
  --set "analysis.consolidation.permeability_m2=$k" \
  --set "analysis.consolidation.constrained_modulus_pa=$m" \
  --set "analysis.consolidation.bed_porosity=$eps" "$@"
