#!/usr/bin/python3
"""lammps_dem_node at scale (issue 16): ranks, the node's own cost, dem_node on the same bed, a wet scene.

Two cases, every run measured by this invocation (nothing is hard-coded):

* bed: the DEM_BENCH v1 settled bed (/work/shared/bench/DEM_BENCH.md), protocol B as bench/dem_bench
  runs it: read bed_<n>.txt.gz, 2000 untimed relaxation steps, then nbench timed steps (2000 at n = 37,
  N = 50653; 1000 at n = 46, N = 97336). lammps_dem_node runs bench/dem_bed/bed_lammps.textproto at
  each of --ranks, dem_node runs bench/dem_bed/bed.textproto (exactly bench/dem_bench's run), on the
  same bed file. Printed per size: pss = N * timed steps / dem.timed_compute_s (for lammps_dem_node
  the LAMMPS `run` time of the timed windows), the speed-up of k ranks over 1 rank, the time the node
  spends outside LAMMPS per window (dem.timed_outside_lammps_per_window_s: handing the window to the
  ranks, gathering and sorting the grains, building the output) and its share of a window, the share
  of the LAMMPS time spent in the node's per-step callback (gravity and fluid forces, fix external),
  dem_node's pss and its ratio to lammps_dem_node on 1 rank.
* wet: a coupled scene, bench/lammps_wet/wet_lammps.textproto (lammps_dem_node, at each of --ranks)
  and its twin wet.textproto (dem_node): 13824 grains settling in a closed box of water, cfd_node,
  Di Felice drag, 40 windows. Printed: the wall time split of summary.json's timings_s (DEM compute,
  CFD compute, serialization, transport wait, coordinator, total), the DEM's particle-steps per
  second over all its steps, the speed-up of the total with k ranks, time outside LAMMPS, callback share.

The LAMMPS node's box: LAMMPS refuses a grain that is not wholly inside the box, and the settled
bed's grains touch the walls (overlaps of micrometres), so the box is the bed's box widened by one
diameter in x and y (the walls stay at 0 and L) and H high. `processors { z: 1 }` (--set
dem.processors.z=1): LAMMPS would otherwise cut the tall box across z, and the lower rank would
hold the whole bed. k ranks: a temporary copy of the scene with `launch { ... args: ["--ranks", "k"] }`
beside it (so that its relative paths resolve), removed after the run (--set cannot set a repeated
field).

Runs alternate within each repetition (bed n=37: lammps 1 rank, 2 ranks, dem_node; n=46: ...;
wet: ...) because identical runs on these shared machines differ by up to +-30%; the summary gives
medians. Pinning (--cpu, default 0): a 1-rank run (and every dem_node run; the coordinator and the
fluid node share that CPU, they wait while the DEM steps) is pinned to that CPU, a k-rank run to k
CPUs starting there (taskset), so the 1-rank and 2-rank runs share CPU 0. The programs (coordinator,
dem_node, lammps_dem_node, cfd_node) are copied from --bindir at the start, so that every run uses
one build even if build/bin is relinked meanwhile.

usage: bench/lammps_bench [--sizes 37,46] [--ranks 1,2] [--reps 1] [--cases bed,wet]
                          [--workdir build/lammps_bench] [--cpu 0|none] [--timeout S] [--beds DIR]
                          [--bindir build/bin] [--bed-steps RELAX,TIMED] [--wet-windows W]
  --sizes takes lattice sides n (10 -> N = 1000, 22 -> 10648, 37 -> 50653, 46 -> 97336).
  --bed-steps and --wet-windows shorten the runs for a quick try (the defaults are DEM_BENCH's and the
  scene's); the JSON records what ran.
Output: one line per run `case=.. code=.. ranks=.. N=.. pss=..` on stdout, progress on stderr, the
tables at the end, and the same in <workdir>/lammps_bench.json (written atomically after every run).
exit codes: 0 ok, 1 a run failed, 2 usage or missing prerequisite.
"""
import argparse
import datetime
import json
import os
import re
import shutil
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dem_bench as db  # noqa: E402  (bench/dem_bench.py: beds, geometry, runs, JSON)
from dem_bench import Fatal, fmt, log  # noqa: E402

