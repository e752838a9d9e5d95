"""Newton's method with residuals in double-double arithmetic, and the test that decides
whether an endpoint is a solution.

A double-double number is an unevaluated sum hi + lo of two floats with |lo| <= ulp(hi)/2,
about 32 significant digits (Dekker, *Numer. Math.* 18, 1971; Hida, Li & Bailey,
"Algorithms for quad-double precision floating point arithmetic", ARITH-15, 2001).
The error-free transformations used here are

* two_sum(a, b) = (s, e) with s = fl(a + b) and s + e = a + b exactly (Knuth);
* two_prod(a, b) = (p, e) with p = fl(a b) and p + e = a b exactly, by Veltkamp's
  splitting into 26-bit halves (no fused multiply-add needed; exact while |a|, |b| <
  2^996);

on which the sum and product of two double-doubles are built (Hida-Li-Bailey's
"sloppy" product and accurate sum, relative error below 4 u^2 with u = 2^-53).

Newton's method with the residual F(x) evaluated in double-double and the Jacobian
solve in double is iterative refinement (Wilkinson; Higham, *Accuracy and Stability
of Numerical Algorithms*, §12.1): at a regular root with condition number κ the error
contracts by about max(C |e|, κ u) per step, down to about κ u^2 — far below what double
precision can resolve — while at a singular root it contracts only linearly (by 1/2
at a double root) and at a point that is no root it does not contract at all. That is
the classification test of :func:`newton_test`: **an endpoint is a regular solution when
the Newton corrections fall below ``step_tol`` (relative, default 1e-16, under the
resolution of a double) with the last one at most ``contraction`` (0.1) times the one
before**. A non-solution cannot pass it; a regular root of condition number up to
about 1e14 does within a few iterations.

The coefficients of the system are computed in double-double from the parameters when
they are a :class:`~synthesis.homotopy.system.PolynomialMap` (or constants), so the
root refined is the root of the system the floating-point parameters define; other
coefficient functions are used in double (the root of the system with the coefficients
rounded to doubles).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .system import PolynomialMap, System

_SPLIT = 134217729.0  # 2^27 + 1, Veltkamp's constant


# -- real double-double, elementwise on float arrays --------------------------------------
def two_sum(a, b):
    """(s, e): s = fl(a + b), s + e = a + b exactly."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _quick_two_sum(a, b):
    s = a + b
    return s, b - (s - a)


def _split(a):
    t = _SPLIT * a
    hi = t - (t - a)
    return hi, a - hi


