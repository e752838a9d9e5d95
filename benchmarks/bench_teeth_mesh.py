"""Time of real teeth on all four gears of a seed-002-sized train, and of both meshing simulations.

    python benchmarks/bench_teeth_mesh.py [--runs 3] [--angles 720]

The train: the total ratio ``i = 1 / (1 + 0.3 cos theta1)`` (a smooth stand-in for the tuned
seed-002 curve, 0.77 .. 1.43) split evenly; a planar pair at 60 mm centre distance and a
non-conical pair with shaft angle 7.6 deg on a sphere of 560 mm (seed 002's sizes: 20-30
teeth of module >= 2.5 mm). Each step is timed by wall clock and by process CPU time (this
machine is shared, so CPU time is the steadier number); the best of ``--runs`` is printed,
with what each simulation found.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from synthesis.gears import (  # noqa: E402
    cut_planar_pair,
    cut_spherical_pair,
    planar_pair,
    ratio_from_curve,
    simulate_mesh,
    spherical_pair,
    split_ratio,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--angles", type=int, default=720)
    args = ap.parse_args()
    total = ratio_from_curve(lambda t: -t - 0.3 * np.sin(t), dtheta2=lambda t: -1 - 0.3 * np.cos(t))
    split = split_ratio(total)
    planar = planar_pair(split.stage1, 60.0)
    bevel = spherical_pair(split.stage2, math.radians(7.6), 560.0)
    steps = {}
    found = {}

    def timed(name, func):
        t, p = time.perf_counter(), time.process_time()
        out = func()
        wall, cpu = time.perf_counter() - t, time.process_time() - p
        best = steps.get(name, (math.inf, math.inf))
        steps[name] = (min(best[0], wall), min(best[1], cpu))
        return out

    for _ in range(args.runs):
        tp = timed("cut planar pair (sun, gear I)", lambda: cut_planar_pair(planar, backlash=0.1, bore_radius=6.0))
        sp = timed("cut non-conical pair (gear II, planet)",
                   lambda: cut_spherical_pair(bevel, backlash=0.1, bore_radius=6.0))
        r1 = timed(f"mesh planar pair ({args.angles} angles)", lambda: simulate_mesh(tp, n_angles=args.angles))
        r2 = timed(f"mesh non-conical pair ({args.angles} angles)", lambda: simulate_mesh(sp, n_angles=args.angles))
        timed("two bevel STL solids", lambda: (sp.driver.mesh(), sp.driven.mesh()))
        found = {"planar": (tp, r1), "non-conical": (sp, r2)}
    print(f"{'step':44s} {'wall s':>8s} {'cpu s':>8s}")
    for name, (wall, cpu) in steps.items():
        print(f"{name:44s} {wall:8.2f} {cpu:8.2f}")
    print(f"{'total':44s} {sum(w for w, _ in steps.values()):8.2f} {sum(c for _, c in steps.values()):8.2f}")
    for name, (pair, rep) in found.items():
        print(f"{name}: {pair.driver.teeth}/{pair.driven.teeth} teeth, m = {pair.module:.4f} mm; clearance min "
              f"{rep.clearance_min:.4f} mm, backlash {rep.backlash_min:.4f} .. {rep.backlash_max:.4f} mm, "
              f"contact ratio min {rep.contact_ratio_min:.3f} (equivalent gears {rep.contact_ratio_analytic_min:.3f})")


if __name__ == "__main__":
    main()
