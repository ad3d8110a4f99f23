#!/usr/bin/python3
"""Speed against error of the coupled benchmarks (issue 18; docs/benchmarks.md, "Speed against error").

Runs the settling scenes (configs/settling/paper, stokes), the consolidation benchmark
(configs/consolidation/, with K and M from its two preliminary runs: M once, K once per grid
and mapping, since those change what the fluid sees of the column) and the wet sand-pile smoke
(configs/sandpile/smoke_wet) with the real programs, varying one setting at a time from each
scene's shipped one, and a few combinations:

    substeps  DEM sub-steps per window 1, 10, 100, 1000 at the scene's DEM step (the window changes)
    cells     cell size about 2, 5, 10 grain diameters where the scene allows
    mapping   the void-fraction mapping: centre, divided (3), kernel (sigma half a cell)
    update    the fluid terms' update policy: every 10 or 100 steps, once a window
    scheme    parallel explicit, serial implicit (Anderson depth 8, reuse 3, rel_tolerance 1e-4)
    combo     a few of the above together (each scene's "combos" below)
    seed      (sand pile only) other insertion seeds: the spread that is noise, not error

Each variant runs --repeats times (2), interleaved (every variant once, then again), under
nice 10, with the shipped setting run before and after it; its wall time is the minimum over the
repeats of summary.json's timings_s.total (the DEM's and CFD's compute times are those of the
same run), and its ratio to the shipped setting is against the two shipped runs that bracket it
(the geometric mean over the repeats), so that the machine's load changing during the sweep does
not enter it. The error is each scene's own benchmark metric:

    paper          bottom_time_rel_error (the front); velocity_rel_l2_error beside it
    stokes         velocity_rel_l2_error against Stokes' transient
    consolidation  pore_pressure_rms_error against Terzaghi; beside it the same RMS against the
                   implicit run's isochrones (the window-converged answer on the same grid)
    sandpile       |base_force_over_weight - 1| (tools/sandpile_study.py's measurement)

Writes OUT/speed_vs_error.csv (a row a variant), OUT/speed_vs_error_runs.csv (a row a run),
OUT/speed_vs_error.md (a table a scene, the Pareto front marked) and a PNG of error against wall
time per scene with the front (--png).

    bench/speed_vs_error.py --png docs/img/speed_vs_error.png            # the sweep (26 min, loaded)
    bench/speed_vs_error.py --quick                                       # a subset, under 3 minutes
    bench/speed_vs_error.py --scenes paper stokes --axes substeps update
    bench/speed_vs_error.py --analyse-only                                # tables and plot from OUT/runs

Timing is measured here, never asserted: this is not a test.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import heap_study  # noqa: E402  (find_coordinator, pyplot, no_nan)
import sandpile_study  # noqa: E402  (the textproto reader and the sand pile's measurement)

AXES = ["substeps", "cells", "mapping", "update", "scheme", "combo", "seed"]
IMPLICIT = ["coupling.scheme=SERIAL_IMPLICIT", "coupling.implicit.rel_tolerance=1e-4",
            "coupling.implicit.anderson.depth=8", "coupling.implicit.anderson.reuse_windows=3"]
PARALLEL = ["coupling.scheme=PARALLEL_EXPLICIT"]
# The update policies set both fields, so that each replaces the scene's own (a scene may ship one).
EVERY_1 = ["dem.fluid_forces.update.every_steps=1", "dem.fluid_forces.update.once_a_window=false"]
EVERY_10 = ["dem.fluid_forces.update.every_steps=10", "dem.fluid_forces.update.once_a_window=false"]
EVERY_100 = ["dem.fluid_forces.update.every_steps=100", "dem.fluid_forces.update.once_a_window=false"]
ONCE = ["dem.fluid_forces.update.every_steps=1", "dem.fluid_forces.update.once_a_window=true"]

# Each scene: its file, its error metric (the front's) and a second one beside it, the grain
# diameter its cells are counted in, the cell sizes to try (in diameters) and why others are not.
SCENES = {
    "paper": {
        "path": "configs/settling/paper.textproto",
        "metric": "bottom_time_rel_error", "metric2": "velocity_rel_l2_error",
        "d_m": 1e-3, "cells_d": [2, 5, 10],
        "combos": [("every 10 + parallel", EVERY_10 + PARALLEL), ("every 10 + kernel", EVERY_10 + ["@kernel"])],
        # The scene's targets (docs/benchmarks.md; tests/validation/settling_test.cpp).
        "targets": {"entry_time_rel_error": 0.01, "terminal_velocity_rel_error": 0.02, "bottom_time_rel_error": 0.03},
    },
    "stokes": {
        "path": "configs/settling/stokes.textproto",
        "metric": "velocity_rel_l2_error", "metric2": "terminal_velocity_rel_error",
        "d_m": 2e-5, "cells_d": [10, 25],
        # The 10 mm box is 500 grains wide: 5 d cells are 1e6 cells (about 4 min a run here), 2 d 1.6e7.
        "cells_note": "5 d and 2 d left out: 100^3 and 250^3 cells in the 10 mm box",
        "combos": [("1000 substeps + implicit", ["@substeps 1000"] + IMPLICIT),
                   ("kernel + 1000 substeps", ["@kernel", "@substeps 1000"])],
        "targets": {"velocity_rel_l2_error": 0.01, "terminal_velocity_rel_error": 0.005},
    },
    "consolidation": {
        "path": "configs/consolidation/scene.textproto",
        # Beside Terzaghi's RMS, the same RMS against the implicit run (the window-converged answer
        # on the same grid): the coupling's own error, which Terzaghi's RMS mixes with the others.
        "metric": "pore_pressure_rms_error", "metric2": "pore_pressure_rms_diff_from_implicit",
        "d_m": 1e-3, "cells_d": [2, 5, 10],
        "prelims": {"permeability": "configs/consolidation/permeability.textproto",
                    "dry_load": "configs/consolidation/dry_load.textproto"},
        "combos": [("1000 substeps + implicit", ["@substeps 1000"] + IMPLICIT),
                   ("every 10 + parallel", EVERY_10 + PARALLEL), ("once a window + implicit", ONCE + IMPLICIT)],
        "targets": {"pore_pressure_rms_error": 0.03, "degree_of_consolidation_max_error": 0.03,
                    "effective_stress_balance_max_error": 0.02},
    },
    "sandpile": {
        "path": "configs/sandpile/smoke_wet.textproto",
        "metric": "base_force_over_weight_error", "metric2": "angle_of_repose_deg",
        "d_m": 2e-3, "cells_d": [2, 5, 10],
        # Its probes are every window (probe_every_s 0); with other windows they are kept at the
        # shipped 3 ms, so that a window of 30 us does not write 100 times the traces.
        "fixed_when_window_changes": ["dem.output.probe_every_s=0.003", "cfd.output.probe_every_s=0.003"],
        "seeds": [2, 3],
        "combos": [("every 10 + parallel", EVERY_10 + PARALLEL), ("every 100 + parallel", EVERY_100 + PARALLEL)],
        # tools/sandpile_study.py --smoke's checks: the base carries the weight within 2 %, at rest.
        "targets": {"base_force_over_weight_error": 0.02, "max_grain_speed_m_per_s": 1e-3},
    },
}

QUICK = {  # scene: [(axis, value)] run with --quick, besides each scene's shipped setting
    "paper": [("substeps", "1000"), ("update", "every 10"), ("scheme", "parallel")],
    "stokes": [("substeps", "1000"), ("scheme", "implicit")],
    "consolidation": [("update", "every 10")],
    "sandpile": [("update", "every 100")],
}


class SweepError(Exception):
    pass


# ---- the scenes and their variants --------------------------------------------------------------


def scene_facts(name: str) -> dict:
    """What the variants need from a scene's file: its step, end, grid and mapping."""
    spec = SCENES[name]
    sc = sandpile_study.parse_textproto(open(os.path.join(ROOT, spec["path"])).read())
    one = sandpile_study.one
    window = one(sc, "time", "window_s")
    subs = int(one(sc, "time", "dem_substeps", default=100))
    grid = one(sc, "cfd", "grid")
    vf = one(sc, "cfd", "void_fraction", default={})
    mapping = next(iter(vf), "divided") if vf else "divided"
    up = one(sc, "dem", "fluid_forces", "update", default={})
    every = int(one(up, "every_steps", default=1) or 1)
    once = one(up, "once_a_window", default=False) in (True, "true")
    update = "once a window" if once else "every step" if every <= 1 else f"every {every}"
    return {
        "window_s": window, "substeps": subs, "dem_dt_s": window / subs, "t_end_s": one(sc, "time", "t_end_s"),
        "n": [int(one(grid, k, default=1)) for k in ("nx", "ny", "nz")],
        "size_m": [one(grid, "size_m", c) for c in "xyz"],
        "mapping": mapping, "update": update,
    }