ROOT = db.ROOT
LAMMPS_BED_SCENE = os.path.join(db.BED_DIR, "bed_lammps.textproto")
WET_DIR = os.path.join(HERE, "lammps_wet")
WET_SCENES = {"lammps_dem_node": os.path.join(WET_DIR, "wet_lammps.textproto"),
              "dem_node": os.path.join(WET_DIR, "wet.textproto")}
LAUNCH = 'launch { program: "lammps_dem_node" }'  # the line a k-rank copy of a LAMMPS scene replaces
# Every program a run needs, found beside the coordinator; dem_bench's snapshot copies this list.
PROGRAMS = ("coordinator", "dem_node", "lammps_dem_node", "cfd_node")
db.QS_PROGRAMS = PROGRAMS
CASES = ("bed", "wet")
CODES = ("lammps_dem_node", "dem_node")
# Keys of summary.json "metrics" read from lammps_dem_node (lammps_dem_node/src/lammps_node.cpp).
LMP_METRIC = {
    "particles": "dem.particles",
    "timed_steps": "dem.timed_steps",
    "timed_s": "dem.timed_compute_s",  # LAMMPS `run` time of the timed windows
    "outside_per_window_s": "dem.timed_outside_lammps_per_window_s",
    "callback_s": "dem.callback_s",  # whole run: the node's per-step callback inside LAMMPS's run
    "lammps_run_s": "dem.lammps_run_s",  # whole run: every LAMMPS `run`
    "outside_s": "dem.outside_lammps_s",  # whole run: advance() minus the LAMMPS runs
    "ranks": "dem.ranks",
    "zmean": "dem.mean_z_m",
    "zmax": "dem.max_z_m",
    "rss": "dem.peak_rss_bytes",
}
# dem_node's, in a coupled scene (its timed metrics cover every step when untimed_steps is 0).
QSW_METRIC = {"particles": "dem.particles", "timed_steps": "dem.timed_steps", "timed_s": "dem.timed_compute_s",
              "zmean": "dem.mean_z_m", "zmax": "dem.max_z_m", "rss": "dem.peak_rss_bytes"}
TIMINGS = ("dem_compute", "cfd_compute", "serialize", "transport_wait", "coordinator", "total")
GRID_RE = re.compile(r"(\d+) by (\d+) by (\d+) MPI processor grid")
TEMP_SCENES = set()  # k-rank copies not yet removed (removed after each run, and at exit)


# ---------------------------------------------------------------------------------------------------
# CPUs
# ---------------------------------------------------------------------------------------------------
def cpu_set(first, count):
    """count CPUs this process may use, starting at `first` (wrapping); None if unpinned (first None)."""
    if first is None:
        return None
    allowed = sorted(os.sched_getaffinity(0))
    k = allowed.index(first)
    ring = allowed[k:] + allowed[:k]
    return ring[:min(count, len(ring))]


# ---------------------------------------------------------------------------------------------------
# Scenes and sets
# ---------------------------------------------------------------------------------------------------
def ranked_scene(scene, ranks):
    """The scene for `ranks` ranks: the scene itself for 1, else a temporary copy beside it whose
    launch is `lammps_dem_node --ranks k`. Returns its path (a copy is in TEMP_SCENES until removed)."""
    if ranks == 1:
        return scene
    with open(scene) as f:
        text = f.read()
    if text.count(LAUNCH) != 1:
        raise Fatal(f"{scene}: expected the line '{LAUNCH}' once, to make its {ranks}-rank copy")
    stem = os.path.splitext(os.path.basename(scene))[0]
    path = os.path.join(os.path.dirname(scene), f".{stem}_ranks{ranks}_{os.getpid()}.textproto")
    TEMP_SCENES.add(path)
    with open(path, "w") as f:
        f.write(f"# temporary copy of {os.path.basename(scene)} for {ranks} ranks (bench/lammps_bench.py)\n")
        f.write(text.replace(LAUNCH, f'launch {{ program: "lammps_dem_node" args: ["--ranks", "{ranks}"] }}'))
    return path


def remove_temp(path):
    if path in TEMP_SCENES:
        try:
            os.remove(path)
        except FileNotFoundError:
            pass
        TEMP_SCENES.discard(path)


def num(x):
    return repr(round(x, 12))


