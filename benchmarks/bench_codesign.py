"""Time the co-design of the bundled seed-002 design: a fresh run and the warm-started one `make demo` does.

    python benchmarks/bench_codesign.py                 # both, printed
    python benchmarks/bench_codesign.py --runs 3        # the median of three of each
    python benchmarks/bench_codesign.py --write synthesis/data/wpst_codesign.json   # refresh the bundled cache

A fresh run tries every mechanism from its requirement-tuned curve (the tuning is timed apart) at every apex
start; the warm run starts from the bundled `wpst_codesign.json`. Both are the stages `synthesis design` runs
(`synthesis.design.stages.codesign_stage`), without the trade-off front, whose time is printed on its own.
There is no peer to run beside it (no other tool co-designs a motion curve with its gears), so the numbers are
absolute: CPU time is printed beside wall time because this machine is shared.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _run(spec, res, own, *, warm: bool, pareto: int = 0):
    from synthesis.design.stages import codesign_stage

    c = dict(spec.codesign)
    if not warm:
        c["warm_start"] = ""
    c["pareto_points"] = pareto
    s = dataclasses.replace(spec, codesign=c)
    t0, c0 = time.perf_counter(), time.process_time()
    cd = codesign_stage(s, res, own)
    return cd, time.perf_counter() - t0, time.process_time() - c0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=1)
    p.add_argument("--write", help="write the fresh run's codesign.json here (the bundled warm start)")
    p.add_argument("--workers", type=int, default=None, help="processes for the starts (default: the design's)")
    a = p.parse_args(argv)
    from synthesis.design import load_design
    from synthesis.design.outputs import _jsonable
    from synthesis.design.stages import motion_stage, synthesis_stage

    spec = load_design()
    if a.workers is not None:
        spec = dataclasses.replace(spec, codesign={**spec.codesign, "workers": a.workers})
    t0 = time.perf_counter()
    res = synthesis_stage(spec)
    own = motion_stage(spec, res, spec.synthesis["mechanism"] - 1)
    print(f"synthesis + tuning of mechanism {own.index + 1}: {time.perf_counter() - t0:.1f} s")
    fresh, warm = [], []
    cd = None
    for _ in range(a.runs):
        cd, wall, cpu = _run(spec, res, own, warm=False)
        fresh.append((wall, cpu))
        print(f"fresh co-design: {wall:.1f} s wall, {cpu:.1f} s CPU in this process; tau {cd.result.tau:+.5f}, "
              f"mechanism {cd.result.point.mechanism + 1}, per mechanism "
              + ", ".join(f"{k + 1}: {t:+.4f}" for k, t in cd.result.per_mechanism), flush=True)
    if a.write:
        from synthesis.atomic import write_text

        doc = {"about": "the bundled seed-002 co-design (warm start of synthesis/data/wpst.toml), written by "
                        f"`python benchmarks/bench_codesign.py --write {a.write}` (seed {spec.codesign['seed']}, "
                        "the settings of wpst.toml [codesign])", **cd.result.as_dict()}
        write_text(a.write, json.dumps(_jsonable(doc), indent=1) + "\n")
        print(f"wrote {a.write}")
        spec = load_design()
    for _ in range(a.runs):
        cdw, wall, cpu = _run(spec, res, own, warm=True)
        warm.append((wall, cpu))
        print(f"warm-started co-design: {wall:.1f} s wall, {cpu:.1f} s CPU; tau {cdw.result.tau:+.5f}", flush=True)
    t0 = time.perf_counter()
    cdp, wall, _ = _run(spec, res, own, warm=True, pareto=spec.codesign["pareto_points"])
    print(f"warm-started co-design with its {len(cdp.pareto)}-point trade-off front: {wall:.1f} s wall")
    print(f"median fresh {statistics.median(w for w, _ in fresh):.1f} s, median warm "
          f"{statistics.median(w for w, _ in warm):.1f} s (the issue's limit: 2 min inside make demo)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
