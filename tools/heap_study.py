#!/usr/bin/python3
"""Angle of repose of a poured heap against rolling resistance (issue #3; docs/heap.md).

Runs configs/heap/scene.textproto with the real programs (build/bin/coordinator, which launches
dem_node) once without a rolling model and once per rolling friction mu_r with the type C
(elastic_plastic) model, reads each run's last particles_*.vtp, measures the angle of repose from the
heap's surface grains, prints a table and writes out/heap/heap_study.json and out/heap/heap_study.png.
Runs are made one after the other (each uses one core).

    tools/heap_study.py                      # the default sweep: none, 0, 0.05, 0.1, 0.2, 0.4
    tools/heap_study.py --mu-r 0.1 0.3 --no-none
    tools/heap_study.py --analyse-only       # re-measure the runs already in out/heap/runs

The angle: grains on the base plate (below the hopper) are binned in a polar grid around the heap's
axis (sectors x radial bins one mean diameter wide); the highest grain top (z + r) of each cell is the
surface there. Surface points between 20 % and 80 % of the apex height (and at least two diameters
above the plate) are fitted with one straight line h = h0 - r tan(angle): the top excludes the rounded
apex, the bottom the toe and the layer of grains that ran out over the plate. Each sector is also
fitted alone; the spread of those angles is reported as the scatter.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import statistics
import struct
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "configs", "heap", "scene.textproto")

# The scene's geometry (configs/heap/scene.textproto): the base plate and the hopper's orifice.
PLATE_Z = 0.0
PLATE_RADIUS = 0.06
ORIFICE_Z = 0.05


class StudyError(Exception):
    pass


# ---- reading the DEM node's particles_*.vtp (dem_node/src/output_vtk.cpp) -----------------------

_ARRAY = re.compile(
    r'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? format="appended" offset="(\d+)"/>'
)
_TYPES = {"Float64": "d", "Int64": "q", "Int32": "i"}


def read_vtp(path: str, need=("Points", "radius", "velocity")) -> dict:
    """The arrays of a VTK XML PolyData file with appended raw data (UInt64 headers).

    Returns {name: list of values (or of tuples for vectors)}, and 'time' from the FieldData. `need`
    names the arrays that must be there (the default: a particles file)."""
    with open(path, "rb") as f:
        data = f.read()
    try:
        start = data.index(b"<AppendedData")
        base = data.index(b"_", start) + 1
    except ValueError:
        raise StudyError(f"{path}: no appended data block (not a dem_node particles file?)") from None
    head = data[:start].decode("ascii", "replace")
    if 'header_type="UInt64"' not in head or 'byte_order="LittleEndian"' not in head:
        raise StudyError(f"{path}: expected little-endian data with UInt64 headers")
    out: dict = {}
    for m in _ARRAY.finditer(head):
        typ, name, comps, offset = m.group(1), m.group(2), int(m.group(3) or 1), int(m.group(4))
        if typ not in _TYPES:
            continue
        pos = base + offset
        (nbytes,) = struct.unpack_from("<Q", data, pos)
        code = _TYPES[typ]
        n = nbytes // struct.calcsize(code)
        vals = struct.unpack_from(f"<{n}{code}", data, pos + 8)
        out[name] = [vals[k : k + comps] for k in range(0, n, comps)] if comps > 1 else list(vals)
    t = re.search(r'Name="TIME"[^>]*>([^<]+)<', head)
    out["time"] = float(t.group(1)) if t else float("nan")
    for name in need:
        if name not in out:
            raise StudyError(f"{path}: no '{name}' array")
    return out


def last_particles_file(run_dir: str, kind: str = "particles") -> str:
    """The run's last dem/<kind>_<window>.vtp (kind: particles or contacts)."""
    dem = os.path.join(run_dir, "dem")
    files = sorted(f for f in os.listdir(dem) if re.fullmatch(kind + r"_\d+\.vtp", f)) if os.path.isdir(dem) else []
    if not files:
        raise StudyError(f"{dem}: no {kind}_*.vtp (was output.no_vtk or no_contacts set?)")
    return os.path.join(dem, files[-1])


# ---- the angle of repose ------------------------------------------------------------------------


def line_fit(points):
    """Least-squares h = a + b r; returns (a, b)."""
    n = len(points)
    mr = sum(r for r, _ in points) / n
    mh = sum(h for _, h in points) / n
    srr = sum((r - mr) ** 2 for r, _ in points)
    if srr <= 0:
        return float("nan"), float("nan")
    b = sum((r - mr) * (h - mh) for r, h in points) / srr
    return mh - b * mr, b


