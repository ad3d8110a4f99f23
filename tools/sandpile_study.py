#!/usr/bin/python3
"""The sand pile formed by hopper flow, dry and in water (issue #17; docs/sandpile.md).

Runs the scenes of configs/sandpile/ with the real programs (build/bin/coordinator, which launches
dem_node and, for the wet cases, cfd_node), one run at a time, over cases x seeds; measures each run
from the files its nodes wrote; writes the measurements into the run's summary.json ("metrics") and
a table; plots the normalised base-pressure profiles of the cases on one PNG with the spread over
seeds shaded (the paper's Fig. 4), the contact force network in a thin central vertical slab, dry
next to wet (Fig. 5), and the distribution of the strong contacts' angle from the vertical.

    tools/sandpile_study.py --smoke            # smoke.textproto: run, measure, check (the default test)
    tools/sandpile_study.py --smoke wet        # smoke_wet.textproto
    tools/sandpile_study.py --seeds 1 2 3      # the four cases, three seeds each (hours: docs/sandpile.md)
    tools/sandpile_study.py --cases dry_rolling --seeds 1 --analyse-only

What is measured, per run (the last particles_*.vtp and contacts_*.vtp, dem/wall_base.csv):
- the pile: grains whose centre is over the base plate (inside the baffle) and below the orifice;
  its weight W = sum of (rho_s - rho_w) V g (rho_w = 0 dry; the water's density wet: buoyant);
- base_force_over_weight: the base sensor's total normal force, averaged over the settled state (the
  rows of its last --settled-s seconds), over W;
- rms_grain_speed_m_per_s: the at-rest check, the pile's translational kinetic energy as a speed at
  the end, sqrt(sum m v^2 / sum m) over its grains, below 1e-3 m/s (docs/decisions.md §66); beside
  it max_grain_speed_m_per_s, the largest speed of one of the pile's grains, with that grain's id and
  its number of contacts, and how many grains move faster than 1e-3 m/s;
  escaped: grains more than 10 mm below the base (out of the container, falling);
- pile_height_m and angle_of_repose_deg: from the surface grid of tools/heap_study.py (the highest
  grain top per sector and radial bin; a line through the 20-80 % band of the apex height);
- coordination_number: 2 x grain-grain contacts among the pile's grains / the pile's grains;
- the profile p(r) = the force of each annulus over its area; dip_ratio D = 1 - p_centre / p_peak on
  the profile merged into bins at least --dip-bin-d mean diameters wide (the centre bin of a
  1-mm-bin sensor holds one or two contacts: its pressure is noise, not a dip);
- the normalisation gamma H: gamma = W / V, the pile's mean (dry) or buoyant (wet) unit weight, V the
  volume under its surface (the median surface of the sectors, integrated over the plate); and the
  paper's rho g H with rho the mean density of the pile, M / V (the same as gamma dry);
- wet: the fluid's water volume at the end against the start (VOF conserves it);
- wet: surface_energy_gain_max, the largest rise of a traced grain's mechanical energy over its free
  fall through the water surface, over its kinetic energy at entry (tools/surface_energy.py: the
  scene's dem.output.trace grains and cfd.output.lines cells), and surface_energy_grains_checked.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import heap_study  # noqa: E402  (the vtp reader and the surface measurement of the dry heap)
import surface_energy  # noqa: E402  (the energy of the traced grains through the water surface)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(ROOT, "configs", "sandpile")
CASES = ["dry", "dry_rolling", "wet", "wet_rolling"]
SMOKES = {"dry": "smoke", "wet": "smoke_wet"}

# The at-rest and load checks of the issue: 1e-3 m/s, the issue's threshold, on the pile's RMS grain
# speed (its translational kinetic energy as a speed; why not the largest grain's: docs/decisions.md
# §66), and the base carrying the pile's (buoyant) weight within 2 % (a pile at rest whose every
# contact with the plate is in a sensor bin carries all of it: the baffle is frictionless,
# docs/sandpile.md).
REST_SPEED_M_PER_S = 1e-3
BASE_FORCE_TOLERANCE = 0.02
# The wet smoke's energy check means something only over enough grains: of its 24 traced grains, 21
# fall freely through the surface in the run of docs/sandpile.md (the others collide there).
SURFACE_ENERGY_MIN_GRAINS = 10

StudyError = heap_study.StudyError


# ---- the resolved scene (the run's scene.textproto) ---------------------------------------------

_TOKEN = re.compile(r'\s*(?:#[^\n]*|([A-Za-z_][\w\[\]]*)\s*(:)?\s*(\{|"(?:[^"\\]|\\.)*"|[^\s{}#]+)?|(\}))')


def parse_textproto(text: str) -> dict:
    """A small reader of protobuf text format: {field: [values]} with messages as dicts."""
    root: dict = {}
    stack = [root]
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise StudyError(f"scene.textproto: cannot read at character {pos}: {text[pos:pos + 40]!r}")
        pos = m.end()
        name, _, value, close = m.groups()
        if close:
            stack.pop()
        elif name:
            if value == "{":
                child: dict = {}
                stack[-1].setdefault(name, []).append(child)
                stack.append(child)
            elif value is not None:
                v: object = value[1:-1]
                if not value.startswith('"'):
                    try:
                        v = float(value)
                    except ValueError:
                        v = value  # an enum name or a bool
                stack[-1].setdefault(name, []).append(v)
    return root


def one(d: dict, *path, default=None):
    """The first value along a path of field names (each step the first element)."""
    for p in path:
        if not isinstance(d, dict) or p not in d:
            return default
        d = d[p][0]
    return d


def scene_geometry(scene: dict) -> dict:
    """What the measurement needs from the resolved scene: plate, baffle, orifice, densities."""
    dem = one(scene, "dem")
    walls = {one(w, "name"): w for w in dem.get("walls", [])}
    for need in ("base", "hopper"):
        if need not in walls:
            raise StudyError(f"the scene has no wall named '{need}' (a configs/sandpile scene has base and hopper)")
    base = one(walls["base"], "disk")
    hopper = one(walls["hopper"], "cone")
    sensor = one(walls["base"], "sensor")
    if base is None or hopper is None or sensor is None:
        raise StudyError("the base must be a disk with a sensor and the hopper a cone")
    grain_mat = one(dem, "insertion", "material", default="")
    mats = dem.get("materials", [])
    mat = next((m for m in mats if one(m, "name") == grain_mat), mats[0] if mats else None)
    g = one(dem, "gravity", "acceleration_m_per_s2", "z", default=-9.81)
    geo = {
        "plate_z_m": one(base, "centre_m", "z", default=0.0),
        "plate_radius_m": one(base, "radius_m"),
        "orifice_z_m": one(hopper, "base_centre_m", "z", default=0.0),
        "sensor_bins": int(one(sensor, "bins", default=20)),
        "sensor_min_m": one(sensor, "min_m", default=0.0),
        "sensor_max_m": one(sensor, "max_m"),
        "grain_density_kg_per_m3": one(mat, "density_kg_per_m3"),
        "gravity_m_per_s2": -g,
        "water_density_kg_per_m3": 0.0,
    }
    cfd = one(scene, "cfd")
    if cfd is not None:
        geo["water_density_kg_per_m3"] = one(cfd, "phases", "water", "density_kg_per_m3")
        grid = one(cfd, "grid")
        level = one(cfd, "phases", "vof", "level_m")
        oz = one(grid, "origin_m", "z", default=0.0)
        geo["initial_water_volume_m3"] = (
            one(grid, "size_m", "x") * one(grid, "size_m", "y") * (level - oz) if level is not None else None
        )
    if geo["sensor_min_m"] != 0 or abs(geo["sensor_max_m"] - geo["plate_radius_m"]) > 1e-12:
        raise StudyError("the base sensor must bin the whole plate, from radius 0 to the plate's radius")
    return geo


def fluid_setup(scene: dict) -> dict:
    """What tools/surface_energy.py needs from a wet scene: the fluid's grid and phases, the grains'
    density, gravity, the drag law, C_m, the window and the insertion's count."""
    geo = scene_geometry(scene)
    dem, cfd = one(scene, "dem"), one(scene, "cfd")
    if cfd is None:
        raise StudyError("the scene has no cfd section: the surface energy is for wet scenes")
    grid = one(cfd, "grid")
    forces = one(dem, "fluid_forces", default={})
    return {
        "origin": [one(grid, "origin_m", c, default=0.0) for c in "xyz"],
        "n": [int(one(grid, k, default=1)) for k in ("nx", "ny", "nz")],
        "size": [one(grid, "size_m", c) for c in "xyz"],
        "rho_w": geo["water_density_kg_per_m3"],
        "rho_a": one(cfd, "phases", "air", "density_kg_per_m3"),
        "mu_w": one(cfd, "phases", "water", "viscosity_pa_s"),
        "mu_a": one(cfd, "phases", "air", "viscosity_pa_s"),
        "rho_s": geo["grain_density_kg_per_m3"],
        "g": geo["gravity_m_per_s2"],
        "cm": one(forces, "added_mass_coefficient", default=0.0),
        "law": next(iter(one(forces, "drag", default={})), None),
        "window_s": one(scene, "time", "window_s"),
        "count": int(one(dem, "insertion", "count", default=0)),
    }


