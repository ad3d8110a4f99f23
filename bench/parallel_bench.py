#!/usr/bin/python3
"""The parallel explicit scheme against the serial one on two cores (issue #18; docs/benchmarks.md,
"The parallel scheme on two cores").

The scene is bench/parallel_bench/cloud.textproto: a dilute cloud of 4096 grains of 1 mm settling in
a 96 x 96 x 144 mm tank of water on 28 x 28 x 42 cells, where the grains and the fluid take about the
same time a window, the case the parallel scheme is for (both nodes compute at once, each with the
other's output of the window's start). It runs --rounds times serial then parallel, interleaved (a
shared, noisy machine), each with --journal none, and prints per round the wall times, their ratio,
and the serial run's DEM and CFD compute times, whose sum over their larger is the speed-up two
cores could give if nothing else took time. The figure is the median of the rounds' ratios.

    bench/parallel_bench.py [--build-dir build] [--rounds 3] [--out out/parallel_bench]
                            [--grid NX NY NZ] [--windows N]

--grid changes the fluid's cells (the tank is fixed, so the cost per window moves with them) and
--windows the run's length. Exit 0 when the runs finished, whatever the ratio; 1 when a run failed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import sandpile_study  # noqa: E402  (the textproto reader)
import speed_vs_error  # noqa: E402  (coordinator_run: one run, its log and summary)

SCENE = os.path.join(ROOT, "bench", "parallel_bench", "cloud.textproto")
RUN_TIMEOUT_S = 3600  # a run of the scene takes seconds; an hour means it hangs
TARGET = 1.7  # the issue's: the parallel scheme at least 1.7 times as fast as the serial one


def run(coord: str, scheme: str, sets: list[str], out: str) -> dict:
    rc, text, s = speed_vs_error.coordinator_run(coord, SCENE, out, [f"coupling.scheme={scheme}"] + sets, RUN_TIMEOUT_S)
    if rc != 0 or s is None:
        sys.stderr.write(text)
        raise SystemExit(f"parallel_bench: the {scheme} run failed (exit {rc}); its output is above")
    t, m = s["timings_s"], s["metrics"]
    return {"total": t["total"], "dem": t["dem_compute"], "cfd": t["cfd_compute"], "particles": m.get("dem.particles", 0),
            "steps": m.get("dem.steps", 0), "cells": m.get("cfd.cells", 0), "mean_z": m.get("dem.mean_z_m", float("nan"))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "parallel_bench"))
    ap.add_argument("--grid", type=int, nargs=3, metavar=("NX", "NY", "NZ"))
    ap.add_argument("--windows", type=int, help="windows of 1 ms to run (the scene: 40)")
    a = ap.parse_args()
    coord = os.path.join(a.build_dir, "bin", "coordinator")
    if not os.access(coord, os.X_OK):
        raise SystemExit(f"parallel_bench: no coordinator at {coord}; build first (tools/build.sh)")
    sets: list[str] = []
    if a.grid:
        for k, v in zip(("nx", "ny", "nz"), a.grid):
            sets.append(f"cfd.grid.{k}={v}")
    if a.windows:
        sets.append(f"time.t_end_s={a.windows * 1e-3!r}")
    print(f"# load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; cores: {os.cpu_count()}")
    try:  # with autogroup, a niced job of another session still takes an equal share of the cores
        with open("/proc/sys/kernel/sched_autogroup_enabled") as f:
            if f.read().strip() == "1":
                print("# note: the scheduler's autogroup is on: other sessions' jobs, niced or not, share the cores "
                      "equally with these runs")
    except OSError:
        pass
    print("| round | serial (s) | parallel (s) | serial / parallel | serial's DEM (s) | serial's CFD (s) | (DEM + CFD) / max |")
    print("|---|---|---|---|---|---|---|")
    ratios, bounds = [], []
    last, last_p = {}, {}
    for k in range(a.rounds):
        s = run(coord, "SERIAL_EXPLICIT", sets, os.path.join(a.out, f"serial_{k}"))
        p = run(coord, "PARALLEL_EXPLICIT", sets, os.path.join(a.out, f"parallel_{k}"))
        ratio = s["total"] / p["total"]
        bound = (s["dem"] + s["cfd"]) / max(s["dem"], s["cfd"])
        ratios.append(ratio)
        bounds.append(bound)
        last, last_p = s, p
        print(f"| {k + 1} | {s['total']:.3f} | {p['total']:.3f} | {ratio:.3f} | {s['dem']:.3f} | {s['cfd']:.3f} | {bound:.3f} |",
              flush=True)
    med = statistics.median(ratios)
    print(f"# load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"# {int(last['particles'])} grains, {int(last['steps'])} DEM steps, {int(last['cells'])} cells; "
          f"times are summary.json's timings_s (total, dem_compute, cfd_compute)")
    # What the parallel scheme's lag (each node one window behind the other) costs here: the cloud's
    # mean fall from its start (the lattice's mean height, from the scene's lattice line) in both runs.
    with open(SCENE) as f:
        lat = sandpile_study.one(sandpile_study.parse_textproto(f.read()), "dem", "insertion", "lattice")
    if not lat:
        raise SystemExit(f"parallel_bench: no lattice insertion in {SCENE}; update the mean-fall line")
    z0 = sandpile_study.one(lat, "origin_m", "z", default=0.0) + (sandpile_study.one(lat, "nz", default=1) - 1) / 2 * \
        sandpile_study.one(lat, "spacing_m")
    fs, fp = (z0 - last["mean_z"]) * 1e3, (z0 - last_p["mean_z"]) * 1e3
    print(f"# the cloud's mean fall: serial {fs:.4f} mm, parallel {fp:.4f} mm ({100 * (fp - fs) / fs:+.2f}%)")
    print(f"parallel_speedup={med:.3f} bound={statistics.median(bounds):.3f} target={TARGET} "
          f"{'met' if med >= TARGET else 'missed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