def lammps_bed_sets(n, relax, timed, txt):
    """dem_bench's --set keys for the bed (the particle file, t_end, untimed steps, walls x1 and y1) and
    the LAMMPS box and split (module docstring)."""
    L, H = db.geometry(n)
    sets = db.quicksand_sets(n, "B", relax, timed, txt)
    for key, value in (("dem.box_min_m.x", num(-db.D)), ("dem.box_min_m.y", num(-db.D)),
                       ("dem.box_max_m.x", num(L + db.D)), ("dem.box_max_m.y", num(L + db.D)),
                       ("dem.box_max_m.z", num(H)), ("dem.processors.z", "1")):
        sets += ["--set", f"{key}={value}"]
    return sets


def scene_window_s(scene):
    with open(scene) as f:
        m = re.search(r"^\s*window_s:\s*([0-9.eE+-]+)", f.read(), re.M)
    if not m:
        raise Fatal(f"{scene}: no time.window_s found")
    return float(m.group(1))


# ---------------------------------------------------------------------------------------------------
# Runs
# ---------------------------------------------------------------------------------------------------
def new_result(case, code, ranks, n, N, rep, rundir):
    return {"case": case, "code": code, "ranks": ranks, "n": n, "N": N, "rep": rep, "rundir": rundir,
            "ok": False, "error": None, "loadavg_before": os.getloadavg()[0]}


def read_summary(path):
    with open(path) as f:
        return json.load(f)


def processor_grid(out):
    """LAMMPS's decomposition from the run's dem/lammps.log ('2 by 1 by 1'), or None."""
    try:
        with open(os.path.join(out, "dem", "lammps.log"), errors="replace") as f:
            m = GRID_RE.search(f.read())
        return f"{m.group(1)}x{m.group(2)}x{m.group(3)}" if m else None
    except OSError:
        return None


def add_timings(r, summary):
    t = summary.get("timings_s") or {}
    r["timings_s"] = {k: t.get(k) for k in TIMINGS}
    r["windows"] = summary.get("windows")
    r["dem_substeps"] = summary.get("dem_substeps")


def run_scene(r, scene, sets, timeout, bindir, cpus, metric_keys):
    """`coordinator run scene --out RUNDIR/out ...` (under taskset when pinned), then summary.json.
    Fills r (ok, error, the metrics of metric_keys as r['m'], timings); returns the summary or None."""
    rundir = r["rundir"]
    os.makedirs(rundir, exist_ok=True)
    out = os.path.join(rundir, "out")
    cmd = (["taskset", "-c", ",".join(map(str, cpus))] if cpus else [])
    cmd += [os.path.join(bindir, "coordinator"), "run", scene, "--out", out, "--journal", "none", "--no-progress"] + sets
    summary_path = os.path.join(out, "summary.json")
    if os.path.exists(summary_path):
        os.remove(summary_path)
    db.PIN_CPU = None  # pinned by taskset, to one CPU or several
    rc, wall, text, gnu = db.run_process(cmd, rundir, timeout)
    r.update(wall_s=wall, exit_code=rc, tree_peak_rss_bytes=gnu["peak_rss_bytes"], cpu_percent=gnu["cpu_percent"],
             loadavg_after=os.getloadavg()[0], cpus=cpus)
    if rc is None:
        r["error"] = f"timed out after {timeout:.0f} s"
        return None
    try:
        summary = read_summary(summary_path)
    except (OSError, ValueError) as e:
        r["error"] = f"exit code {rc}, no readable {summary_path} ({e}):\n{db.tail(text)}"
        return None
    r["status"] = summary.get("status")
    add_timings(r, summary)
    if rc != 0 or summary.get("status") != "ok":
        r["error"] = f"exit code {rc}, status {summary.get('status')}: {summary.get('error', db.tail(text, 5))}"
        return None
    m = summary.get("metrics", {})
    missing = [v for v in metric_keys.values() if v not in m]
    if missing:
        r["error"] = f"summary.json metrics lack {', '.join(missing)}"
        return None
    r["m"] = {k: float(m[v]) for k, v in metric_keys.items()}
    return summary