# ---- the measurement -----------------------------------------------------------------------------


def read_sensor(path: str, settled_s: float) -> dict:
    """The base sensor's force per bin, the mean of its rows in the last settled_s seconds."""
    with open(path) as f:
        head = f.readline().strip().split(",")
        rows = [[float(x) for x in line.split(",") if x != ""] for line in f if line.strip()]
    if not rows:
        raise StudyError(f"{path}: no rows")
    fcols = [k for k, h in enumerate(head) if h.startswith("force_n_")]
    t_last = rows[-1][0]
    # Each row is the mean of the sensor's period before it: the rows of the last settled_s cover it
    # (the cut half a period off, since the DEM clock is a sum of steps and not exactly the window's).
    period = rows[-1][0] - rows[-2][0] if len(rows) > 1 else settled_s
    use = [r for r in rows if r[0] > t_last - settled_s + period / 2]
    force = [statistics.fmean(r[k] for r in use) for k in fcols]
    totals = [sum(r[k] for k in fcols) for r in use]
    return {"force_n": force, "rows": len(use), "from_t_s": use[0][0], "to_t_s": t_last,
            "total_spread_n": max(totals) - min(totals)}


def merged_pressure(force: list, dr: float, group: int) -> list:
    """(r_mid, pressure) of the sensor's bins merged in groups of `group` (force over annulus)."""
    out = []
    for k0 in range(0, len(force) - group + 1, group):
        r0, r1 = k0 * dr, (k0 + group) * dr
        out.append(((r0 + r1) / 2, sum(force[k0:k0 + group]) / (math.pi * (r1 * r1 - r0 * r0))))
    return out