def g(x: float) -> str:
    return f"{x:.12g}"


def substeps_sets(facts: dict, n: int) -> list:
    window = facts["dem_dt_s"] * n
    sets = [f"time.dem_substeps={n}", f"time.window_s={g(window)}"]
    windows = facts["t_end_s"] / window
    if abs(windows - round(windows)) > 1e-9 * windows:  # keep t_end a whole number of windows
        sets.append(f"time.t_end_s={g(math.ceil(windows) * window)}")
    return sets


def cell_counts(facts: dict, h: float) -> list:
    """Cells of about h along each direction the shipped grid divides (a 1-D column keeps nx = ny = 1)."""
    return [max(1, round(s / h)) if n > 1 else 1 for n, s in zip(facts["n"], facts["size_m"])]


def smallest_cell(facts: dict, n: list) -> float:
    return min(s / k for s, k, n0 in zip(facts["size_m"], n, facts["n"]) if n0 > 1)


def grid_sets(n: list) -> list:
    return [f"cfd.grid.{k}={v}" for k, v in zip(("nx", "ny", "nz"), n)]


def variants(name: str, facts: dict, axes: list) -> list:
    """(axis, value, sets) of the scene, its shipped setting first."""
    spec = SCENES[name]
    d = spec["d_m"]
    out = [("shipped", "shipped", [])]
    if "substeps" in axes:
        for n in (1, 10, 100, 1000):
            if n != facts["substeps"]:
                out.append(("substeps", str(n), substeps_sets(facts, n)))
    h0 = smallest_cell(facts, facts["n"])
    if "cells" in axes:
        for r in spec["cells_d"]:
            n = cell_counts(facts, r * d)
            if n == facts["n"]:
                continue  # the shipped grid
            sets = grid_sets(n)
            if facts["mapping"] == "kernel":  # the kernel keeps its bandwidth at half a cell
                sets.append(f"cfd.void_fraction.kernel.bandwidth_m={g(smallest_cell(facts, n) / 2)}")
            out.append(("cells", f"{smallest_cell(facts, n) / d:.3g} d", sets))
    kernel = [f"cfd.void_fraction.kernel.bandwidth_m={g(h0 / 2)}"]
    if "mapping" in axes:
        for m, sets in (("centre", ["cfd.void_fraction.centre={}"]),
                        ("divided", ["cfd.void_fraction.divided.subdivisions=3"]),
                        ("kernel", kernel)):
            if m != facts["mapping"]:
                out.append(("mapping", m, sets))
    if "update" in axes:
        for label, sets in (("every step", EVERY_1), ("every 10", EVERY_10), ("every 100", EVERY_100),
                            ("once a window", ONCE)):
            if label != facts["update"]:
                out.append(("update", label, sets))
    if "scheme" in axes:
        out += [("scheme", "parallel", PARALLEL), ("scheme", "implicit", IMPLICIT)]
    if "combo" in axes:
        for label, parts in spec.get("combos", []):
            sets = []
            for p in parts:  # "@kernel", "@substeps N": the sets of that axis's variant
                sets += (kernel if p == "@kernel" else substeps_sets(facts, int(p.split()[1])) if p.startswith("@substeps")
                         else [p])
            out.append(("combo", label, sets))
    if "seed" in axes:
        out += [("seed", str(s), [f"dem.insertion[0].seed={s}"]) for s in spec.get("seeds", [])]
    fixed = spec.get("fixed_when_window_changes", [])
    return [(a, v, s + fixed if any(x.startswith("time.window_s") for x in s) else s) for a, v, s in out]


