#!/usr/bin/env python3
"""Accuracy and iteration counts of the coupling schemes on the two-oscillator test problem.

Runs the real coordinator and oscillator nodes (build/bin) and prints, for each scheme, the
error against the exact solution at four window sizes with the observed order, then the
iteration counts of the accelerations on the strongly coupled variant. Figures for
docs/benchmarks.md; every number is measured by this run.

usage: bench/coupling_study.py [BUILD_BIN_DIR]
"""
import json
import math
import os
import subprocess
import sys
import tempfile

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(here)
bindir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "build", "bin")
coordinator = os.path.join(bindir, "coordinator")


def run(scene, sets):
    with tempfile.TemporaryDirectory() as out:
        cmd = [coordinator, "run", os.path.join(root, scene), "--out", out, "--journal", "none", "--no-progress"]
        for s in sets:
            cmd += ["--set", s]
        p = subprocess.run(cmd, capture_output=True, text=True)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        summary["_exit"] = p.returncode
        return summary


windows = [0.04, 0.02, 0.01, 0.005]
implicit = ["coupling.scheme=SERIAL_IMPLICIT", "coupling.implicit.rel_tolerance=1e-12",
            "coupling.implicit.anderson.depth=8"]
schemes = [
    ("serial explicit", []),
    ("parallel explicit", ["coupling.scheme=PARALLEL_EXPLICIT"]),
    ("serial implicit, constant waveform", implicit),
    ("serial implicit, linear waveform", implicit + ["coupling.waveform=LINEAR"]),
]
print("## Coupling error against the exact solution (configs/oscillators/scene.textproto, t_end 4 s)")
print()
print("| scheme | " + " | ".join(f"window {w} s" for w in windows) + " | observed order | mean iterations |")
print("|---" * (len(windows) + 3) + "|")
for name, sets in schemes:
    errs, its = [], []
    for w in windows:
        s = run("configs/oscillators/scene.textproto", sets + [f"time.window_s={w}"])
        assert s["_exit"] == 0 and s["status"] == "ok", s
        errs.append(s["metrics"]["max_abs_error"])
        its.append(s["iterations"]["mean"])
    xs = [math.log(w) for w in windows]
    ys = [math.log(e) for e in errs]
    n = len(xs)
    slope = (n * sum(x * y for x, y in zip(xs, ys)) - sum(xs) * sum(ys)) / (n * sum(x * x for x in xs) - sum(xs) ** 2)
    print(f"| {name} | " + " | ".join(f"{e:.3e}" for e in errs) + f" | {slope:.2f} | {sum(its)/len(its):.2f} |")

print()
print("## Strongly coupled variant (configs/oscillators/strong.textproto: 20 windows, rel_tolerance 1e-10)")
print()
print("| acceleration | status | exit code | iterations total | max per window | mean per window |")
print("|---|---|---|---|---|---|")
cases = [
    ("constant omega = 1 (plain Gauss-Seidel)", ["coupling.implicit.constant.omega=1"]),
    ("constant omega = 0.5", ["coupling.implicit.constant.omega=0.5"]),
    ("constant omega = 0.2", ["coupling.implicit.constant.omega=0.2"]),
    ("Aitken, initial omega 0.1", ["coupling.implicit.aitken.initial_omega=0.1"]),
    ("Aitken, initial omega 0.5", ["coupling.implicit.aitken.initial_omega=0.5"]),
    ("Anderson, depth 10, initial omega 0.1 (the scene)", []),
    ("Anderson, depth 10, reuse 2 windows", ["coupling.implicit.anderson.reuse_windows=2"]),
]
for name, sets in cases:
    s = run("configs/oscillators/strong.textproto", sets)
    it = s["iterations"]
    print(f"| {name} | {s['status']} | {s['_exit']} | {it['total']} | {it['max']} | {it['mean']:.2f} |")

print()
print("## Waveforms: 10 samples per window (configs/oscillators/strong-waveform.textproto)")
print()
print("| acceleration | status | exit code | iterations total | max per window | mean per window |")
print("|---|---|---|---|---|---|")
cases = [
    ("constant omega = 1 (plain Gauss-Seidel)", ["coupling.implicit.constant.omega=1"]),
    ("Aitken, initial omega 0.1", ["coupling.implicit.aitken.initial_omega=0.1"]),
    ("Anderson, depth 10, initial omega 0.1 (the scene)", []),
    ("Anderson, depth 10, reuse 2 windows", ["coupling.implicit.anderson.reuse_windows=2"]),
]
for name, sets in cases:
    s = run("configs/oscillators/strong-waveform.textproto", sets)
    it = s["iterations"]
    print(f"| {name} | {s['status']} | {s['_exit']} | {it['total']} | {it['max']} | {it['mean']:.2f} |")

print()
print("A lighter mass (1 g) and longer windows (0.2 s), 200 iterations allowed:")
print()
print("| acceleration | status | exit code | mean per window |")
print("|---|---|---|---|")
harder = ["dem.oscillator.mass_kg=0.001", "time.window_s=0.2", "coupling.implicit.max_iterations=200"]
for name, sets in cases:
    s = run("configs/oscillators/strong-waveform.textproto", harder + sets)
    print(f"| {name} | {s['status']} | {s['_exit']} | {s['iterations']['mean']:.2f} |")

print()
print("## Samples per window and accuracy (scene.textproto, implicit, linear waveform, window 0.04 s)")
print()
print("| samples per window | max_abs_error | mean iterations |")
print("|---|---|---|")
for k in (1, 2, 5, 10):
    s = run("configs/oscillators/scene.textproto", implicit + ["coupling.waveform=LINEAR", "time.window_s=0.04",
                                                               f"dem.oscillator.samples_per_window={k}",
                                                               f"cfd.oscillator.samples_per_window={k}"])
    print(f"| {k} | {s['metrics']['max_abs_error']:.3e} | {s['iterations']['mean']:.2f} |")