def measure_run(run_dir: str, settled_s: float, dip_bin_d: float, sectors: int) -> dict:
    scene_path = os.path.join(run_dir, "scene.textproto")
    if not os.path.isfile(scene_path):
        raise StudyError(f"{run_dir}: no scene.textproto (not a run folder?)")
    scene = parse_textproto(open(scene_path).read())
    geo = scene_geometry(scene)
    vtp = heap_study.read_vtp(heap_study.last_particles_file(run_dir))
    con = heap_study.read_vtp(heap_study.last_particles_file(run_dir, "contacts"),
                              need=("Points", "normal_force", "id_a", "id_b"))
    pz, pr, oz = geo["plate_z_m"], geo["plate_radius_m"], geo["orifice_z_m"]
    rho_s, rho_w, g = geo["grain_density_kg_per_m3"], geo["water_density_kg_per_m3"], geo["gravity_m_per_s2"]
    pts, rad, vel, ids = vtp["Points"], vtp["radius"], vtp["velocity"], vtp["id"]
    pile = [k for k, p in enumerate(pts) if pz < p[2] < oz and math.hypot(p[0], p[1]) < pr]
    if not pile:
        raise StudyError(f"{run_dir}: no grain on the base plate")
    vol = [4.0 / 3.0 * math.pi * rad[k] ** 3 for k in pile]
    weight = sum(vol) * (rho_s - rho_w) * g
    mass = sum(vol) * rho_s
    res = {"time_s": vtp["time"], "particles": len(pts), "pile_particles": len(pile),
           "off_plate": sum(1 for p in pts if p[2] < oz and math.hypot(p[0], p[1]) >= pr),
           "in_hopper": sum(1 for p in pts if p[2] >= oz)}
    speed = [math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2) for v in vel]
    # The at-rest check is the pile's: the RMS speed of its grains weighted by mass, sqrt(2 KE / M)
    # with KE their translational kinetic energy (the grains' masses are their volumes times one
    # density). Not the largest grain's speed: without rolling resistance a grain held by two
    # contacts pivots on them without slipping, which nothing in the contact law damps, and it does
    # not move the pile (dry seed 3's grain 1095, docs/sandpile.md); nor the rotational energy,
    # which grains alone on the plate hold spinning about the vertical (no twisting resistance).
    # The largest grain speed is reported beside it, with that grain's contacts (walls included).
    # A grain that left the container (bounced out of the hopper during the fill, or over the
    # container's wall) falls on for ever below the base; it is counted, and its speed kept apart.
    res["rms_grain_speed_m_per_s"] = math.sqrt(sum(vol[j] * speed[k] ** 2 for j, k in enumerate(pile)) / sum(vol))
    fastest = max(pile, key=lambda k: speed[k])
    res["max_grain_speed_m_per_s"] = speed[fastest]
    res["max_speed_grain_id"] = ids[fastest]
    res["grains_above_rest_speed"] = sum(1 for k in pile if speed[k] >= REST_SPEED_M_PER_S)
    res["max_speed_any_grain_m_per_s"] = max(speed)
    res["escaped"] = sum(1 for p in pts if p[2] < pz - 0.01)
    res["pile_weight_n"] = weight
    res["weight_kind"] = "buoyant (rho_s - rho_w) V g" if rho_w > 0 else "dry rho_s V g"

    sens = read_sensor(os.path.join(run_dir, "dem", "wall_base.csv"), settled_s)
    force = sens["force_n"]
    res["base_force_n"] = sum(force)
    res["base_force_over_weight"] = res["base_force_n"] / weight
    res["sensor_rows_averaged"] = sens["rows"]
    res["sensor_settled_from_t_s"] = sens["from_t_s"]
    res["base_force_spread_n"] = sens["total_spread_n"]

    heap = heap_study.measure_heap(vtp, sectors=sectors, plate_z=pz, plate_radius=pr, orifice_z=oz)
    d_mean = heap.get("mean_diameter_m", 2 * statistics.fmean(rad[k] for k in pile))
    res["pile_height_m"] = heap.get("apex_height_m", float("nan"))
    res["angle_of_repose_deg"] = heap.get("angle_deg", float("nan"))
    res["angle_sector_std_deg"] = heap.get("sector_std_deg", float("nan"))
    res["axis_offset_m"] = heap.get("axis_offset_m", float("nan"))
    res["mean_diameter_m"] = d_mean
    # The volume under the surface: the median surface of each radial bin (one mean diameter wide)
    # over its annulus, the last bin cut at the plate's edge.
    prof = heap.get("profile", [])
    v_pile = 0.0
    for r_mid, h in prof:
        r0, r1 = max(r_mid - d_mean / 2, 0.0), min(r_mid + d_mean / 2, pr)
        if r1 > r0:
            v_pile += math.pi * (r1 * r1 - r0 * r0) * h
    res["pile_volume_m3"] = v_pile
    res["solid_fraction"] = sum(vol) / v_pile if v_pile > 0 else float("nan")
    gamma = weight / v_pile if v_pile > 0 else float("nan")  # N/m^3, mean (buoyant) unit weight
    res["unit_weight_n_per_m3"] = gamma
    H = res["pile_height_m"]
    res["norm_pa"] = gamma * H  # gamma H, the issue's normalisation
    res["paper_norm_pa"] = mass / v_pile * g * H if v_pile > 0 else float("nan")  # rho g H, rho = M / V

    dr = (geo["sensor_max_m"] - geo["sensor_min_m"]) / geo["sensor_bins"]
    res["profile"] = [[r, p] for r, p in merged_pressure(force, dr, 1)]
    group = max(1, math.ceil(dip_bin_d * d_mean / dr - 1e-9))
    coarse = merged_pressure(force, dr, group)
    p_peak = max(p for _, p in coarse)
    res["dip_bin_width_m"] = group * dr
    res["p_centre_pa"] = coarse[0][1]
    res["p_peak_pa"] = p_peak
    res["r_peak_m"] = max(coarse, key=lambda q: q[1])[0]
    res["dip_ratio"] = 1.0 - coarse[0][1] / p_peak if p_peak > 0 else float("nan")
    # The merged profile over gamma H, for the dip of the seeds' mean profile (table()).
    res["coarse_profile_norm"] = [[r, p / res["norm_pa"]] for r, p in coarse]

    # Contacts among the pile's grains: coordination, the slab for the network plot, angles.
    in_pile = {ids[k] for k in pile}
    cpts, fn, ia, ib = con["Points"], con["normal_force"], con["id_a"], con["id_b"]
    touching = collections.Counter(ia) + collections.Counter(b for b in ib if b >= 0)  # a wall's id_b < 0
    res["max_speed_grain_contacts"] = touching[res["max_speed_grain_id"]]
    res["rattlers"] = sum(1 for i in in_pile if touching[i] < 2)  # fewer than 2 contacts, walls included
    pairs = [c for c in range(len(fn)) if ib[c] >= 0 and ia[c] in in_pile and ib[c] in in_pile]
    res["coordination_number"] = 2.0 * len(pairs) / len(pile)
    cx = statistics.fmean(pts[k][0] for k in pile)
    cy = statistics.fmean(pts[k][1] for k in pile)
    mean_fn = statistics.fmean(fn[c] for c in pairs) if pairs else float("nan")
    res["mean_contact_force_n"] = mean_fn
    net, angles = [], []
    for c in pairs:
        a, b = cpts[2 * c], cpts[2 * c + 1]
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        if fn[c] > mean_fn:  # strong contacts: above the mean normal force (Radjai et al. 1998)
            angles.append(math.degrees(math.acos(min(1.0, abs(dz) / math.sqrt(dx * dx + dy * dy + dz * dz)))))
        if abs((a[1] + b[1]) / 2 - cy) < d_mean:  # the central slab, two diameters thick
            net.append([a[0] - cx, a[2] - pz, b[0] - cx, b[2] - pz, fn[c]])
    res["strong_contact_angles_deg"] = angles
    res["strong_contact_mean_angle_deg"] = statistics.fmean(angles) if angles else float("nan")
    res["slab_network"] = net

    summ_path = os.path.join(run_dir, "summary.json")
    summ = json.load(open(summ_path)) if os.path.isfile(summ_path) else {}
    m = summ.get("metrics", {})
    res["wall_s"] = summ.get("timings_s", {}).get("total")
    res["dem_steps"] = m.get("dem.steps")
    if "cfd.water_volume_m3" in m and geo.get("initial_water_volume_m3"):
        w0 = geo["initial_water_volume_m3"]
        res["water_volume_rel_change"] = (m["cfd.water_volume_m3"] - w0) / w0
    if rho_w > 0:
        # No grain gains energy crossing the surface (tools/surface_energy.py); a run without traces
        # (a scene from before them) is measured without it.
        try:
            se = surface_energy.measure(run_dir, fluid_setup(scene), dict(zip(ids, rad)))
        except surface_energy.EnergyError as e:
            res["surface_energy_error"] = str(e)
        else:
            res["surface_energy_grains_checked"] = se["grains_checked"]
            res["surface_energy"] = se
            if se["grains_checked"]:
                res["surface_energy_gain_max"] = se["gain_max"]
    res["at_rest"] = res["rms_grain_speed_m_per_s"] < REST_SPEED_M_PER_S
    res["carries_weight"] = abs(res["base_force_over_weight"] - 1) <= BASE_FORCE_TOLERANCE
    return res


