#!/usr/bin/python3
"""What a coupled step costs against a dry one, and what a scene saves by leaving out what it does not
need (issue #18; docs/benchmarks.md, "The coupled step's cost").

The scene is bench/lammps_wet/wet.textproto: 13 824 grains of 1 mm settling in a closed 28.8 x 28.8 x
33.6 mm box of water, Di Felice drag, 6 x 6 x 7 cells, 40 windows of 100 DEM steps. Its variants, all
made from that file's text:

  dry            the dry twin: no cfd section, no fluid forces (the DEM node alone)
  needless_fluid the dry grains with a fluid node beside them (still water, no fluid forces): what a
                 fluid that no model reads costs
  wet            the scene as shipped (fluid terms every step)
  wet_every10    fluid_forces.update.every_steps = 10
  wet_window     fluid_forces.update.once_a_window
  wet_surface    the wet scene with a VOF surface at 31 mm and air above it (the box's top 2.6 mm)

Each variant runs --rounds times, interleaved (a shared, noisy machine); the table has the smallest
wall time of each, its ratio to the dry twin measured in the same run, and the DEM node's fluid
phase per particle-step.

    bench/coupled_cost.py [--build-dir build] [--rounds 2] [--out out/coupled_cost]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "bench", "lammps_wet", "wet.textproto")


def cut_block(text: str, head: str) -> str:
    """The text without the block that starts with `head` ("cfd {" at line start) and its braces."""
    i = text.find(head)
    if i < 0:
        raise SystemExit(f"coupled_cost: the scene has no '{head}'")
    depth, j = 0, i
    while j < len(text):
        if text[j] == "{":
            depth += 1
        elif text[j] == "}":
            depth -= 1
            if depth == 0:
                break
        j += 1
    return text[:i] + text[j + 1:]


def variants(text: str) -> dict[str, tuple[str, list[str]]]:
    dry = cut_block(cut_block(text, "\ncfd {"), "  fluid_forces {")
    needless = cut_block(text, "  fluid_forces {")
    surface = text.replace("phases { water { density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 } }",
                           "phases { water { density_kg_per_m3: 1000 viscosity_pa_s: 1e-3 } "
                           "air { density_kg_per_m3: 1.2 viscosity_pa_s: 1.8e-5 } vof { level_m: 0.031 } }")
    if surface == text:
        raise SystemExit("coupled_cost: the scene's phases line changed; update the surface variant")
    return {
        "dry": (dry, []),
        "needless_fluid": (needless, []),
        "wet": (text, []),
        "wet_every10": (text, ["--set", "dem.fluid_forces.update.every_steps=10"]),
        "wet_window": (text, ["--set", "dem.fluid_forces.update.once_a_window=true"]),
        "wet_surface": (surface, []),
    }


def run(coord: str, scene_text: str, sets: list[str], out: str) -> dict:
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "scene.in.textproto")
    with open(path, "w") as f:
        f.write(scene_text)
    t0 = time.perf_counter()
    r = subprocess.run([coord, "run", path, "--out", os.path.join(out, "run"), "--journal", "none", "--no-progress"] + sets,
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"coupled_cost: {path} failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    s = json.load(open(os.path.join(out, "run", "summary.json")))
    m = s.get("metrics", {})
    return {"wall_s": wall, "fluid_s": m.get("dem.phase_fluid_s", 0.0), "dem_s": m.get("dem.compute_s", float("nan")),
            "particles": m.get("dem.particles", float("nan"))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "coupled_cost"))
    a = ap.parse_args(argv)
    coord = os.path.join(a.build_dir, "bin", "coordinator")
    if not os.access(coord, os.X_OK):
        print(f"coupled_cost: no {coord}; build first (tools/build.sh)", file=sys.stderr)
        return 2
    text = open(SCENE).read()
    vs = variants(text)
    best: dict[str, dict] = {}
    for r in range(a.rounds):
        for name, (scene, sets) in vs.items():
            res = run(coord, scene, sets, os.path.join(a.out, name))
            if name not in best or res["wall_s"] < best[name]["wall_s"]:
                best[name] = res
            print(f"[coupled_cost] round {r + 1} {name}: {res['wall_s']:.2f} s", flush=True)
    grains, steps = 13824, 4000  # the scene's lattice 24^3, 0.04 s of 1e-5 s steps
    dry = best["dry"]["wall_s"]
    lines = ["| variant | wall (s), best of %d | / dry | fluid terms (ns per particle-step) |" % a.rounds, "|---|---|---|---|"]
    for name, res in best.items():
        ns = 1e9 * res["fluid_s"] / (grains * steps)
        lines.append(f"| {name} | {res['wall_s']:.2f} | {res['wall_s'] / dry:.2f} | {ns:.1f} |")
    table = "\n".join(lines)
    print(table)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "coupled_cost.md"), "w") as f:
        f.write(table + "\n")
    with open(os.path.join(a.out, "coupled_cost.json"), "w") as f:
        json.dump(best, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
