#!/usr/bin/python3
"""OpenFOAM icoFoam reference run of the lid-driven cavity (64 x 64, Re = 100) for the CFD benchmark.

Copies Debian's icoFoam cavity tutorial (package openfoam-examples), changes the mesh to n x n x 1
cells, nu to U L / Re and the run control, runs blockMesh and icoFoam (one process), and reports
cell-steps per second (cells x time steps / wall seconds of icoFoam) and the centre-line velocities'
agreement with Ghia, Ghia & Shin (1982) (tests/data/ghia1982_re100.csv).

    python3 bench/cfd_bench/icofoam.py [workdir]        # default workdir: build/cfd_bench/icofoam
    from icofoam import run_icofoam; r = run_icofoam("/tmp/ico")   # returns a dict
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GHIA_CSV = os.path.join(REPO, "tests", "data", "ghia1982_re100.csv")
BOTELLA_CSV = os.path.join(REPO, "tests", "data", "botella_peyret1998_re100_extrema.csv")
FOAM_BASHRC = "/usr/share/openfoam/etc/bashrc"
TUTORIAL = "/usr/share/doc/openfoam-examples/examples/incompressible/icoFoam/cavity/cavity"
INSTALL_HINT = "install it with tools/cfd-bench-deps.sh (apt-get install openfoam openfoam-examples)"
L = 0.1      # the tutorial's cavity side (blockMeshDict: scale 0.1, unit square) [m]
U_LID = 1.0  # the tutorial's lid velocity (0/U, movingWall) [m/s]


def foam_env():
    """The environment after sourcing OpenFOAM's etc/bashrc (icoFoam needs WM_PROJECT_DIR etc.)."""
    if not os.path.isfile(FOAM_BASHRC) or shutil.which("icoFoam") is None:
        raise RuntimeError(f"OpenFOAM not found ({FOAM_BASHRC}, icoFoam); {INSTALL_HINT}")
    out = subprocess.run(["bash", "-c", f"source {FOAM_BASHRC} >/dev/null 2>&1; env -0"],
                         check=True, capture_output=True).stdout
    return dict(kv.split("=", 1) for kv in out.decode().split("\0") if "=" in kv)


def run_app(app, case, env):
    """Runs an OpenFOAM application on `case` (its log in case/log.<app>); returns (wall s, log)."""
    log = os.path.join(case, f"log.{app}")
    t0 = time.perf_counter()
    with open(log, "w") as f:
        p = subprocess.run([app, "-case", case], env=env, stdout=f, stderr=subprocess.STDOUT)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{app} failed (exit {p.returncode}); see {log}")
    return wall, open(log).read()


def set_entry(path, key, value):
    """Replace the value of a top-level 'key value;' dictionary entry."""
    text = open(path).read()
    new, n = re.subn(rf"(?m)^(\s*{key}\s+)[^;]*;", lambda m: f"{m.group(1)}{value};", text)
    if n != 1:
        raise RuntimeError(f"{path}: expected one '{key}' entry, found {n}")
    open(path, "w").write(new)


def setup_case(case, n, re_number, end_time, dt, write_interval):
    if not os.path.isdir(TUTORIAL):
        raise RuntimeError(f"icoFoam cavity tutorial not found at {TUTORIAL}; {INSTALL_HINT}")
    if os.path.exists(case):
        shutil.rmtree(case)
    shutil.copytree(TUTORIAL, case)
    bmd = os.path.join(case, "system", "blockMeshDict")
    text, k = re.subn(r"\(\s*20\s+20\s+1\s*\)", f"({n} {n} 1)", open(bmd).read())
    if k != 1:
        raise RuntimeError(f"{bmd}: cell counts (20 20 1) not found")
    open(bmd, "w").write(text)
    tp = os.path.join(case, "constant", "transportProperties")
    dims = re.search(r"(?m)^\s*nu\s+(\[[^\]]*\])?", open(tp).read()).group(1)  # keep a unit set
    set_entry(tp, "nu", f"{dims + ' ' if dims else ''}{U_LID * L / re_number:.10g}")
    cd = os.path.join(case, "system", "controlDict")
    for key, value in [("endTime", f"{end_time:.10g}"), ("deltaT", f"{dt:.10g}"),
                       ("writeControl", "runTime"), ("writeInterval", f"{write_interval:.10g}"),
                       ("timePrecision", "10"), ("writePrecision", "10")]:
        set_entry(cd, key, value)


