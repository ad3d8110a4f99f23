#!/usr/bin/python3
"""Plot a Terzaghi consolidation benchmark run (configs/consolidation/scene.textproto).

    /usr/bin/python3 tools/plot_consolidation.py OUT [--output FILE.png]    # default OUT/consolidation.png

Reads OUT/pore_pressure.csv (Tv, z_over_H, p_over_p0, p_over_p0_terzaghi, Tv_sampled),
OUT/consolidation.csv (Tv, U, U_terzaghi, U_settlement, ...) and OUT/summary.json.
Main panel: isochrones of the excess pore pressure P/P0 against depth z/H (drained top at the top),
measured as markers and Terzaghi's series as lines, one colour per T_v.
Side panel: degree of consolidation U against T_v: Terzaghi's U(T_v), the U measured from the pore
pressure and the U measured from the settlement of the top.
"""

from __future__ import annotations

import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from qs_plot import info_box, run_folder, save_atomically  # noqa: E402

TERMS = 400  # series terms m = 0 .. 399, M = (2m+1) pi/2


def terzaghi_u(z: np.ndarray, tv: float) -> np.ndarray:
    """Excess pore pressure u/p0 at z/H and T_v (Terzaghi 1943)."""
    m = (2 * np.arange(TERMS) + 1) * np.pi / 2
    return (2 / m * np.sin(np.outer(z, m)) * np.exp(-m**2 * tv)).sum(axis=1)


def terzaghi_degree(tv: np.ndarray) -> np.ndarray:
    """Average degree of consolidation U(T_v) = 1 - sum 2/M^2 exp(-M^2 T_v)."""
    m = (2 * np.arange(TERMS) + 1) * np.pi / 2
    return 1 - (2 / m**2 * np.exp(-np.outer(tv, m**2))).sum(axis=1)


def info_lines(params: dict, metrics: dict, timings: dict) -> list[str]:
    """Material parameters, the four benchmark errors and the wall time."""
    lines = []
    for key, label, fmt in (("cv", "c_v (m^2/s)", ".4g"), ("permeability_m2", "K (m^2)", ".3e"),
                            ("constrained_modulus_pa", "M (Pa)", ".4g"), ("porosity", "porosity", ".3f"),
                            ("p0", "p0 (Pa)", ".4g"), ("preload_pa", "preload (Pa)", ".4g")):
        if isinstance(params.get(key), (int, float)):
            lines.append(f"{label:<17}{params[key]:{fmt}}")
    for key, label, pct in (("pore_pressure_rms_error", "P/P0 RMS error", False),
                            ("degree_of_consolidation_max_error", "U(pore) max err", True),
                            ("degree_of_consolidation_settlement_max_error", "U(settl) max err", True),
                            ("effective_stress_balance_max_error", "sigma' bal. err", True)):
        if isinstance(metrics.get(key), (int, float)):
            value = f"{100 * metrics[key]:.3g} %" if pct else f"{metrics[key]:.3g}"
            lines.append(f"{label:<17}{value}")
    if isinstance(timings.get("total"), (int, float)):
        lines.append(f"{'wall time':<17}{timings['total']:.3g} s")
    return lines


def main() -> int:
    out, output = run_folder("plot_consolidation", __doc__.splitlines()[0], "consolidation",
                             ("pore_pressure.csv", "consolidation.csv", "summary.json"), "consolidation.png")
    pp = np.atleast_1d(np.genfromtxt(os.path.join(out, "pore_pressure.csv"), delimiter=",", names=True))
    cons = np.atleast_1d(np.genfromtxt(os.path.join(out, "consolidation.csv"), delimiter=",", names=True))
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    metrics, params = summary.get("metrics", {}), summary.get("parameters", {})

    fig, (ax_p, ax_u) = plt.subplots(1, 2, figsize=(12, 6.5), gridspec_kw={"width_ratios": [3, 2]})
    z = np.linspace(0.0, 1.0, 200)
    sampled = {}  # target T_v -> sampled T_v
    for i, tv in enumerate(np.unique(pp["Tv"])):
        rows = pp[pp["Tv"] == tv]
        order = np.argsort(rows["z_over_H"])
        tv_s = sampled[tv] = float(rows["Tv_sampled"][0])
        color = f"C{i % 10}"
        ax_p.plot(terzaghi_u(z, tv_s), z, "-", color=color, lw=1.5, label=f"T_v = {tv:g}")
        ax_p.plot(rows["p_over_p0"][order], rows["z_over_H"][order], "o", color=color, ms=4, mfc="none")
    ax_p.plot([], [], "o", color="grey", mfc="none", label="measured")
    ax_p.plot([], [], "-", color="grey", label="Terzaghi")
    ax_p.set_xlim(0.0, 1.05)
    ax_p.set_ylim(1.0, 0.0)  # inverted: drained top (z/H = 0) at the top
    ax_p.set_xlabel(r"excess pore pressure $P/P_0$")
    ax_p.set_ylabel(r"depth $z/H$  (0 = drained top, 1 = impermeable bottom)")
    ax_p.set_title("isochrones")
    ax_p.legend(loc="lower left", fontsize=8)
    ax_p.grid(alpha=0.3)

    tv_line = np.logspace(-2, np.log10(2), 300)
    ax_u.plot(tv_line, terzaghi_degree(tv_line), "-", color="k", lw=1.5, label="Terzaghi U(T_v)")
    tv_pts = np.array([sampled.get(tv, tv) for tv in cons["Tv"]])
    ax_u.plot(tv_pts, cons["U"], "o", color="C0", mfc="none", ms=7, label="measured U (pore pressure)")
    ax_u.plot(tv_pts, cons["U_settlement"], "x", color="C3", ms=7, label="measured U (settlement)")
    ax_u.set_xscale("log")
    ax_u.set_xlim(0.01, 2.0)
    ax_u.set_ylim(0.0, 1.05)
    ax_u.set_xlabel(r"time factor $T_v = c_v t / H^2$")
    ax_u.set_ylabel("degree of consolidation U")
    ax_u.set_title("degree of consolidation")
    ax_u.legend(loc="upper left", fontsize=8)
    ax_u.grid(alpha=0.3, which="both")

    fig.suptitle(f"{summary.get('scene', 'consolidation')}: Terzaghi 1D consolidation")
    lines = info_lines(params, metrics, summary.get("timings_s", {}))
    info_box(ax_u, lines, 0.97, 0.03, "right", "bottom")
    fig.tight_layout()

    save_atomically(fig, output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
