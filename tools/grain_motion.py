#!/usr/bin/python3
"""How one grain of a sand-pile run moves and what holds it, from dem_node's traces (docs/sandpile.md,
"A grain that pivots for ever").

    tools/grain_motion.py RUN ID [--from-s T] [--block-s B]

RUN is a run folder of a configs/sandpile scene made with `dem.output.trace` for grain ID and for the
grains it touches (`--set 'dem.output.trace[k].id=N'`, one k a grain) and, best, `dem.output.probe_every_s:
0` (a trace row every window). It reads RUN/dem/trace_*.csv, the last particles and contacts files and
the resolved scene, and prints:

- the grain's contacts at the end (partner, normal and tangential force, overlap) against its weight;
- from --from-s on, for each traced partner: the gap between the two surfaces (negative: overlap), the
  largest normal and tangential relative velocity of the contact points, v_r = (v_i - v_j) -
  (w_i r_i + w_j r_j) x n (docs/dem.md §2.1), and the partner's largest speed;
- per block of --block-s: the grain's largest speed and |w| r, its largest kinetic energy (translation
  and rotation, I = 2/5 m r^2) and the range of its height;
- the period of its motion: the mean interval between upward zero crossings of its velocity along the
  direction it moves fastest in;
- with exactly two contacts, both with traced grains: the period of a sphere that rolls without slip
  on two fixed spheres. Its centre can move on the circle of radius rho about the line through their
  centres, whose axis is theta from the vertical; without slip at the two contact points it turns
  about the line through them, at distance d from its centre, so that v = w d and its kinetic energy
  is 1/2 m v^2 (1 + 2 r^2 / (5 d^2)); for small swings about the circle's lowest point
      T = 2 pi sqrt(rho (1 + 2 r^2 / (5 d^2)) / (g sin theta)).
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import heap_study  # noqa: E402  (the vtp reader)
import sandpile_study  # noqa: E402  (the resolved scene: the grains' density, gravity)
import surface_energy  # noqa: E402  (the trace reader)


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def norm(a):
    return math.sqrt(dot(a, a))


def scaled(a, s):
    return [a[0] * s, a[1] * s, a[2] * s]


def read_trace(path: str) -> list:
    """Rows of a trace_<id>.csv: (t, x, v, w), vectors as lists."""
    return [(q[0], q[1:4], q[4:7], q[7:10]) for q in surface_energy.read_trace(path)]


def pivot_period(x, r, partners, g):
    """T of the rolling pendulum on two fixed spheres (module docstring); partners: [(centre, radius)]."""
    (a, _ra), (b, _rb) = partners
    e = scaled(sub(b, a), 1 / norm(sub(b, a)))
    c = sub(x, a)
    rho = norm(sub(c, scaled(e, dot(c, e))))
    theta = math.acos(min(1.0, abs(e[2])))
    # The contact points, a radius from the centre towards each partner, and the line through them.
    pa = sub(x, scaled(sub(x, a), r / norm(sub(x, a))))
    pb = sub(x, scaled(sub(x, b), r / norm(sub(x, b))))
    u = scaled(sub(pb, pa), 1 / norm(sub(pb, pa)))
    xa = sub(x, pa)
    d = norm(sub(xa, scaled(u, dot(xa, u))))
    period = 2 * math.pi * math.sqrt(rho * (1 + 0.4 * r * r / (d * d)) / (g * math.sin(theta)))
    return {"rho_m": rho, "theta_deg": math.degrees(theta), "d_over_r": d / r, "period_s": period}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="the run folder")
    ap.add_argument("id", type=int, help="the grain's id")
    ap.add_argument("--from-s", type=float, default=0.0, help="look from this time on (0)")
    ap.add_argument("--block-s", type=float, default=0.3, help="blocks of the speed table (0.3 s)")
    a = ap.parse_args(argv)

    dem = os.path.join(a.run, "dem")
    traces = surface_energy.trace_files(a.run)
    if a.id not in traces:
        print(f"grain_motion: no {dem}/trace_{a.id}.csv (trace it: --set 'dem.output.trace[0].id={a.id}')",
              file=sys.stderr)
        return 2
    scene = sandpile_study.parse_textproto(open(os.path.join(a.run, "scene.textproto")).read())
    geo = sandpile_study.scene_geometry(scene)
    g, rho_s = geo["gravity_m_per_s2"], geo["grain_density_kg_per_m3"]
    vtp = heap_study.read_vtp(heap_study.last_particles_file(a.run), need=("Points", "radius", "id"))
    con = heap_study.read_vtp(heap_study.last_particles_file(a.run, "contacts"),
                              need=("normal_force", "tangential_force", "overlap", "id_a", "id_b"))
    radius = dict(zip(vtp["id"], vtp["radius"]))
    centre = dict(zip(vtp["id"], vtp["Points"]))
    r = radius[a.id]
    m = rho_s * 4 / 3 * math.pi * r ** 3
    inertia = 0.4 * m * r * r
    print(f"grain {a.id}: radius {r * 1e3:.4f} mm, mass {m:.4e} kg, weight {m * g:.4e} N")

    mine = [k for k in range(len(con["id_a"])) if a.id in (con["id_a"][k], con["id_b"][k])]
    partners = []
    print(f"contacts at t = {con['time']:.4f} s: {len(mine)}")
    for k in mine:
        other = con["id_b"][k] if con["id_a"][k] == a.id else con["id_a"][k]
        what = f"grain {other}" if other >= 0 else "a wall"
        print(f"  {what}: F_n {con['normal_force'][k]:.4e} N ({con['normal_force'][k] / (m * g):.2f} weights), "
              f"|F_t| {con['tangential_force'][k]:.4e} N, overlap {con['overlap'][k] * 1e6:.3f} um")
        if other >= 0:
            partners.append(other)

    rows = [q for q in read_trace(traces[a.id]) if q[0] >= a.from_s - 1e-9]
    if len(rows) < 3:
        print(f"grain_motion: fewer than 3 trace rows after {a.from_s} s", file=sys.stderr)
        return 2
    t0 = rows[0][0]
    for j in sorted(set(partners) | (set(traces) - {a.id})):
        if j not in traces:
            print(f"  grain {j}: not traced")
            continue
        other = {round(q[0], 9): q for q in read_trace(traces[j])}
        gaps, vns, vts, speeds = [], [], [], []
        for t, x, v, w in rows:
            q = other.get(round(t, 9))
            if q is None:
                continue
            _, xj, vj, wj = q
            dist = norm(sub(x, xj))
            n = scaled(sub(x, xj), 1 / dist)
            vr = sub(sub(v, vj), cross([w[i] * r + wj[i] * radius[j] for i in range(3)], n))
            vn = dot(vr, n)
            gaps.append(dist - r - radius[j])
            vns.append(abs(vn))
            vts.append(norm(sub(vr, scaled(n, vn))))
            speeds.append(norm(vj))
        if gaps:
            print(f"  grain {j} from {t0:.3f} s: gap {min(gaps) * 1e6:.3f} to {max(gaps) * 1e6:.3f} um, "
                  f"|v_n| <= {max(vns) * 1e3:.4f} mm/s, |v_t| <= {max(vts) * 1e3:.4f} mm/s, "
                  f"its speed <= {max(speeds) * 1e3:.4f} mm/s")

    print(f"blocks of {a.block_s} s: largest |v| (mm/s), largest |w| r (mm/s), largest kinetic energy (J), "
          f"range of z (um)")
    b0 = t0
    while b0 < rows[-1][0]:
        blk = [q for q in rows if b0 - 1e-9 <= q[0] < b0 + a.block_s - 1e-9]
        if len(blk) >= 2:
            ke = max(0.5 * m * dot(v, v) + 0.5 * inertia * dot(w, w) for _, _, v, w in blk)
            zs = [x[2] for _, x, _, _ in blk]
            print(f"  {b0:.3f}-{b0 + a.block_s:.3f}: {max(norm(v) for _, _, v, _ in blk) * 1e3:.4f}, "
                  f"{max(norm(w) for _, _, _, w in blk) * r * 1e3:.4f}, {ke:.4e}, {(max(zs) - min(zs)) * 1e6:.3f}")
        b0 += a.block_s

    fastest = max(rows, key=lambda q: norm(q[2]))[2]
    e = scaled(fastest, 1 / norm(fastest)) if norm(fastest) > 0 else [1.0, 0.0, 0.0]
    ups = [rows[k][0] for k in range(1, len(rows)) if dot(rows[k - 1][2], e) < 0 <= dot(rows[k][2], e)]
    if len(ups) >= 3:
        dts = [ups[k + 1] - ups[k] for k in range(len(ups) - 1)]
        mean = sum(dts) / len(dts)
        sd = math.sqrt(sum((d - mean) ** 2 for d in dts) / (len(dts) - 1)) if len(dts) > 1 else float("nan")
        print(f"period (upward zero crossings of v along its fastest direction): {mean:.4f} +- {sd:.4f} s "
              f"over {len(dts)} periods")
    if len(mine) == 2 and len(partners) == 2:
        pv = pivot_period(centre[a.id], r, [(centre[p], radius[p]) for p in partners], g)
        print(f"rolling pendulum on its two partners (closed form): rho {pv['rho_m'] * 1e3:.4f} mm, axis "
              f"{pv['theta_deg']:.2f} deg from the vertical, d / r {pv['d_over_r']:.4f}, T {pv['period_s']:.4f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