def read_cell_vectors(path, ncells):
    """The internalField of an ASCII volVectorField file as an (ncells, 3) array."""
    text = open(path).read()
    m = re.search(r"internalField\s+nonuniform\s+List<vector>\s*(\d+)\s*\(", text)
    if not m or int(m.group(1)) != ncells:
        raise RuntimeError(f"{path}: no nonuniform internalField of {ncells} vectors")
    body = text[m.end():text.index("\n)", m.end())]
    vals = np.array([v.split() for v in re.findall(r"\(([^()]*)\)", body)], dtype=float)
    if vals.shape != (ncells, 3):
        raise RuntimeError(f"{path}: read {vals.shape} values, expected ({ncells}, 3)")
    return vals


def centre_lines(U, n):
    """u/U along x = L/2 and v/U along y = L/2 from cell values (x fastest, then y), with walls.

    n even: the line lies between cells n/2-1 and n/2, so linear interpolation = their mean."""
    u = U[:, 0].reshape(n, n) / U_LID  # [j, i]
    v = U[:, 1].reshape(n, n) / U_LID
    c = (np.arange(n) + 0.5) / n
    coord = np.concatenate([[0.0], c, [1.0]])
    if n % 2 == 0:
        u_mid = 0.5 * (u[:, n // 2 - 1] + u[:, n // 2])
        v_mid = 0.5 * (v[n // 2 - 1, :] + v[n // 2, :])
    else:
        u_mid, v_mid = u[:, n // 2], v[n // 2, :]
    u_line = np.concatenate([[0.0], u_mid, [1.0]])  # bottom wall 0, lid U
    v_line = np.concatenate([[0.0], v_mid, [0.0]])
    return coord, u_line, v_line


def load_ghia(path=GHIA_CSV):
    rows = [r.split(",") for r in open(path) if r.strip() and not r.startswith("#")][1:]
    out = {}
    for line, coord, vel in rows:
        out.setdefault(line, []).append((float(coord), float(vel)))
    return {k: np.array(v) for k, v in out.items()}


def ghia_errors(coord, u_line, v_line, ghia):
    """max abs and RMS error (fractions of U) at Ghia's interior points (walls excluded)."""
    res = {}
    for name, key, line in [("u", "u_vs_y", u_line), ("v", "v_vs_x", v_line)]:
        g = ghia[key]
        g = g[(g[:, 0] > 0) & (g[:, 0] < 1)]
        err = np.interp(g[:, 0], coord, line) - g[:, 1]
        res[f"ghia_max_err_{name}"] = float(np.max(np.abs(err)))
        res[f"ghia_rms_{name}"] = float(np.sqrt(np.mean(err ** 2)))
    return res


def cubic_interp(coord, line, xq):
    """4-point Lagrange interpolation of line(coord) at xq (stencil: the two points either side of
    xq, shifted inwards at the ends; the wall points are part of the data)."""
    xq = np.atleast_1d(np.asarray(xq, dtype=float))
    i = np.clip(np.searchsorted(coord, xq) - 1, 0, len(coord) - 2)
    s = np.clip(i - 1, 0, len(coord) - 4)
    idx = s[:, None] + np.arange(4)
    X, Y = coord[idx], line[idx]
    out = np.zeros(len(xq))
    for j in range(4):
        w = np.ones(len(xq))
        for m in range(4):
            if m != j:
                w *= (xq - X[:, m]) / (X[:, j] - X[:, m])
        out += w * Y[:, j]
    return out


DENSE = np.linspace(0.0, 1.0, 20001)


def extremes(coord, u_line, v_line):
    """u min and its y, v max and its x, v min and its x, from the cubic (5e-5 grid, then 1e-7)."""
    def ext(line, sign):
        x = DENSE
        for _ in range(2):  # then 1e-7 around the best point
            f = sign * cubic_interp(coord, line, x)
            i = int(np.argmin(f))
            best = (x[i], sign * f[i])  # sign = +-1
            x = np.linspace(x[max(i - 1, 0)], x[min(i + 1, len(x) - 1)], 1001)
        return best

    (yu, u), (xvx, vx), (xvn, vn) = ext(u_line, 1), ext(v_line, -1), ext(v_line, 1)
    return {"u_min": u, "y_u_min": yu, "v_max": vx, "x_v_max": xvx, "v_min": vn, "x_v_min": xvn}


def load_botella(path=BOTELLA_CSV):
    """The grid-converged extremes (Botella & Peyret 1998): {quantity: (coord, value)}."""
    rows = [r.strip().split(",") for r in open(path) if r.strip() and not r.startswith("#")][1:]
    return {q: (float(c), float(v)) for q, c, v in rows}


def botella_errors(coord, u_line, v_line, ref=None):
    """|extreme - Botella & Peyret| (fractions of U) of u_min, v_max, v_min, and the largest."""
    ref = ref or load_botella()
    ex = extremes(coord, u_line, v_line)
    res = {f"bp_err_{q}": abs(ex[q] - ref[q][1]) for q in ("u_min", "v_max", "v_min")}
    res["bp_max_err"] = max(res.values())
    return res


def run_icofoam(workdir=os.path.join(REPO, "build", "cfd_bench", "icofoam"), n=64, re_number=100.0,
                convective_times=50.0, courant=0.5, steady_check_times=10.0):
    """Runs the case in workdir (replaced); returns a dict of the figures printed by main().

    endTime = convective_times L/U; deltaT = courant dx/U; fields are written every
    steady_check_times L/U (a handful of writes of 4096 cells, negligible next to the solve), so
    that the last two writes show how steady the flow is (steady_change = max |change| of the
    centre-line velocities / U)."""
    env = foam_env()
    dx = L / n
    dt = courant * dx / U_LID
    end_time = convective_times * L / U_LID
    write_interval = min(steady_check_times * L / U_LID, end_time)
    case = os.path.abspath(workdir)
    setup_case(case, n, re_number, end_time, dt, write_interval)

    run_app("blockMesh", case, env)
    wall, log = run_app("icoFoam", case, env)
    steps = len(re.findall(r"(?m)^Time = ", log))
    co = [float(x) for x in re.findall(r"Courant Number mean: \S+ max: (\S+)", log)]
    exec_clock = re.findall(r"ExecutionTime = (\S+) s\s+ClockTime = (\S+) s", log)
    # cell-steps/s per write interval (from icoFoam's per-step ExecutionTime): the cost of a step
    # falls as the flow becomes steady and the linear solvers need fewer (finally 0) iterations
    t_exec = [(float(t), float(e)) for t, e in
              re.findall(r"(?m)^Time = (\S+)\s.*?ExecutionTime = (\S+) s", log, re.S)]
    window_rates, t_prev, e_prev, k_prev = [], 0.0, 0.0, 0
    for k, (t, e) in enumerate(t_exec, 1):
        if t >= t_prev + write_interval - 0.5 * dt:
            window_rates.append(n * n * (k - k_prev) / max(e - e_prev, 1e-9))
            t_prev, e_prev, k_prev = t, e, k
    ncells = n * n
    p_iters = sum(int(x) for x in re.findall(r"Solving for p,.*No Iterations (\d+)", log))

    def time_dirs():
        ds = []
        for d in os.listdir(case):
            try:
                ds.append((float(d), d))
            except ValueError:
                pass
        return [d for t, d in sorted(ds) if t > 0]

    dirs = time_dirs()
    coord, u_line, v_line = centre_lines(read_cell_vectors(os.path.join(case, dirs[-1], "U"), ncells), n)
    steady_change = float("nan")
    if len(dirs) >= 2:
        _, u0, v0 = centre_lines(read_cell_vectors(os.path.join(case, dirs[-2], "U"), ncells), n)
        steady_change = float(max(np.max(np.abs(u_line - u0)), np.max(np.abs(v_line - v0))))
    res = {"code": "icofoam", "cells": ncells, "steps": steps, "seconds": wall,
           "cell_steps_per_s": ncells * steps / wall}
    res.update(ghia_errors(coord, u_line, v_line, load_ghia()))
    res.update(botella_errors(coord, u_line, v_line))
    res.update({"nu": U_LID * L / re_number, "deltaT": dt, "endTime": end_time,
                "courant_nominal": U_LID * dt / dx, "courant_max": max(co) if co else float("nan"),
                "courant_max_last": co[-1] if co else float("nan"),
                "execution_time_s": float(exec_clock[-1][0]) if exec_clock else float("nan"),
                "clock_time_s": float(exec_clock[-1][1]) if exec_clock else float("nan"),
                "steady_change": steady_change, "window_L_over_U": write_interval * U_LID / L,
                "cell_steps_per_s_windows": window_rates,
                "p_iterations_per_step": p_iters / max(steps, 1),
                "steady_between": (dirs[-2] if len(dirs) >= 2 else None, dirs[-1]),
                "case": case})
    return res


def summary_line(r):
    keys = ["cells", "steps", "seconds", "cell_steps_per_s", "ghia_max_err_u", "ghia_max_err_v",
            "ghia_rms_u", "ghia_rms_v"]
    fmt = {"cells": "{}", "steps": "{}", "seconds": "{:.3f}", "cell_steps_per_s": "{:.4g}"}
    return "code=icofoam " + " ".join(f"{k}=" + fmt.get(k, "{:.4f}").format(r[k]) for k in keys)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("workdir", nargs="?", default=os.path.join(REPO, "build", "cfd_bench", "icofoam"))
    ap.add_argument("--n", type=int, default=64, help="cells per side (default 64)")
    ap.add_argument("--re", type=float, default=100.0, help="Reynolds number U L / nu (default 100)")
    ap.add_argument("--convective-times", type=float, default=50.0, help="endTime in L/U (default 50)")
    ap.add_argument("--courant", type=float, default=0.5, help="U deltaT / dx (default 0.5)")
    ap.add_argument("--write-every", type=float, default=10.0,
                    help="write interval in L/U, for the steady-state check (default 10)")
    a = ap.parse_args()
    try:
        r = run_icofoam(a.workdir, a.n, a.re, a.convective_times, a.courant, a.write_every)
    except RuntimeError as e:
        sys.exit(f"icofoam.py: {e}")
    print(f"# nu={r['nu']:.6g} deltaT={r['deltaT']:.6g} endTime={r['endTime']:.6g} "
          f"Co_nominal={r['courant_nominal']:.3f} Co_max={r['courant_max']:.3f} "
          f"p_iter/step={r['p_iterations_per_step']:.1f} ExecutionTime={r['execution_time_s']:.2f}s ClockTime={r['clock_time_s']:.0f}s "
          f"steady_change={r['steady_change']:.2e} (times {r['steady_between'][0]} -> "
          f"{r['steady_between'][1]}) case={r['case']}")
    print(f"# cell_steps_per_s per {r['window_L_over_U']:g} L/U window (from ExecutionTime): "
          + " ".join(f"{x:.3g}" for x in r["cell_steps_per_s_windows"]))
    print(summary_line(r))


if __name__ == "__main__":
    main()
