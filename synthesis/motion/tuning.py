"""Automatic tuning of the nine free nodes of the displacement curve (what seed 002 §4.2 does by hand).

The variables are the ordinates θ2 of the free nodes (their abscissae stay where the
linear law put them, as in the paper, Figs. 6-9); the four fixed nodes are never
touched, so the key poses are met exactly. Requirements decided by the key poses
alone (they read only fixed nodes: with the default scene and criteria α1, α3, β and
h) cannot be changed by the curve: they are reported, not optimised.

Stage 1 — the largest smallest margin. With ``m_i`` the normalised margins
(:mod:`synthesis.motion.requirements`) of the requirements the curve can change,

    maximise τ  subject to  m_i(y) >= τ,  r_j(y) >= min_rate,  nodes strictly monotone,

where r_j is the exact smallest rate θ2'/c on knot interval j
(:func:`~synthesis.motion.curve.monotonicity`): monotonicity is a hard constraint,
with ``min_rate`` > 0 keeping the ratio ``i = 1/r`` bounded (default 0.1: i <= 10).
SLSQP (scipy.optimize.minimize) in the epigraph form, from the linear-law nodes and
from ``n_starts - 1`` random perturbations of them (normal, ``spread_deg``, put back
in order within each segment), drawn from ``numpy.random.default_rng(seed)``: the
same seed gives the same result.

Stage 2 — the smoothest ratio among those. From the best stage-1 point, minimise
the ratio's roughness (RMS of di/dθ1, :class:`~synthesis.motion.ratio.TotalRatio`)
subject to every tunable margin >= τ* - ``margin_slack`` and the same monotonicity
constraints. The result is accepted only if it passes :func:`check_monotone` at
``min_rate`` and its smallest margin is no worse than the start's.

Margins are computed on a trajectory of ``samples`` steps per turn during the
search; the before/after tables are re-evaluated at ``report_samples``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..errors import InputError
from ..spatial2r.mechanism import Mechanism
from .curve import DisplacementCurve, check_monotone, monotonicity
from .ratio import TotalRatio
from .requirements import Criteria, RequirementTable, Scene, evaluate
from .trajectory import Replayer


@dataclass(frozen=True)
class TuningOptions:
    """Settings of :func:`tune` (module docstring)."""

    seed: int = 0
    n_starts: int = 4
    spread_deg: float = 4.0
    samples: int = 360
    report_samples: int = 1440
    min_rate: float = 0.1
    margin_slack: float = 0.01
    maxiter: int = 100
    second_arm: str = "half_period"
    root_distance: float | None = None

    def __post_init__(self) -> None:
        if int(self.n_starts) < 1:
            raise InputError(f"n_starts = {self.n_starts!r} must be >= 1")
        if not (math.isfinite(self.min_rate) and self.min_rate > 0):
            raise InputError(f"min_rate = {self.min_rate!r} must be > 0 (monotone curve, bounded ratio); 0.1 means i <= 10")
        if not (math.isfinite(self.spread_deg) and self.spread_deg >= 0):
            raise InputError(f"spread_deg = {self.spread_deg!r} must be >= 0 deg")
        if not (math.isfinite(self.margin_slack) and self.margin_slack >= 0):
            raise InputError(f"margin_slack = {self.margin_slack!r} must be >= 0")


@dataclass(frozen=True, eq=False)
class TunedDesign:
    """One curve with its requirement table and ratio smoothness."""

    curve: DisplacementCurve
    table: RequirementTable
    roughness: float
    rate_min: float

    def tunable_margin(self, fixed_names) -> float:
        return min(r.normalized_margin for r in self.table.rows if r.name not in fixed_names)


@dataclass(frozen=True, eq=False)
class TuningResult:
    """Before (the linear law, or the given curve) and after tuning.

    ``fixed`` the requirements decided by the key poses alone; ``tau`` the stage-1
    optimum of the smallest tunable normalised margin (at ``options.samples``);
    ``limiting`` the requirements whose margin is within 1e-3 of ``tau`` at the stage-1
    optimum (what stops the smallest margin from growing); ``at_floor`` those that
    stage 2 let down to ``tau - margin_slack`` in exchange for a smoother ratio;
    ``evaluations`` the trajectory replays; ``elapsed_s`` the wall time.
    """

    before: TunedDesign
    after: TunedDesign
    fixed: tuple[str, ...]
    tau: float
    limiting: tuple[str, ...]
    at_floor: tuple[str, ...]
    options: TuningOptions
    starts: int
    evaluations: int
    elapsed_s: float
    message: str = ""

    @property
    def improved(self) -> bool:
        return self.after.tunable_margin(self.fixed) > self.before.tunable_margin(self.fixed)

    def markdown(self) -> str:
        """The before/after table (display units)."""
        lines = ["| # | requirement | bound | before | margin before | after | margin after | pass after | set by |",
                 "|---|---|---|---|---|---|---|---|---|"]
        for b, a in zip(self.before.table.rows, self.after.table.rows):
            db, da = b.as_dict(), a.as_dict()
            lines.append(f"| {a.number} | {a.name} | {da['bound']} | {db['value']:.3f} | {db['margin']:+.3f} "
                         f"({b.normalized_margin:+.3f}) | {da['value']:.3f} | {da['margin']:+.3f} "
                         f"({a.normalized_margin:+.3f}) | {'yes' if a.passed else 'no'} | "
                         f"{'key poses' if a.name in self.fixed else 'curve'} |")
        return "\n".join(lines)


def fixed_requirements(table: RequirementTable, scene: Scene, curve: DisplacementCurve) -> tuple[str, ...]:
    """Names of the requirements that read only fixed nodes (the curve cannot change them)."""
    fixed_nodes = {i + 1 for i in curve.fixed}
    out = []
    for r in table.rows:
        if not r.uses_path and r.points_used and all(scene.node_of(p) in fixed_nodes for p in r.points_used):
            out.append(r.name)
    return tuple(out)


class _Problem:
    """Evaluations shared by objective and constraints, memoised on the free ordinates."""

    def __init__(self, mechanism, curve, scene, criteria, opts):
        self.base = curve
        self.scene, self.criteria, self.opts = scene, criteria, opts
        self.replayer = Replayer(mechanism, curve, opts.samples, second_arm=opts.second_arm,
                                 root_distance=opts.root_distance)
        self.free = np.array(curve.free)
        self.count = 0
        self._memo: dict[bytes, tuple] = {}
        table = evaluate(self.replayer(curve), scene, criteria)
        self.fixed = fixed_requirements(table, scene, curve)
        self.tunable = [i for i, r in enumerate(table.rows) if r.name not in self.fixed]

    def curve(self, y) -> DisplacementCurve:
        v = np.array(self.base.theta2)
        v[self.free] = y
        return self.base.with_nodes(theta2=v)

    def eval(self, y):
        key = np.asarray(y, dtype=float).tobytes()
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        cur = self.curve(y)
        self.count += 1
        table = evaluate(self.replayer(cur), self.scene, self.criteria)
        margins = np.array([table.rows[i].normalized_margin for i in self.tunable])
        rates = np.array([r.rate_min for r in monotonicity(cur).intervals])
        rough = TotalRatio(cur).roughness if np.all(rates > 0) else 1e6
        out = (margins, rates, rough)
        if len(self._memo) > 256:
            self._memo.clear()
        self._memo[key] = out
        return out

    def order(self, y):
        """Differences of consecutive node ordinates in the arm's sense (> 0: monotone nodes)."""
        v = np.array(self.base.theta2)
        v[self.free] = y
        return np.diff(v) * np.sign(self.base.arm_turns)


