#!/usr/bin/env bash
# Regenerates the golden journal of tests/regression: a short implicit run of the oscillator pair
# (linear waveform, Aitken, 2 samples per window, 20 windows). tests/regression/golden_test.cpp
# replays it against the current build; each role must reproduce it bit for bit (tolerance: none).
# Regenerate only when a change to the oscillator node or the protocol is meant to change the bits,
# and say so in the commit message.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
"$root/build/bin/coordinator" run "$root/configs/oscillators/scene.textproto" --out "$out" --no-progress \
  --set time.t_end_s=0.4 --set coupling.scheme=SERIAL_IMPLICIT --set coupling.waveform=LINEAR \
  --set coupling.implicit.rel_tolerance=1e-10 --set coupling.implicit.aitken.initial_omega=0.5 \
  --set dem.oscillator.samples_per_window=2 --set cfd.oscillator.samples_per_window=2
cp "$out/journal.qsj" "$here/oscillators-implicit.qsj"
echo "wrote $here/oscillators-implicit.qsj"
