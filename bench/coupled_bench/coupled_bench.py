#!/usr/bin/python3
"""The coupled step against OpenFOAM's DPMFoam: one settling bed in both codes, in one go (issue 18;
docs/benchmarks.md, "Coupled step against DPMFoam").

The scene is bed.textproto: 25 000 sand grains of 1 mm settling from a lattice in a 30 x 30 x 60 mm
box of water, Gidaspow's drag, 10 x 10 x 20 cells, windows of 1 ms = 100 DEM steps of 1e-5 s.
dpmfoam.py builds the same scene from the DPMFoam Goldschmidt tutorial (README.md lists where the
two differ). Each round runs, in turn:

  dpmfoam           DPMFoam, fluid steps of --foam-delta-t (default: the window), its collision
                    sub-cycles resolving each contact in 12 steps (the tutorial's setting)
  quicksand         coordinator run bed.textproto as shipped (the fluid terms every DEM step)
  quicksand_every10 the same with dem.fluid_forces.update.every_steps=10

Every run is timed from its process start to its end (wall seconds), and its particle-steps per
second are grains x DEM steps / wall seconds. The ratio is quicksand's median over DPMFoam's median,
both measured in this run (the machine is shared). The sanity line compares the grains' state at the
end in the two codes: their mean vertical velocity, the fall of their centre of mass, the top of the
bed. quicksand runs with --journal none (nothing journaled).

    bench/coupled_bench/coupled_bench.py [--build-dir build] [--rounds 2] [--end-time 0.005]
                                          [--side 25] [--cell 0.003] [--out out/coupled_bench]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCENE = os.path.join(HERE, "bed.textproto")
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tools"))
import heap_study  # noqa: E402  (the particles file's reader)
import sandpile_study  # noqa: E402  (the textproto reader)


def parsed(text):
    """The scene text as tools/sandpile_study.py's textproto reader gives it (values in lists)."""
    return sandpile_study.parse_textproto(text)


def one(d, *path):
    """The first value along a path of field names, or an error naming the path."""
    v = sandpile_study.one(d, *path)
    if v is None:
        raise RuntimeError(f"the scene has no {'.'.join(path)}")
    return v


def scene_text(side=None, end_time=None, cell=None, path=SCENE):
    """bed.textproto, with `side` x `side` grains in each layer (the box and its cells scaled with
    them, the cells kept at their size), t_end_s = end_time and cubic cells of `cell` m, where given."""
    text = open(path).read()
    if end_time is not None:
        text = re.sub(r"(\bt_end_s:\s*)[-0-9.eE+]+", lambda m: f"{m.group(1)}{end_time:.10g}", text, count=1)
    if side is not None:
        sc = parsed(text)
        spacing, lx = one(sc, "dem", "insertion", "lattice", "spacing_m"), one(sc, "cfd", "grid", "size_m", "x")
        cell0 = lx / int(one(sc, "cfd", "grid", "nx"))
        new_l = lx + (side - int(one(sc, "dem", "insertion", "lattice", "nx"))) * spacing  # the margins kept
        new_cells = round(new_l / cell0)
        if side < 1 or abs(new_cells * cell0 - new_l) > 1e-9:
            step = next(m for m in range(1, 1000) if abs(m * spacing / cell0 - round(m * spacing / cell0)) < 1e-9)
            raise SystemExit(f"coupled_bench: --side {side} gives a box of {1e3 * new_l:g} mm, not a whole number "
                             f"of {1e3 * cell0:g} mm cells; change it by a multiple of {step}")
        text = re.sub(r"(lattice \{.*?nx: )\d+( ny: )\d+", lambda m: f"{m.group(1)}{side}{m.group(2)}{side}", text, count=1)
        for wall in ("x1", "y1"):
            text = re.sub(rf'(name: "{wall}" plane {{ point_m {{ {wall[0]}: )[-0-9.eE+]+',
                          lambda m: f"{m.group(1)}{new_l:.10g}", text, count=1)
        text = re.sub(r"(grid \{ size_m \{ x: )[-0-9.eE+]+( y: )[-0-9.eE+]+(.*?\} nx: )\d+( ny: )\d+",
                      lambda m: f"{m.group(1)}{new_l:.10g}{m.group(2)}{new_l:.10g}{m.group(3)}{new_cells}{m.group(4)}{new_cells}",
                      text, count=1)
    if cell is not None:
        box = [one(parsed(text), "cfd", "grid", "size_m", k) for k in "xyz"]
        n = [round(b / cell) for b in box]
        if any(abs(c * cell - b) > 1e-9 for c, b in zip(n, box)):
            raise SystemExit(f"coupled_bench: --cell {cell:g} does not divide the box "
                             f"({' x '.join(f'{1e3 * b:g}' for b in box)} mm)")
        text = re.sub(r"(grid \{ size_m \{[^}]*\} )nx: \d+ ny: \d+ nz: \d+",
                      lambda m: f"{m.group(1)}nx: {n[0]} ny: {n[1]} nz: {n[2]}", text, count=1)
    return text