# ---- running ------------------------------------------------------------------------------------


def slug(s: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in s).strip("_")


def first_error(text: str) -> str:
    """The four-part error's first line (what is wrong), or the output's last line."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    for ln in lines:
        if "error:" in ln:
            return ln.split("error:", 1)[1].strip()
    return lines[-1] if lines else "no output"


def coordinator_run(coord: str, scene: str, run_dir: str, sets: list, timeout_s: float) -> tuple:
    """(exit code or 'timeout', output, summary or None) of one `coordinator run`."""
    if os.path.isdir(run_dir):
        shutil.rmtree(run_dir)
    cmd = [coord, "run", os.path.join(ROOT, scene), "--out", run_dir, "--journal", "none", "--no-progress"]
    for s in sets:
        cmd += ["--set", s]
    try:
        p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           timeout=timeout_s)
        rc, text = p.returncode, p.stdout
    except subprocess.TimeoutExpired as e:
        rc, text = "timeout", (e.stdout or b"").decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
    os.makedirs(run_dir, exist_ok=True)
    with open(os.path.join(run_dir, "coordinator.log"), "w") as f:
        f.write(" ".join(cmd) + "\n" + text)
    path = os.path.join(run_dir, "summary.json")
    summ = json.load(open(path)) if os.path.isfile(path) else None
    return rc, text, summ


def stokes_full_trace(run_dir: str, v_t: float) -> dict:
    """v(t) against Stokes' transient over the whole trace: the relative L2, the last sample's
    terminal velocity error, the largest deviation over v_t and its time, the samples."""
    num = den = 0.0
    rows = list(csv.DictReader(open(os.path.join(run_dir, "trace.csv"))))
    dev = (0.0, 0.0)
    for row in rows:
        v, ref = float(row["vz"]), float(row["vz_stokes"])
        num += (v - ref) ** 2
        den += ref * ref
        dev = max(dev, (abs(v - ref) / v_t, float(row["t"])))
    return {"l2": math.sqrt(num / den) if den > 0 else float("nan"), "samples": len(rows),
            "terminal": abs(abs(float(rows[-1]["vz"])) - v_t) / v_t, "dev": dev[0], "dev_t": dev[1]}


def measure(name: str, run_dir: str, summ: dict) -> dict:
    """The scene's errors from a finished run: {metric: value}, and a note."""
    spec = SCENES[name]
    m = dict(summ.get("metrics", {}))
    note = []
    if name == "sandpile":
        res = sandpile_study.measure_run(run_dir, 0.09, 2.0, 8)
        m["base_force_over_weight"] = res["base_force_over_weight"]
        m["base_force_over_weight_error"] = abs(res["base_force_over_weight"] - 1)
        m["angle_of_repose_deg"] = res["angle_of_repose_deg"]
        m["pile_height_m"] = res["pile_height_m"]
        m["max_grain_speed_m_per_s"] = res["max_grain_speed_m_per_s"]
        note.append(f"base/weight {res['base_force_over_weight']:.4f}")
        if not res["at_rest"]:
            note.append(f"not at rest (largest speed {res['max_grain_speed_m_per_s']:.2g} m/s)")
        if res["in_hopper"] or res["off_plate"]:
            note.append(f"{res['in_hopper']} grains in the hopper, {res['off_plate']} off the plate")
    if name == "stokes" and "bottom_time_s" in m:
        # The grain cannot reach the floor in 10 tau (it travels 0.25 um): a path that "ended" is a
        # grain that turned back, and the analysis's L2 covers only the samples before it.
        tr = stokes_full_trace(run_dir, m["terminal_velocity_reference_m_per_s"])
        note.append(f"the grain turned back in the first windows (deviation up to {tr['dev']:.2g} v_t at "
                    f"t = {tr['dev_t'] * 1e6:.3g} us), where the analysis's path ends: L2 and terminal velocity "
                    f"here over all {tr['samples']} samples")
        m["velocity_rel_l2_error"], m["terminal_velocity_rel_error"] = tr["l2"], tr["terminal"]
    return {"metrics": m, "note": "; ".join(note)}