def _design(curve, replayer_samples, mechanism, scene, criteria, opts) -> TunedDesign:
    rep = Replayer(mechanism, curve, replayer_samples, second_arm=opts.second_arm, root_distance=opts.root_distance)
    table = evaluate(rep(curve), scene, criteria)
    mono = monotonicity(curve)
    rough = TotalRatio(curve).roughness if mono.rate_min > 0 else float("inf")
    return TunedDesign(curve=curve, table=table, roughness=rough, rate_min=mono.rate_min)


def _starts(prob: _Problem, rng: np.random.Generator, n: int, spread: float) -> list[np.ndarray]:
    y0 = np.array(prob.base.theta2)[prob.free]
    starts = [y0]
    full = np.array(prob.base.theta2)
    sk = np.sign(prob.base.arm_turns)
    fixed = list(prob.base.fixed)
    for _ in range(n - 1):
        y = full.copy()
        y[prob.free] = y0 + rng.normal(0.0, spread, y0.size)
        for a, b in zip(fixed[:-1], fixed[1:]):  # keep each segment's nodes in order, inside its fixed ends
            seg = np.sort(sk * y[a + 1:b]) * sk
            lo, hi = sorted((full[a], full[b]))
            width = hi - lo
            y[a + 1:b] = np.clip(seg, lo + 0.02 * width, hi - 0.02 * width)
        starts.append(y[prob.free])
    return starts


