"""Benchmark of the fast certified synthesis (parameter homotopy, 6 paths) against `phc -b`.

    python benchmarks/bench_fast.py [--runs 21] [--warm 30] [--first 21] [--triples 1000] [--workers 2] [--no-phc]

In one run, on the bundled seed-002 poses:

* `phc -b` (PHCpack's blackbox solver, Debian package `phcpack`) on equations (4)-(9),
  scaled as `synthesis solve` scales them — one run, wall time;
* the whole `synthesis solve --json` process (Python start-up included), median of
  --runs;
* a warm in-process `synthesize()` call (everything imported, the first call done),
  median and best of --warm (the best run is the timeit convention: this machine's
  speed varies by about ±40 % between identical runs);
* the first `synthesize()` call in a fresh process (after `import synthesis.spatial2r`,
  whose import time is reported beside it), median of --first fresh processes;
* throughput: --triples random solvable pose triples (a random mechanism, random joint
  angles, its three poses) solved by --workers processes, in solves per second;
* recall over those triples: the generating mechanism among the solutions, and every
  reported real solution certified by the Krawczyk test.

Prints a table with the ratios. The subprocesses run with Python's bytecode cache
(`PYTHONDONTWRITEBYTECODE` removed from their environment, one untimed run first), as an
installed package runs; `--no-bytecode-cache` keeps the variable, so that every process
compiles the package's sources again.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def _triple(seed: int):
    from synthesis.spatial2r import random_mechanism

    rng = np.random.default_rng(seed)
    m = random_mechanism(rng)
    ang = np.radians(rng.uniform(20, 160, (2, 2)) * rng.choice([-1, 1], (2, 2)))
    return m, [m.T1] + [m.forward(a, b) for a, b in ang]


def _solve_one(seed: int) -> tuple[bool, bool, bool, float]:
    """(generating mechanism found, every mechanism certified, fell back, seconds)."""
    from synthesis.spatial2r import synthesize

    m, poses = _triple(seed)
    t0 = time.perf_counter()
    r = synthesize(poses)
    dt = time.perf_counter() - t0
    found = any(
        np.max(np.abs(s.F - m.F)) < 1e-6
        and np.max(np.abs(s.W1 - m.W1)) < 1e-6
        and np.max(np.abs(s.B - m.B)) < 3e-4
        and np.max(np.abs(s.P1 - m.P1)) < 3e-4
        for s in r.mechanisms
    )
    return found, all(s.certified for s in r.mechanisms), r.fell_back, dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=21)
    ap.add_argument("--warm", type=int, default=30)
    ap.add_argument("--triples", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-phc", action="store_true")
    ap.add_argument("--phc-runs", type=int, default=1)
    ap.add_argument("--first", type=int, default=21, help="fresh processes for the first-call time")
    ap.add_argument("--no-bytecode-cache", action="store_true")
    args = ap.parse_args(argv)
    env = dict(os.environ)
    if not args.no_bytecode_cache:
        env.pop("PYTHONDONTWRITEBYTECODE", None)

    from synthesis.homotopy import phcpack
    from synthesis.poses import read_poses
    from synthesis.spatial2r import synthesize, two_r_system
    from synthesis.spatial2r.synthesize import solver_parameters

    poses_file = ROOT / "synthesis" / "data" / "wpst_poses.toml"
    ps = read_poses(poses_file)

    phc_s = None
    if not args.no_phc:
        if phcpack.available():
            params, _, _ = solver_parameters(ps.poses)
            phc_all = []
            for _ in range(args.phc_runs):
                peer = phcpack.run_phc(two_r_system(), params, timeout=3600)
                phc_all.append(peer.elapsed_s)
            phc_s = statistics.median(phc_all)
            phc_counts = peer.counts
        else:
            print(f"phc -b: not run; {phcpack.INSTALL_HINT}")

    exe = Path(sys.executable).with_name("synthesis")
    cmd = [str(exe), "solve", str(poses_file), "--json"]
    subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)  # writes the bytecode cache
    proc_times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
        proc_times.append(time.perf_counter() - t0)
    doc = json.loads(out.stdout)
    proc = statistics.median(proc_times)

    probe = ("import time; t0 = time.perf_counter(); import synthesis.spatial2r as s; from synthesis.poses import "
             f"read_poses; t1 = time.perf_counter(); p = read_poses({str(poses_file)!r}).poses; t2 = time.perf_counter(); "
             "s.synthesize(p); t3 = time.perf_counter(); print(t1 - t0, t3 - t2)")
    firsts, imports = [], []
    for _ in range(args.first):
        o = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, env=env)
        a, b = map(float, o.stdout.split())
        imports.append(a)
        firsts.append(b)
    first = statistics.median(firsts) if firsts else float("nan")

    synthesize(ps.poses)  # warm up: imports, caches
    warm_times = []
    for _ in range(args.warm):
        t0 = time.perf_counter()
        synthesize(ps.poses)
        warm_times.append(time.perf_counter() - t0)
    warm = statistics.median(warm_times)

    t0 = time.perf_counter()
    if args.triples <= 0:
        results = []
    elif args.workers > 1:
        with ProcessPoolExecutor(args.workers) as ex:
            results = list(ex.map(_solve_one, range(args.triples), chunksize=8))
    else:
        results = [_solve_one(k) for k in range(args.triples)]
    wall = time.perf_counter() - t0
    found = sum(r[0] for r in results)
    certified = sum(r[1] for r in results)
    fell_back = sum(r[2] for r in results)
    per = statistics.median(r[3] for r in results) if results else float("nan")

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; bytecode cache "
          f"{'off' if args.no_bytecode_cache else 'on'}")
    print(f"seed-002 example: {doc['paths']['tracked']} paths tracked, {len(doc['mechanisms'])} mechanisms, "
          f"certified: {[m['certified'] for m in doc['mechanisms']]}")
    print(f"{'':42s}{'seconds':>10s}{'vs phc -b':>12s}")
    if phc_s is not None:
        print(f"{'phc -b (264 paths)':42s}{phc_s:10.3f}{'1.0x':>12s}   ({phc_counts.get('real', '?')} real solutions; "
              f"median of {len(phc_all)}: {', '.join(f'{v:.1f}' for v in phc_all)} s)")

    def ratio(t):
        return f"{phc_s / t:.0f}x" if phc_s else "-"

    # the median, and the best run (the timeit convention: slower runs are other processes'
    # interference; this VM's speed varies by about +-40 % between identical runs)
    print(f"{'synthesis solve, whole process':42s}{proc:10.3f}{ratio(proc):>12s}   (median of {args.runs}; "
          f"best {min(proc_times):.3f} s = {ratio(min(proc_times))}, worst {max(proc_times):.3f} s)")
    print(f"{'synthesize(), warm in-process call':42s}{warm:10.4f}{ratio(warm):>12s}   (median of {args.warm}; "
          f"best {min(warm_times) * 1e3:.1f} ms = {ratio(min(warm_times))}, worst {max(warm_times) * 1e3:.1f} ms)")
    if firsts:
        print(f"{'synthesize(), first call, fresh process':42s}{first:10.4f}{ratio(first):>12s}   (median of "
              f"{args.first}; {first / warm:.2f}x the warm call; import of synthesis.spatial2r "
              f"{statistics.median(imports) * 1e3:.0f} ms median)")
    if not results:
        return 0
    print(f"throughput on {args.workers} processes: {args.triples / wall:.1f} solves/s "
          f"({args.triples} random triples in {wall:.1f} s; median {per * 1e3:.1f} ms a solve)")
    print(f"recall: {found}/{args.triples} generating mechanisms found ({100.0 * found / args.triples:.2f} %); "
          f"all reported solutions certified in {certified}/{args.triples} solves; "
          f"{fell_back} fell back to the full 264-path solve")
    return 0


if __name__ == "__main__":
    sys.exit(main())
