"""Endgames: endpoints at s = 0 (t = 1), singular or not.

Near s = 0 a path is a Puiseux series X(s) = X0 + a s^{1/c} + ..., c the path's cycle
(winding) number; X0 may be a regular solution (c = 1), a singular one, or a point at
infinity (in homogeneous coordinates those are finite points with some h_g = 0).

Power-series endgame (the default; Morgan, Sommese & Wampler, Numer. Math. 63, 1992;
Bates et al., *Numerically solving polynomial systems with Bertini*, SIAM 2013, §3.3).
The path is sampled at s_k = s_0 ρ^k with its velocity. The cycle number is
estimated from three samples, c ≈ log ρ / log(|X_k - X_{k-1}| / |X_{k-1} - X_{k-2}|),
and the endpoint from the cubic Hermite interpolant of the last two samples in
w = s^{1/c} (values and dX/dw = c w^{c-1} dX/ds) evaluated at w = 0. The endgame
stops when two successive estimates agree.

Cauchy endgame (``method="cauchy"``). Tracking around the circle |s| = r returns to
the starting point after exactly c loops, and the endpoint is the mean of X over
them (Cauchy's integral formula, trapezoid rule on ``samples`` points per loop); the
estimate is repeated on shrinking circles until two agree. It costs more loops but
gives the cycle number exactly; it is the check on the power-series estimate.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverError
from .tracker import (DONE, MAX_STEPS, MIN_STEP, RUNNING, STATUS_TEXT, Circle, LogRadial, TrackerOptions, advance, newton,
                      restrict, track, velocity)


@dataclass(frozen=True)
class EndgameOptions:
    """Settings of the endgames."""

    method: str = "power_series"  # or "cauchy"
    start_radius: float = 0.1  # the endgame starts at s = start_radius (t = 0.9)
    ratio: float = 0.25  # s_{k+1} = ratio s_k (power series); circle radii (Cauchy)
    min_radius: float = 1e-12  # the endgame gives up below this s
    max_cycle: int = 12  # largest cycle number considered
    agreement_tol: float = 1e-8  # two successive estimates agree (relative max-norm)
    # a path with cycle number one ends as soon as Newton's method on the target system,
    # started from the estimate, converges to newton_tol within four iterations
    newton_exit: bool = True
    newton_tol: float = 1e-11
    # a path is at infinity once |h_g| / max|X_g| < infinity_ratio and its valuation
    # (the exponent ν in |h_g| ~ s^ν) has stayed above min_valuation for three samples.
    # A path to a large finite root (|x| ~ 1e2 on the hard triples of issue 17) can grow
    # steadily on its way there: at 1e-3 such paths were called infinite, at 1e-5 none
    infinity_ratio: float = 1e-5
    min_valuation: float = 0.1
    # a path that stops in the endgame zone (step size below the minimum, or too many steps:
    # the accuracy limit of double precision, e.g. a singular point at infinity where the
    # Jacobian's condition number grows like a power of 1/s) is at infinity, not failed, when
    # in one of the groups ``stall_infinity_groups`` (indices into the partition) the
    # valuation of h_g stayed positive and steady over its last three samples, and the
    # samples' geometric convergence bounds h_g / max|X_g| at s = 0 by ``stall_infinity_ratio``
    # (:func:`stalled_at_infinity`). Off by default: give the groups in which no wanted
    # solution can have a ratio that small (for the 2R system, the unit vectors F and W1 of
    # every real mechanism have ratio at least 1)
    stall_infinity_groups: tuple = ()
    stall_infinity_ratio: float = 0.1
    # Cauchy only
    samples: int = 16
    closure_tol: float = 1e-8
    # inside the endgame zone: max_steps counts the steps between two samples (a path to a
    # large, ill-conditioned root needs more than 40 there; a singular one fails sooner)
    tracker: TrackerOptions = field(
        default_factory=lambda: TrackerOptions(
            tol=1e-9, target_error=1e-4, max_first_correction=3e-3, min_step=1e-9, max_steps=300, max_step=0.7
        )
    )


def _hermite_at_zero(wa, wb, Xa, Xb, Da, Db):
    """Cubic Hermite interpolant through (wb, Xb, Db), (wa, Xa, Da) evaluated at w = 0."""
    h = (wa - wb)[:, None]
    th = (-wb / (wa - wb))[:, None]
    h00 = 2 * th**3 - 3 * th**2 + 1
    h10 = th**3 - 2 * th**2 + th
    h01 = -2 * th**3 + 3 * th**2
    h11 = th**3 - th**2
    return h00 * Xb + h10 * h * Db + h01 * Xa + h11 * h * Da


def _h_ratios(X, groups_h):
    """|h_g| / max(|X_g|) for every group (N, m); ``groups_h`` lists (columns, h column)."""
    out = np.empty((X.shape[0], len(groups_h)))
    for g, (cols, hc) in enumerate(groups_h):
        out[:, g] = np.abs(X[:, hc]) / np.maximum(np.max(np.abs(X[:, cols]), axis=1), np.abs(X[:, hc]))
    return out


def stalled_at_infinity(HX, HS, nu, groups_h, options: EndgameOptions):
    """Which of the paths that stopped in the endgame zone are at infinity, and the evidence.

    ``HX`` (3, N, n) and ``HS`` (3, N) are each path's last three endgame samples (oldest
    first, at s_k = start_radius ratio^k), ``nu`` (2, N, m) the valuations of h_g / max|X_g|
    measured between them (|h_g| ~ s^ν). A path is at infinity in a group g of
    ``options.stall_infinity_groups`` when

    * h_g decays steadily: ν >= ``min_valuation`` on both intervals, the two estimates
      within a factor of two of each other (near s = 0 a path is a Puiseux series, and
      the valuation estimates settle to the exponent of h_g's leading term: Morgan, Sommese
      & Wampler, Numer. Math. 63, 1992; HomotopyContinuation.jl's ``judge`` declares a path
      at infinity from such valuation estimates that agree, with a negative valuation in
      affine coordinates, i.e. a positive one of h_g);
    * the group's coordinates X_g, h_g converge geometrically: q = |Δ_2| / |Δ_1| < 1 for the
      differences of successive samples, as a power series in s^(1/c) makes them;
    * and the motion still to come, at most R = |Δ_2| q / (1 - q) by the same geometric
      decrease, cannot lift the ratio: (|h_g| + R) / (max|X_g| - R) at the last sample, a
      bound on h_g / max|X_g| at s = 0, is at most ``options.stall_infinity_ratio``.

    The bound is the safeguard: in a group where every wanted solution has h_g / max|X_g|
    of order one (unit vectors), a path held below it does not end at one of them.
    Returns (mask (N,), messages: the evidence, or None).
    """
    e = options
    N = HX.shape[1]
    out = np.zeros(N, dtype=bool)
    why: list[str | None] = [None] * N
    if not e.stall_infinity_groups or not groups_h:
        return out, why
    bad = [g for g in e.stall_infinity_groups if not 0 <= int(g) < len(groups_h)]
    if bad:
        raise SolverError(f"stall_infinity_groups {bad} name no group of the partition (groups 0 .. {len(groups_h) - 1})")
    ok = np.isfinite(HX).all(axis=(0, 2)) & np.isfinite(HS).all(axis=0)
    for g in e.stall_infinity_groups:
        cols, hc = groups_h[g]
        cg = list(cols) + [hc]
        with np.errstate(divide="ignore", invalid="ignore"):
            d1 = np.max(np.abs(HX[1][:, cg] - HX[0][:, cg]), axis=1)
            d2 = np.max(np.abs(HX[2][:, cg] - HX[1][:, cg]), axis=1)
            q = d2 / d1
            R = d2 * q / (1.0 - q)
            bound = (np.abs(HX[2, :, hc]) + R) / (np.max(np.abs(HX[2][:, cols]), axis=1) - R)
        n0, n1 = nu[0, :, g], nu[1, :, g]
        steady = (n0 >= e.min_valuation) & (n1 >= e.min_valuation) & (np.maximum(n0, n1) <= 2 * np.minimum(n0, n1))
        hit = (ok & steady & (q > 0) & (q < 1) & np.isfinite(bound) & (bound > 0)
               & (bound <= e.stall_infinity_ratio) & ~out)
        for i in np.nonzero(hit)[0]:
            why[i] = (f"at infinity: over its last three endgame samples (s = {HS[0, i]:.3g} .. {HS[2, i]:.3g}) the "
                      f"homogenising coordinate of group {g} decayed as s^{n0[i]:.2f}, then s^{n1[i]:.2f}, and the "
                      f"samples' geometric convergence (ratio {q[i]:.2f}) bounds |h|/max|X| there by {bound[i]:.2g} "
                      "at s = 0")
        out |= hit
    return out, why


def cauchy_endgame(hom, X, options: EndgameOptions = EndgameOptions()):
    """Cauchy endgame from points ``X`` at s = start_radius (real). Same return as
    :func:`power_series_endgame`; ``cycle`` is the number of loops that closed."""
    o = options
    N, n = X.shape
    M = o.samples
    r = np.full(N, o.start_radius)
    cur = np.array(X, dtype=complex, copy=True)  # point at s = r on the positive real axis
    est = np.full((N, n), np.nan + 0j)
    prev = np.full((N, n), np.nan + 0j)
    cycle = np.zeros(N, dtype=np.int64)
    converged = np.zeros(N, dtype=bool)
    failed = np.zeros(N, dtype=bool)
    reason: list[str | None] = [None] * N
    steps = np.zeros(N, dtype=np.int64)
    active = np.arange(N)
    dtheta = 2 * np.pi / M
    loop_opts = TrackerOptions(
        tol=o.tracker.tol, target_error=o.tracker.target_error, max_first_correction=o.tracker.max_first_correction,
        initial_step=dtheta, max_step=dtheta,
    )
    while active.size:
        A = active
        start_pt = cur[A].copy()
        pts = cur[A].copy()
        sums = np.zeros((A.size, n), dtype=complex)
        closed = np.zeros(A.size, dtype=bool)
        lost = np.zeros(A.size, dtype=bool)
        loops = np.zeros(A.size, dtype=np.int64)
        for k in range(M * o.max_cycle):
            live = np.nonzero(~closed & ~lost)[0]
            if live.size == 0:
                break
            sums[live] += pts[live]
            th0 = np.full(live.size, (k % M) * dtheta)
            res = track(restrict(hom, A[live]), pts[live], th0, th0 + dtheta, Circle, r[A[live]], loop_opts)
            steps[A[live]] += res["steps"]
            ok = res["status"] == DONE
            pts[live] = res["X"]
            lost[live[~ok]] = True
            if (k + 1) % M == 0:
                loops[live] += 1
                scale = 1.0 + np.max(np.abs(start_pt[live]), axis=1)
                back = np.max(np.abs(pts[live] - start_pt[live]), axis=1) <= o.closure_tol * scale
                closed[live[back & ok]] = True
        still = []
        for j, i in enumerate(A):
            if lost[j]:
                failed[i] = True
                reason[i] = f"Cauchy loop at radius {r[i]:.3g} lost the path"
                continue
            if closed[j]:
                prev[i] = est[i]
                est[i] = sums[j] / (M * loops[j])
                cycle[i] = loops[j]
                scale = 1.0 + np.max(np.abs(est[i]))
                if np.isfinite(prev[i]).all() and np.max(np.abs(est[i] - prev[i])) <= o.agreement_tol * scale:
                    converged[i] = True
                    continue
            # not closed within max_cycle loops (a branch point inside the circle) or not yet settled
            still.append(i)
        still = np.array(still, dtype=np.int64)
        nxt = r[still] * o.ratio
        over = still[nxt < o.min_radius]
        for i in over:
            reason[i] = reason[i] or f"Cauchy estimates did not settle down to radius {r[i]:.3g}"
        go = still[nxt >= o.min_radius]
        if go.size == 0:
            break
        res = track(restrict(hom, go), cur[go], -np.log(r[go]), -np.log(r[go] * o.ratio), LogRadial, None, o.tracker)
        steps[go] += res["steps"]
        ok = res["status"] == DONE
        cur[go] = res["X"]
        r[go] *= o.ratio
        for i in go[~ok]:
            failed[i] = True
            reason[i] = f"lost the path moving in to radius {r[i]:.3g}"
        active = go[ok]
    best = np.where(np.isfinite(est).all(axis=1)[:, None], est, cur)
    return {
        "X": best,
        "converged": converged,
        "cycle": cycle,
        "radius": r,
        "failed": failed & ~converged,
        "failed_reason": reason,
        "steps": steps,
    }


def track_to_end(hom, X0, tracker: TrackerOptions, options: EndgameOptions = EndgameOptions(), groups_h=None):
    """Track every path from s = 1 to its end with the power-series endgame, in one loop.

    The main run (s from 1 to ``start_radius``) and the endgame samples (s_k =
    start_radius ratio^k) are checkpoints of the same batched tracking loop, so
    every step of every path is taken in one large batch. Inside the endgame zone
    the endgame's tracker settings (``options.tracker``: tolerance, minimum step,
    steps per sample) apply.

    A path is at infinity when, in some group, h_g / max|X_g| is below ``infinity_ratio``
    with a steady positive valuation; and, in the groups ``stall_infinity_groups``, when it
    stops in the endgame zone with the evidence :func:`stalled_at_infinity` asks for.

    Returns a dict: ``X`` (endpoint estimates, or the last point), ``converged``,
    ``cycle``, ``infinite``, ``reached_endgame``, ``failed``, ``failed_reason`` (why a
    path failed; for a stopped path found at infinity, the evidence), ``steps``,
    ``rejected``, ``tau``.
    """
    o, e = tracker, options
    X = np.array(X0, dtype=complex, copy=True)
    N, n = X.shape
    tau = np.zeros(N)
    tau_eg = -np.log(e.start_radius)
    dtau = -np.log(e.ratio)
    tau_max = -np.log(e.min_radius)
    v, okv = velocity(hom, X, tau, np.zeros(N), LogRadial)
    step = np.full(N, o.initial_step)
    status = np.where(okv, RUNNING, -1)
    steps = np.zeros(N, dtype=np.int64)
    steps_main = np.zeros(N, dtype=np.int64)
    seg_steps = np.zeros(N, dtype=np.int64)
    rejected = np.zeros(N, dtype=np.int64)
    next_cp = np.full(N, tau_eg)
    in_eg = np.zeros(N, dtype=bool)
    nan = np.nan + 0j
    HX = np.full((3, N, n), nan)
    HD = np.full((3, N, n), nan)
    HS = np.full((3, N), np.nan)
    m = 0 if groups_h is None else len(groups_h)
    rho = np.full((2, N, m), np.nan)
    nu = np.full((2, N, m), np.nan)
    est = np.full((N, n), nan)
    cycle = np.zeros(N, dtype=np.int64)
    samples = np.zeros(N, dtype=np.int64)
    converged = np.zeros(N, dtype=bool)
    infinite = np.zeros(N, dtype=bool)
    failed = ~okv
    reason: list[str | None] = [None if k else "the start point is singular" for k in okv]
    zeros = np.zeros(N)
    kappa = np.full(N, np.nan)  # Newton's quadratic constant along each path (see tracker.newton)
    eg_o = e.tracker
    while True:
        idx = np.nonzero(status == RUNNING)[0]
        if idx.size == 0:
            break
        # endgame paths use the endgame's tracker settings
        main_i = idx[~in_eg[idx]]
        eg_i = idx[in_eg[idx]]
        for sub, opts in ((main_i, o), (eg_i, eg_o)):
            if sub.size == 0:
                continue
            kap = kappa[sub]
            accept, Xc, tn, vn, newstep, reached = advance(
                restrict(hom, sub), LogRadial, X[sub], tau[sub], v[sub], step[sub], next_cp[sub], zeros[sub], opts, kap
            )
            kappa[sub] = kap
            acc = sub[accept]
            X[acc], tau[acc], v[acc] = Xc[accept], tn[accept], vn[accept]
            step[sub] = newstep
            rejected[sub[~accept]] += 1
            steps[sub] += 1
            seg_steps[sub] += 1
            # failures
            too_small = sub[step[sub] < opts.min_step]
            too_many = sub[seg_steps[sub] >= (opts.max_steps if opts is eg_o else o.max_steps)]
            for i, why in [(i, MIN_STEP) for i in too_small] + [(i, MAX_STEPS) for i in too_many]:
                if status[i] != RUNNING:
                    continue
                status[i] = why
                failed[i] = True
                where = f"in the endgame at s = {np.exp(-tau[i]):.3g}" if in_eg[i] else f"at t = {1 - np.exp(-tau[i]):.6g}"
                reason[i] = f"tracking stopped {where}: {STATUS_TEXT[why]}"
            C = sub[reached]
            C = C[status[C] == RUNNING]
            if C.size == 0:
                continue
            seg_steps[C] = 0
            # a checkpoint: record a sample of the endgame
            steps_main[C[~in_eg[C]]] = steps[C[~in_eg[C]]]
            in_eg[C] = True
            step[C] = np.maximum(step[C], 0.25 * dtau)
            sC = np.exp(-tau[C])
            HX[0, C], HX[1, C], HX[2, C] = HX[1, C], HX[2, C], X[C]
            HD[0, C], HD[1, C], HD[2, C] = HD[1, C], HD[2, C], -v[C] / sC[:, None]
            HS[0, C], HS[1, C], HS[2, C] = HS[1, C], HS[2, C], sC
            samples[C] += 1
            done = np.zeros(C.size, dtype=bool)
            B = samples[C] >= 2
            if B.any():
                Cb = C[B]
                d1 = np.max(np.abs(HX[1, Cb] - HX[0, Cb]), axis=1)
                d2 = np.max(np.abs(HX[2, Cb] - HX[1, Cb]), axis=1)
                with np.errstate(divide="ignore", invalid="ignore"):
                    q = d2 / d1
                    c_est = np.log(e.ratio) / np.log(q)
                c_est = np.where((q > 0) & (q < 1) & np.isfinite(c_est), c_est, 1.0)
                c = np.clip(np.rint(c_est), 1, e.max_cycle).astype(np.int64)
                c[samples[Cb] < 3] = 1
                wa = HS[1, Cb] ** (1.0 / c)
                wb = HS[2, Cb] ** (1.0 / c)
                Da = HD[1, Cb] * (c * HS[1, Cb] / wa)[:, None]
                Db = HD[2, Cb] * (c * HS[2, Cb] / wb)[:, None]
                E = _hermite_at_zero(wa, wb, HX[1, Cb], HX[2, Cb], Da, Db)
                prev = est[Cb]
                est[Cb] = E
                cycle[Cb] = c
                scale = 1.0 + np.max(np.abs(E), axis=1)
                agree = np.isfinite(prev).all(axis=1) & (np.max(np.abs(E - prev), axis=1) <= e.agreement_tol * scale)
                # a path that looks regular (c = 1): Newton on the target itself (s = 0) from the
                # estimate; quadratic convergence there ends the endgame early
                try_newton = np.nonzero((c == 1) & ~agree)[0]
                if e.newton_exit and try_newton.size:
                    Xn, conv, _, _, _ = newton(restrict(hom, Cb[try_newton]), E[try_newton], np.zeros(try_newton.size, dtype=complex), e.newton_tol, 4)
                    hit = try_newton[conv]
                    est[Cb[hit]] = Xn[conv]
                    agree[hit] = True
                converged[Cb[agree]] = True
                done[B] = agree
            if m:
                r_now = _h_ratios(X[C], groups_h)
                with np.errstate(divide="ignore", invalid="ignore"):
                    nu_new = np.log(r_now / rho[1, C]) / np.log(e.ratio)
                rho[0, C], rho[1, C] = rho[1, C], r_now
                nu[0, C], nu[1, C] = nu[1, C], nu_new
                steady = (
                    (nu[0, C] >= e.min_valuation)
                    & (nu[1, C] >= e.min_valuation)
                    & (np.abs(nu[1, C] - nu[0, C]) <= 0.5 * e.min_valuation)
                    & (r_now < e.infinity_ratio)
                )
                inf_now = np.any(steady, axis=1) & ~done
                infinite[C[inf_now]] = True
                done |= inf_now
            status[C[done]] = DONE
            go = C[~done]
            next_cp[go] = tau[go] + dtau
            over = go[next_cp[go] > tau_max]
            for i in over:
                reason[i] = f"endgame estimates did not settle down to s = {np.exp(-tau[i]):.3g}"
            status[over] = DONE
    # a path stopped in the endgame zone (the accuracy limit of double precision near a singular
    # point at infinity) may be at infinity on the evidence of its last samples
    stopped = np.nonzero(failed & in_eg & (samples >= 3) & ~converged & ~infinite)[0]
    if e.stall_infinity_groups and m and stopped.size:
        hit, why = stalled_at_infinity(HX[:, stopped], HS[:, stopped], nu[:, stopped], groups_h, e)
        for j in np.nonzero(hit)[0]:
            i = stopped[j]
            infinite[i] = True
            reason[i] = f"{why[j]} ({reason[i]})"
    best = np.where(np.isfinite(est).all(axis=1)[:, None], est, X)
    return {
        "X": best,
        "converged": converged,
        "cycle": cycle,
        "infinite": infinite,
        "reached_endgame": in_eg,
        "failed": failed & ~converged & ~infinite,
        "failed_reason": reason,
        "steps": steps,
        "steps_to_endgame": np.where(in_eg, steps_main, steps),
        "rejected": rejected,
        "tau": tau,
    }


__all__ = ["EndgameOptions", "cauchy_endgame", "track_to_end", "stalled_at_infinity"]
