#!/usr/bin/python3
"""DEM benchmark driver: quicksand's dem_node against LAMMPS and LIGGGHTS on the DEM_BENCH scene.

The scene and the protocols are DEM_BENCH v1 (/work/shared/bench/DEM_BENCH.md): a bed of monodisperse
1 mm spheres (Hertz-Mindlin, e = 0.5, mu = 0.5) in a box with five frictional walls, n^3 particles.

* Benchmark, protocol B: every code reads the same settled bed (bench/dem_bed/beds/bed_<n>.txt.gz),
  runs 2000 untimed relaxation steps, then `nbench` timed steps (20000 / 5000 / 2000 / 1000 for
  n = 10 / 22 / 37 / 46). pss = N * nbench / (time of the timed steps): the "Loop time" of that `run`
  for LAMMPS and LIGGGHTS, metrics dem.timed_compute_s for quicksand. One thread, one process, no mpirun.
  Codes alternate within each repetition (lammps, liggghts, quicksand, lammps, ...) because identical
  runs on these shared machines differ by up to +-30%; the summary compares medians. Every run is
  pinned to one CPU (--cpu, default 0), the same for all codes: the two cores differ by up to 40%.
* Physics check, protocol A (--check, on by default): settle the lattice of gen_init (DEM_BENCH §4) for
  nsettle steps (§5 table) in LAMMPS and in quicksand at n = 10 and 22, then compare with LAMMPS the bed
  height and the coordination number Z (particle-particle contacts per particle, each contact counted
  for both partners): PASS if both are within 2%. Two heights are reported: max z of the particle
  centres + r, and 2 * mean(z) of the centres; the criterion is 2 * mean(z), because max z + r is one
  particle and too noisy (see CHECK_CRITERIA).

Every figure printed is measured by this run; nothing is hard-coded. Output: one line per run
`code=<name> n=<N> pss=<particle-steps per second>` on stdout, progress on stderr, a summary table at
the end, and the same in <workdir>/dem_bench.json (written atomically, also after every run).

usage: bench/dem_bench [--codes lammps,liggghts,quicksand] [--sizes 10,22,37] [--reps 3]
                       [--workdir build/dem_bench] [--no-check | --check-only] [--check-sizes 10,22]
                       [--check-codes lammps,quicksand] [--check-tolerance 0.02] [--timeout S]
                       [--beds DIR] [--bindir build/bin] [--cpu 0|none]
  --sizes takes lattice sides n (10 -> N = 1000, 22 -> 10648, 37 -> 50653, 46 -> 97336).
  Without quicksand (no build, or dem_node without DEM physics): bench/dem_bench --codes lammps,liggghts
The quicksand programs (coordinator, dem_node) are copied from --bindir at the start, so that all runs
of one invocation use one build even if build/bin is rebuilt meanwhile.
LAMMPS, LIGGGHTS and GNU time come from Debian: tools/bench-deps.sh installs them.
exit codes: 0 ok, 1 a run failed or a physics check FAILED, 2 usage or missing prerequisite.
"""
import argparse
import datetime
import gzip
import hashlib
import json
import math
import os
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BED_DIR = os.path.join(HERE, "dem_bed")
SHARED_BENCH = "/work/shared/bench"  # origin of the DEM_BENCH definition and beds (fallback only)

# ============================ quicksand side: edit here =========================================
# The DEM scene run for quicksand; `coordinator run QUICKSAND_SCENE --out DIR --journal none
# --no-progress --set KEY=VALUE ...` with one --set per entry of QUICKSAND_SET. The values are
# str.format templates; the fields are
#   {particles}  absolute path of the particle file: text, one particle a line `id x y z vx vy vz` (SI),
#                lines starting with '#' are comments (protocol A: init_<n>.txt, B: bed_<n>.txt)
#   {untimed}    steps before the timed phase (protocol A: nsettle, B: 2000 relaxation steps)
#   {timed}      timed steps (nbench)
#   {n} lattice side, {N} particle count, {L} box side (m, walls at x,y = 0 and L, floor z = 0),
#   {H} box height (m, open top), {dt} time step (s), {protocol} "A" or "B",
#   {steps} untimed + timed steps, {t_end} simulated time of all steps, steps * dt (s, 12 digits)
# These keys match bench/dem_bed/bed.textproto as first committed (76e79ea): the particle file is its
# first insertion, the step count follows from t_end (windows of 100 steps), and the walls x1 and y1
# are walls[2] and walls[4] in the order the scene lists them (floor, x0, x1, y0, y1).
QUICKSAND_SCENE = os.path.join(BED_DIR, "bed.textproto")
QUICKSAND_SET = {
    "dem.insertion[0].file.path": "{particles}",
    "time.t_end_s": "{t_end}",
    "dem.output.untimed_steps": "{untimed}",
    "dem.walls[2].plane.point_m.x": "{L}",
    "dem.walls[4].plane.point_m.y": "{L}",
}
# Keys of summary.json "metrics" this script reads (the contract with dem_node).
QS_METRIC = {
    "particles": "dem.particles",
    "timed_steps": "dem.timed_steps",
    "timed_s": "dem.timed_compute_s",  # compute time of the timed steps only
    "Z": "dem.coordination_number",
    "zmax": "dem.max_z_m",  # max z of the particle centres
    "zmean": "dem.mean_z_m",  # mean z of the particle centres
    "rss": "dem.peak_rss_bytes",  # dem_node's own peak RSS
}
# The half list's pairs per particle at the end of the run, when the build reports it.
QS_NEIGHBOURS = "dem.list_pairs_per_particle"
# Where dem_node's step time went (whole run, the untimed steps too), when the build reports it.
QS_PHASES = ("integrate", "neighbour", "pairs", "walls", "fluid")
# ================================================================================================