def finish_lammps(r, ranks, expect_steps, out):
    """Checks and derived figures of a lammps_dem_node run whose metrics are in r['m']."""
    g = r["m"]
    if int(g["particles"]) != r["N"] or int(g["timed_steps"]) != expect_steps or int(g["ranks"]) != ranks:
        r["error"] = (f"lammps_dem_node ran {g['particles']:.0f} grains, {g['timed_steps']:.0f} timed steps on "
                      f"{g['ranks']:.0f} ranks; expected {r['N']}, {expect_steps}, {ranks}")
        return
    if not g["timed_s"] > 0:
        r["error"] = f"{LMP_METRIC['timed_s']} = {g['timed_s']}"
        return
    r["processor_grid"] = processor_grid(out)
    sub = r.get("dem_substeps") or 0
    timed_windows = g["timed_steps"] / sub if sub else None
    r.update(timed_steps=int(g["timed_steps"]), timed_s=g["timed_s"], pss=r["N"] * g["timed_steps"] / g["timed_s"],
             outside_per_window_s=g["outside_per_window_s"], callback_s=g["callback_s"], lammps_run_s=g["lammps_run_s"],
             outside_s=g["outside_s"], zmean_m=g["zmean"], zmax_m=g["zmax"], peak_rss_bytes=int(g["rss"]), ok=True)
    r["callback_share"] = g["callback_s"] / g["lammps_run_s"] if g["lammps_run_s"] > 0 else None
    if timed_windows:
        lammps_per_window = g["timed_s"] / timed_windows
        r["lammps_per_window_s"] = lammps_per_window
        r["outside_share"] = g["outside_per_window_s"] / (lammps_per_window + g["outside_per_window_s"])


def run_lammps_bed(n, bed_txt, relax, timed, ranks, rep, rundir, a, bindir, cpus):
    r = new_result("bed", "lammps_dem_node", ranks, n, n ** 3, rep, rundir)
    r.update(untimed_steps=relax)
    scene = None
    try:
        scene = ranked_scene(LAMMPS_BED_SCENE, ranks)
        if run_scene(r, scene, lammps_bed_sets(n, relax, timed, bed_txt), a.timeout, bindir, cpus, LMP_METRIC) is not None:
            finish_lammps(r, ranks, timed, os.path.join(rundir, "out"))
    except (OSError, Fatal) as e:
        r["error"] = f"{type(e).__name__}: {e}"
    finally:
        if scene:
            remove_temp(scene)
    return r


def run_dem_node_bed(n, bed_txt, relax, timed, rep, rundir, a, bindir, cpus):
    """Exactly bench/dem_bench's quicksand run (db.run_quicksand), plus the timings of its summary."""
    r = new_result("bed", "dem_node", 1, n, n ** 3, rep, rundir)
    r.update(untimed_steps=relax)
    try:
        db.PIN_CPU = cpus[0] if cpus else None
        q = db.run_quicksand(n, "B", relax, timed, bed_txt, rundir, a.timeout, bindir)
    except OSError as e:
        r["error"] = f"{type(e).__name__}: {e}"
        return r
    r.update(ok=q["ok"], error=q["error"], wall_s=q.get("wall_s"), exit_code=q.get("exit_code"),
             cpu_percent=q.get("cpu_percent"), loadavg_after=q.get("loadavg_after"), cpus=cpus[:1] if cpus else None,
             tree_peak_rss_bytes=q.get("tree_peak_rss_bytes"))
    try:
        add_timings(r, read_summary(os.path.join(rundir, "qs_out", "summary.json")))
    except (OSError, ValueError):
        pass
    if q["ok"]:
        r.update(timed_steps=q["timed_steps"], timed_s=q["loop_s"], pss=q["pss"], zmean_m=q["zmean_m"],
                 zmax_m=q["zmax_m"], Z=q.get("Z"), peak_rss_bytes=q.get("peak_rss_bytes"), phases_s=q.get("phases_s"))
    return r


def run_wet(code, ranks, windows, rep, rundir, a, bindir, cpus):
    scene0 = WET_SCENES[code]
    r = new_result("wet", code, ranks, None, None, rep, rundir)
    scene = None
    try:
        window = scene_window_s(scene0)
        sets = ["--set", "dem.output.untimed_steps=0"]
        if windows:
            sets += ["--set", f"time.t_end_s={windows * window:.12g}"]
        scene = ranked_scene(scene0, ranks) if code == "lammps_dem_node" else scene0
        keys = LMP_METRIC if code == "lammps_dem_node" else QSW_METRIC
        summary = run_scene(r, scene, sets, a.timeout, bindir, cpus, keys)
        if summary is None:
            return r
        g = r["m"]
        r["N"] = int(g["particles"])
        steps = (summary.get("windows") or 0) * (summary.get("dem_substeps") or 0)
        if int(g["timed_steps"]) != steps or not g["timed_s"] > 0:
            r["error"] = f"timed steps {g['timed_steps']:.0f} (expected {steps}), timed compute {g['timed_s']} s"
            return r
        m = summary.get("metrics", {})
        r["cfd_cells"] = m.get("cfd.cells")
        r["cfd_pressure_iterations_per_step"] = m.get("cfd.pressure_iterations_per_step")
        if code == "lammps_dem_node":
            finish_lammps(r, ranks, steps, os.path.join(rundir, "out"))
        else:
            r.update(timed_steps=steps, timed_s=g["timed_s"], pss=r["N"] * steps / g["timed_s"], zmean_m=g["zmean"],
                     zmax_m=g["zmax"], peak_rss_bytes=int(g["rss"]), ok=True)
            if all(f"dem.phase_{k}_s" in m for k in db.QS_PHASES):
                r["phases_s"] = {k: float(m[f"dem.phase_{k}_s"]) for k in db.QS_PHASES}
    except (OSError, Fatal) as e:
        r["error"] = f"{type(e).__name__}: {e}"
    finally:
        if scene and scene != scene0:
            remove_temp(scene)
    return r