def run_variant(coord: str, name: str, axis: str, value: str, sets: list, run_dir: str, a, note: str = "") -> dict:
    t0 = time.monotonic()
    rc, text, summ = coordinator_run(coord, SCENES[name]["path"], run_dir, sets, a.timeout)
    rec = {"scene": name, "axis": axis, "value": value, "sets": sets, "exit": rc,
           "elapsed_s": time.monotonic() - t0, "run_dir": os.path.relpath(run_dir, ROOT)}
    if rc == 0 and summ and summ.get("status") == "ok":
        t = summ.get("timings_s", {})
        rec.update(status="ok", wall_s=t.get("total"), dem_s=t.get("dem_compute"), cfd_s=t.get("cfd_compute"),
                   iterations_mean=summ.get("iterations", {}).get("mean"), windows=summ.get("windows"))
        try:
            rec.update(measure(name, run_dir, summ))
        except (sandpile_study.StudyError, OSError, KeyError, ValueError) as e:
            rec.update(status="failed", note=f"not measured: {e}")
    elif rc == 2:
        rec.update(status="refused", note=first_error(text))
    elif rc == "timeout":
        rec.update(status="timeout", note=f"stopped after {a.timeout:g} s")
    else:
        st = (summ or {}).get("status", "failed")
        rec.update(status=st if st != "ok" else "failed", note=f"exit {rc}: {first_error(text)}")
    if note:
        rec["note"] = "; ".join(x for x in (note, rec.get("note")) if x)
    write_record(rec)
    if not a.keep_runs:
        for sub in ("dem", "cfd"):
            shutil.rmtree(os.path.join(run_dir, sub), ignore_errors=True)
    return rec


def write_record(rec: dict) -> None:
    with open(os.path.join(ROOT, rec["run_dir"], "sve.json"), "w") as f:
        json.dump(heap_study.no_nan(rec), f, indent=1)


def run_logged(coord, name, axis, value, sets, out, tag, prelims, a, t_start) -> dict:
    """One run of a variant (tag: r<repeat>, or r<repeat>_b<k> for the shipped setting's k-th)."""
    run_dir = os.path.join(out, "runs", name, slug(f"{axis}_{value}"), tag)
    full, k_note = sets, ""
    if name == "consolidation":
        extra, k_note = consolidation_sets(prelims, sets)
        full = sets + extra
    r = run_variant(coord, name, axis, value, full, run_dir, a, k_note)
    err = r.get("metrics", {}).get(SCENES[name]["metric"])
    print(f"[sve] {name} {axis}={value} {tag}: {r['status']}"
          + (f" {r['wall_s']:.3g} s (DEM {r['dem_s']:.3g}, CFD {r['cfd_s']:.3g}), "
             f"{SCENES[name]['metric']} {fmt(err)}" if r["status"] == "ok" else f": {r.get('note', '')}")
          + f"  [{(time.monotonic() - t_start) / 60:.1f} min]", flush=True)
    return r


def load_results(out: str) -> list:
    """The records of the runs in OUT/runs (for --analyse-only)."""
    recs = []
    for dirpath, _, files in sorted(os.walk(os.path.join(out, "runs"))):
        if "sve.json" in files:
            recs.append(dict({"run_dir": os.path.relpath(dirpath, ROOT)}, **json.load(open(os.path.join(dirpath, "sve.json")))))
    return recs


def prelim_key(sets: list) -> tuple:
    """The overrides a consolidation variant shares with its permeability run: its grid and mapping."""
    return tuple(s for s in sets if s.startswith(("cfd.grid.", "cfd.void_fraction.")))


