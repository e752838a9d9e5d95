"""Benchmark of the dynamics stage (issue 13): four speeds x 720 samples, target under 2 s.

    python benchmarks/bench_dynamics.py [--runs 5] [--samples 720] [--speeds 50 70 90 110]

On the bundled seed-002 design (mechanism 1, the tuned curve of ``python -m synthesis.motion``,
the gear train of ``synthesis.gears.seed002_train`` with its teeth cut; made once, not timed):

* the whole stage, ``synthesis.dynamics.design_dynamics`` — model (URDF, gear solids by
  trimesh, Pinocchio), RNEA for every sample, mesh torques, tooth loads and stresses at every
  speed, the energy balance, paw accelerations, motor — median and best of --runs;
* its parts: model build, one RNEA + gravity pass over the samples (shared by every speed,
  ``tau(n) = omega^2 tau_1 + tau_g``), against the plain way, one ``pin.rnea`` call per sample
  *per speed*, which the stage avoids;
* the peak input torque and power at each speed and the energy-balance residual, so a run
  shows what it computed.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--samples", type=int, default=720)
    ap.add_argument("--speeds", type=float, nargs="+", default=[50.0, 70.0, 90.0, 110.0])
    a = ap.parse_args(argv)

    import pinocchio as pin

    from synthesis import dynamics as D
    from synthesis.gears import seed002_train

    t0 = time.perf_counter()
    design = seed002_train()
    sm_curve = design.curve
    from importlib.resources import files

    from synthesis.poses import read_poses
    from synthesis.spatial2r import synthesize

    sm = synthesize(read_poses(files("synthesis") / "data" / "wpst_poses.toml").poses).mechanisms[0]
    print(f"seed-002 design (synthesis, tuning, gears, teeth; not timed): {time.perf_counter() - t0:.1f} s")
    opts = D.DynamicsOptions(speeds_rpm=tuple(a.speeds), samples=a.samples)
    D.design_dynamics(sm, sm_curve, design, opts)  # warm: imports, first calls
    times = []
    for _ in range(a.runs):
        t = time.perf_counter()
        res = D.design_dynamics(sm, sm_curve, design, opts)
        times.append(time.perf_counter() - t)
    n = len(a.speeds)
    print(f"\nwhole dynamics stage, {n} speeds x {a.samples} samples: median {statistics.median(times):.3f} s, "
          f"best {min(times):.3f} s over {a.runs} runs (target < 2 s)")
    for k, v in res.timings.items():
        print(f"  {k:<20} {v:.3f} s (last run)")

    dm, cm = res.model, res.motion
    t = time.perf_counter()
    D.joint_torques(dm, cm)
    shared = time.perf_counter() - t
    q, v, acc = D._states(dm, cm)
    data = dm.model.createData()
    t = time.perf_counter()
    for rpm in a.speeds:
        w = 2 * math.pi * rpm / 60
        for k in range(q.shape[0]):
            pin.rnea(dm.model, data, q[k], w * v[k], w * w * acc[k])
    plain = time.perf_counter() - t
    calls = q.shape[0]
    print(f"\nRNEA: one pass shared by all speeds (rnea + gravity per sample) {shared * 1e3:.1f} ms "
          f"({shared / calls * 1e6:.1f} us a sample); one rnea per sample per speed {plain * 1e3:.1f} ms; "
          f"ratio {plain / shared:.2f}")

    print("\nspeed (r/min)  peak input torque (N m)  peak input power (W)  energy-balance residual")
    for s in res.speeds:
        print(f"{s.speed_rpm:13.0f}  {s.peak_input_torque_Nm:23.4f}  {s.peak_input_power_W:20.3f}  "
              f"{res.energy_residual(s.speed_rpm):.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