# ---------------------------------------------------------------------------------------------------
# Summary
# ---------------------------------------------------------------------------------------------------
def med(rows, key):
    return db.median_or_none([r.get(key) for r in rows])


def med_timing(rows, key):
    return db.median_or_none([(r.get("timings_s") or {}).get(key) for r in rows])


def configs(ranks):
    return [("lammps_dem_node", k) for k in ranks] + [("dem_node", 1)]


def summarize(runs, cases, sizes, ranks):
    out = {"bed": {}, "wet": {}}

    def cell(case, n, code, k):
        ok = [r for r in runs if r["case"] == case and r["n"] == n and r["code"] == code and r["ranks"] == k and r["ok"]]
        failed = sum(1 for r in runs if r["case"] == case and r["n"] == n and r["code"] == code and r["ranks"] == k
                     and not r["ok"])
        c = {"runs": len(ok), "failed": failed}
        if ok:
            pss = [r["pss"] for r in ok]
            c.update(pss_median=statistics.median(pss), pss_min=min(pss), pss_max=max(pss),
                     outside_per_window_s=med(ok, "outside_per_window_s"), outside_share=med(ok, "outside_share"),
                     lammps_per_window_s=med(ok, "lammps_per_window_s"), callback_share=med(ok, "callback_share"),
                     wall_s=med(ok, "wall_s"), zmean_m=med(ok, "zmean_m"), peak_rss_bytes=med(ok, "peak_rss_bytes"),
                     cpu_percent_min=min((r["cpu_percent"] for r in ok if r.get("cpu_percent") is not None), default=None),
                     loadavg_max=max(max(r.get("loadavg_before") or 0, r.get("loadavg_after") or 0) for r in ok),
                     processor_grid=ok[0].get("processor_grid"), N=ok[0]["N"],
                     timings_s={t: med_timing(ok, t) for t in TIMINGS})
        return c

    for case in cases:
        for n in (sizes if case == "bed" else [None]):
            key = str(n ** 3) if case == "bed" else "wet"
            row = {f"{code}_{k}": cell(case, n, code, k) for code, k in configs(ranks)}
            one = row.get("lammps_dem_node_1", {}).get("pss_median")
            for k in ranks:
                c = row[f"lammps_dem_node_{k}"]
                if one and c.get("pss_median"):
                    c["speedup_vs_1_rank"] = c["pss_median"] / one
                t1 = row.get("lammps_dem_node_1", {}).get("timings_s", {}).get("total")
                tk = c.get("timings_s", {}).get("total") if c.get("runs") else None
                if t1 and tk:
                    c["total_speedup_vs_1_rank"] = t1 / tk
            q = row["dem_node_1"]
            if one and q.get("pss_median"):
                q["vs_lammps_dem_node_1_rank"] = q["pss_median"] / one
            out[case][key] = row
    return out


def ms(x):
    return fmt(x and x * 1e3, ".2f")


def pct(x):
    return fmt(x and 100 * x, ".1f")