# ---- DEM_BENCH constants (DEM_BENCH.md §1, §3, §4, §5) ----
D = 1.0e-3  # particle diameter (m)
R = D / 2
RHO = 2650.0  # density (kg/m3)
S = 1.2 * D  # lattice spacing
VMAX = 0.01  # initial velocity components uniform in [-VMAX, VMAX]
SEED = 20240601  # random.Random seed of the initial velocities
DT = 8.9098e-06  # time step (s), 0.2 * Rayleigh
GRAV = 9.81
RELAX_STEPS = 2000  # protocol B untimed relaxation
# n -> (protocol-A settle steps, timed steps), DEM_BENCH §4 table
SIZES = {10: (12000, 20000), 22: (14000, 5000), 37: (17000, 2000), 46: (18000, 1000)}
CHECK_TIMED_STEPS = 1000  # protocol-A check: steps run after settling before the state is compared
CHECK_TOLERANCE = 0.02  # relative, on the criteria of CHECK_CRITERIA (--check-tolerance)
# Quantities the check compares with LAMMPS: (result key, label, is a pass criterion).
# Why the height criterion is 2 * mean(z) and not max z + r: the settled bed's max z is a single
# particle, often one resting on top of the surface. Six protocol-A settles at n = 10 that differ only
# in the seed of the initial velocities (LAMMPS and LIGGGHTS, 12 beds, same contact law) gave max z + r
# from 7.50 to 8.30 mm (std 3.3%), LAMMPS and LIGGGHTS from the same initial state differ by 7%;
# 2 * mean(z) spread 6.89 to 7.06 mm (std 0.7%). At n = 22 (6 beds): max z + r 2.7% range, 2 * mean(z)
# 0.55%, Z 0.3%. Z at n = 10 spread 3.99 to 4.14 (std 1.2%), so at N = 1000 even a correct code can
# miss 2% on Z (two independent beds differ by more than 2% about one time in four).
CHECK_CRITERIA = (("height_2mean_m", "height 2*mean(z)", True),
                  ("Z", "Z", True),
                  ("height_max_m", "height max z + r (not a criterion: too noisy)", False))

CODES = ("lammps", "liggghts", "quicksand")
BINARIES = {"lammps": "lmp", "liggghts": "liggghts"}  # Debian 12 packages lammps / liggghts
DECKS = {"lammps": os.path.join(BED_DIR, "lammps_bench.in"), "liggghts": os.path.join(BED_DIR, "liggghts_bench.in")}
TIME = "/usr/bin/time"  # GNU time (package `time`), for the peak RSS
# Warnings every DEM_BENCH deck run prints and that change nothing (kept in the JSON, not echoed): a new
# thermo_style drops the earlier `thermo_modify lost error norm no`, whose two settings are the defaults
# of `units si` anyway.
KNOWN_WARNINGS = (re.compile(r"New thermo_style command, previous thermo_modify settings will be lost"),)
BUSY_CPU_PERCENT = 95  # a run whose process got less CPU than this waited for the CPU (noted in the summary)
DEPS_HINT = "run tools/bench-deps.sh (installs the Debian packages lammps, liggghts and time)"


class Fatal(Exception):
    """A prerequisite is missing or an argument is wrong: the benchmark cannot start (exit 2)."""


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def nsettle_formula(n):
    """DEM_BENCH §5: free fall of the lattice plus 0.05 s of relaxation, rounded up to 1000 steps."""
    return int(math.ceil((math.sqrt(2 * n * S / GRAV) + 0.05) / DT / 1000) * 1000)


for _n, (_ns, _) in SIZES.items():  # the table and the formula of DEM_BENCH must agree
    assert nsettle_formula(_n) == _ns, (_n, nsettle_formula(_n), _ns)


# ---------------------------------------------------------------------------------------------------
# Input files. Same logic and same bytes as /work/shared/bench/gen_init.py and make_bed.py (copied
# here so that the benchmark does not depend on /work/shared at run time).
# ---------------------------------------------------------------------------------------------------
def geometry(n):
    """Box side L (walls at x, y = 0 and L, floor z = 0) and height H (open top) for lattice side n."""
    return round(n * S, 12), round((n + 2) * S, 12)


def write_init(n, outdir, seed=SEED):
    """Protocol A initial state (gen_init.py): init_<n>.txt and init_<n>.data; returns their paths."""
    rng = random.Random(seed)
    L, H = geometry(n)
    atoms = []
    pid = 0
    for k in range(n):
        for j in range(n):
            for i in range(n):
                pid += 1
                x, y, z = (i + 0.5) * S, (j + 0.5) * S, (k + 0.5) * S
                v = [VMAX * (2.0 * rng.random() - 1.0) for _ in range(3)]
                atoms.append((pid, x, y, z, v[0], v[1], v[2]))
    N = len(atoms)
    txt, data = os.path.join(outdir, f"init_{n}.txt"), os.path.join(outdir, f"init_{n}.data")
    with open(txt + ".tmp", "w") as f:
        f.write(f"# DEM_BENCH initial state n={n} N={N} d={D} rho={RHO} L={L!r} H={H!r}\n")
        f.write("# id x y z vx vy vz\n")
        for a in atoms:
            f.write("%d %.10e %.10e %.10e %.10e %.10e %.10e\n" % a)
    with open(data + ".tmp", "w") as f:
        f.write(f"DEM_BENCH initial state n={n}\n\n{N} atoms\n1 atom types\n\n")
        f.write(f"0.0 {L!r} xlo xhi\n0.0 {L!r} ylo yhi\n0.0 {H!r} zlo zhi\n\n")
        f.write("Atoms\n\n")
        for a in atoms:
            f.write("%d 1 %.6e %.6e %.10e %.10e %.10e\n" % (a[0], D, RHO, a[1], a[2], a[3]))
        f.write("\nVelocities\n\n")
        for a in atoms:
            f.write("%d %.10e %.10e %.10e 0 0 0\n" % (a[0], a[4], a[5], a[6]))
    os.replace(txt + ".tmp", txt)
    os.replace(data + ".tmp", data)
    return txt, data


