#!/usr/bin/python3
"""A/B timing of two builds of dem_node's step loop on a DEM_BENCH bed, on a shared, noisy machine.

Identical runs on these machines differ by up to +-30% from one minute to the next, so two builds
timed one after the other cannot be told apart below that. This runs both at once instead: one
`dem_step_bench` process per build (bench/dem_step_bench.cpp), each holding the same bed, and hands
them blocks of steps in turn (A B, then B A, ...), both pinned to one CPU (--cpu; with two
processes on two cores, each keeps to its own, and the cores of a shared machine differ by up to
40% for minutes), so that both see the same load; it prints each
block's ns per particle-step and the ratio B/A, then the median ratio and its spread. With
--check-bits it also says whether the two builds' grains have the same bits at the end (a change
meant to leave the results alone must print SAME).

With --n-b, side B runs a bed of another size (the same build may be both sides): the block ratios
are then the cost per particle-step of one size against the other's under the same load, which is
how issue #3's cost spread can be measured on a machine whose speed changes from minute to minute.

  cmake --build build && bench/dem_ab.py --a OLD/bin --b build/bin [--n 37] [--blocks 10]
                                         [--steps K] [--relax 2000] [--check-bits] [--cpu 0|none]
                                         [--n-b 37]

--a / --b: folders holding dem_step_bench (build a baseline in a worktree: git worktree add
/tmp/base HEAD~1 && cmake -S /tmp/base -B /tmp/base/build -G Ninja && cmake --build /tmp/base/build
--target dem_step_bench). --n: the bed's lattice side (10, 22, 37: N = 1000, 10648, 50653); the
bed, the scene and protocol B's 2000 untimed relaxation steps are those of bench/dem_bench.
--steps: steps per block (default: about a second of work at 120 ns per particle-step, for each
side's own N). --n-b: side B's lattice side (default --n); --check-bits needs both the same.
Every figure is measured in the run. Exit codes: 0 ok, 1 a process failed, 2 usage or missing file.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dem_bench  # noqa: E402  (the DEM_BENCH scene, beds and constants)


class Side:
    """One dem_step_bench process."""

    def __init__(self, name, bindir, args):
        exe = os.path.join(bindir, "dem_step_bench")
        if not os.access(exe, os.X_OK):
            sys.exit(f"dem_ab: {exe} is missing (build the target dem_step_bench in that tree)")
        self.name = name
        self.p = subprocess.Popen([exe] + args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                  preexec_fn=dem_bench.pin)

    def ask(self, cmd):
        self.p.stdin.write(cmd + "\n")
        self.p.stdin.flush()
        line = self.p.stdout.readline().split()
        if not line or line[0] not in ("ok", "state"):
            code = self.p.poll()
            print(f"dem_ab: {self.name} answered {' '.join(line) or 'nothing'} to '{cmd}' (exit code {code})",
                  file=sys.stderr)
            sys.exit(1)
        return line

    def run(self, steps):
        _, sec, n, _ = self.ask(f"run {steps}")
        return float(sec) / (int(n) * steps) * 1e9

    def close(self):
        self.p.stdin.close()
        self.p.wait()


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", required=True, help="folder with the baseline build's dem_step_bench")
    ap.add_argument("--b", required=True, help="folder with the candidate build's dem_step_bench")
    ap.add_argument("--n", type=int, default=37, choices=sorted(dem_bench.SIZES))
    ap.add_argument("--n-b", type=int, default=0, choices=[0] + sorted(dem_bench.SIZES),
                    help="side B's lattice side (default: --n); compares two sizes' cost per particle-step")
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--steps", type=int, default=0, help="steps per block (default: ~1 s of work)")
    ap.add_argument("--relax", type=int, default=dem_bench.RELAX_STEPS)
    ap.add_argument("--check-bits", action="store_true")
    dem_bench.add_cpu_argument(ap, "both processes run on")
    a = ap.parse_args(argv)
    dem_bench.apply_cpu(ap, a)
    if a.blocks < 2:
        ap.error("--blocks must be at least 2 (the blocks alternate which build runs first)")
    n_b = a.n_b or a.n
    if a.check_bits and n_b != a.n:
        ap.error("--check-bits compares the same bed: leave out --n-b")
    steps = [a.steps or max(50, round(1.0 / (120e-9 * n ** 3))) for n in (a.n, n_b)]
    with tempfile.TemporaryDirectory(prefix="dem_ab_") as tmp:
        sides = []
        for name, bindir, n, k in (("A", a.a, a.n, steps[0]), ("B", a.b, n_b, steps[1])):
            bed = dem_bench.write_bed(n, dem_bench.find_bed(n, None), tmp)[0]
            args = [dem_bench.QUICKSAND_SCENE] + dem_bench.quicksand_sets(n, "B", a.relax, a.blocks * k, bed)
            sides.append(Side(name, bindir, args))
        if a.relax:
            for s in sides:  # the untimed relaxation, one after the other
                s.run(a.relax)
        sizes = f"N={a.n ** 3}" if n_b == a.n else f"N={a.n ** 3} (A) and {n_b ** 3} (B)"
        print(f"{sizes} steps per block {steps[0] if n_b == a.n else steps}, blocks {a.blocks}")
        ratios, times = [], ([], [])
        for blk in range(a.blocks):
            order = (0, 1) if blk % 2 == 0 else (1, 0)
            t = [0.0, 0.0]
            for k in order:
                t[k] = sides[k].run(steps[k])
            times[0].append(t[0])
            times[1].append(t[1])
            ratios.append(t[1] / t[0])
            print(f"block {blk}: A {t[0]:.1f} B {t[1]:.1f} ns per particle-step, B/A {t[1] / t[0]:.3f}", flush=True)
        q = statistics.quantiles(ratios, n=4) if len(ratios) >= 4 else [min(ratios), 0, max(ratios)]
        print(f"summary {sizes} A {statistics.median(times[0]):.1f} B {statistics.median(times[1]):.1f} "
              f"ns per particle-step; B/A median {statistics.median(ratios):.3f} (quartiles {q[0]:.3f}-{q[2]:.3f})")
        if a.check_bits:
            st = [s.ask("state") for s in sides]
            same = st[0][1] == st[1][1]
            print(f"bits {'SAME' if same else 'DIFFER'}: A {st[0][1]} (builds {st[0][2]}, pairs {st[0][3]}), "
                  f"B {st[1][1]} (builds {st[1][2]}, pairs {st[1][3]})")
        for s in sides:
            s.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
