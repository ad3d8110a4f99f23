#!/usr/bin/python3
"""The coupled bench's bed in OpenFOAM's DPMFoam (Debian's openfoam v1912), for bench/coupled_bench.

Copies Debian's DPMFoam Goldschmidt tutorial (package openfoam-examples) into a work folder and
edits it there into bed.textproto's scene (the grains, the box, the grid, the water, the contact
and drag law; README.md says where DPMFoam cannot follow), runs blockMesh and DPMFoam (one
process), and reads back from DPMFoam's log the fluid steps, the DEM steps (its move-collide
sub-cycles) and the clock, and from its last write the grains' positions and velocities.

    python3 bench/coupled_bench/dpmfoam.py [workdir] [--end-time 0.02] [--delta-t 1e-3]
    from dpmfoam import run_dpmfoam; r = run_dpmfoam(scene, "/tmp/dpm")   # returns a dict
"""
import argparse
import gzip
import math
import os
import re
import shutil
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "cfd_bench"))
from icofoam import INSTALL_HINT, foam_env, run_app, set_entry  # noqa: E402  (the same OpenFOAM set-up)

TUTORIAL = "/usr/share/doc/openfoam-examples/examples/lagrangian/DPMFoam/Goldschmidt"


def tsuji_alpha(e):
    """OpenFOAM's pairSpringSliderDashpot damps with eta_n = alpha sqrt(m* k_n) delta^(1/4),
    k_n = 4/3 E* sqrt(R*) (Tsuji et al. 1992). dem_node's default (RestitutionMapping TSUJI) damps
    with 2 sqrt(5/6) |beta| sqrt(S_n m*), S_n = 2 E* sqrt(R* delta), beta = ln e / sqrt(ln^2 e + pi^2):
    the same force when alpha = sqrt(5) |beta|."""
    b = abs(math.log(e)) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)
    return math.sqrt(5.0) * b


def sub(path, pattern, repl, count=1, flags=re.S):
    """Replace `pattern` in a case file exactly `count` times (the tutorial changed if not)."""
    text = open(path).read()
    new, n = re.subn(pattern, repl, text, flags=flags)
    if n != count:
        raise RuntimeError(f"{path}: expected {count} match(es) of {pattern!r}, found {n}; "
                           "the tutorial changed, update dpmfoam.py")
    open(path, "w").write(new)


def patch_entry(path, patch, body):
    """Replace a patch's dictionary `patch { ... }` (no nested braces) in a field file."""
    sub(path, rf"(\n\s*{patch}\s*\n\s*)\{{[^{{}}]*\}}", lambda m: m.group(1) + "{\n" + body + "\n    }")


def write_positions(case, xyz):
    """constant/kinematicCloudPositions: the tutorial's header, then our grains (metres)."""
    src = gzip.open(os.path.join(TUTORIAL, "constant", "kinematicCloudPositions.gz"), "rt").read()
    head = src[:src.index("\n(\n") + 1]
    body = "\n".join(f"({x:.9g} {y:.9g} {z:.9g})" for x, y, z in xyz)
    path = os.path.join(case, "constant", "kinematicCloudPositions")
    open(path, "w").write(f"{head}{len(xyz)}\n(\n{body}\n)\n")
    gz = path + ".gz"
    if os.path.exists(gz):
        os.remove(gz)