def find_bed(n, beds_dir):
    """The stored common bed bed_<n>.txt.gz: --beds DIR, else bench/dem_bed/beds, else DEM_BENCH's."""
    dirs = [beds_dir] if beds_dir else [os.path.join(BED_DIR, "beds"), os.path.join(SHARED_BENCH, "beds")]
    for d in dirs:
        p = os.path.join(d, f"bed_{n}.txt.gz")
        if os.path.isfile(p):
            return p
    raise Fatal(f"no settled bed bed_{n}.txt.gz in {' or '.join(dirs)}; the common beds of DEM_BENCH are "
                f"stored in {SHARED_BENCH}/beds (copies of n=10, 22, 37 in bench/dem_bed/beds)")


def write_bed(n, src_gz, outdir):
    """Protocol B bed (make_bed.py): bed_<n>.txt (velocities 0) and bed_<n>.data; returns their paths."""
    with gzip.open(src_gz, "rt") as f:
        atoms = [l.split()[:4] for l in f if l.strip() and not l.startswith("#")]
    atoms.sort(key=lambda a: int(a[0]))
    if len(atoms) != n ** 3:
        raise Fatal(f"{src_gz} holds {len(atoms)} particles, expected n^3 = {n ** 3}")
    L, H = geometry(n)
    N = len(atoms)
    txt, data = os.path.join(outdir, f"bed_{n}.txt"), os.path.join(outdir, f"bed_{n}.data")
    with open(txt + ".tmp", "w") as f:
        f.write(f"# DEM_BENCH settled bed n={n} N={N} d={D} rho={RHO} L={L!r} H={H!r}\n# id x y z vx vy vz\n")
        for a in atoms:
            f.write(f"{a[0]} {a[1]} {a[2]} {a[3]} 0 0 0\n")
    with open(data + ".tmp", "w") as f:
        f.write(f"DEM_BENCH settled bed n={n}\n\n{N} atoms\n1 atom types\n\n")
        f.write(f"0.0 {L!r} xlo xhi\n0.0 {L!r} ylo yhi\n0.0 {H!r} zlo zhi\n\nAtoms\n\n")
        for a in atoms:
            f.write(f"{a[0]} 1 {D:.6e} {RHO:.6e} {a[1]} {a[2]} {a[3]}\n")
    os.replace(txt + ".tmp", txt)
    os.replace(data + ".tmp", data)
    return txt, data


# ---------------------------------------------------------------------------------------------------
# Running one process
# ---------------------------------------------------------------------------------------------------
def bench_env():
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = "1"  # single thread everywhere (LAMMPS is linked with libgomp)
    return env


# The CPU every run is pinned to (--cpu), or None. Unpinned, a run stays on whichever core it starts
# on, and the two cores of these shared machines differ by up to 40% for minutes at a time; pinned,
# all codes and sizes run on the same core. The coordinator and dem_node share it (the coordinator
# waits while the node steps).
PIN_CPU = 0


def pin():
    """preexec_fn of every timed process: pins it (and its children) to PIN_CPU."""
    if PIN_CPU is not None:
        os.sched_setaffinity(0, {PIN_CPU})


def parse_cpu(text):
    """--cpu: a CPU this process may run on, or 'none'; sets PIN_CPU."""
    global PIN_CPU
    if text == "none":
        PIN_CPU = None
        return
    allowed = sorted(os.sched_getaffinity(0))
    if not text.isdigit() or int(text) not in allowed:
        raise Fatal(f"--cpu {text}: give one of the CPUs this process may run on ({allowed}) or 'none'")
    PIN_CPU = int(text)


def add_cpu_argument(ap, pinned="every run is pinned to"):
    """The --cpu option, as every DEM bench script takes it."""
    ap.add_argument("--cpu", default="0", help=f"the CPU {pinned}, or 'none' (default 0)")


def apply_cpu(ap, a):
    """Sets PIN_CPU from a parsed --cpu, or ends with the parser's usage error (exit code 2)."""
    try:
        parse_cpu(a.cpu)
    except Fatal as e:
        ap.error(str(e))


