"""Benchmark of the seed-000 optimiser (issue 16): time to a design meeting every target and gear check.

    python benchmarks/bench_seed000_optimiser.py [--seeds 0 1 2] [--method staged|de] [--jobs 1]

From the paper's Table 1 (``synthesis/data/seed000_zhou2023_table1.toml``), the default budget
(``OptimiseSettings()``: the staged CMA-ES method, at most 5000 + 600 evaluations), one run per
seed. Per seed it prints the evaluations and seconds until the first candidate met all ten targets
and every gear check on the fast path, the whole run's time, and the winner's smallest normalised
margin (targets and gear checks) on the full path, with pass/fail. The machine is shared: times
vary by tens of per cent between identical runs, so the summary gives the median, and the
evaluation counts (which do not depend on the load) are printed beside them.

``--method de`` runs the earlier differential evolution with its default budget instead, for
comparison (it does not reach feasibility from Table 1 within that budget).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def run(seed: int, method: str) -> dict:
    from synthesis.trains.design import paper_design
    from synthesis.trains.optimise import OptimiseSettings, optimise

    t = time.perf_counter()
    res = optimise(paper_design(), OptimiseSettings(seed=seed, method=method, progress=False))
    return {"seed": seed, "feasible_evaluations": res.feasible_evaluations, "feasible_s": res.feasible_s,
            "evaluations": res.evaluations, "seconds": time.perf_counter() - t, "score": res.score,
            "passed": res.passed}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--method", choices=("staged", "de"), default="staged")
    ap.add_argument("--jobs", type=int, default=1, help="seeds run in parallel (processes); 1 = one after another")
    a = ap.parse_args(argv)
    print(f"seed-000 optimiser, method {a.method}, default budget, from Table 1; {os.cpu_count()} cores, "
          f"{a.jobs} job(s)")
    if a.jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(run, a.seeds, [a.method] * len(a.seeds)))
    else:
        rows = [run(s, a.method) for s in a.seeds]
    print(f"{'seed':>4}  {'feasible after':>26}  {'whole run':>16}  {'margin':>8}  all met (full path)")
    for r in rows:
        fe = (f"{r['feasible_evaluations']:5d} evals, {r['feasible_s']:6.1f} s" if r["feasible_evaluations"]
              is not None else "never")
        print(f"{r['seed']:>4}  {fe:>26}  {r['evaluations']:5d}, {r['seconds']:6.1f} s  {r['score']:+8.4f}  "
              f"{'yes' if r['passed'] else 'NO'}")
    ok = [r for r in rows if r["feasible_s"] is not None]
    if ok:
        print(f"median time to feasibility {statistics.median(r['feasible_s'] for r in ok):.1f} s "
              f"({len(ok)}/{len(rows)} seeds feasible; median {statistics.median(r['feasible_evaluations'] for r in ok):.0f}"
              f" evaluations); median whole run {statistics.median(r['seconds'] for r in rows):.1f} s")
    return 0 if len(ok) == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