def consolidation_prelims(coord: str, keys: set, out: str, a) -> dict:
    """K and the bed porosity per grid and mapping (the permeability run with the same cfd
    overrides); M once (the dry load run: no fluid, and every variant keeps the DEM step)."""
    pre = SCENES["consolidation"]["prelims"]
    res: dict = {"K": {}}
    d = os.path.join(out, "prelims", "dry_load")
    if a.analyse_only:
        saved = json.load(open(os.path.join(out, "prelims", "prelims.json")))
        return {"M": saved["M"], "K": {tuple(json.loads(k)): v for k, v in saved["K"].items()}}
    rc, text, summ = coordinator_run(coord, pre["dry_load"], d, [], a.timeout)
    if rc != 0 or not summ:
        raise SweepError(f"consolidation's dry load run failed (exit {rc}): {first_error(text)}")
    res["M"] = {"value": summ["metrics"]["constrained_modulus_pa"], "wall_s": summ["timings_s"]["total"]}
    print(f"[sve] consolidation prelim dry_load: M = {res['M']['value']:.4g} Pa ({res['M']['wall_s']:.1f} s)", flush=True)
    for key in sorted(keys):
        d = os.path.join(out, "prelims", "permeability_" + (slug("_".join(key)) or "shipped"))
        rc, text, summ = coordinator_run(coord, pre["permeability"], d, list(key), a.timeout)
        if rc != 0 or not summ or summ.get("status") != "ok":
            res["K"][key] = {"error": f"exit {rc}: {first_error(text)}"}
        else:
            m = summ["metrics"]
            res["K"][key] = {"value": m["permeability_m2"], "porosity": m["bed_porosity"],
                             "law_difference": m.get("permeability_rel_difference_from_law"),
                             "gradient_pa_per_m": m.get("seepage_gradient_pa_per_m"),
                             "wall_s": summ["timings_s"]["total"]}
        print(f"[sve] consolidation prelim permeability {' '.join(key) or '(shipped)'}: {res['K'][key]}", flush=True)
    os.makedirs(os.path.join(out, "prelims"), exist_ok=True)
    with open(os.path.join(out, "prelims", "prelims.json"), "w") as f:
        json.dump({"M": res["M"], "K": {json.dumps(list(k)): v for k, v in res["K"].items()}}, f, indent=1)
    return res


# A permeability run whose K is further than this from the drag law's own K at the bed's porosity
# (the shipped column's is 0.9 % off it) did not reach a steady seepage: its K is not the column's.
K_LAW_LIMIT = 0.5


def consolidation_sets(prelims: dict, sets: list) -> tuple:
    """The analysis's K, M and porosity for a variant, and a note when the shipped K stands in."""
    key, note = prelim_key(sets), ""
    k = prelims["K"][key]
    bad = k.get("error") or (f"K = {k['value']:.3g} m², {k['law_difference']:+.0%} off the drag law's "
                             f"(seepage gradient {k['gradient_pa_per_m']:.3g} Pa/m)"
                             if abs(k.get("law_difference") or 0) > K_LAW_LIMIT else "")
    if bad:
        if not key:
            raise SweepError(f"the shipped permeability run gave {bad}")
        note = f"its own permeability run gave {bad}: measured with the shipped K"
        k = prelims["K"][()]
    return ([f"analysis.consolidation.permeability_m2={k['value']!r}",
             f"analysis.consolidation.constrained_modulus_pa={prelims['M']['value']!r}",
             f"analysis.consolidation.bed_porosity={k['porosity']!r}"], note)


# ---- the tables and the plot --------------------------------------------------------------------


def combine(runs: list) -> dict:
    """A variant's repeats: the minimum wall time (with that run's node times), the errors of the
    first (they must agree: the runs are deterministic)."""
    ok = [r for r in runs if r["status"] == "ok"]
    if not ok:
        return dict(runs[0], repeats=len(runs))
    best = min(ok, key=lambda r: r["wall_s"])
    out = dict(ok[0], wall_s=best["wall_s"], dem_s=best["dem_s"], cfd_s=best["cfd_s"], repeats=len(ok),
               wall_s_max=max(r["wall_s"] for r in ok))
    # Against the shipped runs just before and after it, the geometric mean over the repeats.
    ratios = [r["wall_s"] / math.sqrt(r["bracket_wall_s"][0] * r["bracket_wall_s"][-1])
              for r in ok if r.get("bracket_wall_s")]
    out["wall_ratio"] = math.exp(statistics.fmean(math.log(x) for x in ratios)) if ratios else None
    metric = SCENES[out["scene"]]["metric"]
    errs = {r["metrics"].get(metric) for r in ok}
    if len(errs) > 1:
        out["note"] = (out.get("note", "") + f"; repeats differ: {sorted(e for e in errs if e is not None)}").lstrip("; ")
    return out


# Errors within 1 % of each other count as equal on the front: a run that costs twice as much for
# an error lower in the third digit is not a better setting.
FRONT_TIE = 0.01


def pareto(rows: list) -> set:
    """Indices of the rows no other row beats: as fast or faster (the wall time against the shipped
    runs that bracket it) and as accurate or more."""
    pts = [(i, r["wall_ratio"], r["error"]) for i, r in enumerate(rows)  # a seed is no setting
           if r["status"] == "ok" and r["axis"] != "seed" and r.get("error") is not None and math.isfinite(r["error"])
           and r.get("wall_ratio")]

    def beats(w2, e2, w, e):
        not_worse = e2 <= e * (1 + FRONT_TIE)
        return w2 <= w and not_worse and (w2 < w or e2 < e * (1 - FRONT_TIE))

    return {i for i, w, e in pts if not any(beats(w2, e2, w, e) for j, w2, e2 in pts if j != i)}