METRICS = ["dip_ratio", "pile_height_m", "angle_of_repose_deg", "coordination_number",
           "base_force_over_weight", "rms_grain_speed_m_per_s", "max_grain_speed_m_per_s", "escaped",
           "water_volume_rel_change", "surface_energy_gain_max", "surface_energy_grains_checked"]


def write_metrics(run_dir: str, res: dict) -> None:
    """Adds the measurements to the run's summary.json: "metrics" and "parameters.sandpile"."""
    path = os.path.join(run_dir, "summary.json")
    summ = json.load(open(path))
    for k in METRICS:
        if k in res:
            summ.setdefault("metrics", {})[k] = res[k]
    summ.setdefault("parameters", {})["sandpile"] = {
        "measured_by": "tools/sandpile_study.py",
        "weight": res["weight_kind"],
        "pile_weight_n": res["pile_weight_n"],
        "base_force_n": res["base_force_n"],
        "settled_from_t_s": res["sensor_settled_from_t_s"],
        "dip_bin_width_m": res["dip_bin_width_m"],
        "unit_weight_n_per_m3": res["unit_weight_n_per_m3"],
        "paper_rho_g_h_pa": res["paper_norm_pa"],
        "gamma_h_pa": res["norm_pa"],
    }
    se = res.get("surface_energy")
    if se is not None:
        summ["parameters"]["sandpile"]["surface_energy"] = {
            k: se[k] for k in ("grains_traced", "grains_checked", "statuses", "gain_max_grain", "crossing_change_max",
                               "fluid_work_bound_max", "numerical_tolerance", "failing_grains", "passes",
                               "added_mass_coefficient") if k in se}
    with open(path + ".tmp", "w") as f:
        json.dump(heap_study.no_nan(summ), f, indent=2)
    os.replace(path + ".tmp", path)