def setup_case(case, s, end_time, delta_t):
    """The tutorial copied into `case` and edited into the scene `s` (a dict from coupled_bench)."""
    if not os.path.isdir(TUTORIAL):
        raise RuntimeError(f"DPMFoam Goldschmidt tutorial not found at {TUTORIAL}; {INSTALL_HINT}")
    if os.path.exists(case):
        shutil.rmtree(case)
    shutil.copytree(TUTORIAL, case)
    sysd, const, zero = (os.path.join(case, d) for d in ("system", "constant", "0"))
    # The mesh: the scene's box in mm, its cells; every face a wall but the top, which is open.
    lx, ly, lz = (1e3 * v for v in s["box_m"])
    verts = [(0, 0, 0), (lx, 0, 0), (lx, ly, 0), (0, ly, 0), (0, 0, lz), (lx, 0, lz), (lx, ly, lz), (0, ly, lz)]
    vtext = "vertices\n(\n" + "".join(f"    ({x:.9g} {y:.9g} {z:.9g})\n" for x, y, z in verts) + ");"
    bmd = os.path.join(sysd, "blockMeshDict")
    sub(bmd, r"vertices\s*\(.*?\n\);", lambda m: vtext)
    nx, ny, nz = s["cells"]
    sub(bmd, r"(\n\s*hex \(0 1 2 3 4 5 6 7\) )\(\s*2\s+30\s+90\s*\)", lambda m: f"{m.group(1)}({nx} {ny} {nz})")
    sub(bmd, r"(frontAndBack\s*\{\s*type\s+)symmetry;", r"\1wall;")
    # Fields: the tutorial's inlet (bottom) becomes a wall, its symmetry planes walls.
    p, u = os.path.join(zero, "p"), os.path.join(zero, "U.air")
    wall_p = "        type            fixedFluxPressure;\n        phi             phi.air;\n        value           $internalField;"
    patch_entry(p, "frontAndBack", wall_p)
    patch_entry(u, "frontAndBack", "        type            noSlip;")
    patch_entry(u, "bottom", "        type            noSlip;")
    # The fluid: water. The phase keeps the tutorial's name, air (its field files are named so).
    tp = os.path.join(const, "transportProperties")
    set_entry(tp, "rho.air", f"{s['fluid_density']:.10g}")
    set_entry(tp, "nu", f"{s['fluid_viscosity'] / s['fluid_density']:.10g}")
    # The grains, their contact law and their walls.
    kcp = os.path.join(const, "kinematicCloudProperties")
    text = open(kcp).read()
    alpha = tsuji_alpha(s["restitution"])
    text = re.sub(r"(\n\s*rho0\s+)[^;]*;", rf"\g<1>{s['density']:.10g};", text)
    text = re.sub(r"(\n\s*youngsModulus\s+)[^;]*;", rf"\g<1>{s['youngs_modulus']:.10g};", text)
    text = re.sub(r"(\n\s*poissonsRatio\s+)[^;]*;", rf"\g<1>{s['poisson_ratio']:.10g};", text)
    text = re.sub(r"(\n\s*alpha\s+)[^;]*;", rf"\g<1>{alpha:.10g};", text)
    text = re.sub(r"(\n\s*mu\s+)[^;]*;", rf"\g<1>{s['friction']:.10g};", text)
    text = re.sub(r"(\n\s*e\s+)[^;]*;", rf"\g<1>{s['restitution']:.10g};", text)
    text = re.sub(r"(\n\s*value\s+)0\.0025;", rf"\g<1>{s['diameter']:.10g};", text)
    text = re.sub(r"(\n\s*maxInteractionDistance\s+)[^;]*;", rf"\g<1>{s['diameter']:.10g};", text)
    for key, n in [("rho0", 1), ("youngsModulus", 2), ("poissonsRatio", 2), ("alpha", 2), ("mu", 7),
                   ("maxInteractionDistance", 1)]:
        if len(re.findall(rf"\n\s*{key}\s+[^;]*;", text)) != n:
            raise RuntimeError(f"{kcp}: expected {n} '{key}' entries; the tutorial changed, update dpmfoam.py")
    if "ErgunWenYuDrag" not in text or "pairSpringSliderDashpot" not in text:
        raise RuntimeError(f"{kcp}: no ErgunWenYuDrag or pairSpringSliderDashpot; the tutorial changed")
    open(kcp, "w").write(text)
    write_positions(case, s["positions_m"])
    cd = os.path.join(sysd, "controlDict")
    for key, value in [("endTime", f"{end_time:.10g}"), ("deltaT", f"{delta_t:.10g}"),
                       ("writeControl", "runTime"), ("writeInterval", f"{end_time:.10g}"),
                       ("writeFormat", "ascii"), ("writePrecision", "10"), ("timePrecision", "10")]:
        set_entry(cd, key, value)