def load_scene(text=None):
    """The numbers of the scene that the DPMFoam case and the sanity line need (SI)."""
    sc = parsed(text if text is not None else open(SCENE).read())
    lat = one(sc, "dem", "insertion", "lattice")
    o = [one(lat, "origin_m", k) for k in "xyz"]
    sp = one(lat, "spacing_m")
    n = [int(one(lat, k)) for k in ("nx", "ny", "nz")]
    i, j, k = np.meshgrid(*(np.arange(c) for c in n), indexing="ij")
    pos = np.stack([o[0] + sp * i.ravel(), o[1] + sp * j.ravel(), o[2] + sp * k.ravel()], axis=1)
    mat, grid, water = one(sc, "dem", "materials"), one(sc, "cfd", "grid"), one(sc, "cfd", "phases", "water")
    return {
        "density": one(mat, "density_kg_per_m3"),
        "youngs_modulus": one(mat, "youngs_modulus_pa"),
        "poisson_ratio": one(mat, "poisson_ratio"),
        "restitution": one(mat, "restitution"),
        "friction": one(mat, "friction"),
        "diameter": one(sc, "dem", "insertion", "size", "monodisperse", "diameter_m"),
        "positions_m": pos,
        "box_m": [one(grid, "size_m", k) for k in "xyz"],
        "cells": [int(one(grid, k)) for k in ("nx", "ny", "nz")],
        "fluid_density": one(water, "density_kg_per_m3"),
        "fluid_viscosity": one(water, "viscosity_pa_s"),
        "t_end_s": one(sc, "time", "t_end_s"),
        "window_s": one(sc, "time", "window_s"),
        "dem_substeps": int(one(sc, "time", "dem_substeps")),
    }


def run_quicksand(coord, scene_path, out, sets):
    t0 = time.perf_counter()
    r = subprocess.run([coord, "run", scene_path, "--out", out, "--journal", "none", "--no-progress"] + sets,
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"coordinator run {scene_path} failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    s = json.load(open(os.path.join(out, "summary.json")))
    m = s["metrics"]
    v = heap_study.read_vtp(heap_study.last_particles_file(out))
    n = int(m["dem.particles"])
    return {"particles": n, "dem_steps": int(m["dem.steps"]), "cfd_steps": int(m["cfd.cfd_steps"]),
            "cells": int(m["cfd.cells"]), "wall_s": wall, "pss": n * m["dem.steps"] / wall,
            "dem_compute_s": s["timings_s"]["dem_compute"], "cfd_compute_s": s["timings_s"]["cfd_compute"],
            "fluid_phase_s": m.get("dem.phase_fluid_s", float("nan")),
            "coordination_number": m.get("dem.coordination_number", float("nan")),
            "positions_m": np.asarray(v["Points"]), "velocities_m_per_s": np.asarray(v["velocity"])}


def sanity(r, z0_mean):
    """The grains' state at the end: mean v_z (mm/s), fall of the centre of mass (mm), bed top (mm)."""
    x, v = r["positions_m"], r["velocities_m_per_s"]
    return {"mean_vz_mm_s": 1e3 * float(np.mean(v[:, 2])), "com_fall_mm": 1e3 * (z0_mean - float(np.mean(x[:, 2]))),
            "top_mm": 1e3 * float(np.max(x[:, 2]))}


def uptime():
    try:
        return open("/proc/loadavg").read().split()[:3]
    except OSError:
        return ["?"] * 3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "coupled_bench"))
    ap.add_argument("--rounds", type=int, default=2, help="runs of each code, interleaved (default 2)")
    ap.add_argument("--end-time", type=float, default=0.005, help="simulated seconds (default 0.005 = 5 windows)")
    ap.add_argument("--side", type=int, help="grains along x and y (default the scene's 25; changed by a multiple of 5)")
    ap.add_argument("--cell", type=float, help="cubic cells of this size in m, both codes (default the scene's 3 mm)")
    ap.add_argument("--foam-delta-t", type=float, help="DPMFoam's fluid step (default the scene's window)")
    ap.add_argument("--anchor-time", type=float, default=0.004,
                    help="simulated s of DPMFoam's Goldschmidt tutorial as shipped, run once first (0: skip; default 0.004)")
    ap.add_argument("--skip-dpmfoam", action="store_true", help="quicksand only (no ratio)")
    a = ap.parse_args(argv)
    try:
        return bench(a)
    except RuntimeError as e:  # a run that failed: its message names the log
        print(f"coupled_bench: {e}", file=sys.stderr)
        return 1