def print_summary(s, cases, sizes, ranks, reps, relax, bed_timed):
    label = {"lammps_dem_node": "lammps_dem_node", "dem_node": "dem_node"}
    if "bed" in cases:
        print()
        print(f"## DEM_BENCH settled bed, protocol B ({relax} relaxation + timed steps), median of up to {reps} runs")
        print("| N | code | ranks | LAMMPS grid | timed steps | Mpss (min-max) | speed-up vs 1 rank | outside LAMMPS "
              "per window, ms (% of window) | callback % of LAMMPS | pss / lammps_dem_node 1 rank | 2 mean z, mm | CPU % "
              "(min) |")
        print("|---" * 12 + "|")
        for n in sizes:
            row = s["bed"][str(n ** 3)]
            for code, k in configs(ranks):
                c = row[f"{code}_{k}"]
                if not c["runs"]:
                    print(f"| {n ** 3} | {label[code]} | {k} | | {bed_timed[n]} | FAILED ({c['failed']} runs) | | | | | | |")
                    continue
                lmp = code == "lammps_dem_node"
                ratio = "-" if lmp else fmt(c.get("vs_lammps_dem_node_1_rank"), ".2f")
                print(f"| {n ** 3} | {label[code]} | {k} | {c.get('processor_grid') or ('-' if not lmp else 'n/a')} "
                      f"| {bed_timed[n]} "
                      f"| {c['pss_median'] / 1e6:.3f} ({c['pss_min'] / 1e6:.3f}-{c['pss_max'] / 1e6:.3f}) "
                      f"| {fmt(c.get('speedup_vs_1_rank'), '.2f', '-')} "
                      f"| {(ms(c.get('outside_per_window_s')) + ' (' + pct(c.get('outside_share')) + '%)') if lmp else '-'} "
                      f"| {pct(c.get('callback_share')) if lmp else '-'} | {ratio} "
                      f"| {fmt(c.get('zmean_m') and 2e3 * c['zmean_m'], '.4f')} | {fmt(c.get('cpu_percent_min'), 'd')} |")
    if "wet" in cases and "wet" in s["wet"]:
        row = s["wet"]["wet"]
        Ns = [c.get("N") for c in row.values() if c.get("N")]
        print()
        print(f"## coupled wet bed (bench/lammps_wet, {fmt(Ns[0] if Ns else None, 'd')} grains, cfd_node), median of up "
              f"to {reps} runs: wall time split of summary.json timings_s, seconds")
        print("| code | ranks | total | DEM compute | CFD compute | serialize | transport wait | coordinator "
              "| total speed-up vs 1 rank | DEM Mpss | outside LAMMPS per window, ms (%) | callback % of LAMMPS | 2 mean z, mm "
              "| CPU % (min) |")
        print("|---" * 14 + "|")
        for code, k in configs(ranks):
            c = row[f"{code}_{k}"]
            if not c["runs"]:
                print(f"| {label[code]} | {k} | FAILED ({c['failed']} runs) |" + " |" * 11)
                continue
            t = c["timings_s"]
            lmp = code == "lammps_dem_node"
            print(f"| {label[code]} | {k} | " + " | ".join(fmt(t.get(x), ".2f") for x in TIMINGS[-1:] + TIMINGS[:-1])
                  + f" | {fmt(c.get('total_speedup_vs_1_rank'), '.2f', '-')} | {c['pss_median'] / 1e6:.3f} "
                  f"| {(ms(c.get('outside_per_window_s')) + ' (' + pct(c.get('outside_share')) + '%)') if lmp else '-'} "
                  f"| {pct(c.get('callback_share')) if lmp else '-'} "
                  f"| {fmt(c.get('zmean_m') and 2e3 * c['zmean_m'], '.4f')} | {fmt(c.get('cpu_percent_min'), 'd')} |")
    busy = []
    for case in cases:
        for key, row in s[case].items():
            for name, c in row.items():
                if c.get("runs") and c.get("cpu_percent_min") is not None:
                    k = int(name.rsplit("_", 1)[1])
                    if c["cpu_percent_min"] < db.BUSY_CPU_PERCENT:
                        busy.append(f"{case}{'' if case == key else ' N=' + key} {name.rsplit('_', 1)[0]} {k} rank(s) "
                                    f"({c['cpu_percent_min']}% CPU, load up to {c['loadavg_max']:.1f})")
    if busy:
        print(f"note: runs that got less than {db.BUSY_CPU_PERCENT}% of one core over the whole process tree "
              "(start-up and waits included): " + "; ".join(busy))