def two_prod(a, b):
    """(p, e): p = fl(a b), p + e = a b exactly (Dekker's product with Veltkamp's split)."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def dd_add(ah, al, bh, bl):
    """(ah + al) + (bh + bl) in double-double."""
    s, e = two_sum(ah, bh)
    t, f = two_sum(al, bl)
    s, e = _quick_two_sum(s, e + t)
    return _quick_two_sum(s, e + f)


def dd_mul(ah, al, bh, bl):
    """(ah + al) (bh + bl) in double-double."""
    p, e = two_prod(ah, bh)
    return _quick_two_sum(p, e + (ah * bl + al * bh))


# -- complex double-double: tuples (re_hi, re_lo, im_hi, im_lo) ------------------------------
def cdd(z) -> tuple:
    """A complex array as a complex double-double (lo parts zero)."""
    z = np.asarray(z, dtype=complex)
    zero = np.zeros(z.shape)
    return (z.real.copy(), zero, z.imag.copy(), zero.copy())


def cdd_add(a, b) -> tuple:
    rh, rl = dd_add(a[0], a[1], b[0], b[1])
    ih, il = dd_add(a[2], a[3], b[2], b[3])
    return (rh, rl, ih, il)


def cdd_mul(a, b) -> tuple:
    """(ar + i ai)(br + i bi) = (ar br - ai bi) + i (ar bi + ai br), each part in double-double."""
    p1 = dd_mul(a[0], a[1], b[0], b[1])
    p2 = dd_mul(a[2], a[3], b[2], b[3])
    p3 = dd_mul(a[0], a[1], b[2], b[3])
    p4 = dd_mul(a[2], a[3], b[0], b[1])
    rh, rl = dd_add(p1[0], p1[1], -p2[0], -p2[1])
    ih, il = dd_add(p3[0], p3[1], p4[0], p4[1])
    return (rh, rl, ih, il)


def cdd_to_complex(a) -> np.ndarray:
    """The nearest complex double."""
    return (a[0] + a[1]) + 1j * (a[2] + a[3])


def _take(a, idx, axis=-1) -> tuple:
    return tuple(np.take(v, idx, axis=axis) for v in a)


def _put(dst, key, src) -> None:
    for d, s in zip(dst, src):
        d[key] = s


def _empty(shape) -> tuple:
    return tuple(np.zeros(shape) for _ in range(4))


def _padded_sums(values: tuple, starts: np.ndarray, total: int, n_out: int, present: np.ndarray) -> tuple:
    """Sums of consecutive groups of the last axis (groups start at ``starts``), in
    double-double: group g holds the terms starts[g] .. starts[g+1]-1; output column
    present[g]; outputs not present are zero."""
    lead = values[0].shape[:-1]
    ends = np.append(starts[1:], total)
    counts = ends - starts
    out = _empty(lead + (n_out,))
    if counts.size == 0:
        return out
    acc = _empty(lead + (starts.size,))
    for j in range(int(counts.max())):
        live = np.nonzero(counts > j)[0]
        term = _take(values, starts[live] + j)
        cur = _take(acc, live)
        _put(acc, (..., live), cdd_add(cur, term))
    _put(out, (..., present), acc)
    return out


def _monomials_cdd(levels, n_monomials: int, x: tuple) -> tuple:
    """Monomial values (N, M) in complex double-double along a monomial tree."""
    N = x[0].shape[0]
    M = _empty((N, n_monomials))
    M[0][:, 0] = 1.0
    for idx, parent, var in levels:
        _put(M, (slice(None), idx), cdd_mul(_take(M, parent), _take(x, var)))
    return M


class ExtendedEvaluator:
    """F(x; p) in complex double-double for a :class:`System` at one parameter point, or
    at one parameter point per row (``p`` of shape (N, n_p): then :meth:`residual` takes
    the ``rows`` its points belong to; equal rows share their coefficients, computed once).

    With the compiled kernel (:mod:`synthesis.homotopy.kernels`) the sums are done in C,
    operation for operation as here (the same double-double algorithms in the same
    order), so the results are the same to the last bit."""

    def __init__(self, system: System, p=None):
        c = system._compiled
        self.system = system
        self.c = c
        self.exact_coefficients = True
        pm = getattr(system._coeff_fn, "__self__", None)
        K = system.n_terms
        self.row_of = None
        if p is not None and np.ndim(p) == 2:
            P = np.asarray(p, dtype=complex)
            first: dict[bytes, int] = {}
            self.row_of = np.array([first.setdefault(r.tobytes(), len(first)) for r in P], dtype=np.int64)
            p = P[np.flatnonzero(np.diff(np.concatenate([[-1], np.maximum.accumulate(self.row_of)])) > 0)]
        if system._coeff_fn is None:
            coef = cdd(system._const)
        elif isinstance(pm, PolynomialMap) and p is not None:
            coef = _dd_sums(pm.levels, pm.n_monomials, cdd(np.atleast_2d(np.asarray(p, dtype=complex))),
                            pm._t_mono, cdd(pm._t_coef), pm._starts, pm.n_outputs, pm._present)
            if np.ndim(p) < 2:
                coef = tuple(v[0] for v in coef)
        else:
            coef = cdd(system.coefficients(p))
            self.exact_coefficients = False
        self.coef = _take(coef, c.term_order)  # in sorted-term order
        self.coef_double = cdd_to_complex(coef) if K else np.zeros(0, dtype=complex)
        self.n_equations = system.n_equations
        self._magnitudes = None  # coefficient_magnitudes, when first asked

    @property
    def per_row(self) -> bool:
        """Whether the coefficients are given per row (one parameter point per point)."""
        return self.coef[0].ndim == 2

    def _rows(self, rows):
        if self.row_of is None:
            return rows
        return self.row_of if rows is None else self.row_of[rows]

    def coefficients_double(self, rows=None) -> np.ndarray:
        """The coefficients rounded to double, (K,) or, per row, (len(rows), K)."""
        if not self.per_row:
            return self.coef_double
        r = self._rows(rows)
        return self.coef_double if r is None else self.coef_double[r]

    def coefficient_magnitudes(self, rows=None) -> np.ndarray:
        """|c_k| of the coefficients rounded to double in sorted-term order, (K,) or, per
        row, (len(rows), K); computed once per parameter row."""
        if self._magnitudes is None:
            self._magnitudes = np.abs(self.coef_double)[..., self.c.term_order]
        r = self._rows(rows) if self.per_row else None
        return self._magnitudes if r is None else self._magnitudes[r]

    def residual(self, x: tuple, rows=None) -> tuple:
        """F at points x (complex double-double, each part (N, n)) -> (N, n_equations);
        with per-row coefficients, ``rows`` (N,) says whose coefficients each point takes
        (default: all rows, in order)."""
        c = self.c
        if self.per_row:
            r = self._rows(rows)
            r = np.arange(x[0].shape[0]) if r is None else r
            coef = self.coef
        else:
            r = np.zeros(x[0].shape[0], dtype=np.int64)
            coef = tuple(v[None, :] for v in self.coef)
        return _dd_sums(c.levels, c.n_monomials, x, c.term_mono, coef, c.eq_starts, self.n_equations,
                        np.arange(self.n_equations), r)


def _dd_sums(levels, n_monomials: int, x: tuple, term_mono, coef: tuple, starts, n_out: int, present, rows=None) -> tuple:
    """sum_t coef[rows[i], t] x_i^{e_t} over consecutive groups of terms (group g: terms
    starts[g] .. starts[g+1]-1, written to output present[g]; outputs not present are
    zero), in complex double-double: the monomials along the monomial tree, one product
    each, then the terms added in order to a zero sum. ``coef`` (R, T) per row, or (T,)
    for all rows (``rows`` None)."""
    from . import kernels

    N = x[0].shape[0]
    if rows is None:
        coef = tuple(np.atleast_2d(v) for v in coef)
        rows = np.zeros(N, dtype=np.int64)
    if kernels.dd_available():
        out = kernels.dd_sums(levels, n_monomials, x, term_mono, coef, starts, rows)
    else:
        M = _monomials_cdd(levels, n_monomials, x)
        terms = cdd_mul(_take(M, term_mono), _take(coef, rows, axis=0))
        out = _padded_sums(terms, starts, term_mono.size, starts.size, np.arange(starts.size))
    if starts.size == n_out:
        return out
    full = _empty((N, n_out))
    _put(full, (..., present), out)
    return full


@dataclass(frozen=True)
class NewtonTest:
    """The outcome of :func:`newton_test` for a batch of points (arrays over the batch).

    ``x`` the refined points (double), ``x_lo`` their low parts (x + x_lo is the
    double-double value); ``steps`` (N, k) the relative Newton corrections
    |dx| / (1 + |x|) of every iteration (NaN after a point stopped); ``converged`` the
    test passed (a regular root); ``residual`` ||F(x)||_inf in double-double rounded to
    double; ``backward_error`` max_i |F_i(x)| / sum_k |c_k x^e_k| (componentwise, the
    relative change of the coefficients that makes x an exact root); ``condition`` the
    condition number of the row-scaled Jacobian at x; ``moved`` the relative distance
    from the starting point to x; ``exact_coefficients`` whether the coefficients were
    computed in double-double from the parameters.
    """

    x: np.ndarray
    x_lo: np.ndarray
    steps: np.ndarray
    converged: np.ndarray
    residual: np.ndarray
    backward_error: np.ndarray
    condition: np.ndarray
    moved: np.ndarray
    exact_coefficients: bool


def term_scale(system: System, x: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """sum_k |c_k x^e_k| per equation (N, n_equations) at points x for term coefficients
    ``coef``: the scale of the residual, the denominator of the componentwise backward
    error (Higham, *Accuracy and Stability*, §7.1, applied to the coefficients)."""
    c = system._compiled
    M = np.abs(system.monomials(x))
    mags = np.abs(np.asarray(coef))[..., c.term_order] * M[:, c.term_mono]  # coef (K,) or (N, K)
    return np.add.reduceat(mags, c.eq_starts, axis=1)


def _jacobian_at(system: System, ev: ExtendedEvaluator, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``system.jacobian_terms(x, ev.coefficients_double(rows))``: with per-row coefficients and
    the compiled kernel, point i takes its row of the evaluator's coefficient table in place
    (:func:`~synthesis.homotopy.kernels.jacobian_terms` with ``rows``) instead of a copy of
    the table row by row; the same products, so the same bits."""
    from . import kernels

    c = system._compiled
    if ev.per_row and kernels.dd_available() and len(c.d_term) and x.dtype == complex:
        r = ev._rows(rows)
        table = ev.coef_double
        if r is not None and np.iscomplexobj(table) and table.ndim == 2:
            return kernels.jacobian_terms(c, x, table, c.term_order[c.d_term], system.n_equations, system.n_variables,
                                          rows=r)
    return system.jacobian_terms(x, ev.coefficients_double(rows))


