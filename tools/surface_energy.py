#!/usr/bin/python3
"""No grain gains energy crossing the water surface (issue #17; docs/sandpile.md, "What is measured").

For the grains a wet scene traces (dem.output.trace: dem/trace_<id>.csv, one row a window with
dem.output.probe_every_s 0) and the fluid cells it probes (cfd.output.lines through the cell centres
of the columns about the stream: cfd/line_*.csv, one block a window with cfd.output.probe_every_s 0),
this follows each grain's mechanical energy through its free fall from its last contact above the
surface to its first contact below it, and finds the largest rise.

The energy is the one dem_node's equation of motion lets only the drag change in still fluid
(docs/coupling.md §1-2; MODEL_B laws, static buoyancy with the mixture density at the grain):

    (m + C_m rho V) dv/dt = (m - rho V) g + beta (u - v)        (u = 0: still fluid)

so that, with rho = rho(x, t) the mixture density dem_node interpolates at the grain (trilinear
between cell centres of the window's fields, rho = alpha rho_w + (1 - alpha) rho_a),

    E = 1/2 m v^2 + m Psi,   dPsi = g (m - rho V) / (m + C_m rho V) dz   along the grain's path,
    dE/dt = m beta (u - v).v / (m + C_m rho V)   <= 0 where |u| <= |v|.

With C_m = 0 (the sandpile scenes) E = 1/2 m v^2 + m g z - V g int rho dz: the kinetic energy, the
weight's potential and buoyancy's potential with the model's own water-air profile (water below the
surface, air above, blended over the surface cell as dem_node blends it). With C_m > 0 the kinetic
term stays 1/2 m v^2: dem_node's added mass C_m rho V (du/dt - dv/dt) has no -d(C_m rho V)/dt (v - u)
term, so v is continuous where the added mass jumps at the surface and 1/2 (m + C_m rho V) v^2 would
rise there by 1/2 C_m (rho_w - rho_a) V v^2 with no force doing work (docs/sandpile.md).

Psi is integrated window by window along the chord between two trace samples with the fields of that
window (the fluid node's state at the window's end, which is what the DEM node gets in the serial
explicit scheme): Gauss-Legendre on the pieces between the cell-centre planes, exact for the
trilinear interpolant when C_m = 0.

Contacts are excluded: a sample is free when its force (trace columns fx, fy, fz: gravity and the
contacts; the fluid's forces are not in it) is the weight m g alone, and a window is free when both
its samples are and the angular velocity did not change across it (only a contact's torque changes
w: a collision shorter than the window leaves no force at either sample but turns the grain). A
grain's checked segment is the run of free windows around its surface crossing (the first window in
which the water fraction at the grain passes 1/2); a window whose cells were not probed also ends it.

The tolerance: the drag can do positive work only where the fluid is faster than the grain
(beta (u - v).v <= beta |v| (|u| - |v|)). Its largest such work over the segment is bounded from the
probed fluid velocity at the grain (the trapezoid of max(0, beta (u - v).v) over each window, beta
from the scene's law at the grain's porosity, density, viscosity and slip; with C_m > 0 also of
max(0, C_m rho V du/dt.v), du/dt from two windows' probes) and allowed; beyond it a
rise of NUMERICAL_TOLERANCE of the kinetic energy at entry (the last sample above the surface) is
allowed for the integration (see the constant).

    tools/surface_energy.py out/sandpile/smoke_wet                 # the per-grain table of a run
    tools/surface_energy.py RUN --contacts force                    # contacts from the force alone: fails
    tools/surface_energy.py RUN --buoyancy none                     # buoyancy's potential left out
    tools/surface_energy.py --blocks configs/sandpile/wet.textproto --traces 40   # scene blocks
"""

from __future__ import annotations

import argparse
import glob
import math
import os
import sys

# A rise of E of more than this fraction of the grain's kinetic energy at entry, beyond the fluid's
# possible work, fails the check. What the reconstruction itself can make up is far smaller: the chord
# integral is exact for the interpolated density (C_m = 0); the grain's path leaves the chord by at
# most g dt^2 / 8 = 1.1e-5 m in a 3 ms window, where the density changes by <= 1.1 kg/m^3 (its
# gradient is at most (rho_w - rho_a) / 10 mm), <= 1e-7 of the entry energy; velocity Verlet's
# energy error in the buoyancy ramp (stiffness V g d(rho)/dz, omega dt ~ 6e-4 at the 3e-5 s step) is
# ~ (omega dt)^2 ~ 3e-7 of it. 1e-3 is over 1000 times those, and below the rises that collisions
# between two samples gave 11 grains of the wet smoke (2e-3 to 0.13, seen with --contacts force).
NUMERICAL_TOLERANCE = 1e-3

