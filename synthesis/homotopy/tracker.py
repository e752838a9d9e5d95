"""Predictor-corrector path tracking of many paths at once (numpy, complex128).

The homotopy is written in s = 1 - t, the distance to the target system: paths run
from s = 1 (start system) to s = 0 (target). Every path is advanced in a real path
parameter τ along a curve s(τ) of the complex plane:

* :class:`LogRadial`: s = e^{-τ}, τ in [0, ∞) — the main run and the endgame's
  radial moves. Near s = 0 an endpoint's Puiseux series x0 + a s^{1/c} is smooth in
  τ, so steps need not shrink as the path nears its end;
* :class:`Circle`: s = r e^{iτ} — loops about s = 0 for the Cauchy endgame.

One step:

* predictor: classical Runge-Kutta of order 4 on the Davidenko equation
  dX/dτ = -H_X^{-1} H_s ds/dτ; the first stage is the velocity left by the last
  Newton iteration of the previous step (one solve with two right-hand sides);
* corrector: Newton's method on H(X, s(τ + Δτ)) = 0, at most ``max_newton``
  iterations, converged when a correction is below ``tol`` while contracting;
* step size from the corrector: the first Newton correction e measures the
  predictor's error (order 5 in Δτ), and the next step is
  Δτ (target_error / e)^{1/5}, clipped to [1/4, 4] times the last one. A step is
  rejected when Newton does not converge or e exceeds ``max_first_correction``
  (the predictor may have left the path's basin); a path fails when its step
  falls below ``min_step`` or it exceeds ``max_steps``.

Norms are max-norms relative to 1 + ||X||. All active paths take their step
together, each with its own Δτ: the cost of a step is a few batched evaluations and
batched linear solves, whatever the number of paths.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RUNNING, DONE, MIN_STEP, MAX_STEPS, NONFINITE = 0, 1, 2, 3, 4
STATUS_TEXT = {
    RUNNING: "running",
    DONE: "done",
    MIN_STEP: "step size fell below the minimum",
    MAX_STEPS: "maximum number of steps reached",
    NONFINITE: "a non-finite value (overflow) on the path",
}


@dataclass(frozen=True)
class TrackerOptions:
    """Settings of the tracker (tolerances are relative: divided by 1 + ||X||_inf)."""

    tol: float = 1e-9
    target_error: float = 1e-6
    max_first_correction: float = 1e-4
    max_newton: int = 3
    initial_step: float = 0.05
    max_step: float = 0.5
    min_step: float = 1e-12
    max_steps: int = 2000


class LogRadial:
    """s = e^{-τ}: τ = 0 is the start system, τ -> ∞ the target."""

    @staticmethod
    def s(tau: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.exp(-tau).astype(complex)

    @staticmethod
    def ds(tau: np.ndarray, r: np.ndarray) -> np.ndarray:
        return -np.exp(-tau).astype(complex)


class Linear:
    """s = 1 - τ, τ in [0, 1]: straight to the target (for paths known to end regular)."""

    @staticmethod
    def s(tau: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (1.0 - tau).astype(complex)

    @staticmethod
    def ds(tau: np.ndarray, r: np.ndarray) -> np.ndarray:
        return -np.ones_like(tau, dtype=complex)


class Circle:
    """s = r e^{iτ}: a loop of radius r about the target as τ runs over [0, 2π)."""

    @staticmethod
    def s(tau: np.ndarray, r: np.ndarray) -> np.ndarray:
        return r * np.exp(1j * tau)

    @staticmethod
    def ds(tau: np.ndarray, r: np.ndarray) -> np.ndarray:
        return 1j * r * np.exp(1j * tau)


def solve_batch(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched A X = B for A (N, n, n), B (N, n, k); returns (X, ok), ok False where
    A is singular or a value is not finite."""
    try:
        X = np.linalg.solve(A, B)
        ok = np.isfinite(X).all(axis=(1, 2))
        if ok.all():
            return X, ok
    except np.linalg.LinAlgError:
        pass
    ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(B), axis=(1, 2))
    X = np.full(B.shape, np.nan, dtype=complex)
    for i in np.nonzero(ok)[0]:
        try:
            X[i] = np.linalg.solve(A[i], B[i])
        except np.linalg.LinAlgError:
            ok[i] = False
    ok &= np.all(np.isfinite(X), axis=(1, 2))
    return X, ok