def stop_group(p):
    """End the process group this script started (GNU time, its child and any nodes): TERM, then KILL."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            return
        try:
            p.wait(timeout=10)
            return
        except subprocess.TimeoutExpired:
            continue


def run_process(cmd, rundir, timeout):
    """Run cmd under GNU time -v in rundir, stdout+stderr to rundir/output.txt. Kills the process group
    on timeout. Returns (returncode or None on timeout, wall seconds, output text, GNU time's figures:
    peak_rss_bytes and cpu_percent, the share of one core the whole process got; well below 100 means
    the machine was busy and the run was descheduled)."""
    out_path, time_path = os.path.join(rundir, "output.txt"), os.path.join(rundir, "time.txt")
    full = [TIME, "-v", "-o", time_path] + cmd
    with open(os.path.join(rundir, "cmd.txt"), "w") as f:
        f.write(" ".join(full) + "\n")
    t0 = time.monotonic()
    with open(out_path, "w") as out:
        p = subprocess.Popen(full, cwd=rundir, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             env=bench_env(), start_new_session=True, preexec_fn=pin)
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop_group(p)
            rc = None
        except KeyboardInterrupt:  # the child runs in its own session: it did not get the Ctrl-C
            stop_group(p)
            raise
    wall = time.monotonic() - t0
    with open(out_path, errors="replace") as f:
        text = f.read()
    gnu = {"peak_rss_bytes": None, "cpu_percent": None}
    try:
        with open(time_path) as f:
            t = f.read()
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", t)
        gnu["peak_rss_bytes"] = int(m.group(1)) * 1024 if m else None
        m = re.search(r"Percent of CPU this job got: (\d+)%", t)
        gnu["cpu_percent"] = int(m.group(1)) if m else None
    except OSError:
        pass
    return rc, wall, text, gnu


def tail(text, lines=15):
    return "\n".join(text.rstrip().splitlines()[-lines:])


def new_result(code, protocol, n, untimed, timed, rundir):
    return {"code": code, "protocol": protocol, "n": n, "N": n ** 3, "untimed_steps": untimed,
            "timed_steps": timed, "rundir": rundir, "ok": False, "error": None,
            "loadavg_before": os.getloadavg()[0]}


def finish_result(r, zmax, zmean):
    """Bed heights from the centres: max z + r and 2 * mean(z) (the check criterion); pss and its cost."""
    r["zmax_m"], r["zmean_m"] = zmax, zmean
    r["height_max_m"] = zmax + R if zmax is not None else None
    r["height_2mean_m"] = 2 * zmean if zmean is not None else None
    if r.get("loop_s"):
        r["pss"] = r["N"] * r["timed_steps"] / r["loop_s"]
        r["ns_per_particle_step"] = 1e9 / r["pss"]


# ---------------------------------------------------------------------------------------------------
# LAMMPS and LIGGGHTS (the decks bench/dem_bed/<code>_bench.in)
# ---------------------------------------------------------------------------------------------------
LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
NEIGHS_RE = re.compile(r"Ave neighs/atom = ([0-9.eE+-]+)")  # the half list's pairs per particle


def parse_deck_output(text):
    """Timed loop (the run between DEMBENCH_TIMED_START and _END) and the final thermo line after _END."""
    res = {}
    i, j = text.find("DEMBENCH_TIMED_START"), text.find("DEMBENCH_TIMED_END")
    if i < 0 or j < 0:
        raise ValueError("the timed phase markers DEMBENCH_TIMED_START/END are missing (the run stopped early)")
    m = LOOP_RE.search(text, i, j)
    if not m:
        raise ValueError("no 'Loop time' line in the timed phase")
    res.update(loop_s=float(m.group(1)), procs=int(m.group(2)), steps=int(m.group(3)), atoms=int(m.group(4)))
    nb = NEIGHS_RE.search(text, m.end(), j)  # printed after the timed run's loop time
    if nb:
        res["neighbours_per_particle"] = float(nb.group(1))
    lines = text[j:].splitlines()
    for k, line in enumerate(lines):
        head = line.split()
        if head and head[0] == "Step" and k + 1 < len(lines):
            # LAMMPS names the columns c_zmax, v_Zpp; LIGGGHTS zmax, Zpp
            names = [re.sub(r"^[cv]_", "", h) for h in head]
            vals = lines[k + 1].split()
            if len(vals) == len(names):
                row = dict(zip(names, vals))
                res.update(zmax=float(row["zmax"]), zmean=float(row["zave"]), Z=float(row["Zpp"]),
                           ke_J=float(row["KinEng"]), rke_J=float(row["rke"]))
                break
    if "Z" not in res:
        raise ValueError("no final thermo line (Step ... zmax zave Zpp) after DEMBENCH_TIMED_END")
    return res


def run_deck(code, n, protocol, untimed, timed, data_path, rundir, timeout):
    """Run LAMMPS or LIGGGHTS on the DEM_BENCH deck: untimed steps, then the timed phase."""
    os.makedirs(rundir, exist_ok=True)
    r = new_result(code, protocol, n, untimed, timed, rundir)
    cmd = [BINARIES[code], "-in", DECKS[code], "-log", "log.txt", "-var", "data", data_path,
           "-var", "nsettle", str(untimed), "-var", "nbench", str(timed)]
    rc, wall, text, gnu = run_process(cmd, rundir, timeout)
    r.update(wall_s=wall, peak_rss_bytes=gnu["peak_rss_bytes"], cpu_percent=gnu["cpu_percent"], exit_code=rc,
             loadavg_after=os.getloadavg()[0])
    r["version"] = text.splitlines()[0].strip() if text else None
    r["warnings"] = sorted(set(l.strip() for l in text.splitlines() if l.startswith("WARNING")))
    errors = [l.strip() for l in text.splitlines() if l.startswith("ERROR")]
    if rc is None:
        r["error"] = f"timed out after {timeout:.0f} s"
        return r
    if rc != 0 or errors:
        r["error"] = f"exit code {rc}: " + (errors[0] if errors else tail(text, 5))
        return r
    try:
        p = parse_deck_output(text)
    except ValueError as e:
        r["error"] = f"{e}; see {rundir}/output.txt"
        return r
    if p["steps"] != timed or p["atoms"] != n ** 3 or p["procs"] != 1:
        r["error"] = f"timed run was {p['steps']} steps, {p['atoms']} atoms, {p['procs']} procs; expected {timed}, {n ** 3}, 1"
        return r
    r.update(loop_s=p["loop_s"], Z=p["Z"], ke_J=p["ke_J"], rke_J=p["rke_J"], ok=True,
             neighbours_per_particle=p.get("neighbours_per_particle"))
    finish_result(r, p["zmax"], p["zmean"])
    return r


# ---------------------------------------------------------------------------------------------------
# quicksand (coordinator + dem_node)
# ---------------------------------------------------------------------------------------------------
def coordinator_path(bindir):
    return os.path.join(bindir, "coordinator")


def quicksand_sets(n, protocol, untimed, timed, data_txt_path):
    """The `--set KEY=VALUE` arguments of QUICKSAND_SET for one run of QUICKSAND_SCENE (the fields
    are documented beside QUICKSAND_SET)."""
    L, H = geometry(n)
    fields = {"particles": os.path.abspath(data_txt_path), "untimed": untimed, "timed": timed,
              "n": n, "N": n ** 3, "L": repr(L), "H": repr(H), "dt": repr(DT), "protocol": protocol,
              "steps": untimed + timed, "t_end": format((untimed + timed) * DT, ".12g")}
    args = []
    for key, template in QUICKSAND_SET.items():
        args += ["--set", f"{key}={template.format(**fields)}"]
    return args


def run_quicksand(n, protocol, nsettle_or_relax, nbench, data_txt_path, workdir, timeout=3600.0,
                  bindir=os.path.join(ROOT, "build", "bin")):
    """Run quicksand on the DEM_BENCH scene: `coordinator run QUICKSAND_SCENE --out DIR ...` with the
    --set keys of QUICKSAND_SET, then read DIR/summary.json (metrics QS_METRIC).
    n: lattice side (N = n^3); protocol "A" or "B"; nsettle_or_relax: untimed steps; nbench: timed
    steps; data_txt_path: particle file (id x y z vx vy vz); workdir: this run's own folder."""
    os.makedirs(workdir, exist_ok=True)
    r = new_result("quicksand", protocol, n, nsettle_or_relax, nbench, workdir)
    out = os.path.join(workdir, "qs_out")
    cmd = [coordinator_path(bindir), "run", QUICKSAND_SCENE, "--out", out, "--journal", "none", "--no-progress"]
    cmd += quicksand_sets(n, protocol, nsettle_or_relax, nbench, data_txt_path)
    summary_path = os.path.join(out, "summary.json")
    if os.path.exists(summary_path):
        os.remove(summary_path)  # never read a summary of an earlier run
    rc, wall, text, gnu = run_process(cmd, workdir, timeout)
    # GNU time's maximum RSS covers the coordinator and the nodes it waited for (the largest of them);
    # its CPU share counts the coordinator and dem_node together
    r.update(wall_s=wall, exit_code=rc, tree_peak_rss_bytes=gnu["peak_rss_bytes"], cpu_percent=gnu["cpu_percent"],
             loadavg_after=os.getloadavg()[0], warnings=[])
    if rc is None:
        r["error"] = f"timed out after {timeout:.0f} s"
        return r
    try:
        with open(summary_path) as f:
            summary = json.load(f)
    except (OSError, ValueError) as e:
        r["error"] = f"exit code {rc}, no readable {summary_path} ({e}):\n{tail(text)}"
        return r
    r["status"] = summary.get("status")
    if rc != 0 or summary.get("status") != "ok":
        r["error"] = f"exit code {rc}, status {summary.get('status')}: {summary.get('error', tail(text, 5))}"
        return r
    m = summary.get("metrics", {})
    missing = [v for v in QS_METRIC.values() if v not in m]
    if missing:
        r["error"] = f"summary.json metrics lack {', '.join(missing)}"
        return r
    g = {k: m[v] for k, v in QS_METRIC.items()}
    if int(g["particles"]) != n ** 3 or int(g["timed_steps"]) != nbench:
        r["error"] = f"quicksand ran {g['particles']} particles, {g['timed_steps']} timed steps; expected {n ** 3}, {nbench}"
        return r
    if not g["timed_s"] > 0:
        r["error"] = f"{QS_METRIC['timed_s']} = {g['timed_s']}"
        return r
    r.update(loop_s=float(g["timed_s"]), Z=float(g["Z"]), peak_rss_bytes=int(g["rss"]), ok=True)
    if QS_NEIGHBOURS in m:
        r["neighbours_per_particle"] = float(m[QS_NEIGHBOURS])
    if all(f"dem.phase_{k}_s" in m for k in QS_PHASES):
        r["phases_s"] = {k: float(m[f"dem.phase_{k}_s"]) for k in QS_PHASES}
    finish_result(r, float(g["zmax"]), float(g["zmean"]))
    return r