def measure_heap(vtp: dict, sectors: int = 8, frac=(0.2, 0.8), plate_z: float = PLATE_Z,
                 plate_radius: float = PLATE_RADIUS, orifice_z: float = ORIFICE_Z) -> dict:
    """The heap on a plate at plate_z (radius plate_radius) below an orifice at orifice_z: its
    angle of repose, apex, foot, surface profile and motion (the module's docstring)."""
    pts, rad, vel = vtp["Points"], vtp["radius"], vtp["velocity"]
    heap = [
        (p, r, v)
        for p, r, v in zip(pts, rad, vel)
        if p[2] > plate_z and p[2] < orifice_z - 0.002 and math.hypot(p[0], p[1]) < plate_radius + r
    ]
    res = {
        "time_s": vtp["time"],
        "particles": len(pts),
        "heap_particles": len(heap),
        "in_hopper": sum(1 for p in pts if p[2] >= orifice_z - 0.002),
        "fell_off_plate": sum(1 for p in pts if p[2] <= plate_z),
    }
    if len(heap) < 50:
        res.update(angle_deg=float("nan"), note="no heap on the plate")
        return res
    d_mean = 2 * statistics.fmean(r for _, r, _ in heap)
    speeds = [math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2) for _, _, v in heap]
    res["heap_mean_speed_m_per_s"] = statistics.fmean(speeds)
    res["heap_max_speed_m_per_s"] = max(speeds)
    # At rest? The share of heap grains still moving faster than 1 cm/s.
    res["moving_fraction"] = sum(1 for v in speeds if v > 0.01) / len(speeds)
    cx = statistics.fmean(p[0] for p, _, _ in heap)
    cy = statistics.fmean(p[1] for p, _, _ in heap)
    res["axis_offset_m"] = math.hypot(cx, cy)
    # Surface: the highest grain top in each (sector, radial bin) cell.
    nbins = int(math.ceil((plate_radius + d_mean) / d_mean))
    top = [[None] * nbins for _ in range(sectors)]
    for p, r, _ in heap:
        dx, dy = p[0] - cx, p[1] - cy
        rho = math.hypot(dx, dy)
        k = min(int(rho / d_mean), nbins - 1)
        s = int((math.atan2(dy, dx) + math.pi) / (2 * math.pi) * sectors) % sectors
        h = p[2] + r - plate_z
        if top[s][k] is None or h > top[s][k]:
            top[s][k] = h
    apex = max(h for row in top for h in row if h is not None)
    lo, hi = max(frac[0] * apex, 2 * d_mean), frac[1] * apex
    # Near the axis a cell is narrow and its highest grain is often below the surface: only cells
    # at least two diameters wide (arc 2 pi r / sectors >= 2 d) are used.
    r_min = sectors * d_mean / math.pi
    res["apex_height_m"] = apex
    res["mean_diameter_m"] = d_mean
    # Median surface height per radial bin (for the profile plot).
    profile = []
    for k in range(nbins):
        hs = [top[s][k] for s in range(sectors) if top[s][k] is not None]
        if hs:
            profile.append(((k + 0.5) * d_mean, statistics.median(hs)))
    res["profile"] = [[round(r, 6), round(h, 6)] for r, h in profile]
    # The heap's foot: the first radius where the median surface is below two diameters.
    foot = next((r for r, h in profile if h < 2 * d_mean), float("nan"))
    res["foot_radius_m"] = foot
    band = [  # (sector, r, h) of the surface points in the fitted band
        (s, (k + 0.5) * d_mean, top[s][k])
        for s in range(sectors)
        for k in range(nbins)
        if top[s][k] is not None and lo <= top[s][k] <= hi and (k + 0.5) * d_mean >= r_min
    ]
    if apex < 4 * d_mean or len(band) < 2 * sectors:
        res.update(angle_deg=float("nan"), note=f"no heap: apex {apex * 1e3:.1f} mm above the plate")
        return res
    _, b = line_fit([(r, h) for _, r, h in band])
    res["angle_deg"] = math.degrees(math.atan(-b))
    res["fit_points"] = len(band)
    res["fit_radii_m"] = [min(r for _, r, _ in band), max(r for _, r, _ in band)]
    per = []
    for s in range(sectors):
        sp = [(r, h) for ss, r, h in band if ss == s]
        if len(sp) >= 3:
            per.append(math.degrees(math.atan(-line_fit(sp)[1])))
    res["sector_angles_deg"] = [round(x, 2) for x in per]
    res["sector_std_deg"] = statistics.stdev(per) if len(per) > 1 else float("nan")
    return res


