#!/usr/bin/python3
"""Why dem_node's cost per particle-step rises from 1k to 50k grains: the memory hierarchy against the work.

Issue #3 asks that the cost per particle-step of the DEM_BENCH settled bed stay within 20% from N = 1k
to 50k. Two things change with N in that scene, and this study separates them:
* the work per grain: the 1k bed (10 x 10 x ~7 grains) has a larger share of grains at its five walls
  and its free top than the 50k bed, so fewer neighbours and contacts per grain;
* the memory: the 1k bed's arrays and lists (~0.5 MB) stay in the core's L2 cache, the 50k bed's
  (~25 MB) stream from the shared L3 or from memory every step.
It runs, alternating, with one build and protocol B (2000 untimed steps, then `--timed` steps):
  single   the 1k bed of DEM_BENCH (bed_10), as bench/dem_bench runs it (the median of
           --single-repeats runs, default 5, because one is only a fifth of a second);
  tiles    50 copies of that same bed, 5 x 5 side by side and 2 high, each in its own box of walls
           (rectangles 2 mm apart): 50,000 grains whose every grain does exactly the work of the
           single bed's (same neighbours, contacts, wall contacts) while the arrays are 50 times as
           large; a z-layer of cells holds ~2,300 grains, as the 50k bed's ~2,500;
  bed37    the 50k bed of DEM_BENCH (bed_37).
and prints, per run, `case=<name> n=<N> pss=<particle-steps/s> ns_per_ps=... Z=... list_pairs=...
wall_contacts=...`, then medians and the ratios
  tiles / single  the memory hierarchy alone (same work per grain),
  bed37 / tiles   the 50k bed's own work per grain at the same memory size,
  bed37 / single  the issue's spread.

  cmake --build build && bench/dem_tiles.py [--reps 3] [--timed 2000] [--cases single,tiles,bed37]
                                           [--single-repeats 5] [--cpu 0|none]

Every figure is measured in the run. Exit codes: 0 ok, 1 a run failed, 2 usage or missing file.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dem_bench  # noqa: E402  (the DEM_BENCH scene, beds and constants)

TILES = (5, 5, 2)        # tiles along x, y, z
GAP_M = 2e-3             # between the boxes: more than a diameter, so no grain sees a neighbour box's wall
RELAX_STEPS = dem_bench.RELAX_STEPS
METRICS = ("particles", "timed_steps", "timed_compute_s", "coordination_number", "list_pairs_per_particle",
           "wall_contacts_per_particle")


def read_bed(path):
    with open(path) as f:
        return [l.split()[:4] for l in f if l.strip() and not l.startswith("#")]


def write_tiles(bed_txt, n, workdir):
    """The tiled particle file and scene (walls: the floor plane, then rectangles); returns the scene."""
    L, H = dem_bench.geometry(n)
    pitch = L + GAP_M
    level = H + GAP_M  # the second layer of boxes stands on floors at this height
    atoms = read_bed(bed_txt)
    tx, ty, tz = TILES
    part = os.path.join(workdir, "tiles.txt")
    pid = 0
    with open(part + ".tmp", "w") as f:
        f.write(f"# {tx} x {ty} x {tz} copies of {os.path.basename(bed_txt)}, pitch {pitch} m, levels {level} m\n")
        f.write("# id x y z vx vy vz\n")
        for iz in range(tz):
            for iy in range(ty):
                for ix in range(tx):
                    for a in atoms:
                        pid += 1
                        f.write(f"{pid} {float(a[1]) + ix * pitch!r} {float(a[2]) + iy * pitch!r} "
                                f"{float(a[3]) + iz * level!r} 0 0 0\n")
    os.replace(part + ".tmp", part)
    span_x, span_y, span_z = tx * pitch, ty * pitch, tz * level

    def rect(name, c, nrm, u, hu, hv):
        v3 = lambda k, p: f"{k} {{ x: {p[0]!r} y: {p[1]!r} z: {p[2]!r} }}"  # noqa: E731
        return (f'  walls {{ name: "{name}" rectangle {{ {v3("centre_m", c)} {v3("normal", nrm)} '
                f'{v3("u_axis", u)} half_u_m: {hu!r} half_v_m: {hv!r} }} }}')

    walls = ['  walls { name: "floor" plane { point_m { z: 0 } normal { z: 1 } } }']
    for ix in range(tx):  # each column of boxes: its two x sides, over all y and z
        for side, (x, nx) in enumerate(((ix * pitch, 1.0), (ix * pitch + L, -1.0))):
            walls.append(rect(f"x{ix}_{side}", (x, span_y / 2, span_z / 2), (nx, 0, 0), (0, 1, 0), span_y / 2, span_z / 2))
    for iy in range(ty):
        for side, (y, ny) in enumerate(((iy * pitch, 1.0), (iy * pitch + L, -1.0))):
            walls.append(rect(f"y{iy}_{side}", (span_x / 2, y, span_z / 2), (0, ny, 0), (1, 0, 0), span_x / 2, span_z / 2))
    for iz in range(1, tz):
        for iy in range(ty):
            for ix in range(tx):
                walls.append(rect(f"floor{ix}{iy}{iz}", (ix * pitch + L / 2, iy * pitch + L / 2, iz * level),
                                  (0, 0, 1), (1, 0, 0), L / 2, L / 2))
    with open(dem_bench.QUICKSAND_SCENE) as f:
        lines = [l for l in f.read().split("\n") if not l.strip().startswith("walls {")]
    at = next(k for k, l in enumerate(lines) if l.strip().startswith("neighbor"))
    lines[at:at] = walls
    scene = os.path.join(workdir, "tiles.textproto")
    with open(scene + ".tmp", "w") as f:
        f.write("\n".join(lines).replace('name: "dem_bed"', 'name: "dem_tiles"').replace("init_10.txt", "tiles.txt"))
    os.replace(scene + ".tmp", scene)
    return scene, pid


def run_case(coordinator, scene, sets, out, timed):
    steps = RELAX_STEPS + timed
    cmd = [coordinator, "run", scene, "--out", out, "--journal", "none", "--no-progress",
           "--set", f"time.t_end_s={format(steps * dem_bench.DT, '.12g')}",
           "--set", f"dem.output.untimed_steps={RELAX_STEPS}"]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v}"]
    summary = os.path.join(out, "summary.json")
    if os.path.exists(summary):
        os.remove(summary)
    p = subprocess.run(cmd, capture_output=True, text=True, env=dem_bench.bench_env(), preexec_fn=dem_bench.pin)
    try:
        with open(summary) as f:
            s = json.load(f)
    except (OSError, ValueError):
        s = {}
    if p.returncode != 0 or s.get("status") != "ok":
        raise RuntimeError(f"{' '.join(cmd)}: exit {p.returncode}\n{dem_bench.tail(p.stdout + p.stderr)}")
    m = {k: float(s["metrics"]["dem." + k]) for k in METRICS}
    if int(m["timed_steps"]) != timed:
        raise RuntimeError(f"{scene}: {m['timed_steps']} timed steps, expected {timed}")
    m["ns_per_ps"] = m["timed_compute_s"] / (m["timed_steps"] * m["particles"]) * 1e9
    return m


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--timed", type=int, default=2000, help="timed steps of every case (default 2000)")
    ap.add_argument("--cases", default="single,tiles,bed37")
    ap.add_argument("--single-repeats", type=int, default=5,
                    help="runs of the single bed per rep, median taken (default 5: one run is only 2e6 "
                         "particle-steps, a fifth of a second, and a busy moment of the machine shows in it)")
    ap.add_argument("--workdir", default=os.path.join(dem_bench.ROOT, "build", "dem_tiles"))
    ap.add_argument("--bindir", default=os.path.join(dem_bench.ROOT, "build", "bin"))
    dem_bench.add_cpu_argument(ap)
    a = ap.parse_args(argv)
    dem_bench.apply_cpu(ap, a)
    cases = a.cases.split(",")
    if not set(cases) <= {"single", "tiles", "bed37"} or min(a.reps, a.timed, a.single_repeats) < 1:
        ap.error("--cases takes single, tiles, bed37; --reps, --timed and --single-repeats must be positive")
    os.makedirs(a.workdir, exist_ok=True)
    try:
        bindir, _ = dem_bench.snapshot_quicksand(a.bindir, os.path.join(a.workdir, "bin"))
        bed10, _ = dem_bench.write_bed(10, dem_bench.find_bed(10, None), a.workdir)
        bed37, _ = dem_bench.write_bed(37, dem_bench.find_bed(37, None), a.workdir) if "bed37" in cases else (None, None)
    except dem_bench.Fatal as e:
        print(f"dem_tiles: {e}", file=sys.stderr)
        return 2
    tiles_scene, n_tiles = write_tiles(bed10, 10, a.workdir)

    def box(n, path):
        L, _ = dem_bench.geometry(n)
        return {"dem.insertion[0].file.path": path, "dem.walls[2].plane.point_m.x": repr(L),
                "dem.walls[4].plane.point_m.y": repr(L)}

    plan = {"single": (dem_bench.QUICKSAND_SCENE, box(10, bed10)),
            "tiles": (tiles_scene, {}),
            "bed37": (dem_bench.QUICKSAND_SCENE, box(37, bed37) if bed37 else {})}
    coordinator = dem_bench.coordinator_path(bindir)
    runs = {c: [] for c in cases}
    try:
        for rep in range(a.reps):
            for c in cases:
                scene, sets = plan[c]
                reps = [run_case(coordinator, scene, sets, os.path.join(a.workdir, f"{c}_out"), a.timed)
                        for _ in range(a.single_repeats if c == "single" else 1)]
                m = sorted(reps, key=lambda x: x["ns_per_ps"])[len(reps) // 2]  # the median run
                runs[c].append(m)
                print(f"case={c} n={int(m['particles'])} pss={1e9 / m['ns_per_ps']:.4g} ns_per_ps={m['ns_per_ps']:.1f} "
                      f"Z={m['coordination_number']:.3f} list_pairs={m['list_pairs_per_particle']:.3f} "
                      f"wall_contacts={m['wall_contacts_per_particle']:.3f} rep={rep + 1}", flush=True)
    except RuntimeError as e:
        print(f"dem_tiles: a run failed: {e}", file=sys.stderr)
        return 1
    med = {c: statistics.median(r["ns_per_ps"] for r in runs[c]) for c in cases}
    print("summary median ns per particle-step: " + ", ".join(f"{c} {med[c]:.1f}" for c in cases))
    for num, den, what in (("tiles", "single", "the memory hierarchy alone (same work per grain)"),
                           ("bed37", "tiles", "the 50k bed's own work at the same memory size"),
                           ("bed37", "single", "the spread of issue #3 (target <= 1.2)")):
        if num in med and den in med:
            # per rep too: the cases alternate, so a rep's ratio sees one state of the machine
            per = [x["ns_per_ps"] / y["ns_per_ps"] for x, y in zip(runs[num], runs[den])]
            print(f"summary ratio {num}/{den} = {med[num] / med[den]:.2f} (per rep {', '.join(f'{p:.2f}' for p in per)}): {what}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