# A free sample's force is the weight m g: the trace's m g against the grain's rho_s V g, to rounding.
FORCE_REL_TOLERANCE = 1e-9

# Gauss-Legendre nodes and weights on [0, 1], 3 points (exact to degree 5).
_GL = [(0.5 - 0.5 * math.sqrt(0.6), 5 / 18), (0.5, 8 / 18), (0.5 + 0.5 * math.sqrt(0.6), 5 / 18)]


class EnergyError(Exception):
    pass


# The scene's numbers come from tools/sandpile_study.py (fluid_setup): the grid ("origin", "n",
# "size"), the phases ("rho_w", "rho_a", "mu_w", "mu_a"), the grains' "rho_s", "g", "cm" (C_m), the
# drag "law", "window_s" and the insertion's "count".


# ---- the drag law (closures/src/drag/), for the fluid's possible work -----------------------------


def di_felice_beta(d, eps, rho, mu, slip):
    """beta of closures/src/drag/di_felice_drag.cpp (MODEL_B): (pi/8) rho d^2 Cd|w| eps^(1 - chi)."""
    re = eps * rho * d * slip / mu
    chi = 3.7 - 0.65 * math.exp(-(1.5 - math.log10(re)) ** 2 / 2) if re > 0 else 3.7
    cd_speed = 0.3969 * slip + 6.048 * math.sqrt(slip * mu / (rho * d * eps)) + 23.04 * mu / (rho * d * eps)
    return math.pi / 8 * rho * d * d * cd_speed * eps ** (1.0 - chi)


LAWS = {"di_felice": di_felice_beta}


# ---- the fluid's cells, as the DEM node interpolates them -----------------------------------------


class FluidCells:
    """The probed cells' water fraction, porosity and velocity, by window (cfd/line_*.csv: each
    point's value is its cell's), and dem_node's trilinear interpolation of them
    (closures/include/quicksand/closures/cell_fields.hpp: between cell centres, constant beyond the
    outer ones)."""

    def __init__(self, run_dir: str, setup: dict):
        self.o, self.n = setup["origin"], setup["n"]
        self.h = [setup["size"][d] / self.n[d] for d in range(3)]
        self.win = setup["window_s"]
        self.cells: dict = {}  # window -> {(i, j, k): (alpha, eps, ux, uy, uz)}
        files = sorted(glob.glob(os.path.join(run_dir, "cfd", "line_*.csv")))
        if not files:
            raise EnergyError(f"{run_dir}/cfd: no line_*.csv (the scene probes no fluid cells: cfd.output.lines)")
        for path in files:
            with open(path) as f:
                head = f.readline().strip().split(",")
                col = {k: head.index(k) for k in ("t", "x", "y", "z", "eps", "alpha", "ux", "uy", "uz")}
                for line in f:
                    r = line.split(",")
                    if len(r) < len(head):
                        continue
                    w = round(float(r[col["t"]]) / self.win)
                    ijk = tuple(min(self.n[d] - 1, max(0, int(math.floor((float(r[col["xyz"[d]]]) - self.o[d]) / self.h[d]))))
                                for d in range(3))
                    self.cells.setdefault(w, {})[ijk] = tuple(float(r[col[k]]) for k in ("alpha", "eps", "ux", "uy", "uz"))

    def _corners(self, x):
        axes = []
        for d in range(3):
            q = (x[d] - self.o[d]) / self.h[d] - 0.5
            n = self.n[d]
            if n == 1 or not q > 0:
                axes.append((0, 0, 0.0))
            elif q >= n - 1:
                axes.append((n - 1, n - 1, 0.0))
            else:
                i0 = int(q)
                axes.append((i0, i0 + 1, q - i0))
        return axes

    def sample(self, w: int, x):
        """(alpha, eps, (ux, uy, uz)) at x with window w's fields, or None where a cell it needs was
        not probed."""
        cells = self.cells.get(w)
        if cells is None:
            return None
        axes = self._corners(x)
        acc = [0.0] * 5
        for c in range(8):
            wt, ijk = 1.0, []
            for d in range(3):
                b = (c >> d) & 1
                i0, i1, w1 = axes[d]
                wt *= w1 if b else 1 - w1
                ijk.append(i1 if b else i0)
            if wt == 0:
                continue
            v = cells.get(tuple(ijk))
            if v is None:
                return None
            for k in range(5):
                acc[k] += wt * v[k]
        return acc[0], acc[1], (acc[2], acc[3], acc[4])

    def breaks(self, x0, x1):
        """The chord's parameters s in (0, 1) where it crosses a plane of cell centres (where the
        interpolant's polynomial pieces meet)."""
        out = []
        for d in range(3):
            q0 = (x0[d] - self.o[d]) / self.h[d] - 0.5
            q1 = (x1[d] - self.o[d]) / self.h[d] - 0.5
            if q1 == q0:
                continue
            lo, hi = sorted((q0, q1))
            for k in range(max(0, math.floor(lo) + 1), min(self.n[d] - 1, math.ceil(hi) - 1) + 1):
                out.append((k - q0) / (q1 - q0))
        return sorted(s for s in out if 0 < s < 1)