# ---- running ------------------------------------------------------------------------------------


def find_coordinator(build_dir: str) -> str:
    coord = os.path.join(build_dir, "bin", "coordinator")
    node = os.path.join(build_dir, "bin", "dem_node")
    missing = [p for p in (coord, node) if not (os.path.isfile(p) and os.access(p, os.X_OK))]
    if missing:
        raise StudyError(
            "the programs are missing: "
            + ", ".join(missing)
            + f"\n  build them first: cmake --build {os.path.relpath(build_dir, ROOT) if build_dir.startswith(ROOT) else build_dir} (from {ROOT}),"
            " or give another build folder with --build-dir"
        )
    return coord


def case_sets(case: dict) -> list:
    if case["rolling"] == "none":
        return []
    return [
        "dem.contact.rolling.elastic_plastic.damping_ratio=0.3",
        f"dem.materials[0].rolling_friction={case['mu_r']}",
    ]


def run_case(coord: str, case: dict, run_dir: str, extra_sets: list) -> float:
    return run_scene(coord, SCENE, run_dir, case_sets(case) + extra_sets, case["label"], "heap")


def run_scene(coord: str, scene: str, run_dir: str, sets: list, label: str, tag: str) -> float:
    """Runs `coordinator run scene` into a fresh run_dir with the overrides; its output goes to
    run_dir/coordinator.log. Returns the wall time, s; a failed run raises StudyError with its tail."""
    if os.path.isdir(run_dir):
        shutil.rmtree(run_dir)
    cmd = [coord, "run", scene, "--out", run_dir, "--journal", "none", "--no-progress"]
    for s in sets:
        cmd += ["--set", s]
    print(f"[{tag}] {label}: {' '.join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd)}",
          flush=True)
    t0 = time.monotonic()
    p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    os.makedirs(run_dir, exist_ok=True)
    with open(os.path.join(run_dir, "coordinator.log"), "w") as f:
        f.write(p.stdout)
    if p.returncode != 0:
        tail = "\n".join(p.stdout.strip().splitlines()[-12:])
        raise StudyError(f"{label}: coordinator exited {p.returncode} after {wall:.1f} s\n{tail}")
    return wall


def no_nan(x):
    """x with NaN replaced by None (strict JSON has no NaN)."""
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, dict):
        return {k: no_nan(v) for k, v in x.items()}
    if isinstance(x, list):
        return [no_nan(v) for v in x]
    return x


def fmt(x, spec):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        width = re.match(r"\d*", spec).group(0)
        return "-".rjust(int(width) if width else 1)
    return format(x, spec)