def read_list(path, kind):
    """An ASCII lagrangian field: 'positions' (v1706 format: (x y z) celli per line) or a vector field."""
    text = open(path).read()
    m = re.search(r"\n(\d+)\s*\n\(\n", text)
    if not m:
        raise RuntimeError(f"{path}: no ASCII list (write the case with writeFormat ascii)")
    n = int(m.group(1))
    rows = re.findall(r"\(([-0-9.eE+]+) ([-0-9.eE+]+) ([-0-9.eE+]+)\)", text[m.end():])
    a = np.array(rows[:n], dtype=float)
    if a.shape != (n, 3):
        raise RuntimeError(f"{path}: read {a.shape} {kind}, expected ({n}, 3)")
    return a


def run_case(case):
    """blockMesh and DPMFoam in `case`; the counts and the clock from DPMFoam's log."""
    env = foam_env()
    run_app("blockMesh", case, env)
    wall, log = run_app("DPMFoam", case, env)
    steps = len(re.findall(r"(?m)^Time = ", log))
    # DPMFoam prints "N move-collide subCycles" in a step it sub-cycles (N > 1); else one DEM step.
    sub_cycles = [int(x) for x in re.findall(r"(?m)^\s*(\d+) move-collide subCycles", log)]
    parcels = [int(x) for x in re.findall(r"Current number of parcels\s*=\s*(\d+)", log)]
    clock = [float(x) for x in re.findall(r"ExecutionTime = (\S+) s", log)]
    if not parcels:
        raise RuntimeError(f"DPMFoam reported no cloud; see {case}/log.DPMFoam")
    dem_steps = steps - len(sub_cycles) + sum(sub_cycles)
    return {"particles": parcels[-1], "cfd_steps": steps, "dem_steps": dem_steps,
            "sub_cycles_max": max(sub_cycles, default=1), "wall_s": wall,
            "execution_time_s": clock[-1] if clock else float("nan"),
            "pss": parcels[-1] * dem_steps / wall, "pss_fluid_steps": parcels[-1] * steps / wall, "case": case}


def run_dpmfoam(s, workdir, end_time, delta_t):
    """Runs the scene `s` in DPMFoam for end_time s of fluid steps delta_t; returns a dict."""
    case = os.path.abspath(workdir)
    setup_case(case, s, end_time, delta_t)
    r = run_case(case)
    last = sorted((float(d), d) for d in os.listdir(case) if re.fullmatch(r"[0-9.eE+-]+", d) and float(d) > 0)
    if not last:
        raise RuntimeError(f"DPMFoam wrote no time; see {case}/log.DPMFoam")
    cloud = os.path.join(case, last[-1][1], "lagrangian", "kinematicCloud")
    r.update({"code": "dpmfoam", "end_time_s": float(last[-1][1]),
              "positions_m": read_list(os.path.join(cloud, "positions"), "positions"),
              "velocities_m_per_s": read_list(os.path.join(cloud, "U"), "velocities")})
    return r


def run_goldschmidt(workdir, end_time):
    """The anchor: the Goldschmidt tutorial as shipped (24 750 grains of 2.5 mm fluidised by air,
    2 x 30 x 90 cells, fluid steps of 2e-5 s), run for end_time s and written once at the end."""
    if not os.path.isdir(TUTORIAL):
        raise RuntimeError(f"DPMFoam Goldschmidt tutorial not found at {TUTORIAL}; {INSTALL_HINT}")
    case = os.path.abspath(workdir)
    if os.path.exists(case):
        shutil.rmtree(case)
    shutil.copytree(TUTORIAL, case)
    cd = os.path.join(case, "system", "controlDict")
    for key, value in [("endTime", f"{end_time:.10g}"), ("writeInterval", f"{end_time:.10g}")]:
        set_entry(cd, key, value)
    r = run_case(case)
    r["code"] = "goldschmidt"
    return r


def main():
    from coupled_bench import load_scene  # noqa: E402  (the scene's numbers, from bed.textproto)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("workdir", nargs="?", default="/tmp/coupled_bench_dpmfoam")
    ap.add_argument("--end-time", type=float, default=0.005)
    ap.add_argument("--delta-t", type=float, default=1e-3)
    a = ap.parse_args()
    r = run_dpmfoam(load_scene(), a.workdir, a.end_time, a.delta_t)
    print({k: v for k, v in r.items() if not isinstance(v, np.ndarray)})


if __name__ == "__main__":
    main()