# ---- running -------------------------------------------------------------------------------------


def find_programs(build_dir: str, wet: bool) -> str:
    coord = heap_study.find_coordinator(build_dir)
    cfd = os.path.join(build_dir, "bin", "cfd_node")
    if wet and not os.access(cfd, os.X_OK):
        raise StudyError(f"the program is missing: {cfd}\n  build it first: cmake --build {build_dir}")
    return coord


# ---- the table and the plots ---------------------------------------------------------------------


def spread(xs):
    xs = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    if not xs:
        return float("nan"), float("nan")
    return statistics.fmean(xs), (statistics.stdev(xs) if len(xs) > 1 else float("nan"))


def dip_of_mean_profile(runs: list) -> float:
    """D = 1 - p_centre / p_peak of the seeds' mean of p / (gamma H) on the merged bins: the dip of
    the averaged profile (what the paper's figure shows), less noisy than one seed's."""
    profs = [r.get("coarse_profile_norm") for r in runs if r.get("coarse_profile_norm")]
    if not profs:
        return float("nan")
    n = min(len(p) for p in profs)
    mean = [statistics.fmean(p[k][1] for p in profs) for k in range(n)]
    peak = max(mean)
    return 1.0 - mean[0] / peak if peak > 0 else float("nan")


def table(by_case: dict) -> str:
    f = heap_study.fmt
    lines = ["| case | seeds | D (mean ± sd) | D's standard error | D of the mean profile | H (mm) | angle (°) | Z "
             "| base / weight | pile's RMS speed (mm/s) | largest grain speed (mm/s; its contacts) "
             "| grains not in the pile (escaped), per seed | water ΔV/V | surface E rise / KE_in (grains) | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case, runs in by_case.items():
        d = spread([r["dip_ratio"] for r in runs])
        se_d = d[1] / math.sqrt(len(runs)) if len(runs) > 1 else float("nan")
        d_mp = dip_of_mean_profile(runs)
        h = spread([r["pile_height_m"] * 1e3 for r in runs])
        a = spread([r["angle_of_repose_deg"] for r in runs])
        z = spread([r["coordination_number"] for r in runs])
        bw = [r["base_force_over_weight"] for r in runs]
        vrms = max(r["rms_grain_speed_m_per_s"] for r in runs) * 1e3
        fast = max(runs, key=lambda r: r["max_grain_speed_m_per_s"])
        wv = [r["water_volume_rel_change"] for r in runs if "water_volume_rel_change" in r]
        wall = spread([r["wall_s"] for r in runs])
        se = [r for r in runs if "surface_energy_gain_max" in r]
        se_txt = (f"{max(r['surface_energy_gain_max'] for r in se):+.1e} ({sum(r['surface_energy_grains_checked'] for r in se)})"
                  if se else "–")
        lines.append(
            f"| {case} | {len(runs)} | {f(d[0], '.3f')} ± {f(d[1], '.3f')} | {f(se_d, '.3f')} | {f(d_mp, '.3f')} "
            f"| {f(h[0], '.1f')} ± {f(h[1], '.1f')} "
            f"| {f(a[0], '.1f')} ± {f(a[1], '.1f')} | {f(z[0], '.2f')} | {min(bw):.4f}–{max(bw):.4f} "
            f"| {vrms:.2g} | {fast['max_grain_speed_m_per_s'] * 1e3:.2g} ({fast['max_speed_grain_contacts']}) "
            f"| {', '.join(str(r['particles'] - r['pile_particles']) + (' (' + str(r.get('escaped', 0)) + ')' if r.get('escaped') else '') for r in runs)} "
            f"| {('%.1e' % max(wv, key=abs)) if wv else '–'} | {se_txt} | {f(wall[0], '.0f')} |")
    return "\n".join(lines)


def plots(by_case: dict, out: str) -> list:
    plt = heap_study.pyplot("sandpile")
    if plt is None:
        return []
    from matplotlib.collections import LineCollection
    written = []

    def save(fig, name):
        fig.tight_layout()
        written.append(os.path.join(out, name))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

    # Fig. 4: p / (gamma H) against r / R (R the plate's radius), the mean over seeds, the spread shaded.
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for i, (case, runs) in enumerate(by_case.items()):
        n = min(len(r["profile"]) for r in runs)
        rr = [q[0] for q in runs[0]["profile"][:n]]
        R = rr[-1] + (rr[1] - rr[0]) / 2 if n > 1 else 1.0
        ys = [[r["profile"][k][1] / r["norm_pa"] for k in range(n)] for r in runs]
        mean = [statistics.fmean(y[k] for y in ys) for k in range(n)]
        x = [r_ / R for r_ in rr]
        ax.plot(x, mean, "-", color=f"C{i}", label=f"{case} ({len(runs)} seed{'s' if len(runs) > 1 else ''})")
        if len(runs) > 1:
            ax.fill_between(x, [min(y[k] for y in ys) for k in range(n)], [max(y[k] for y in ys) for k in range(n)],
                            color=f"C{i}", alpha=0.2, lw=0)
    ax.set_xlabel("r / R (R: the base plate's radius)")
    ax.set_ylabel("p / (γ H)   (γ: mean unit weight, buoyant in water)")
    ax.set_title("base pressure profile (shaded: min-max over seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "sandpile_profiles.png")

    # Fig. 5: the slab's contact network, dry next to wet (the first seed of each), and the angles.
    # Forces over each pile's mean contact force: the piles' weights differ (buoyancy), the chains'
    # structure is what is compared.
    pair = [c for c in ("dry_rolling", "wet_rolling") if c in by_case] or list(by_case)[:2]
    fig, axes = plt.subplots(1, len(pair) + 1, figsize=(5.2 * len(pair) + 4.5, 3.8),
                             gridspec_kw={"width_ratios": [1.3] * len(pair) + [1]})
    rel = {c: [s[4] / by_case[c][0]["mean_contact_force_n"] for s in by_case[c][0]["slab_network"]] for c in pair}
    fmax = max((max(v, default=0) for v in rel.values()), default=1) or 1
    for ax, case in zip(axes, pair):
        net = by_case[case][0]["slab_network"]
        lc = LineCollection([[(s[0] * 1e3, s[1] * 1e3), (s[2] * 1e3, s[3] * 1e3)] for s in net],
                            linewidths=[0.3 + 3.5 * f / fmax for f in rel[case]], cmap="inferno_r")
        lc.set_array(rel[case])
        lc.set_clim(0, fmax)
        ax.add_collection(lc)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
        ax.set_title(f"{case}: contacts in the central slab")
        fig.colorbar(lc, ax=ax, label="F_n / mean F_n", shrink=0.7)
    bx = axes[-1]
    for i, case in enumerate(pair):
        angs = [a for r in by_case[case] for a in r["strong_contact_angles_deg"]]
        if angs:
            bx.hist(angs, bins=18, range=(0, 90), density=True, histtype="step", lw=1.5, color=f"C{i}",
                    label=f"{case} (mean {statistics.fmean(angs):.1f}°)")
    bx.set_xlabel("strong contact's angle from the vertical (°)")
    bx.set_ylabel("density")
    bx.set_title("strong contacts (F_n > mean)")
    bx.legend(fontsize=8)
    save(fig, "sandpile_network.png")
    return written


# ---- main ----------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--smoke", nargs="?", const="dry", choices=sorted(SMOKES),
                    help="run the smoke scene (dry: smoke.textproto, wet: smoke_wet.textproto), measure it "
                         "and check it; exit 1 if the pile is not at rest, the base does not carry its weight "
                         "or (wet) a grain gains energy crossing the surface")
    ap.add_argument("--cases", nargs="+", default=CASES, choices=CASES, help="cases (default: all four)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="insertion seeds (1 2 3)")
    ap.add_argument("--out", default=None, help="output folder (out/sandpile, or out/sandpile/smoke_*)")
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"), help="build folder holding bin/")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                    help="extra override for every run (e.g. dem.materials[0].youngs_modulus_pa=1e7)")
    ap.add_argument("--settled-s", type=float, default=0.09,
                    help="average the base sensor over the run's last SETTLED_S s (0.09: its last 3 rows)")
    ap.add_argument("--dip-bin-d", type=float, default=2.0,
                    help="bins of the dip ratio at least this many mean diameters wide (2)")
    ap.add_argument("--sectors", type=int, default=8, help="azimuthal sectors of the surface grid (8)")
    ap.add_argument("--analyse-only", action="store_true", help="measure the runs already in OUT/runs")
    ap.add_argument("--no-plots", action="store_true", help="write no PNG (the tests)")
    a = ap.parse_args(argv)

    if a.smoke:
        jobs = [(SMOKES[a.smoke], None)]
        out = a.out or os.path.join(ROOT, "out", "sandpile", SMOKES[a.smoke])
    else:
        jobs = [(c, s) for c in a.cases for s in a.seeds]
        out = a.out or os.path.join(ROOT, "out", "sandpile")
    try:
        coord = None if a.analyse_only else find_programs(a.build_dir, any("wet" in c for c, _ in jobs))
        by_case: dict = {}
        for case, seed in jobs:
            scene = os.path.join(SCENES, case + ".textproto")
            if not os.path.isfile(scene):
                raise StudyError(f"the scene is missing: {scene}")
            run_dir = out if a.smoke else os.path.join(out, "runs", f"{case}_s{seed}")
            sets = ([f"dem.insertion[0].seed={seed}"] if seed is not None else []) + a.sets
            label = case + (f" seed {seed}" if seed is not None else "")
            if not a.analyse_only:
                heap_study.run_scene(coord, scene, run_dir, sets, label, "sandpile")
            elif not a.smoke and not os.path.isfile(os.path.join(run_dir, "summary.json")):
                # The cases need not have run over the same seeds (more seeds where D spreads); a
                # run still going has no summary yet.
                print(f"[sandpile] {label}: no finished run in {os.path.relpath(run_dir, ROOT)}, left out", flush=True)
                continue
            res = measure_run(run_dir, a.settled_s, a.dip_bin_d, a.sectors)
            res.update(case=case, seed=seed, run_dir=os.path.relpath(run_dir, ROOT))
            write_metrics(run_dir, res)
            by_case.setdefault(case, []).append(res)
            print(f"[sandpile] {label}: D {res['dip_ratio']:.3f}, H {res['pile_height_m'] * 1e3:.1f} mm, "
                  f"angle {heap_study.fmt(res['angle_of_repose_deg'], '.1f')} deg, Z {res['coordination_number']:.2f}, "
                  f"base/weight {res['base_force_over_weight']:.4f}, RMS speed {res['rms_grain_speed_m_per_s']:.2e} m/s "
                  f"(largest {res['max_grain_speed_m_per_s']:.2e}, grain {res['max_speed_grain_id']}, "
                  f"{res['max_speed_grain_contacts']} contacts), "
                  f"{res['pile_particles']} of {res['particles']} grains in the pile, wall {heap_study.fmt(res['wall_s'], '.1f')} s"
                  + (f", surface energy rise {res['surface_energy_gain_max']:+.2e} of the entry energy over "
                     f"{res['surface_energy_grains_checked']} grains" if "surface_energy_gain_max" in res else ""),
                  flush=True)
    except StudyError as e:
        print(f"[sandpile] error: {e}", file=sys.stderr)
        return 2

    os.makedirs(out, exist_ok=True)
    tab = table(by_case)
    print()
    print(tab)
    keep = {c: [{k: v for k, v in r.items() if k not in ("slab_network",)} for r in runs] for c, runs in by_case.items()}
    with open(os.path.join(out, "sandpile_study.json"), "w") as f:
        json.dump(heap_study.no_nan({"settled_s": a.settled_s, "dip_bin_d": a.dip_bin_d, "sets": a.sets,
                                     "cases": keep}), f, indent=1)
    with open(os.path.join(out, "sandpile_table.md"), "w") as f:
        f.write(tab + "\n")
    for p in [] if a.no_plots else plots(by_case, out):
        print(f"[sandpile] wrote {os.path.relpath(p, ROOT)}")
    if a.smoke:
        r = by_case[SMOKES[a.smoke]][0]
        bad = []
        if not r["at_rest"]:
            bad.append(f"the pile is not at rest: its RMS grain speed sqrt(2 KE / M) is "
                       f"{r['rms_grain_speed_m_per_s']:.3g} m/s (at rest: below {REST_SPEED_M_PER_S:g} m/s; "
                       f"{r['grains_above_rest_speed']} grains faster than that)")
        if not r["carries_weight"]:
            bad.append(f"the base carries {r['base_force_over_weight']:.4f} of the pile's weight "
                       f"({r['weight_kind']}; within {BASE_FORCE_TOLERANCE:.0%} required)")
        if r["in_hopper"] or r["off_plate"]:
            bad.append(f"{r['in_hopper']} grains stayed in the hopper and {r['off_plate']} left the plate")
        if a.smoke == "wet":
            se = r.get("surface_energy")
            if se is None:
                bad.append(f"no surface energy check: {r.get('surface_energy_error')}")
            elif se["grains_checked"] < SURFACE_ENERGY_MIN_GRAINS:
                bad.append(f"the surface energy was checked on {se['grains_checked']} grains "
                           f"(at least {SURFACE_ENERGY_MIN_GRAINS} required; {se['statuses']})")
            elif not se["passes"]:
                bad.append(f"grains {se['failing_grains']} gain energy crossing the surface: up to "
                           f"{se['gain_max']:.3g} of their entry energy (grain {se['gain_max_grain']}; allowed "
                           f"{se['numerical_tolerance']:g} + the fluid's possible work, at most {se['fluid_work_bound_max']:.2g})")
        for b in bad:
            print(f"[sandpile] check failed: {b}", file=sys.stderr)
        if bad:
            return 1
        print(f"[sandpile] smoke {a.smoke}: at rest and the base carries the pile's weight"
              + (f"; no grain gains energy crossing the surface ({r['surface_energy_grains_checked']} grains)"
                 if a.smoke == "wet" else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