# ---------------------------------------------------------------------------------------------------
def preflight(cases, ranks, bindir, pinned):
    problems = []
    if not os.access(db.TIME, os.X_OK):
        problems.append(f"{db.TIME} (GNU time) is missing: {db.DEPS_HINT}")
    for prog in PROGRAMS:
        if prog == "cfd_node" and "wet" not in cases:
            continue
        if not os.access(os.path.join(bindir, prog), os.X_OK):
            hint = "tools/lammps-deps.sh, then tools/build.sh" if prog == "lammps_dem_node" else "tools/build.sh"
            problems.append(f"{os.path.join(bindir, prog)} not found: {hint}")
    if max(ranks) > 1 and not db.which("mpirun"):
        problems.append("mpirun not found (more than one rank): tools/lammps-deps.sh installs openmpi-bin")
    if pinned and not db.which("taskset"):
        problems.append("taskset (util-linux) not found: install it or run with --cpu none")
    scenes = [LAMMPS_BED_SCENE, db.QUICKSAND_SCENE] if "bed" in cases else []
    scenes += list(WET_SCENES.values()) if "wet" in cases else []
    problems += [f"scene {p} is missing" for p in scenes if not os.path.isfile(p)]
    if problems:
        raise Fatal("cannot start:\n  " + "\n  ".join(problems))