def tune(mechanism: Mechanism, curve: DisplacementCurve, scene: Scene, criteria: Criteria = Criteria(),
         options: TuningOptions = TuningOptions()) -> TuningResult:
    """Tune the free nodes of ``curve`` (usually :func:`~synthesis.motion.curve.linear_law_curve`) for the §2
    requirements on ``mechanism`` in ``scene`` (module docstring). Pure and reproducible: the
    randomness is ``numpy.random.default_rng(options.seed)``."""
    if not isinstance(options, TuningOptions):
        raise InputError(f"options must be TuningOptions, got {type(options).__name__}")
    t0 = time.perf_counter()
    opts = options
    prob = _Problem(mechanism, curve, scene, criteria, opts)
    if not prob.tunable:
        raise InputError("no requirement depends on the free nodes with this scene and criteria; nothing to tune")
    before = _design(curve, opts.report_samples, mechanism, scene, criteria, opts)
    rng = np.random.default_rng(opts.seed)
    starts = _starts(prob, rng, int(opts.n_starts), math.radians(opts.spread_deg))
    nfree = len(prob.free)
    eps_order = 1e-4

    cons1 = [
        {"type": "ineq", "fun": lambda z: prob.eval(z[:nfree])[0] - z[nfree]},
        {"type": "ineq", "fun": lambda z: prob.eval(z[:nfree])[1] - opts.min_rate},
        {"type": "ineq", "fun": lambda z: prob.order(z[:nfree]) - eps_order},
    ]
    best = None
    for y0 in starts:
        m0, _, _ = prob.eval(y0)
        z0 = np.append(y0, float(np.min(m0)))
        sol = minimize(lambda z: -z[nfree], z0, method="SLSQP", constraints=cons1,
                       options={"maxiter": int(opts.maxiter), "ftol": 1e-9})
        y = sol.x[:nfree]
        margins, rates, rough = prob.eval(y)
        if np.min(rates) < opts.min_rate * (1 - 1e-6) or np.min(prob.order(y)) <= 0:
            continue
        tau = float(np.min(margins))
        if best is None or tau > best[0] + 1e-9 or (abs(tau - best[0]) <= 1e-9 and rough < best[2]):
            best = (tau, y, rough)
    msg = []
    if best is None:
        y_best, tau = starts[0], float(np.min(prob.eval(starts[0])[0]))
        msg.append("stage 1 found no feasible point; kept the start")
    else:
        tau, y_best = best[0], best[1]

    # stage 2: smoothest ratio with the margins held
    floor = tau - opts.margin_slack
    cons2 = [
        {"type": "ineq", "fun": lambda y: prob.eval(y)[0] - floor},
        {"type": "ineq", "fun": lambda y: prob.eval(y)[1] - opts.min_rate},
        {"type": "ineq", "fun": lambda y: prob.order(y) - eps_order},
    ]
    r0 = prob.eval(y_best)[2]
    sol2 = minimize(lambda y: prob.eval(y)[2] / max(r0, 1e-12), y_best, method="SLSQP", constraints=cons2,
                    options={"maxiter": int(opts.maxiter), "ftol": 1e-10})
    m2, rates2, rough2 = prob.eval(sol2.x)
    if np.min(m2) >= floor - 1e-6 and np.min(rates2) >= opts.min_rate * (1 - 1e-6) and rough2 <= r0:
        y_final = sol2.x
    else:
        y_final = y_best
        msg.append("stage 2 did not keep the margins; kept the stage-1 optimum")

    tuned = prob.curve(y_final)
    check_monotone(tuned, opts.min_rate * (1 - 1e-6))
    after = _design(tuned, opts.report_samples, mechanism, scene, criteria, opts)
    fixed = prob.fixed
    if after.tunable_margin(fixed) < before.tunable_margin(fixed):
        after = before
        msg.append("tuning did not improve on the start; kept it")
    stage1 = evaluate(prob.replayer(prob.curve(y_best)), scene, criteria).rows
    limiting = tuple(stage1[i].name for i in prob.tunable if stage1[i].normalized_margin <= tau + 1e-3)
    at_floor = tuple(r.name for r in after.table.rows
                     if r.name not in fixed and r.normalized_margin <= tau - opts.margin_slack + 1e-3)
    return TuningResult(before=before, after=after, fixed=fixed, tau=float(tau), limiting=limiting,
                        at_floor=at_floor, options=opts,
                        starts=len(starts), evaluations=prob.count, elapsed_s=time.perf_counter() - t0,
                        message="; ".join(msg))


__all__ = ["TuningOptions", "TunedDesign", "TuningResult", "fixed_requirements", "tune"]
