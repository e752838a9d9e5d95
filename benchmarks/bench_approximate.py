"""Benchmark and studies of the approximate synthesis from n poses (issue 15).

    python benchmarks/bench_approximate.py [--runs 5] [--warm 10] [--cases 100] [--noise-cases 40] [--skip ...]

In one run:

* timing of 13 poses: the whole `synthesis solve wpst_13_points.toml --json` process (Python
  start-up included), median of --runs; a warm in-process `synthesize_approximate()` call on
  the bundled seed-002 13-point file and on random noisy 13-pose problems, median and best of
  --warm (the issue asks for under 2 s);
* recovery: --cases random problems, n = 4 ... 13 in turn (a random mechanism, random joint
  angles, its poses), solved with the defaults: is the best minimum the generating mechanism
  (F, W1 to 1e-6, B, P1 to 3e-4 mm, fit residual below 1e-8 mm)?
* the noise study: --noise-cases problems with sigma = 0.5 mm on each position coordinate and
  0.2 deg on each component of a rotation vector turning each orientation, rotation length
  0.5 mm / 0.2 deg = 143.2 mm (so that both count alike), both references: the RMS distance
  of the fitted poses from the true ones against that of the noisy data, the errors of alpha
  and L1, and the pooled chi-square of the residual (sum of squares / (sigma^2 x degrees of
  freedom); 1 when the fit is the maximum-likelihood one);
* the seed-002 13-point comparison: the minima of the bundled file, and of the same points
  with the other ten positions rounded to whole millimetres, against the exact 3-pose mechanisms.

There is no peer here: PHCpack and rational-linkages solve the exact 3-pose problem only.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

POINTS = ROOT / "synthesis" / "data" / "wpst_13_points.toml"
SIGMA_MM, SIGMA_DEG = 0.5, 0.2


def _timing(runs: int, warm: int) -> None:
    from synthesis.poses import read_poses
    from synthesis.spatial2r.approximate import random_problem, synthesize_approximate

    exe = [sys.executable, "-m", "synthesis.cli", "solve", str(POINTS), "--json"]
    walls = []
    for _ in range(runs):
        t = time.perf_counter()
        out = subprocess.run(exe, capture_output=True, text=True, cwd=ROOT, check=True)
        walls.append(time.perf_counter() - t)
        json.loads(out.stdout)
    print(f"| `synthesis solve wpst_13_points.toml --json`, whole process | {statistics.median(walls):.3f} s median, "
          f"{min(walls):.3f} s best of {runs} |")
    ps = read_poses(POINTS).poses
    synthesize_approximate(ps)
    ts = []
    for _ in range(warm):
        t = time.perf_counter()
        synthesize_approximate(ps)
        ts.append(time.perf_counter() - t)
    print(f"| `synthesize_approximate()`, seed-002 13 points, warm | {statistics.median(ts):.3f} s median, "
          f"{min(ts):.3f} s best of {warm} |")
    ts = []
    for k in range(warm):
        _, _, _, noisy = random_problem(np.random.default_rng([7, k]), 13, SIGMA_MM, SIGMA_DEG)
        t = time.perf_counter()
        r = synthesize_approximate(noisy)
        ts.append(time.perf_counter() - t)
    print(f"| `synthesize_approximate()`, random noisy 13 poses, warm | {statistics.median(ts):.3f} s median, "
          f"{min(ts):.3f} s best, {max(ts):.3f} s worst of {warm} ({len(r.subsets)} subsets, {r.starts} starts) |")


def _recovery(cases: int) -> None:
    from synthesis.spatial2r.approximate import random_problem, synthesize_approximate

    found, ts = 0, []
    for k in range(cases):
        n = 4 + k % 10
        m, _, true, _ = random_problem(np.random.default_rng([20261215, k]), n)
        t = time.perf_counter()
        best = synthesize_approximate(true).mechanisms[0]
        ts.append(time.perf_counter() - t)
        ok = (np.max(np.abs(best.F - m.F)) < 1e-6 and np.max(np.abs(best.W1 - m.W1)) < 1e-6
              and np.max(np.abs(best.B - m.B)) < 3e-4 and np.max(np.abs(best.P1 - m.P1)) < 3e-4
              and best.fit_residual < 1e-8)
        found += bool(ok)
        if not ok:
            print(f"  missed case {k} (n = {n}): fit residual {best.fit_residual:.3g} mm")
    print(f"recovery: {found} of {cases} random problems (n = 4 ... 13, defaults), median {statistics.median(ts):.3f} s, "
          f"worst {max(ts):.3f} s")


def _noise(cases: int) -> None:
    from synthesis.spatial2r.approximate import random_problem, synthesize_approximate
    from synthesis.spatial2r.degenerate import rotation_angle

    ell = SIGMA_MM / math.radians(SIGMA_DEG)
    print(f"noise study: sigma = {SIGMA_MM} mm / {SIGMA_DEG} deg, {cases} problems (n = 4 ... 13), rotation length "
          f"{ell:.1f} mm")
    print("| reference | fitted-vs-true / noisy-vs-true, position (RMS) | same, orientation | worst problem, position "
          "| chi-square (pooled) | alpha error (deg, median / worst) | L1 error (mm, median / worst) |")
    print("|---|---|---|---|---|---|---|")
    for ref in ("fixed", "free"):
        e_p, n_p, e_r, n_r, worst, da, dl = [], [], [], [], [], [], []
        cost, dof = 0.0, 0
        for k in range(cases):
            n = 4 + k % 10
            m, _, true, noisy = random_problem(np.random.default_rng([20261216, k]), n, SIGMA_MM, SIGMA_DEG)
            best = synthesize_approximate(noisy, rotation_length=ell, reference=ref).mechanisms[0]
            reached = best.mechanism.forward(best.joint_angles[:, 0], best.joint_angles[:, 1])
            ep = [np.sum((a[:3, 3] - t[:3, 3]) ** 2) for a, t in zip(reached, true)]
            npp = [np.sum((y[:3, 3] - t[:3, 3]) ** 2) for y, t in zip(noisy, true)]
            e_p += ep
            n_p += npp
            e_r += [rotation_angle(a[:3, :3], t[:3, :3]) ** 2 for a, t in zip(reached, true)]
            n_r += [rotation_angle(y[:3, :3], t[:3, :3]) ** 2 for y, t in zip(noisy, true)]
            worst.append(math.sqrt(np.mean(ep) / np.mean(npp)))
            da.append(abs(best.alpha_deg - math.degrees(m.alpha)))
            dl.append(abs(best.L1 - m.L1))
            cost += best.cost
            dof += 6 * n - (8 + 2 * (n - 1) + 6) if ref == "free" else 6 * (n - 1) - (8 + 2 * (n - 1))
        chi = cost / (SIGMA_MM ** 2 * dof)
        note = "" if ref == "free" else " (pose 1 taken as exact: its noise is not in the residual's count)"
        print(f"| {ref} | {math.sqrt(np.mean(e_p) / np.mean(n_p)):.3f} | {math.sqrt(np.mean(e_r) / np.mean(n_r)):.3f} | "
              f"{max(worst):.3f} | {chi:.3f}{note} | {statistics.median(da):.3f} / {max(da):.3f} | "
              f"{statistics.median(dl):.3f} / {max(dl):.3f} |")


def _seed002() -> None:
    from synthesis.poses import read_poses
    from synthesis.spatial2r import synthesize
    from synthesis.spatial2r.approximate import synthesize_approximate
    from synthesis.spatial2r.synthesize import same_dyad

    exact = synthesize(read_poses(ROOT / "synthesis" / "data" / "wpst_poses.toml").poses)
    ps = read_poses(POINTS).poses

    def rounded(p):
        M = np.array(p.matrix)
        M[:3, 3] = np.round(M[:3, 3])
        return replace(p, matrix=M)

    for label, data in (("read off exactly", ps), ("other ten positions rounded to 1 mm",
                                                    [p if p.orientation_weight > 0 else rounded(p) for p in ps])):
        r = synthesize_approximate(data)
        print(f"seed 002, 13 points, {label}: {len(r.subsets)} subset(s), {r.starts} starts, {r.elapsed_s:.2f} s")
        print("| | alpha (deg) | L1 (mm) | L2 (mm) | fit residual (mm) | largest error (mm; deg at points 1, 4, 8) "
              "| within boxes "
              "| same dyad as exact |")
        print("|---|---|---|---|---|---|---|---|")
        for k, e in enumerate(exact.mechanisms, 1):
            print(f"| exact 3-pose mechanism {k} | {e.alpha_deg:.4f} | {e.L1:.4f} | {e.L2:.4f} | | | | |")
        for k, m in enumerate(r.mechanisms, 1):
            same = [j + 1 for j, e in enumerate(exact.mechanisms)
                    if same_dyad(m.mechanism, e.mechanism, r.length_scale, r.origin, tol=1e-6)]
            err = m.per_pose_error_deg
            whole = [j for j, p in enumerate(data) if p.orientation_weight > 0]
            print(f"| fit minimum {k} | {m.alpha_deg:.4f} | {m.L1:.4f} | {m.L2:.4f} | {m.fit_residual:.3g} | "
                  f"{err[:, 0].max():.3f}, {err[whole, 1].max():.3f} | {m.tolerance_verdict([p.name for p in data])} | "
                  f"{same or 'no'} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--warm", type=int, default=10)
    ap.add_argument("--cases", type=int, default=100)
    ap.add_argument("--noise-cases", type=int, default=40, dest="noise_cases")
    ap.add_argument("--skip", nargs="*", default=[], choices=("timing", "recovery", "noise", "seed002"))
    a = ap.parse_args()
    if "timing" not in a.skip:
        print("| what | time |\n|---|---|")
        _timing(a.runs, a.warm)
    if "recovery" not in a.skip:
        _recovery(a.cases)
    if "noise" not in a.skip:
        _noise(a.noise_cases)
    if "seed002" not in a.skip:
        _seed002()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