def pyplot(tag: str):
    """matplotlib.pyplot on the Agg backend, or None (with a note) when matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"[{tag}] matplotlib is not installed (Debian: apt-get install python3-matplotlib); no plot",
              file=sys.stderr)
        return None
    return plt


def plot(results: list, path: str) -> None:
    plt = pyplot("heap")
    if plt is None:
        return
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    c = [r for r in results if r["rolling"] != "none" and not math.isnan(r.get("angle_deg", float("nan")))]
    if c:
        ax.errorbar([r["mu_r"] for r in c], [r["angle_deg"] for r in c],
                    yerr=[r.get("sector_std_deg", 0) or 0 for r in c], fmt="o-", capsize=3,
                    label="type C (elastic_plastic), rough base; bars: scatter of the 8 sectors")
    for r in results:
        if r["rolling"] == "none":
            a = r.get("angle_deg", float("nan"))
            ax.plot([0], [0 if math.isnan(a) else a], "x", color="C3", ms=9,
                    label="no rolling model" + (" (no heap)" if math.isnan(a) else ""))
    ax.set_xlabel("rolling friction $\\mu_r$")
    ax.set_ylabel("angle of repose (deg)")
    ax.set_title("angle of repose vs rolling resistance")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    for r in results:
        if r.get("profile"):
            bx.plot([q[0] * 1e3 for q in r["profile"]], [q[1] * 1e3 for q in r["profile"]], label=r["label"])
    bx.set_xlabel("radius (mm)")
    bx.set_ylabel("surface height (mm), median of sectors")
    bx.set_title("heap profiles")
    bx.set_aspect("equal")
    bx.grid(alpha=0.3)
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"[heap] wrote {os.path.relpath(path, ROOT)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mu-r", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.2, 0.4],
                    help="rolling friction values run with the type C model (default 0 0.05 0.1 0.2 0.4)")
    ap.add_argument("--no-none", action="store_true", help="skip the run without a rolling model")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "heap"), help="output folder (out/heap)")
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"), help="build folder holding bin/")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                    help="extra override for every run (e.g. time.t_end_s=2)")
    ap.add_argument("--sectors", type=int, default=8, help="azimuthal sectors of the surface grid (8)")
    ap.add_argument("--analyse-only", action="store_true", help="measure the runs already in OUT/runs")
    a = ap.parse_args(argv)

    cases = [] if a.no_none else [{"label": "none", "rolling": "none", "mu_r": 0.0}]
    cases += [{"label": f"C mu_r={m:g}", "rolling": "elastic_plastic", "mu_r": m} for m in a.mu_r]
    try:
        if not os.path.isfile(SCENE):
            raise StudyError(f"the scene is missing: {SCENE}")
        coord = None if a.analyse_only else find_coordinator(a.build_dir)
        os.makedirs(a.out, exist_ok=True)
        results = []
        for case in cases:
            tag = "none" if case["rolling"] == "none" else f"C_{case['mu_r']:g}"
            run_dir = os.path.join(a.out, "runs", tag)
            res = dict(case, run_dir=os.path.relpath(run_dir, ROOT), sets=case_sets(case) + a.sets)
            if a.analyse_only:
                old = os.path.join(run_dir, "wall_time_s")
                res["wall_s"] = float(open(old).read()) if os.path.isfile(old) else float("nan")
            else:
                res["wall_s"] = run_case(coord, case, run_dir, a.sets)
                with open(os.path.join(run_dir, "wall_time_s"), "w") as f:
                    f.write(f"{res['wall_s']:.3f}\n")
            vtp = last_particles_file(run_dir)
            res["vtp"] = os.path.relpath(vtp, ROOT)
            res.update(measure_heap(read_vtp(vtp), sectors=a.sectors))
            summ = os.path.join(run_dir, "summary.json")
            if os.path.isfile(summ):
                m = json.load(open(summ)).get("metrics", {})
                res["kinetic_energy_j"] = m.get("dem.kinetic_energy_j")
                res["dem_compute_s"] = m.get("dem.compute_s")
                res["steps"] = m.get("dem.steps")
            results.append(res)
            print(f"[heap] {case['label']}: angle {fmt(res.get('angle_deg'), '.1f')} deg, "
                  f"{res['heap_particles']} grains in the heap, wall {res['wall_s']:.1f} s", flush=True)
    except StudyError as e:
        print(f"[heap] error: {e}", file=sys.stderr)
        return 2

    print()
    hdr = f"{'case':<14} {'mu_r':>5} {'angle':>7} {'+-sect':>6} {'apex':>6} {'foot':>6} {'heap':>5} " \
          f"{'off':>4} {'v_mean':>7} {'mov':>5} {'wall':>6}"
    print(hdr)
    print(f"{'':<14} {'':>5} {'(deg)':>7} {'(deg)':>6} {'(mm)':>6} {'(mm)':>6} {'grns':>5} {'plt':>4} "
          f"{'(mm/s)':>7} {'(%)':>5} {'(s)':>6}")
    for r in results:
        print(f"{r['label']:<14} {r['mu_r']:>5g} {fmt(r.get('angle_deg'), '7.1f')} "
              f"{fmt(r.get('sector_std_deg'), '6.1f')} {fmt(r.get('apex_height_m', float('nan')) * 1e3, '6.1f')} "
              f"{fmt(r.get('foot_radius_m', float('nan')) * 1e3, '6.1f')} {r['heap_particles']:>5} "
              f"{r['fell_off_plate']:>4} {fmt(r.get('heap_mean_speed_m_per_s', float('nan')) * 1e3, '7.2f')} "
              f"{fmt(r.get('moving_fraction', float('nan')) * 100, '5.1f')} {r['wall_s']:>6.1f}")
    total = sum(r["wall_s"] for r in results if not math.isnan(r["wall_s"]))
    print(f"total wall time {total:.1f} s")
    out_json = os.path.join(a.out, "heap_study.json")
    with open(out_json, "w") as f:
        json.dump(no_nan({"scene": os.path.relpath(SCENE, ROOT), "band_fraction_of_apex": [0.2, 0.8],
                          "sectors": a.sectors, "total_wall_s": total, "runs": results}), f, indent=1)
    print(f"[heap] wrote {os.path.relpath(out_json, ROOT)}")
    plot(results, os.path.join(a.out, "heap_study.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