def _term_scale_at(system: System, ev: ExtendedEvaluator, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``term_scale(system, x, ev.coefficients_double(rows))`` with the magnitudes |c_k| of the
    evaluator's coefficients taken once per parameter row (in sorted-term order) instead of
    once per point: the same products and sums, so the same bits."""
    if not ev.per_row:
        return term_scale(system, x, ev.coefficients_double(rows))
    c = system._compiled
    M = np.abs(system.monomials(x))
    return np.add.reduceat(ev.coefficient_magnitudes(rows) * M[:, c.term_mono], c.eq_starts, axis=1)


def condition_numbers(J: np.ndarray) -> np.ndarray:
    """Condition numbers (2-norm) of a batch of Jacobians with rows scaled to unit norm."""
    cond = np.full(J.shape[0], np.inf)
    good = np.all(np.isfinite(J), axis=(1, 2))
    if good.any():
        Jg = J if good.all() else J[good]  # (no copy when every Jacobian is finite)
        rows = np.linalg.norm(Jg, axis=2, keepdims=True)
        rows[rows == 0] = 1.0
        sv = np.linalg.svd(Jg / rows, compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            cond[good] = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    return cond


#: points per block of :func:`newton_test`: a block's arrays (its coefficients, Jacobians,
#: monomials; about 1.6 MB for the 2R system) stay in the cache instead of streaming
#: through memory; the points are independent, so the blocks change no result
NEWTON_BLOCK = 512


def newton_test(
    system: System,
    x0: np.ndarray,
    p=None,
    *,
    iterations: int = 10,
    step_tol: float = 1e-16,
    contraction: float = 0.1,
    evaluator: ExtendedEvaluator | None = None,
) -> NewtonTest:
    """Newton's method from the points ``x0`` (N, n) with double-double residuals (at the
    parameters ``p``, or at ``p[i]`` for point i when ``p`` is (N, n_p)), and the
    test of the module docstring: converged when a correction is below ``step_tol``
    (relative to 1 + |x|) and at most ``contraction`` times the one before.

    A point stops iterating once it has passed (after one more correction, so that x
    carries double-double accuracy), or when a correction is not finite or exceeds
    1e8 (relative; it is no root). The points go through in blocks of
    :data:`NEWTON_BLOCK` (row by row, so the same results).
    """
    ev = evaluator or ExtendedEvaluator(system, p)
    x0 = np.array(np.atleast_2d(x0), dtype=complex)
    N = x0.shape[0]
    parts = [_newton_block(system, ev, x0[a:a + NEWTON_BLOCK], np.arange(a, min(N, a + NEWTON_BLOCK)), iterations,
                           step_tol, contraction) for a in range(0, max(N, 1), NEWTON_BLOCK)]
    if len(parts) == 1:
        return parts[0]
    fields = ("x", "x_lo", "steps", "converged", "residual", "backward_error", "condition", "moved")
    return NewtonTest(**{f: np.concatenate([getattr(q, f) for q in parts]) for f in fields},
                      exact_coefficients=ev.exact_coefficients)


def _newton_block(system: System, ev: ExtendedEvaluator, x0: np.ndarray, rows: np.ndarray, iterations: int,
                  step_tol: float, contraction: float) -> NewtonTest:
    """:func:`newton_test` for the points x0, rows ``rows`` of the evaluator ``ev``."""
    from .tracker import solve_batch

    N, n = x0.shape
    x = cdd(x0)
    steps = np.full((N, iterations), np.nan)
    converged = np.zeros(N, dtype=bool)
    extra = np.zeros(N, dtype=bool)  # passed: one more correction, then stop
    live = np.arange(N)
    for k in range(iterations):
        if live.size == 0:
            break
        xl = _take(x, live, axis=0)
        F = cdd_to_complex(ev.residual(xl, rows[live]))
        xd = cdd_to_complex(xl)
        J = _jacobian_at(system, ev, xd, rows[live])
        dx, ok = solve_batch(J, -F[..., None])
        dx = dx[..., 0]
        with np.errstate(invalid="ignore", over="ignore"):
            d = np.where(ok, np.max(np.abs(dx), axis=1) / (1.0 + np.max(np.abs(xd), axis=1)), np.inf)
        steps[live, k] = d
        good = ok & np.isfinite(d) & (d < 1e8)
        upd = cdd_add(xl, (np.where(good[:, None], dx.real, 0.0), np.zeros((live.size, n)),
                           np.where(good[:, None], dx.imag, 0.0), np.zeros((live.size, n))))
        _put(x, (live,), upd)
        stop = ~good | extra[live]
        if k >= 1:
            prev = steps[live, k - 1]
            passed = good & (d <= step_tol) & (d <= contraction * prev)
            converged[live[passed]] = True
            stop |= passed & (d <= step_tol * 1e-8)
            extra[live[passed]] = True
        live = live[~stop]
    xd = cdd_to_complex(x)
    xlo = ((x[0] - xd.real) + x[1]) + 1j * ((x[2] - xd.imag) + x[3])
    F = ev.residual(x, rows)
    Fd = np.abs(cdd_to_complex(F))
    scale = _term_scale_at(system, ev, xd, rows)
    with np.errstate(divide="ignore", invalid="ignore"):
        be = np.max(np.where(scale > 0, Fd / scale, np.where(Fd > 0, np.inf, 0.0)), axis=1)
    cond = condition_numbers(_jacobian_at(system, ev, xd, rows))
    moved = np.max(np.abs(xd - x0), axis=1) / (1.0 + np.max(np.abs(x0), axis=1))
    return NewtonTest(
        x=xd, x_lo=xlo, steps=steps, converged=converged, residual=np.max(Fd, axis=1),
        backward_error=be, condition=cond, moved=moved, exact_coefficients=ev.exact_coefficients,
    )


__all__ = [
    "two_sum", "two_prod", "dd_add", "dd_mul", "cdd", "cdd_add", "cdd_mul", "cdd_to_complex",
    "ExtendedEvaluator", "NewtonTest", "newton_test", "condition_numbers", "term_scale",
]