# ---------------------------------------------------------------------------------------------------
# Summary
# ---------------------------------------------------------------------------------------------------
def median_or_none(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def summarize(runs, codes, sizes):
    """Medians per code and size, quicksand's ratios, cost per particle-step and its spread over N."""
    per = {}
    for code in codes:
        per[code] = {}
        for n in sizes:
            ok = [r for r in runs if r["code"] == code and r["n"] == n and r["ok"]]
            if not ok:
                per[code][str(n ** 3)] = {"runs": 0}
                continue
            pss = [r["pss"] for r in ok]
            med = statistics.median(pss)
            rss = median_or_none([r.get("peak_rss_bytes") for r in ok])
            nbr = median_or_none([r.get("neighbours_per_particle") for r in ok])
            per[code][str(n ** 3)] = {
                "runs": len(ok), "pss_median": med, "pss_min": min(pss), "pss_max": max(pss),
                "ns_per_particle_step": 1e9 / med, "peak_rss_bytes_median": rss,
                "peak_rss_bytes_per_particle": rss / n ** 3 if rss else None,
                "Z_median": median_or_none([r.get("Z") for r in ok]),
                "neighbours_per_particle_median": nbr,
                "ns_per_pair_step": 1e9 / med / nbr if nbr else None,
                "cpu_percent_min": min((r["cpu_percent"] for r in ok if r.get("cpu_percent") is not None), default=None)}
    out = {"per_code": per}
    for code in codes:  # spread of the cost over N and the marginal memory per particle
        cells = [(int(k), v) for k, v in per[code].items() if v.get("runs")]
        if len(cells) >= 2:
            ns = [v["ns_per_particle_step"] for _, v in cells]
            per[code]["ns_spread_max_over_min"] = max(ns) / min(ns)
            if all(v.get("ns_per_pair_step") for _, v in cells):
                ns = [v["ns_per_pair_step"] for _, v in cells]
                per[code]["ns_per_pair_spread_max_over_min"] = max(ns) / min(ns)
            (n0, v0), (n1, v1) = min(cells), max(cells)
            if v0["peak_rss_bytes_median"] and v1["peak_rss_bytes_median"]:
                per[code]["rss_bytes_per_added_particle"] = (
                    (v1["peak_rss_bytes_median"] - v0["peak_rss_bytes_median"]) / (n1 - n0))
    if "quicksand" in codes:
        ratios = {}
        for n in sizes:
            k = str(n ** 3)
            q = per["quicksand"][k].get("pss_median")
            row = {}
            for c in ("lammps", "liggghts"):
                if c in codes and q and per[c][k].get("pss_median"):
                    row[f"vs_{c}"] = q / per[c][k]["pss_median"]
            refs = [per[c][k]["pss_median"] for c in ("lammps", "liggghts") if c in codes and per[c][k].get("pss_median")]
            if q and refs:
                row["vs_faster_of_lammps_liggghts"] = q / max(refs)
            ratios[k] = row
        out["quicksand_ratio"] = ratios
    return out


def fmt(x, spec, none="n/a"):
    return none if x is None else format(x, spec)


def print_summary(s, codes, sizes, reps):
    Ns = [str(n ** 3) for n in sizes]
    per = s["per_code"]
    head = "| code | " + " | ".join(f"N={k}" for k in Ns)
    print()
    print(f"## DEM_BENCH protocol B, 1 thread / 1 process: median of up to {reps} runs, "
          "million particle-steps per second (min-max)")
    print(head + " |")
    print("|---" * (len(Ns) + 1) + "|")
    for c in codes:
        cells = []
        for k in Ns:
            v = per[c][k]
            cells.append("n/a" if not v.get("runs") else
                         f"{v['pss_median'] / 1e6:.2f} ({v['pss_min'] / 1e6:.2f}-{v['pss_max'] / 1e6:.2f}, {v['runs']} runs)")
        print(f"| {c} | " + " | ".join(cells) + " |")
    print()
    print("## cost per particle-step (ns, from the median pss); spread = max/min over the sizes")
    print(head + " | spread |")
    print("|---" * (len(Ns) + 2) + "|")
    for c in codes:
        cells = [fmt(per[c][k].get("ns_per_particle_step"), ".1f") for k in Ns]
        print(f"| {c} | " + " | ".join(cells) + f" | {fmt(per[c].get('ns_spread_max_over_min'), '.3f')} |")
    print()
    # A grain of a larger bed has more neighbours (fewer of them are at a wall): the cost per pair
    # of the half list tells a code's own scaling apart from the bed's.
    print("## cost per neighbour pair (ns per pair-step: ns per particle-step / the half list's pairs per "
          "particle, each code's own count at the end of the timed run); spread = max/min")
    print(head + " | spread |")
    print("|---" * (len(Ns) + 2) + "|")
    for c in codes:
        cells = [f"{fmt(per[c][k].get('ns_per_pair_step'), '.2f')} "
                 f"({fmt(per[c][k].get('neighbours_per_particle_median'), '.3f')} pairs)" for k in Ns]
        print(f"| {c} | " + " | ".join(cells) + f" | {fmt(per[c].get('ns_per_pair_spread_max_over_min'), '.3f')} |")
    print()
    print("## peak RSS, MB (bytes per particle); last column: bytes per added particle, smallest to largest N")
    print(head + " | per added particle |")
    print("|---" * (len(Ns) + 2) + "|")
    for c in codes:
        cells = []
        for k in Ns:
            v = per[c][k]
            rss = v.get("peak_rss_bytes_median")
            cells.append("n/a" if not rss else f"{rss / 2**20:.1f} ({v['peak_rss_bytes_per_particle']:.0f})")
        print(f"| {c} | " + " | ".join(cells) + f" | {fmt(per[c].get('rss_bytes_per_added_particle'), '.0f')} |")
    if "quicksand_ratio" in s:
        print()
        print("## quicksand pss / other code's pss (medians; > 1 means quicksand is faster)")
        cols = [c for c in ("lammps", "liggghts") if c in codes] + ["faster_of_lammps_liggghts"]
        print("| N | " + " | ".join(f"vs {c}" for c in cols) + " |")
        print("|---" * (len(cols) + 1) + "|")
        for k in Ns:
            row = s["quicksand_ratio"].get(k, {})
            print(f"| {k} | " + " | ".join(fmt(row.get(f"vs_{c}"), ".2f") for c in cols) + " |")
        spread = per["quicksand"].get("ns_spread_max_over_min")
        print(f"quicksand cost spread over N (max/min of median ns per particle-step): {fmt(spread, '.3f')}")
    busy = [f"{c} N={k} ({v['cpu_percent_min']}%)" for c in codes for k in Ns
            for v in [per[c][k]] if v.get("runs") and v.get("cpu_percent_min") is not None and v["cpu_percent_min"] < BUSY_CPU_PERCENT]
    if busy:
        print(f"note: the machine was busy: the whole process (start-up included) got less than "
              f"{BUSY_CPU_PERCENT}% of a core in " + ", ".join(busy))


# ---------------------------------------------------------------------------------------------------
# Physics check (protocol A)
# ---------------------------------------------------------------------------------------------------
def compare_check(check_runs, tol):
    """Each non-LAMMPS code against LAMMPS at each size: the criteria of CHECK_CRITERIA must agree within
    tol (relative); a failed run is a FAIL. Returns (list of comparison dicts, any FAIL)."""
    results, failed = [], False
    by = {(r["code"], r["n"]): r for r in check_runs}
    for (code, n), r in sorted(by.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        if code == "lammps":
            continue
        ref = by.get(("lammps", n))
        for q, _, crit in CHECK_CRITERIA:
            c = {"n": n, "N": n ** 3, "code": code, "quantity": q, "criterion": crit}
            if not (ref and ref["ok"] and r["ok"]):
                c.update(verdict="FAIL" if crit else "n/a", reason="a run failed")
            else:
                rel = abs(r[q] - ref[q]) / abs(ref[q])
                c.update(lammps=ref[q], value=r[q], rel=rel,
                         verdict=("PASS" if rel <= tol else "FAIL") if crit else "info")
            failed |= c["verdict"] == "FAIL"
            results.append(c)
    return results, failed


# ---------------------------------------------------------------------------------------------------
def write_json_atomic(path, obj):
    """Write to a temp file in the same folder and rename: readers never see half a file."""
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def parse_list(text, what, valid=None, conv=str):
    try:
        items = [conv(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise Fatal(f"--{what}: cannot parse '{text}'")
    bad = [x for x in items if valid is not None and x not in valid]
    if bad or not items:
        raise Fatal(f"--{what}: {bad or text} not allowed; choose from {', '.join(map(str, valid))}")
    return items


def which(prog):
    for d in os.environ.get("PATH", "").split(os.pathsep) + ["/usr/bin", "/usr/local/bin"]:
        p = os.path.join(d, prog)
        if os.path.isfile(p) and os.access(p, os.X_OK):
            return p
    return None


def preflight(needed, bindir):
    """Every program and file the selected codes need, checked before the first run."""
    problems = []
    if not os.access(TIME, os.X_OK):
        problems.append(f"{TIME} (GNU time, for the peak RSS) is missing: {DEPS_HINT}")
    for code in needed:
        if code in BINARIES:
            if not which(BINARIES[code]):
                problems.append(f"{code}: binary '{BINARIES[code]}' not found on PATH: {DEPS_HINT}")
            if not os.path.isfile(DECKS[code]):
                problems.append(f"{code}: deck {DECKS[code]} is missing")
        elif code == "quicksand":
            for prog in QS_PROGRAMS:
                if not os.access(os.path.join(bindir, prog), os.X_OK):
                    problems.append(f"quicksand: {os.path.join(bindir, prog)} not found: build with tools/build.sh "
                                    "(or leave quicksand out: --codes lammps,liggghts)")
            if not os.path.isfile(QUICKSAND_SCENE):
                problems.append(f"quicksand: scene {QUICKSAND_SCENE} not found (or leave quicksand out: "
                                "--codes lammps,liggghts)")
    if problems:
        raise Fatal("cannot start:\n  " + "\n  ".join(problems))


QS_PROGRAMS = ("coordinator", "dem_node")  # the scene launches dem_node, found beside the coordinator


def snapshot_quicksand(bindir, dest):
    """Copy the quicksand programs to dest so that every run of this invocation uses one build, even if
    build/bin is rebuilt meanwhile (a relink half-way makes runs fail). Returns (dest, {name: sha256})."""
    os.makedirs(dest, exist_ok=True)
    sums = {}
    for prog in QS_PROGRAMS:
        src = os.path.join(bindir, prog)
        if not os.access(src, os.X_OK):
            raise Fatal(f"quicksand: {src} not found: build with tools/build.sh")
        shutil.copy2(src, os.path.join(dest, prog))
        with open(os.path.join(dest, prog), "rb") as f:
            sums[prog] = hashlib.sha256(f.read()).hexdigest()
    p = subprocess.run([os.path.join(dest, "coordinator"), "--help"], capture_output=True)
    if p.returncode != 0:
        raise Fatal(f"quicksand: the copy of {bindir}/coordinator does not start (exit {p.returncode}); "
                    "was it being rebuilt? try again")
    return dest, sums


def git_commit():
    try:
        rev = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain"], capture_output=True, text=True).stdout
        return rev + ("+dirty" if dirty.strip() else "")
    except OSError:
        return None


def machine_info():
    info = {"host": os.uname().nodename, "cpus": os.cpu_count(), "loadavg_start": os.getloadavg()}
    try:
        with open("/proc/cpuinfo") as f:
            m = re.search(r"model name\s*:\s*(.*)", f.read())
        info["cpu"] = m.group(1) if m else None
    except OSError:
        pass
    try:
        q = subprocess.run(["dpkg-query", "-W", "-f", "${Package} ${Version}\n", "lammps", "liggghts", "time"],
                           capture_output=True, text=True)
        info["debian_packages"] = q.stdout.split("\n")[:-1]
    except OSError:
        pass
    info["pinned_cpu"] = PIN_CPU
    return info


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--codes", default=",".join(CODES), help="comma list of lammps, liggghts, quicksand (default all)")
    ap.add_argument("--sizes", default="10,22,37",
                    help="lattice sides n (N = n^3), from 10, 22, 37, 46 (default 10,22,37)")
    ap.add_argument("--reps", type=int, default=3, help="repetitions of each run (default 3)")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "build", "dem_bench"),
                    help="inputs, run folders and dem_bench.json (default build/dem_bench)")
    ap.add_argument("--check", dest="check", action="store_true", default=True,
                    help="protocol-A physics check against LAMMPS (default on)")
    ap.add_argument("--no-check", dest="check", action="store_false", help="skip the physics check")
    ap.add_argument("--check-only", action="store_true", help="run the physics check only, no benchmark")
    ap.add_argument("--check-sizes", default="10,22", help="lattice sides of the check (default 10,22)")
    ap.add_argument("--check-codes", default=None,
                    help="codes settled in the check; LAMMPS is the reference (default lammps, plus quicksand "
                         "if it is in --codes)")
    ap.add_argument("--check-tolerance", type=float, default=CHECK_TOLERANCE,
                    help=f"relative tolerance of the check (default {CHECK_TOLERANCE})")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds allowed per run (default 3600)")
    ap.add_argument("--beds", default=None, help="folder holding bed_<n>.txt.gz (default bench/dem_bed/beds, "
                                                 f"then {SHARED_BENCH}/beds)")
    ap.add_argument("--bindir", default=os.path.join(ROOT, "build", "bin"), help="quicksand binaries (default build/bin)")
    add_cpu_argument(ap)
    a = ap.parse_args(argv)
    parse_cpu(a.cpu)

    codes = parse_list(a.codes, "codes", CODES)
    sizes = parse_list(a.sizes, "sizes", sorted(SIZES), int)
    if a.check_only and not a.check:
        raise Fatal("--check-only and --no-check exclude each other")
    if a.check_only:
        sizes = []
    check_sizes = parse_list(a.check_sizes, "check-sizes", sorted(SIZES), int) if a.check else []
    if a.reps < 1:
        raise Fatal("--reps must be at least 1")
    check_codes = []
    if a.check:
        default = "lammps" + (",quicksand" if "quicksand" in codes else "")
        check_codes = parse_list(a.check_codes or default, "check-codes", CODES)
        if "lammps" not in check_codes:
            raise Fatal("--check-codes must include lammps (the reference of the check)")
        check_codes = ["lammps"] + [c for c in check_codes if c != "lammps"]
    preflight(sorted(set(codes) | set(check_codes)), a.bindir)

    workdir = os.path.abspath(a.workdir)
    inputs = os.path.join(workdir, "inputs")
    os.makedirs(inputs, exist_ok=True)
    json_path = os.path.join(workdir, "dem_bench.json")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    runsdir = os.path.join(workdir, "runs", stamp)
    report = {"benchmark": "DEM_BENCH v1", "complete": False, "started": datetime.datetime.now().isoformat(),
              "args": vars(a), "codes": codes, "sizes_n": sizes, "reps": a.reps, "quicksand_commit": git_commit(),
              "machine": machine_info(), "runs": [], "check_runs": []}
    write_json_atomic(json_path, report)

    qs_bindir = a.bindir
    if "quicksand" in codes or "quicksand" in check_codes:
        qs_bindir, report["quicksand_binaries_sha256"] = snapshot_quicksand(a.bindir, os.path.join(runsdir, "bin"))
        log(f"quicksand: runs use a copy of {a.bindir}/{{{','.join(QS_PROGRAMS)}}} in {qs_bindir}")

    # ---- inputs ----
    beds = {}
    for n in sizes:
        src = find_bed(n, a.beds)
        beds[n] = write_bed(n, src, inputs)
        log(f"bed n={n} N={n ** 3}: {src} -> {beds[n][1]}")
    inits = {n: write_init(n, inputs) for n in check_sizes}

    def run_one(code, n, protocol, untimed, timed, files, rundir):
        if code == "quicksand":
            return run_quicksand(n, protocol, untimed, timed, files[0], rundir, a.timeout, qs_bindir)
        return run_deck(code, n, protocol, untimed, timed, files[1], rundir, a.timeout)

    failures = 0
    # ---- benchmark, protocol B: repetitions outermost, codes alternating innermost ----
    total, k = a.reps * len(sizes) * len(codes), 0
    for rep in range(1, a.reps + 1):
        for n in sizes:
            for code in codes:
                k += 1
                rundir = os.path.join(runsdir, f"B_{code}_n{n}_rep{rep}")
                log(f"[{k}/{total}] {code} N={n ** 3} protocol B rep {rep}: {RELAX_STEPS} + {SIZES[n][1]} steps ...")
                r = run_one(code, n, "B", RELAX_STEPS, SIZES[n][1], beds[n], rundir)
                r["rep"] = rep
                report["runs"].append(r)
                write_json_atomic(json_path, report)
                if r["ok"]:
                    print(f"code={code} n={r['N']} pss={r['pss']:.0f}", flush=True)
                    log(f"    timed {r['loop_s']:.3f} s, Z {r['Z']:.3f}, peak RSS {fmt(r.get('peak_rss_bytes') and r['peak_rss_bytes'] / 2**20, '.1f')} MB, "
                        f"wall {r['wall_s']:.1f} s, CPU {fmt(r.get('cpu_percent'), 'd')}%, "
                        f"load before/after {r['loadavg_before']:.2f}/{r['loadavg_after']:.2f}")
                    ph = r.get("phases_s")
                    if ph and sum(ph.values()) > 0:
                        tot = sum(ph.values())
                        log("    step time (whole run): " + ", ".join(f"{k} {100 * v / tot:.0f}%" for k, v in ph.items()))
                    for w in r.get("warnings", []):
                        if not any(k.search(w) for k in KNOWN_WARNINGS):
                            log(f"    {w}")
                else:
                    failures += 1
                    log(f"    FAILED: {r['error']}")
    if sizes:
        report["summary"] = summarize(report["runs"], codes, sizes)
        print_summary(report["summary"], codes, sizes, a.reps)
        write_json_atomic(json_path, report)

    # ---- physics check, protocol A ----
    check_failed = False
    if a.check:
        print()
        crit = " and ".join(label for _, label, c in CHECK_CRITERIA if c)
        print(f"## physics check, protocol A (settled lattice) against LAMMPS: {crit} within {a.check_tolerance:.1%}")
        for n in check_sizes:
            for code in check_codes:
                nsettle = SIZES[n][0]
                rundir = os.path.join(runsdir, f"A_{code}_n{n}")
                log(f"check: {code} N={n ** 3} protocol A: {nsettle} + {CHECK_TIMED_STEPS} steps ...")
                r = run_one(code, n, "A", nsettle, CHECK_TIMED_STEPS, inits[n], rundir)
                report["check_runs"].append(r)
                write_json_atomic(json_path, report)
                if r["ok"]:
                    print(f"CHECK {code} n={r['N']}: height(max z + r) = {r['height_max_m']:.5e} m, "
                          f"2*mean(z) = {r['height_2mean_m']:.5e} m, Z = {r['Z']:.4f} "
                          f"(wall {r['wall_s']:.1f} s)", flush=True)
                else:
                    failures += 1
                    print(f"CHECK {code} n={n ** 3}: run FAILED: {r['error']}", flush=True)
        comps, check_failed = compare_check(report["check_runs"], a.check_tolerance)
        report["check"] = {"tolerance": a.check_tolerance, "reference": "lammps", "comparisons": comps,
                           "criteria": [q for q, _, c in CHECK_CRITERIA if c],
                           "passed": (not check_failed) if comps else None}
        names = {q: label for q, label, _ in CHECK_CRITERIA}
        for c in comps:
            if "rel" in c:
                print(f"{c['verdict']} {c['code']} n={c['N']} {names[c['quantity']]}: {c['value']:.5g} vs "
                      f"lammps {c['lammps']:.5g} ({c['rel']:.2%})")
            else:
                print(f"{c['verdict']} {c['code']} n={c['N']} {names[c['quantity']]}: {c['reason']}")
        if not comps:
            print("CHECK SKIPPED: no code to compare with LAMMPS (quicksand is not in --codes / --check-codes)")

    if qs_bindir != a.bindir:
        shutil.rmtree(qs_bindir, ignore_errors=True)  # about 60 MB; the sha256 stay in the JSON
    report["complete"] = True
    report["finished"] = datetime.datetime.now().isoformat()
    report["failed_runs"] = failures
    write_json_atomic(json_path, report)
    log(f"results: {json_path}")
    return 1 if failures or check_failed else 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except Fatal as e:
        print(f"dem_bench: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("dem_bench: interrupted (dem_bench.json keeps the finished runs, complete: false)", file=sys.stderr)
        sys.exit(1)