def settings_text(sets: list) -> str:
    return " ".join(s for s in sets if not s.startswith(("analysis.consolidation.", "dem.output.probe", "cfd.output.probe")))


def rows_of(results: list, plan: list) -> dict:
    """Per scene, the combined rows in the plan's order, with the front."""
    by: dict = {}
    for r in results:
        by.setdefault(r["scene"], {}).setdefault((r["axis"], r["value"]), []).append(r)
    out = {}
    for scene in [s for s in SCENES if s in by]:
        variants_ = by[scene]
        spec = SCENES[scene]
        order = [(p[1], p[2]) for p in plan if p[0] == scene]
        rows = [combine(runs) for runs in variants_.values()]
        rows.sort(key=lambda r: order.index((r["axis"], r["value"])) if (r["axis"], r["value"]) in order else len(order))
        ref = next((r for r in rows if (r["axis"], r["value"]) == ("scheme", "implicit") and r["status"] == "ok"), None)
        for r in rows:
            m = r.get("metrics", {})
            if scene == "consolidation" and ref and r["status"] == "ok":
                m["pore_pressure_rms_diff_from_implicit"] = rms_diff(r["run_dir"], ref["run_dir"])
            r["targets"] = targets(scene, m) if r["status"] == "ok" else "–"
            r["metric"], r["metric2"] = spec["metric"], spec["metric2"]
            r["error"], r["error2"] = m.get(spec["metric"]), m.get(spec["metric2"])
            if r["axis"] == "shipped":
                r["wall_ratio"] = 1.0
        front = pareto(rows)
        for i, r in enumerate(rows):
            r["front"] = i in front
        out[scene] = rows
    return out


def excess_pressure(run_dir: str) -> dict:
    """pore_pressure.csv as {T_v: [(z/H, p/p0 - Terzaghi's at the sampled T_v)]}."""
    out: dict = {}
    with open(os.path.join(ROOT, run_dir, "pore_pressure.csv")) as f:
        for row in csv.DictReader(f):
            out.setdefault(row["Tv"], []).append((float(row["z_over_H"]),
                                                  float(row["p_over_p0"]) - float(row["p_over_p0_terzaghi"])))
    return out


def rms_diff(run_dir: str, ref_dir: str) -> float | None:
    """The largest over T_v of the RMS over the cells of the two runs' deviations from Terzaghi's
    (each at its own sampled T_v), differenced; None on another grid."""
    a, b = excess_pressure(run_dir), excess_pressure(ref_dir)
    worst = 0.0
    for tv, ra in a.items():
        rb = b.get(tv, [])
        if len(ra) != len(rb) or any(abs(x[0] - y[0]) > 1e-6 for x, y in zip(ra, rb)):  # H differs by ~1e-9
            return None
        worst = max(worst, math.sqrt(sum((x[1] - y[1]) ** 2 for x, y in zip(ra, rb)) / len(ra)))
    return worst if a else None


def targets(scene: str, m: dict) -> str:
    t = SCENES[scene].get("targets", {})
    if not m:
        return "–"
    missed = [f"{k} {fmt(m.get(k))} > {v:g}" for k, v in t.items() if not (m.get(k) is not None and m[k] <= v)]
    return "met" if not missed else "missed: " + ", ".join(missed)


def fmt(x, spec=".3g") -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


CSV_FIELDS = ["scene", "axis", "value", "settings", "wall_s", "wall_ratio", "dem_s", "cfd_s", "iterations_mean",
              "metric", "error", "metric2", "error2", "targets", "status", "front", "note", "repeats", "wall_s_max"]


def write_csv(tables: dict, path: str) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        for rows in tables.values():
            for r in rows:
                w.writerow({k: (settings_text(r["sets"]) if k == "settings" else r.get(k)) for k in CSV_FIELDS})


RUN_FIELDS = ["scene", "axis", "value", "run", "settings", "wall_s", "dem_s", "cfd_s", "bracket_wall_s",
              "metric", "error", "status", "note"]


