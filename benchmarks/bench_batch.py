"""Benchmark of the batched synthesis (issue 14) beside the one-by-one loop and `phc -b`.

    nice python benchmarks/bench_batch.py [--n 10000] [--workers 2] [--one-by-one 400]
        [--sizes 1,10,100,1000,10000,100000] [--recall 100000] [--phc-runs 1] [--plot out.png]

Every input is a random solvable pose triple: a random mechanism
(:func:`synthesis.spatial2r.random_mechanism`), random joint angles, its three poses by
forward kinematics (seeded: triple k comes from ``default_rng([2026, k])``). In one run:

* `phc -b` (PHCpack's blackbox solver) on the seed-002 system, scaled as the solver
  scales it: seconds per solve (one triple: PHCpack has no batch mode);
* throughput: N triples by ``synthesize_batch`` on --workers processes (each process
  solves its share in chunks of --chunk), wall clock from the first solve's start to
  the last one's end (making the random triples and checking the answers against the
  generating mechanisms are not solving; the time from submitting to the last result,
  which includes them, is printed beside), the pool started and warmed up before
  (imports and one-time set-up done);
* the one-by-one loop: ``synthesize`` called on each of --one-by-one triples, in a loop,
  on the same number of processes;
* time per solve against the batch size N (--sizes), batched on the pool;
* recall over --recall triples: the generating mechanism among the answers (F, W1 to
  1e-6, B, P1 to 3e-4 mm), the real solutions not certified (each listed with its
  condition number and the certificate's note), triples that took the detour or the full
  solve.

Prints a table with the ratios; with --plot, the time per solve against N (log-log).
Times are wall-clock on a shared 2-core machine: the table gives medians and best runs
where runs repeat.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def triple(k: int):
    """The k-th random solvable triple: (mechanism, [T1, T2, T3])."""
    from synthesis.spatial2r import random_mechanism

    rng = np.random.default_rng([2026, k])
    m = random_mechanism(rng)
    ang = np.radians(rng.uniform(20, 160, (2, 2)) * rng.choice([-1, 1], (2, 2)))
    return m, [m.T1] + [m.forward(a, b) for a, b in ang]


def _found(m, r) -> bool:
    return any(np.max(np.abs(s.F - m.F)) < 1e-6 and np.max(np.abs(s.W1 - m.W1)) < 1e-6
               and np.max(np.abs(s.B - m.B)) < 3e-4 and np.max(np.abs(s.P1 - m.P1)) < 3e-4 for s in r.mechanisms)


def _summary(ks, results, gen) -> dict:
    out = {"n": len(ks), "found": 0, "mechanisms": 0, "uncertified": [], "detour": 0, "full": 0, "paths": 0}
    for k, m, r in zip(ks, gen, results):
        out["found"] += _found(m, r)
        out["mechanisms"] += len(r.mechanisms)
        out["detour"] += r.detour_solve is not None
        out["full"] += r.fell_back
        out["paths"] += r.solve.counts["tracked"]
        for s in r.mechanisms:
            if not s.certified:
                out["uncertified"].append((k, float(s.condition), s.certificate_note))
    return out


def solve_chunk(task) -> dict:
    """Worker: build the triples ks (not timed), solve them in batches of ``chunk`` (timed:
    the process time of the solves, and their start and end on the wall clock, which all
    processes share)."""
    ks, chunk, mode = task
    from synthesis.spatial2r import synthesize, synthesize_batch

    gen = [triple(k) for k in ks]
    w0 = time.time()
    t0 = time.perf_counter()
    if mode == "batch":
        results = []
        for a in range(0, len(gen), chunk):
            results += synthesize_batch([p for _, p in gen[a:a + chunk]])
    else:
        results = [synthesize(p) for _, p in gen]
    dt = time.perf_counter() - t0
    w1 = time.time()
    s = _summary(ks, results, [m for m, _ in gen])
    s["seconds"] = dt
    s["span"] = (w0, w1)
    return s


def warm(_=None) -> int:
    from synthesis.spatial2r import synthesize_batch

    synthesize_batch([triple(10**9)[1]])
    return os.getpid()


def run_pool(ex, ks, workers: int, chunk: int, mode: str) -> tuple[float, dict]:
    """Solve the triples ks on the pool: one task per worker (its share, in chunks).
    Returns (wall seconds from the first solve's start to the last one's end, merged
    summary; its "round_trip" is the time from submitting the tasks to the last result,
    which includes making the random triples and checking the answers)."""
    shares = [list(ks[i::workers]) for i in range(workers)] if len(ks) >= workers else [list(ks)]
    t0 = time.perf_counter()
    parts = list(ex.map(solve_chunk, [(s, chunk, mode) for s in shares if s]))
    round_trip = time.perf_counter() - t0
    wall = max(p["span"][1] for p in parts) - min(p["span"][0] for p in parts)
    total = {"round_trip": round_trip, "n": 0, "found": 0, "mechanisms": 0, "uncertified": [], "detour": 0, "full": 0, "paths": 0,
             "cpu_seconds": 0.0}
    for p in parts:
        for key in ("n", "found", "mechanisms", "detour", "full", "paths"):
            total[key] += p[key]
        total["uncertified"] += p["uncertified"]
        total["cpu_seconds"] += p["seconds"]
    return wall, total


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="triples for the throughput row")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=1024, help="triples per synthesize_batch call")
    ap.add_argument("--one-by-one", type=int, default=400, help="triples for the one-by-one loop")
    ap.add_argument("--sizes", default="1,10,100,1000,10000", help="batch sizes N for time per solve vs N")
    ap.add_argument("--recall", type=int, default=0, help="triples for the recall run (0: the --n run)")
    ap.add_argument("--phc-runs", type=int, default=1)
    ap.add_argument("--plot", default=None, help="PNG of time per solve against N")
    args = ap.parse_args(argv)

    from synthesis.homotopy import kernels, phcpack
    from synthesis.poses import read_poses
    from synthesis.spatial2r import two_r_system
    from synthesis.spatial2r.synthesize import solver_parameters

    print(f"compiled kernel: {'yes' if kernels.available() else 'no (numpy formulas)'}; {args.workers} worker processes; "
          f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    phc = []
    if args.phc_runs > 0 and phcpack.available():
        params, _, _ = solver_parameters(read_poses(ROOT / "synthesis" / "data" / "wpst_poses.toml").poses)
        for _ in range(args.phc_runs):
            phc.append(phcpack.run_phc(two_r_system(), params, timeout=3600).elapsed_s)
    elif args.phc_runs > 0:
        print(f"phc -b: not run; {phcpack.INSTALL_HINT}")
    phc_s = statistics.median(phc) if phc else None

    with ProcessPoolExecutor(args.workers) as ex:
        list(ex.map(warm, range(args.workers)))
        wall_b, sb = run_pool(ex, range(args.n), args.workers, args.chunk, "batch")
        wall_1, s1 = run_pool(ex, range(args.one_by_one), args.workers, args.chunk, "one")
        sizes = [int(v) for v in args.sizes.split(",") if v]
        per_n = []
        for N in sizes:
            if N == args.n:
                per_n.append((N, wall_b / N))
                continue
            w, _ = run_pool(ex, range(10**7, 10**7 + N), args.workers, args.chunk, "batch")
            per_n.append((N, w / N))
        rec = None
        if args.recall and args.recall != args.n:
            wall_r, rec = run_pool(ex, range(2 * 10**7, 2 * 10**7 + args.recall), args.workers, args.chunk, "batch")
            per_n.append((args.recall, wall_r / args.recall))

    rate_b, rate_1 = args.n / wall_b, args.one_by_one / wall_1
    print(f"\n{'':44s}{'s per solve':>12s}{'solves/s':>11s}{'vs phc -b':>11s}{'vs one-by-one':>15s}")
    if phc_s:
        print(f"{'phc -b, seed-002 system (264 paths)':44s}{phc_s:12.3f}{1 / phc_s:11.3f}{'1x':>11s}{'':>15s}"
              f"   (median of {len(phc)}: {', '.join(f'{v:.1f}' for v in phc)} s)")

    def ratio(t):
        return f"{phc_s / t:.0f}x" if phc_s else "-"

    print(f"{f'synthesize() one by one, {args.workers} processes':44s}{1 / rate_1:12.5f}{rate_1:11.1f}"
          f"{ratio(1 / rate_1):>11s}{'1x':>15s}   ({args.one_by_one} triples in {wall_1:.1f} s)")
    print(f"{f'synthesize_batch, {args.workers} processes, N = {args.n}':44s}{1 / rate_b:12.5f}{rate_b:11.1f}"
          f"{ratio(1 / rate_b):>11s}{f'{rate_b / rate_1:.1f}x':>15s}   ({wall_b:.1f} s wall, "
          f"{sb['cpu_seconds']:.1f} s in the workers' solves; {sb['round_trip']:.1f} s with making the triples "
          "and checking the answers)")
    print("\ntime per solve against N (batched, same pool):")
    for N, t in sorted(per_n):
        print(f"  N = {N:7d}: {t * 1e3:8.3f} ms per solve ({1 / t:8.1f} solves/s)")

    def recall_lines(s, label):
        print(f"\n{label}: generating mechanism found in {s['found']}/{s['n']} ({100.0 * s['found'] / s['n']:.3f} %); "
              f"{s['mechanisms']} mechanisms, {len(s['uncertified'])} not certified; {s['detour']} took the detour, "
              f"{s['full']} the full 264-path solve; {s['paths']} parameter paths tracked first")
        for k, cond, note in s["uncertified"][:20]:
            print(f"  triple {k}: condition number {cond:.2e}: {note}")

    recall_lines(sb, f"recall, the N = {args.n} run")
    recall_lines(s1, "recall, the one-by-one run")
    if rec is not None:
        recall_lines(rec, f"recall, {args.recall} triples")

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        ns, ts = zip(*sorted(per_n))
        ax.loglog(ns, np.array(ts) * 1e3, "o-", label=f"synthesize_batch, {args.workers} processes")
        ax.axhline(1e3 / rate_1, color="C1", ls="--", label="synthesize() one by one")
        ax.axhline(1.0, color="k", ls=":", label="1000 solves/s")
        ax.set_xlabel("triples N")
        ax.set_ylabel("wall time per solve (ms)")
        ax.set_title("spatial 2R synthesis, certified, 2 cores")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"\nwrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