def bench(a) -> int:
    from dpmfoam import foam_env, run_dpmfoam, run_goldschmidt  # noqa: E402

    coord = os.path.join(a.build_dir, "bin", "coordinator")
    if not os.access(coord, os.X_OK):
        print(f"coupled_bench: no {coord}; build first (tools/build.sh)", file=sys.stderr)
        return 2
    if not a.skip_dpmfoam:
        try:
            foam_env()
        except RuntimeError as e:
            print(f"coupled_bench: {e}", file=sys.stderr)
            return 2
    os.makedirs(a.out, exist_ok=True)
    text = scene_text(a.side, a.end_time, a.cell)
    scene_path = os.path.join(a.out, "bed.textproto")
    open(scene_path, "w").write(text)
    s = load_scene(text)
    foam_dt = a.foam_delta_t or s["window_s"]
    z0 = float(np.mean(s["positions_m"][:, 2]))
    load0 = uptime()
    print(f"[coupled_bench] {len(s['positions_m'])} grains, {s['cells'][0]} x {s['cells'][1]} x {s['cells'][2]} cells, "
          f"{s['t_end_s']:g} s; load average {' '.join(load0)}", flush=True)
    anchor = None
    if a.anchor_time > 0 and not a.skip_dpmfoam:
        anchor = run_goldschmidt(os.path.join(a.out, "goldschmidt"), a.anchor_time)
        print(f"[coupled_bench] anchor, DPMFoam's Goldschmidt tutorial as shipped: {anchor['particles']} grains, "
              f"{anchor['cfd_steps']} fluid steps, {anchor['dem_steps']} DEM steps in {anchor['wall_s']:.1f} s: "
              f"{anchor['pss'] / 1e6:.3f} M particle-steps/s ({anchor['pss_fluid_steps'] / 1e6:.3f} M counting "
              "fluid steps)", flush=True)
    codes = ([] if a.skip_dpmfoam else ["dpmfoam"]) + ["quicksand", "quicksand_every10"]
    runs = {c: [] for c in codes}
    for rnd in range(a.rounds):
        for c in codes:
            if c == "dpmfoam":
                r = run_dpmfoam(s, os.path.join(a.out, "dpmfoam"), s["t_end_s"], foam_dt)
                r["cells"] = s["cells"][0] * s["cells"][1] * s["cells"][2]
            else:
                sets = ["--set", "dem.fluid_forces.update.every_steps=10"] if c.endswith("every10") else []
                r = run_quicksand(coord, scene_path, os.path.join(a.out, c), sets)
            r.update(sanity(r, z0))
            runs[c].append(r)
            print(f"[coupled_bench] round {rnd + 1} {c}: {r['wall_s']:.1f} s, {r['dem_steps']} DEM steps, "
                  f"{r['cfd_steps']} CFD steps, {r['pss'] / 1e6:.3f} M particle-steps/s", flush=True)
    load1 = uptime()
    med = {c: statistics.median(r["pss"] for r in rs) for c, rs in runs.items()}
    lines = [f"| code | grains | DEM steps | CFD steps | cells | wall (s) | M particle-steps/s (median of {a.rounds}) "
             "| / DPMFoam | mean v_z at the end (mm/s) | centre-of-mass fall (mm) | top grain (mm) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, rs in runs.items():
        last = rs[-1]
        walls = ", ".join(f"{r['wall_s']:.1f}" for r in rs)
        ratio = f"{med[c] / med['dpmfoam']:.1f}" if "dpmfoam" in med else "–"
        lines.append(f"| {c} | {last['particles']} | {last['dem_steps']} | {last['cfd_steps']} | {last['cells']} | {walls} "
                     f"| {med[c] / 1e6:.3f} | {ratio} | {last['mean_vz_mm_s']:.2f} | {last['com_fall_mm']:.3f} "
                     f"| {last['top_mm']:.2f} |")
    table = "\n".join(lines)
    print(table)
    if "dpmfoam" in med:
        for c in codes[1:]:
            per_round = [q["pss"] / d["pss"] for q, d in zip(runs[c], runs["dpmfoam"])]
            print(f"ratio {c} / dpmfoam: {med[c] / med['dpmfoam']:.1f} (per round: "
                  + ", ".join(f"{x:.1f}" for x in per_round) + ")")
        d, q = runs["dpmfoam"][-1], runs["quicksand"][-1]
        print(f"sanity at t = {s['t_end_s']:g} s: mean v_z {q['mean_vz_mm_s']:.2f} mm/s (quicksand) vs "
              f"{d['mean_vz_mm_s']:.2f} mm/s (DPMFoam), centre-of-mass fall {q['com_fall_mm']:.3f} vs "
              f"{d['com_fall_mm']:.3f} mm, top grain {q['top_mm']:.2f} vs {d['top_mm']:.2f} mm; quicksand's "
              f"coordination number at the end {q['coordination_number']:.2f}")
    if anchor:
        print(f"anchor (Goldschmidt as shipped, {anchor['particles']} grains, {anchor['dem_steps']} DEM steps): "
              f"{anchor['pss'] / 1e6:.3f} M particle-steps/s")
    print(f"load average: {' '.join(load0)} at the start, {' '.join(load1)} at the end")
    with open(os.path.join(a.out, "coupled_bench.md"), "w") as f:
        f.write(table + "\n")
    with open(os.path.join(a.out, "coupled_bench.json"), "w") as f:
        json.dump({c: [{k: v for k, v in r.items() if not isinstance(v, np.ndarray)} for r in rs]
                   for c, rs in runs.items()} | {"anchor": anchor, "load_start": load0, "load_end": load1}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