def write_runs_csv(results: list, path: str) -> None:
    """Every run, repeats and the shipped brackets included."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=RUN_FIELDS)
        w.writeheader()
        for r in results:
            metric = SCENES[r["scene"]]["metric"]
            w.writerow({"scene": r["scene"], "axis": r["axis"], "value": r["value"],
                        "run": os.path.basename(r.get("run_dir", "")), "settings": settings_text(r.get("sets", [])),
                        "wall_s": r.get("wall_s"), "dem_s": r.get("dem_s"), "cfd_s": r.get("cfd_s"),
                        "bracket_wall_s": " ".join(f"{x:.4g}" for x in r.get("bracket_wall_s", [])),
                        "metric": metric, "error": r.get("metrics", {}).get(metric), "status": r["status"],
                        "note": r.get("note", "")})


def markdown(tables: dict, prelims: dict | None) -> str:
    out = []
    for scene, rows in tables.items():
        spec = SCENES[scene]
        out.append(f"**{scene}** (`{spec['path']}`): error `{spec['metric']}`, beside it `{spec['metric2']}`; "
                   "**bold**: on the Pareto front; targets: "
                   + ", ".join(f"{k} ≤ {v:g}" for k, v in spec.get("targets", {}).items()))
        out.append("")
        out.append(f"| axis | value | wall (s) | / shipped | DEM (s) | CFD (s) | iterations | {spec['metric']} "
                   f"| {spec['metric2']} | targets | status |")
        out.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            b = "**" if r.get("front") else ""
            st = r["status"] + (f": {r['note']}" if r.get("note") else "")
            out.append(f"| {r['axis']} | {r['value']} | {fmt(r.get('wall_s'), '.3g')} | {fmt(r.get('wall_ratio'), '.2f')} "
                       f"| {fmt(r.get('dem_s'), '.3g')} | {fmt(r.get('cfd_s'), '.3g')} | {fmt(r.get('iterations_mean'), '.2f')} "
                       f"| {b}{fmt(r.get('error'), '.3g')}{b} | {fmt(r.get('error2'), '.3g')} | {r.get('targets', '–')} | {st} |")
        seeds = [r["error"] for r in rows if r["axis"] in ("shipped", "seed") and r.get("error") is not None]
        if len(seeds) > 1:
            out.append("")
            out.append(f"Seeds {', '.join(['1'] + [r['value'] for r in rows if r['axis'] == 'seed'])} at the shipped "
                       f"setting: {spec['metric']} {min(seeds):.2g} to {max(seeds):.2g}; a difference within that is "
                       "the pile's chaos, not the setting's error.")
        if spec.get("cells_note") and any(r["axis"] == "cells" for r in rows):
            out.append("")
            out.append(f"Cells: {spec['cells_note']}.")
        out.append("")
    if prelims:
        out.append("Consolidation's preliminary runs: M once, K and the bed porosity per grid and mapping")
        out.append("")
        out.append("| permeability run's overrides | K (m²) | bed porosity | wall (s) |")
        out.append("|---|---|---|---|")
        for key, k in prelims["K"].items():
            out.append(f"| {' '.join(key) or 'shipped'} | {fmt(k.get('value'), '.4g')} | {fmt(k.get('porosity'), '.4f')} "
                       f"| {fmt(k.get('wall_s'), '.3g')} |" if "error" not in k else f"| {' '.join(key)} | {k['error']} | | |")
        out.append(f"| dry load: M = {prelims['M']['value']:.4g} Pa | | | {prelims['M']['wall_s']:.3g} |")
        out.append("")
    return "\n".join(out)


def short(r: dict) -> str:
    return {"substeps": f"{r['value']} sub", "update": r["value"].replace("every ", "β/").replace("once a window", "β/win"),
            "seed": f"seed {r['value']}"}.get(r["axis"], r["value"])


def plot(tables: dict, path: str, title: str) -> None:
    plt = heap_study.pyplot("sve")
    if plt is None:
        return
    from matplotlib import ticker
    panels = [(s, "metric") for s in tables] + [(s, "metric2") for s in tables if s in ("paper", "consolidation")]
    cols = min(3, len(panels))
    rows_n = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(5.2 * cols, 4.3 * rows_n), squeeze=False)
    colours = {a: f"C{i}" for i, a in enumerate(["shipped"] + AXES)}
    for ax, (scene, which) in zip(axes.flat, panels):
        rows = tables[scene]
        key = "error" if which == "metric" else "error2"
        pts = [r for r in rows if r["status"] == "ok" and r.get(key) is not None and math.isfinite(r[key]) and r[key] > 0
               and r.get("wall_ratio")]
        for r in pts:
            shipped = r["axis"] == "shipped"
            ax.scatter(r["wall_ratio"], r[key], s=90 if shipped else 30, marker="*" if shipped else "o",
                       color="k" if shipped else colours[r["axis"]], zorder=3,
                       label=r["axis"])
            ax.annotate(short(r), (r["wall_ratio"], r[key]), fontsize=6.5, xytext=(3, 2),
                        textcoords="offset points")
        if which == "metric":
            fr = sorted((r for r in pts if r["front"]), key=lambda r: r["wall_ratio"])
            if fr:
                ax.step([r["wall_ratio"] for r in fr], [r[key] for r in fr], where="post", color="r", lw=1, alpha=0.7,
                        label="Pareto front", zorder=2)
        bad = [f"{r['axis']} {r['value']} ({r['status']})" for r in rows if r["status"] != "ok"]
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # plain numbers at 1, 2, 5 of each decade, however narrow the range
            axis.set_major_locator(ticker.LogLocator(subs=(1, 2, 5)))
            axis.set_major_formatter(ticker.FuncFormatter(lambda x, _: f"{x:g}"))
            axis.set_minor_formatter(ticker.NullFormatter())
        ax.set_xlabel("wall time / the shipped setting's" + ("\nnot plotted: " + ", ".join(bad) if bad else ""),
                      fontsize=9)
        ax.set_ylabel(SCENES[scene][which])
        ax.set_title(scene + ("" if which == "metric" else " (beside the front" + (
            "; the implicit run is the reference)" if scene == "consolidation" else ")")), fontsize=10)
        ax.grid(alpha=0.3, which="both")
        h, lab = ax.get_legend_handles_labels()
        seen = dict(zip(lab, h))
        ax.legend(seen.values(), seen.keys(), fontsize=6.5, loc="best")
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---- main ---------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"), help="build folder holding bin/ (build/)")
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES), help="scenes (all four)")
    ap.add_argument("--axes", nargs="+", default=AXES, choices=AXES, help="axes (all)")
    ap.add_argument("--quick", action="store_true", help="a subset that runs in under 3 minutes")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each variant, interleaved (2)")
    ap.add_argument("--out", default=None, help="output folder (out/speed_vs_error, or out/speed_vs_error_quick)")
    ap.add_argument("--png", default=None, help="the plot's path (OUT/speed_vs_error.png)")
    ap.add_argument("--nice", type=int, default=10, help="niceness added to the runs (10)")
    ap.add_argument("--timeout", type=float, default=900, help="a run's time limit, s (900)")
    ap.add_argument("--keep-runs", action="store_true", help="keep the nodes' output folders (dem/, cfd/)")
    ap.add_argument("--analyse-only", action="store_true", help="tables and plot from the runs already in OUT/runs")
    a = ap.parse_args(argv)
    out = os.path.abspath(a.out or os.path.join(ROOT, "out", "speed_vs_error" + ("_quick" if a.quick else "")))
    png = a.png or os.path.join(out, "speed_vs_error.png")
    try:
        coord = None if a.analyse_only else heap_study.find_coordinator(a.build_dir)
    except heap_study.StudyError as e:
        print(f"[sve] error: {e}", file=sys.stderr)
        return 2
    if a.nice and not a.analyse_only:
        os.nice(a.nice)

    plan = []  # (scene, axis, value, sets)
    for name in a.scenes:
        facts = scene_facts(name)
        vs = variants(name, facts, a.axes if not a.quick else AXES)
        if a.quick:
            vs = [v for v in vs if v[0] == "shipped" or (v[0], v[1]) in QUICK.get(name, [])]
        plan += [(name, ax, val, sets) for ax, val, sets in vs]

    t_start = time.monotonic()
    prelims = None
    try:
        if any(p[0] == "consolidation" for p in plan):
            keys = {prelim_key(p[3]) for p in plan if p[0] == "consolidation"} | {()}
            prelims = consolidation_prelims(coord, keys, out, a)
        planned = {(p[0], p[1], p[2]) for p in plan}
        results = [r for r in load_results(out) if (r["scene"], r["axis"], r["value"]) in planned] if a.analyse_only else []
        for rep in range(0 if a.analyse_only else a.repeats):
            for name in a.scenes:
                todo = [p for p in plan if p[0] == name and p[1] != "shipped"]
                if not todo:
                    continue
                # The shipped setting runs before and after every variant: each variant's ratio is
                # against the two runs that bracket it, so a change of the machine's load between
                # variants does not enter it.
                base = run_logged(coord, name, "shipped", "shipped", [], out, f"r{rep + 1}_b0", prelims, a, t_start)
                results.append(base)
                for k, (_, axis, value, sets) in enumerate(todo):
                    # A refusal or a failure is deterministic: it is not repeated.
                    if rep and any((r["scene"], r["axis"], r["value"]) == (name, axis, value) and r["status"] != "ok"
                                   for r in results):
                        continue
                    r = run_logged(coord, name, axis, value, sets, out, f"r{rep + 1}", prelims, a, t_start)
                    after = run_logged(coord, name, "shipped", "shipped", [], out, f"r{rep + 1}_b{k + 1}", prelims, a,
                                       t_start)
                    r["bracket_wall_s"] = [b["wall_s"] for b in (base, after) if b["status"] == "ok"]
                    write_record(r)
                    results += [r, after]
                    base = after
    except SweepError as e:
        print(f"[sve] error: {e}", file=sys.stderr)
        return 1

    tables = rows_of(results, plan)
    os.makedirs(out, exist_ok=True)
    write_csv(tables, os.path.join(out, "speed_vs_error.csv"))
    write_runs_csv(results, os.path.join(out, "speed_vs_error_runs.csv"))
    md = markdown(tables, prelims)
    with open(os.path.join(out, "speed_vs_error.md"), "w") as f:
        f.write(md + "\n")
    print()
    print(md)
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    plot(tables, png, f"error against wall time, each variant against the shipped runs before and after it "
                      f"(geometric mean of {a.repeats} interleaved repeats, under load); red: the Pareto front, "
                      "star: the shipped setting")
    print(f"[sve] wrote {os.path.relpath(os.path.join(out, 'speed_vs_error.csv'))} (and _runs.csv), "
          f"{os.path.relpath(os.path.join(out, 'speed_vs_error.md'))}, {os.path.relpath(png)}"
          + ("" if a.analyse_only else f" in {(time.monotonic() - t_start) / 60:.1f} min"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