def restrict(hom, idx: np.ndarray):
    """The homotopy for the rows ``idx`` of the current batch: a homotopy with per-path
    data (each path its own target, :class:`~synthesis.homotopy.parameter.BatchParameterHomotopy`)
    has a ``subset`` method; any other homotopy is the same for every row."""
    sub = getattr(hom, "subset", None)
    return hom if sub is None else sub(idx)


def _norm(v: np.ndarray) -> np.ndarray:
    return np.max(np.abs(v), axis=1)


def velocity(hom, X, tau, r, pm):
    """dX/dτ at the points X for the curve ``pm``; returns (v, ok)."""
    lin = getattr(hom, "linearized", None)
    if lin is not None:  # evaluation and solve in one call
        _, v, ok = lin(X, pm.s(tau, r), pm.ds(tau, r), newton=False)
        return v, ok
    _, A, Hs = hom.evaluate(X, pm.s(tau, r), need_h=False)
    y, ok = solve_batch(A, (-Hs * pm.ds(tau, r)[:, None])[..., None])
    return hom.lift(y[..., 0]), ok


def newton(hom, X, s, tol, max_iter, ds=None, kappa=None):
    """Newton's method on H(·, s) = 0 for a batch of points X (N, n).

    Converged when the error left after a correction, estimated from the contraction
    θ = |dx_k| / |dx_{k-1}| as θ / (1 - θ) |dx_k| (or |dx_1| itself after the first),
    is below ``tol`` (relative), every correction at most half the previous one.
    ``kappa`` (N,) are estimates of Newton's quadratic constant (|dx_2| / |dx_1|^2,
    measured on earlier steps of the same paths): where given, the first correction
    is enough when 16 κ |dx_1|^2, a bound on the error it leaves, is below ``tol``
    (and |dx_1| < 1e-3) — one
    evaluation fewer per step on well-behaved paths; it is updated in place whenever
    a second correction is computed.
    Returns (X, converged, iterations, first_correction, v). When ``ds`` (ds/dτ at
    s) is given, ``v`` is the path velocity dX/dτ from the Jacobian of the last
    iteration (NaN where not converged).
    """
    X = X.copy()
    N, n = X.shape
    conv = np.zeros(N, dtype=bool)
    iters = np.zeros(N, dtype=np.int64)
    first = np.full(N, np.inf)
    prev = np.full(N, np.inf)
    v = np.full((N, n), np.nan + 0j)
    live = np.arange(N)
    want_v = ds is not None
    for k in range(max_iter):
        if live.size == 0:
            break
        h = hom if live.size == N else restrict(hom, live)
        lin = getattr(h, "linearized", None)
        if lin is not None:  # evaluation and solve in one call
            dx, vk, ok = lin(X[live], s[live], ds[live] if want_v else None, newton=True)
        else:
            H, A, Hs = h.evaluate(X[live], s[live], need_t=want_v)
            if want_v:
                rhs = np.stack([-H, -Hs * ds[live][:, None]], axis=2)
            else:
                rhs = -H[..., None]
            sol, ok = solve_batch(A, rhs)
            dx = hom.lift(sol[:, :, 0])
            vk = hom.lift(sol[:, :, 1]) if want_v else None
        dn = np.where(ok, _norm(dx) / (1.0 + _norm(X[live])), np.inf)
        X[live[ok]] += dx[ok]
        iters[live] += 1
        if k == 0:
            first[live] = dn
            left = dn
            if kappa is not None:
                kl = kappa[live]
                known = np.isfinite(kl) & (dn < 1e-3)
                left = np.where(known, np.minimum(dn, 16.0 * kl * dn * dn), dn)
            contracting = np.ones(live.size, dtype=bool)
        else:
            theta = dn / prev[live]
            contracting = theta <= 0.5
            left = dn * theta / (1.0 - np.minimum(theta, 0.5))
            if kappa is not None and k == 1:
                good = ok & (prev[live] > 0) & np.isfinite(prev[live])
                kappa[live[good]] = dn[good] / prev[live][good] ** 2
        prev[live] = dn
        done = ok & (left < tol) & contracting
        if want_v:
            v[live[done]] = vk[done]
        conv[live[done]] = True
        live = live[~done & ok & contracting]
    return X, conv, iters, first, v