def parse_bed_steps(text):
    if text is None:
        return None
    try:
        relax, timed = (int(x) for x in text.split(","))
    except ValueError:
        raise Fatal(f"--bed-steps: give RELAX,TIMED (two integers), not '{text}'")
    if relax < 0 or timed < 100 or timed % 100 or relax % 100:
        raise Fatal("--bed-steps: both multiples of 100 (the scene's window), TIMED at least 100")
    return relax, timed


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="37,46", help="lattice sides n of the bed (default 37,46; from 10, 22, 37, 46)")
    ap.add_argument("--ranks", default="1,2", help="lammps_dem_node rank counts (default 1,2; 1 is always run)")
    ap.add_argument("--reps", type=int, default=1, help="repetitions of every run (default 1)")
    ap.add_argument("--cases", default="bed,wet", help="bed, wet or both (default bed,wet)")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "build", "lammps_bench"),
                    help="inputs, run folders and lammps_bench.json (default build/lammps_bench)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds allowed per run (default 3600)")
    ap.add_argument("--beds", default=None, help="folder holding bed_<n>.txt.gz (default bench/dem_bed/beds, "
                                                 f"then {db.SHARED_BENCH}/beds)")
    ap.add_argument("--bindir", default=os.path.join(ROOT, "build", "bin"), help="the programs (default build/bin)")
    ap.add_argument("--bed-steps", default=None, help="RELAX,TIMED steps of the bed (default 2000 and DEM_BENCH's nbench)")
    ap.add_argument("--wet-windows", type=int, default=None, help="windows of the wet scene (default the scene's, 40)")
    db.add_cpu_argument(ap, pinned="1-rank runs are pinned to (k-rank runs: k CPUs from it)")
    a = ap.parse_args(argv)
    db.apply_cpu(ap, a)
    first_cpu = db.PIN_CPU
    if a.reps < 1:
        raise Fatal("--reps must be at least 1")
    if a.wet_windows is not None and a.wet_windows < 1:
        raise Fatal("--wet-windows must be at least 1")
    cases = db.parse_list(a.cases, "cases", CASES)
    cases = [c for c in CASES if c in cases]
    sizes = db.parse_list(a.sizes, "sizes", sorted(db.SIZES), int) if "bed" in cases else []
    ranks = sorted(set([1] + db.parse_list(a.ranks, "ranks", None, int)))
    if min(ranks) < 1:
        raise Fatal("--ranks: rank counts are at least 1")
    steps = parse_bed_steps(a.bed_steps)
    relax = steps[0] if steps else db.RELAX_STEPS
    bed_timed = {n: steps[1] if steps else db.SIZES[n][1] for n in sizes}
    preflight(cases, ranks, a.bindir, first_cpu is not None)
    ncpu = len(os.sched_getaffinity(0))
    if max(ranks) > ncpu:
        log(f"warning: {max(ranks)} ranks on {ncpu} CPUs: the ranks share CPUs")

    workdir = os.path.abspath(a.workdir)
    inputs = os.path.join(workdir, "inputs")
    os.makedirs(inputs, exist_ok=True)
    json_path = os.path.join(workdir, "lammps_bench.json")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    runsdir = os.path.join(workdir, "runs", stamp)
    report = {"benchmark": "lammps_dem_node scale (issue 16): DEM_BENCH v1 bed protocol B and a coupled wet bed",
              "complete": False, "started": datetime.datetime.now().isoformat(), "command": " ".join(sys.argv),
              "args": vars(a), "cases": cases, "sizes_n": sizes, "ranks": ranks, "reps": a.reps,
              "bed_relax_steps": relax, "bed_timed_steps": {str(n): t for n, t in bed_timed.items()},
              "wet_windows": a.wet_windows, "quicksand_commit": db.git_commit(), "machine": db.machine_info(),
              "runs": []}
    report["machine"]["pinned_cpu"] = first_cpu
    db.write_json_atomic(json_path, report)

    bindir, report["binaries_sha256"] = db.snapshot_quicksand(a.bindir, os.path.join(runsdir, "bin"))
    log(f"runs use a copy of {a.bindir}/{{{','.join(PROGRAMS)}}} in {bindir}")
    beds = {}
    for n in sizes:
        src = db.find_bed(n, a.beds)
        beds[n] = db.write_bed(n, src, inputs)[0]
        log(f"bed n={n} N={n ** 3}: {src} -> {beds[n]}")

    plan = [("bed", n, code, k) for n in sizes for code, k in configs(ranks)]
    plan += [("wet", None, code, k) for code, k in configs(ranks)] if "wet" in cases else []
    failures, total = 0, a.reps * len(plan)
    try:
        for rep in range(1, a.reps + 1):
            for i, (case, n, code, k) in enumerate(plan):
                idx = (rep - 1) * len(plan) + i + 1
                cpus = cpu_set(first_cpu, k)
                what = f"N={n ** 3}" if case == "bed" else "wet scene"
                rundir = os.path.join(runsdir, f"{case}_{code}_r{k}" + (f"_n{n}" if n else "") + f"_rep{rep}")
                log(f"[{idx}/{total}] {case} {code} {k} rank(s) {what} rep {rep}, CPUs {cpus or 'any'} ...")
                if case == "bed" and code == "lammps_dem_node":
                    r = run_lammps_bed(n, beds[n], relax, bed_timed[n], k, rep, rundir, a, bindir, cpus)
                elif case == "bed":
                    r = run_dem_node_bed(n, beds[n], relax, bed_timed[n], rep, rundir, a, bindir, cpus)
                else:
                    r = run_wet(code, k, a.wet_windows, rep, rundir, a, bindir, cpus)
                r.pop("m", None)
                report["runs"].append(r)
                db.write_json_atomic(json_path, report)
                if r["ok"]:
                    print(f"case={case} code={code} ranks={k} N={r['N']} pss={r['pss']:.0f}", flush=True)
                    t = r.get("timings_s") or {}
                    log(f"    timed {r['timed_s']:.3f} s, outside LAMMPS/window {ms(r.get('outside_per_window_s'))} ms, "
                        f"total {fmt(t.get('total'), '.1f')} s (DEM {fmt(t.get('dem_compute'), '.1f')}, "
                        f"CFD {fmt(t.get('cfd_compute'), '.2f')}), wall {r['wall_s']:.1f} s, "
                        f"CPU {fmt(r.get('cpu_percent'), 'd')}%, load {r['loadavg_before']:.2f}/{r['loadavg_after']:.2f}"
                        + (f", grid {r['processor_grid']}" if r.get("processor_grid") else ""))
                else:
                    failures += 1
                    print(f"case={case} code={code} ranks={k} FAILED", flush=True)
                    log(f"    FAILED: {r['error']}")
    finally:
        for p in list(TEMP_SCENES):
            remove_temp(p)
        shutil.rmtree(bindir, ignore_errors=True)  # the sha256 stay in the JSON
    report["summary"] = summarize(report["runs"], cases, sizes, ranks)
    print_summary(report["summary"], cases, sizes, ranks, a.reps, relax, bed_timed)
    report["complete"] = True
    report["finished"] = datetime.datetime.now().isoformat()
    report["failed_runs"] = failures
    report["machine"]["loadavg_end"] = os.getloadavg()
    db.write_json_atomic(json_path, report)
    log(f"results: {json_path}")
    return 1 if failures else 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except Fatal as e:
        print(f"lammps_bench: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        for p in list(TEMP_SCENES):
            remove_temp(p)
        print("lammps_bench: interrupted (lammps_bench.json keeps the finished runs, complete: false)", file=sys.stderr)
        sys.exit(1)