# ---- the traces -----------------------------------------------------------------------------------


def read_trace(path: str) -> list:
    with open(path) as f:
        head = f.readline().strip().split(",")
        if head[:13] != ["t", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz"]:
            raise EnergyError(f"{path}: not a dem_node trace (header {head})")
        return [[float(v) for v in line.split(",")] for line in f if line.strip()]


def trace_files(run_dir: str) -> dict:
    out = {}
    for p in glob.glob(os.path.join(run_dir, "dem", "trace_*.csv")):
        try:
            out[int(os.path.basename(p)[6:-4])] = p
        except ValueError:
            pass
    return dict(sorted(out.items()))


# ---- one grain ------------------------------------------------------------------------------------


def grain_energy(rows: list, radius: float, setup: dict, fluid: FluidCells, buoyancy: str = "model",
                 contacts: str = "exclude", kinetic: str = "model") -> dict:
    """The check for one traced grain. buoyancy: "model" (the model's density at the grain: the
    check), "none" (buoyancy's potential left out), "water" (the water's density everywhere, as if
    the air were water); contacts: "exclude" (the check), "force" (windows judged by the force at
    their two samples alone), "keep" (no window excluded); kinetic: "model" (1/2 m v^2 with the
    potential of the reduced gravity: the check) or "added_mass" (1/2 (m + C_m rho V) v^2 with the
    potential (m - rho V) g z). The others than the check's are wrong definitions, for showing what the
    check sees."""
    g, rho_w, rho_a, cm = setup["g"], setup["rho_w"], setup["rho_a"], setup["cm"]
    vol = 4.0 / 3.0 * math.pi * radius ** 3
    m = setup["rho_s"] * vol
    d = 2 * radius
    beta_of = LAWS.get(setup["law"])
    if beta_of is None:
        raise EnergyError(f"drag law '{setup['law']}': the fluid's possible work is computed for {sorted(LAWS)} only")
    win = setup["window_s"]
    wins = [round(r[0] / win) for r in rows]
    n = len(rows)

    def density(alpha):
        if buoyancy == "none":
            return 0.0
        if buoyancy == "water":
            return rho_w
        return alpha * rho_w + (1 - alpha) * rho_a

    # Free samples (the force is the weight alone) and free windows (and w unchanged across it).
    mg = m * g
    free_s = [abs(r[10]) <= FORCE_REL_TOLERANCE * mg and abs(r[11]) <= FORCE_REL_TOLERANCE * mg
              and abs(r[12] + mg) <= FORCE_REL_TOLERANCE * mg for r in rows]
    free_w = [False] + [free_s[k - 1] and free_s[k] and (contacts == "force" or rows[k - 1][7:10] == rows[k][7:10])
                        for k in range(1, n)]
    if contacts == "keep":
        free_w = [False] + [True] * (n - 1)

    # The water fraction at the grain at each sample (the fields of the window it ends).
    alpha = []
    for k in range(n):
        s = fluid.sample(wins[k], rows[k][1:4])
        alpha.append(None if s is None else s[0])
    cross = next((k for k in range(1, n) if alpha[k - 1] is not None and alpha[k] is not None
                  and alpha[k - 1] < 0.5 <= alpha[k]), None)
    res = {"radius_m": radius}
    if cross is None:
        res["status"] = "no crossing" if any(a is not None for a in alpha) else "never in the probed cells"
        return res
    res["entry_t_s"] = rows[cross - 1][0]
    res["entry_z_m"] = rows[cross - 1][3]
    v_in = math.sqrt(sum(c * c for c in rows[cross - 1][4:7]))
    ke_in = 0.5 * m * v_in * v_in
    res["entry_speed_m_per_s"] = v_in
    res["entry_kinetic_j"] = ke_in

    # The window's chord integral of m dPsi = g (m - rho V) m / (m + C_m rho V) dz (J), and the
    # fluid's possible work: the trapezoid of the positive parts of the drag's and the added mass's
    # power at its two samples.
    def window(k):
        x0, x1 = rows[k - 1][1:4], rows[k][1:4]
        pts = [0.0] + fluid.breaks(x0, x1) + [1.0]
        psi = 0.0
        for a, b in zip(pts, pts[1:]):
            for s, wq in _GL:
                t = a + (b - a) * s
                smp = fluid.sample(wins[k], [x0[c] + t * (x1[c] - x0[c]) for c in range(3)])
                if smp is None:
                    return None
                rho = density(smp[0])
                psi += wq * (b - a) * g * (m - rho * vol) * (m / (m + cm * rho * vol) if kinetic == "model" else 1.0)
        psi *= x1[2] - x0[2]
        # The fluid acceleration dem_node's added mass uses over the window: the change of the fluid
        # velocity at the grain's position at the window's start between the last fields and these.
        acc = (0.0, 0.0, 0.0)
        if cm > 0:
            before = fluid.sample(wins[k] - 1, x0)
            now = fluid.sample(wins[k], x0)
            if before is None or now is None:
                return None
            acc = tuple((now[2][c] - before[2][c]) / win for c in range(3))
        power = []
        for x, v in ((x0, rows[k - 1][4:7]), (x1, rows[k][4:7])):
            smp = fluid.sample(wins[k], x)
            if smp is None:
                return None
            a_, eps, u = smp
            rho = a_ * rho_w + (1 - a_) * rho_a
            slip = [u[c] - v[c] for c in range(3)]
            w = math.sqrt(sum(c * c for c in slip))
            beta = beta_of(d, eps, rho, a_ * setup["mu_w"] + (1 - a_) * setup["mu_a"], w) if w > 0 else 0.0
            p_drag = beta * sum(slip[c] * v[c] for c in range(3))
            p_am = cm * rho * vol * sum(acc[c] * v[c] for c in range(3))
            power.append((max(0.0, p_drag) + max(0.0, p_am)) * m / (m + cm * rho * vol))
        return psi, 0.5 * (rows[k][0] - rows[k - 1][0]) * (power[0] + power[1])

    if not free_w[cross]:
        res["status"] = "in contact at the surface"
        return res
    lo = cross
    while lo - 1 >= 1 and free_w[lo - 1]:
        lo -= 1
    lo -= 1  # the segment's first sample
    hi = cross
    while hi + 1 < n and free_w[hi + 1]:
        hi += 1
    # Energies along the segment; a window whose cells were not probed ends it.
    def kin(k):
        m_k = m if kinetic == "model" or alpha[k] is None else m + cm * density(alpha[k]) * vol
        return 0.5 * m_k * sum(c * c for c in rows[k][4:7])

    E, allow = [kin(lo)], [0.0]
    ends = "contact" if hi + 1 < n else "end of run"
    for k in range(lo + 1, hi + 1):
        wk = window(k)
        if wk is None:
            if k <= cross:  # the part above the surface that was probed is kept; restart after it
                E, allow, lo = [kin(k)], [0.0], k
                continue
            hi, ends = k - 1, "unprobed cells"
            break
        psi, a_k = wk
        E.append(E[-1] + kin(k) - kin(k - 1) + psi)
        allow.append(allow[-1] + a_k)
    if hi <= cross - 1 or lo >= cross:
        res["status"] = "unprobed cells at the surface"
        return res
    # The largest rise E_j - E_i (i < j), and the fluid's possible work over the whole segment.
    rise, lowest, at = -math.inf, E[0], None
    for j in range(1, len(E)):
        if E[j] - lowest > rise:
            rise, at = E[j] - lowest, j
        lowest = min(lowest, E[j])
    c = cross - lo  # index of the first sample below the surface in E
    res.update({
        "status": "checked",
        "segment_from_z_m": rows[lo][3], "segment_to_z_m": rows[hi][3],
        "segment_from_t_s": rows[lo][0], "segment_to_t_s": rows[hi][0],
        "segment_windows": hi - lo, "windows_above": c - 1, "windows_below": hi - cross,
        "segment_ends": ends,
        "gain_over_entry": rise / ke_in,
        "gain_at_t_s": rows[lo + at][0],
        "crossing_change_over_entry": (E[c] - E[c - 1]) / ke_in,
        "segment_change_over_entry": (E[-1] - E[0]) / ke_in,
        "fluid_work_bound_over_entry": allow[-1] / ke_in,
        "exit_speed_m_per_s": math.sqrt(sum(x * x for x in rows[hi][4:7])),
    })
    res["tolerance_over_entry"] = NUMERICAL_TOLERANCE + res["fluid_work_bound_over_entry"]
    res["passes"] = res["gain_over_entry"] <= res["tolerance_over_entry"]
    return res


# ---- a run ----------------------------------------------------------------------------------------


def measure(run_dir: str, setup: dict, radii: dict, buoyancy: str = "model", contacts: str = "exclude",
            kinetic: str = "model") -> dict:
    """The check over every traced grain of a run; setup: the scene's numbers
    (sandpile_study.fluid_setup); radii: id -> radius (the particles file)."""
    traces = trace_files(run_dir)
    if not traces:
        raise EnergyError(f"{run_dir}/dem: no trace_*.csv (the scene traces no grain: dem.output.trace)")
    fluid = FluidCells(run_dir, setup)
    grains = {}
    for gid, path in traces.items():
        if gid not in radii:
            grains[gid] = {"status": "no such grain"}
            continue
        grains[gid] = grain_energy(read_trace(path), radii[gid], setup, fluid, buoyancy, contacts, kinetic)
    checked = {k: r for k, r in grains.items() if r["status"] == "checked"}
    statuses: dict = {}
    for r in grains.values():
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    out = {"buoyancy": buoyancy, "contacts": contacts, "kinetic": kinetic, "grains_traced": len(grains),
           "grains_checked": len(checked), "statuses": statuses, "added_mass_coefficient": setup["cm"],
           "numerical_tolerance": NUMERICAL_TOLERANCE, "grains": grains}
    if checked:
        worst = max(checked, key=lambda k: checked[k]["gain_over_entry"])
        out.update({
            "gain_max": checked[worst]["gain_over_entry"], "gain_max_grain": worst,
            "crossing_change_max": max(r["crossing_change_over_entry"] for r in checked.values()),
            "fluid_work_bound_max": max(r["fluid_work_bound_over_entry"] for r in checked.values()),
            "failing_grains": sorted(k for k, r in checked.items() if not r["passes"]),
        })
        out["passes"] = not out["failing_grains"]
    return out


def table(res: dict) -> str:
    lines = ["| grain | entry t (s) | entry v (m/s) | free fall z (mm) | windows above/below | ends | "
             "largest rise / KE_in | at the crossing | over the fall | fluid bound | exit v (m/s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for gid, r in res["grains"].items():
        if r["status"] != "checked":
            lines.append(f"| {gid} | {r['status']} | | | | | | | | | |")
            continue
        lines.append(
            f"| {gid} | {r['entry_t_s']:.3f} | {r['entry_speed_m_per_s']:.3f} | "
            f"{r['segment_from_z_m'] * 1e3:.1f} → {r['segment_to_z_m'] * 1e3:.1f} | {r['windows_above']}/{r['windows_below']} | "
            f"{r['segment_ends']} | {r['gain_over_entry']:+.2e}{'' if r['passes'] else ' FAIL'} | "
            f"{r['crossing_change_over_entry']:+.3f} | {r['segment_change_over_entry']:+.3f} | "
            f"{r['fluid_work_bound_over_entry']:.1e} | {r['exit_speed_m_per_s']:.3f} |")
    return "\n".join(lines)


# ---- the scene blocks -----------------------------------------------------------------------------


def scene_blocks(setup: dict, traces: int, columns: int, z_top: float) -> str:
    """The dem.output.trace and cfd.output.lines blocks that let a wet scene report the check: `traces`
    ids spread evenly over the insertion's count (ids count from 1), and a vertical line through the
    cell centres of each of the columns x columns columns about the grid's centre, from the bottom
    layer to the one holding z_top."""
    count = setup["count"]
    ids = [round(count * (k + 1) / traces) for k in range(traces)]
    o, nn, size = setup["origin"], setup["n"], setup["size"]
    h = [size[d] / nn[d] for d in range(3)]
    centre = [(nn[d] - columns) // 2 for d in range(2)]
    top = min(nn[2] - 1, int((z_top - o[2]) // h[2]))
    dem = "    " + "\n    ".join(" ".join(f"trace {{ id: {i} }}" for i in ids[r:r + 6]) for r in range(0, len(ids), 6))

    def c(d, i):
        return f"{o[d] + (i + 0.5) * h[d]:.6g}"

    lines = []
    for i in range(centre[0], centre[0] + columns):
        for j in range(centre[1], centre[1] + columns):
            lines.append(f'    lines {{ name: "e{i}_{j}" from_m {{ x: {c(0, i)} y: {c(1, j)} z: {c(2, 0)} }} '
                         f'to_m {{ x: {c(0, i)} y: {c(1, j)} z: {c(2, top)} }} points: {top + 1} }}')
    return "dem.output:\n" + dem + "\ncfd.output:\n" + "\n".join(lines)


def main(argv=None) -> int:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import heap_study  # noqa: E402  (the vtp reader)
    import sandpile_study  # noqa: E402  (the scene reader)

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", nargs="?", help="a wet run's folder (scene.textproto, dem/trace_*.csv, cfd/line_*.csv)")
    ap.add_argument("--buoyancy", choices=("model", "none", "water"), default="model",
                    help="buoyancy's potential: the model's density at the grain (the check), none, or water's everywhere")
    ap.add_argument("--contacts", choices=("exclude", "force", "keep"), default="exclude",
                    help="contact windows: excluded (the check), judged by the samples' force alone, or kept")
    ap.add_argument("--kinetic", choices=("model", "added_mass"), default="model",
                    help="the kinetic term: 1/2 m v^2 (the check) or 1/2 (m + C_m rho V) v^2")
    ap.add_argument("--blocks", metavar="SCENE", help="print the trace and line blocks for SCENE and exit")
    ap.add_argument("--traces", type=int, default=40, help="with --blocks: how many grains to trace (40)")
    ap.add_argument("--columns", type=int, default=4, help="with --blocks: columns x columns probed columns (4)")
    ap.add_argument("--z-top", type=float, default=None,
                    help="with --blocks: the highest probed height, m (default: a cell above the orifice)")
    a = ap.parse_args(argv)
    try:
        if a.blocks:
            scene = sandpile_study.parse_textproto(open(a.blocks).read())
            setup = sandpile_study.fluid_setup(scene)
            z_top = a.z_top if a.z_top is not None else \
                sandpile_study.scene_geometry(scene)["orifice_z_m"] + setup["size"][2] / setup["n"][2]
            print(scene_blocks(setup, a.traces, a.columns, z_top))
            return 0
        if not a.run_dir:
            ap.error("give a run folder or --blocks SCENE")
        scene = sandpile_study.parse_textproto(open(os.path.join(a.run_dir, "scene.textproto")).read())
        vtp = heap_study.read_vtp(heap_study.last_particles_file(a.run_dir), need=("Points", "radius", "id"))
        res = measure(a.run_dir, sandpile_study.fluid_setup(scene), dict(zip(vtp["id"], vtp["radius"])), a.buoyancy, a.contacts, a.kinetic)
    except (EnergyError, heap_study.StudyError, OSError) as e:
        print(f"[surface_energy] error: {e}", file=sys.stderr)
        return 2
    print(table(res))
    print(f"\n{res['grains_checked']} of {res['grains_traced']} traced grains checked ({res['statuses']}); "
          f"buoyancy {res['buoyancy']}, contacts {res['contacts']}, kinetic {res['kinetic']}, C_m {res['added_mass_coefficient']:g}")
    if res["grains_checked"]:
        print(f"largest rise {res['gain_max']:+.3e} of the entry energy (grain {res['gain_max_grain']}); at the "
              f"crossing {res['crossing_change_max']:+.3e}; fluid bound up to {res['fluid_work_bound_max']:.2e}; "
              f"failing: {res['failing_grains'] or 'none'}")
        return 0 if res["passes"] else 1
    return 1


if __name__ == "__main__":
    sys.exit(main())