def advance(hom, pm, X, tau, v, step, tau_target, r, o: TrackerOptions, kappa=None):
    """One predictor-corrector step for a batch, each path with its own step size,
    truncated so as not to pass ``tau_target``.

    Returns (accept, X_new, tau_new, v_new, next_step, reached): for rejected paths the
    new values are meaningless and ``next_step`` is the reduced step; ``reached`` marks
    accepted steps that landed on ``tau_target``. ``kappa`` (per path, updated in
    place) lets Newton's method stop after one correction, see :func:`newton`.
    """
    remaining = tau_target - tau
    h = np.minimum(step, remaining)
    last = h >= remaining
    tn = np.where(last, tau_target, tau + h)
    hh = (tn - tau)[:, None]
    k2, o2 = velocity(hom, X + 0.5 * hh * v, tau + 0.5 * hh[:, 0], r, pm)
    k3, o3 = velocity(hom, X + 0.5 * hh * k2, tau + 0.5 * hh[:, 0], r, pm)
    k4, o4 = velocity(hom, X + hh * k3, tn, r, pm)
    okp = o2 & o3 & o4
    Xp = np.where(okp[:, None], X + hh / 6.0 * (v + 2.0 * k2 + 2.0 * k3 + k4), X)
    Xc, conv, iters, first, vn = newton(hom, Xp, pm.s(tn, r), o.tol, o.max_newton, pm.ds(tn, r), kappa)
    accept = okp & conv & (first <= o.max_first_correction) & np.all(np.isfinite(Xc), axis=1)
    err = np.where(np.isfinite(first), first, 1e300)
    factor = np.clip(0.9 * (o.target_error / np.maximum(err, 1e-300)) ** 0.2, 0.25, 4.0)
    newstep = np.where(accept, np.maximum(step, h) * factor, h * np.minimum(factor, 0.5))
    return accept, Xc, tn, vn, np.minimum(newstep, o.max_step), accept & last


def track(hom, X0, tau0, tau1, pm=LogRadial, r=None, options: TrackerOptions = TrackerOptions(), step0=None, v0=None):
    """Track every path i from τ0[i] to τ1[i] (τ1 > τ0) along the curve ``pm``.

    Returns a dict with the end points ``X``, the reached ``tau``, the per-path
    ``status`` (DONE, MIN_STEP, MAX_STEPS, NONFINITE), ``steps`` and ``rejected``
    counts, the last step size ``step`` and the velocity ``v`` dX/dτ at the end.
    ``v0``, the velocity at the start, is computed when not given.
    """
    o = options
    X = np.array(X0, dtype=complex, copy=True)
    N = X.shape[0]
    tau = np.array(np.broadcast_to(tau0, (N,)), dtype=float)
    tau1 = np.array(np.broadcast_to(tau1, (N,)), dtype=float)
    r = np.zeros(N) if r is None else np.array(np.broadcast_to(r, (N,)), dtype=float)
    step = np.full(N, o.initial_step) if step0 is None else np.array(np.broadcast_to(step0, (N,)), dtype=float)
    step = np.clip(step, o.min_step, o.max_step)
    status = np.where(tau >= tau1, DONE, RUNNING)
    steps = np.zeros(N, dtype=np.int64)
    rejected = np.zeros(N, dtype=np.int64)
    if v0 is None:
        v, okv = velocity(hom, X, tau, r, pm)
        status[~okv & (status == RUNNING)] = NONFINITE
    else:
        v = np.array(v0, dtype=complex, copy=True)
    native = getattr(hom, "track_linear", None) if pm is Linear else None
    if native is not None and native(X, tau, tau1, step, v, status, steps, rejected, o):
        return {"X": X, "tau": tau, "status": status, "steps": steps, "rejected": rejected, "step": step, "v": v}
    kappa = np.full(N, np.nan)
    while True:
        idx = np.nonzero(status == RUNNING)[0]
        if idx.size == 0:
            break
        kap = kappa[idx]
        accept, Xc, tn, vn, newstep, reached = advance(
            hom if idx.size == N else restrict(hom, idx), pm, X[idx], tau[idx], v[idx], step[idx], tau1[idx], r[idx], o, kap
        )
        kappa[idx] = kap
        a = idx[accept]
        X[a], tau[a], v[a] = Xc[accept], tn[accept], vn[accept]
        step[idx] = newstep
        rejected[idx[~accept]] += 1
        steps[idx] += 1
        status[idx[reached]] = DONE
        run = status == RUNNING
        status[run & (step < o.min_step)] = MIN_STEP
        status[run & (steps >= o.max_steps)] = MAX_STEPS
    return {"X": X, "tau": tau, "status": status, "steps": steps, "rejected": rejected, "step": step, "v": v}


__all__ = ["TrackerOptions", "track", "advance", "newton", "velocity", "solve_batch", "restrict", "LogRadial", "Linear", "Circle", "STATUS_TEXT"]
