"""The compiled inner loop of the batched parameter homotopy, and its numpy twin.

:class:`~synthesis.homotopy.parameter.BatchParameterHomotopy` spends its time in one
operation, repeated for every active path at every predictor stage and Newton
iteration: evaluate H, H_s and dH/dX at (X, s) and solve the linearized system

    (dH/dX Q) y = -H   (Newton),     (dH/dX Q) y = -H_s ds/dτ   (velocity),

dX = Q y (Q: basis of the patches' tangent space). In numpy this is some thirty array
operations and a batched LAPACK solve per call — a few microseconds of arithmetic per
path, but tens of microseconds of call overhead, and LAPACK's per-matrix cost for
12 x 12 systems. ``_kernels.c`` does it row by row in C (a plan of the system's index
arrays is built once): the parameters along the path (rational in s), the coefficients
(the system's :class:`~synthesis.homotopy.system.PolynomialMap`, forward mode for
d/ds), the terms, the Jacobian, and Gaussian elimination with partial pivoting. It is
general: any system whose coefficients are a PolynomialMap with real coefficients of
parameters that move along rational paths.

For the straight parameter paths (s = 1 - τ, :class:`~synthesis.homotopy.tracker.Linear`)
the whole tracking loop runs in C as well (:func:`track_linear`: the predictor, the
corrector and the step control of :mod:`synthesis.homotopy.tracker`, eight paths at a time
in the processor's vector lanes, without a Python call per step): the same steps path by
path as tracker.py's loop, the end points equal to rounding.

The classification's double-double residuals and its Jacobians (:func:`dd_sums`,
:func:`jacobian_terms`) are the second extension, ``_ddkernels.c`` (eight points at a
time in the vector lanes, the numpy formulas' operations in their order, so the same bits;
:func:`dd_available`).

The extensions are built by ``pip install`` (``setup.py``). Without it (no compiler), or
with the environment variable ``SYNTHESIS_NO_KERNEL`` set, :func:`available` is False
and the numpy formulas of the same quantities are used: the same solutions, rounded
differently.
"""
from __future__ import annotations

import os

import numpy as np

try:  # built by setup.py
    from . import _kernels
except ImportError:  # pragma: no cover - without a C compiler
    _kernels = None
try:  # built by setup.py: the double-double residuals, several points at a time
    from . import _ddkernels
except ImportError:  # pragma: no cover - without a C compiler, or an older build
    _ddkernels = None
if os.environ.get("SYNTHESIS_NO_KERNEL"):  # the numpy formulas, for comparison (benchmarks)
    _kernels = _ddkernels = None


def available() -> bool:
    """Whether the compiled tracker kernel (``_kernels``) is importable."""
    return _kernels is not None


def dd_available() -> bool:
    """Whether the compiled double-double residuals and Jacobians (``_ddkernels``, used by
    :func:`dd_sums` and :func:`jacobian_terms`) are importable."""
    return _ddkernels is not None


def _flat_levels(levels):
    if not levels:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    return tuple(np.ascontiguousarray(np.concatenate([lv[k] for lv in levels]).astype(np.int64)) for k in range(3))


def make_plan(hsys, pm, Q: np.ndarray, path):
    """The kernel's plan for the homogenized system ``hsys`` whose coefficients are the
    PolynomialMap ``pm`` of parameters moving along ``path`` (a
    :class:`~synthesis.homotopy.parameter.RationalPaths` of power 1), with tangent basis
    ``Q``; None when the kernel is not available or does not apply."""
    if _kernels is None or path.power != 1 or np.any(np.imag(pm._t_coef) != 0):
        return None
    c = hsys._compiled
    i64 = lambda a: np.ascontiguousarray(np.asarray(a, dtype=np.int64))  # noqa: E731
    f64 = lambda a: np.ascontiguousarray(np.asarray(a, dtype=float))  # noqa: E731
    pl = _flat_levels(pm.levels)
    xl = _flat_levels(c.levels)
    rows, cols = np.nonzero(Q)
    return _kernels.make_plan(
        path.numerator.shape[1] - 1, path.denominator.shape[1] - 1, path.denominator.shape[2],
        Q.shape[0], Q.shape[1], hsys.n_equations,
        i64(path.uses), *pl, i64(pm._t_mono), f64(np.real(pm._t_coef)), i64(pm._starts), i64(pm._present),
        *xl, i64(c.term_order), i64(c.term_mono), i64(c.eq_starts),
        i64(c.term_order[c.d_term]), f64(c.d_factor), i64(c.d_mono), i64(c.d_starts), i64(c.d_targets),
        i64(rows), i64(cols), np.ascontiguousarray(Q[rows, cols].astype(complex)),
    )


def linearized_solve(plan, X, s, ds, member, path, newton: bool, want_v: bool):
    """(dx, v, ok) for the rows (X, s, ds, member), computed by the kernel (see the module
    docstring); ``dx`` is meaningful with ``newton``, ``v`` with ``want_v`` or without
    ``newton``."""
    N, nx = X.shape
    dx = np.empty((N, nx), dtype=complex)
    v = np.empty((N, nx), dtype=complex)
    ok = np.empty(N, dtype=bool)
    ds = np.zeros(N, dtype=complex) if ds is None else ds
    _kernels.solve(plan, np.ascontiguousarray(X, dtype=complex), np.ascontiguousarray(s, dtype=complex),
                   np.ascontiguousarray(ds, dtype=complex), np.ascontiguousarray(member, dtype=np.int64),
                   path.numerator, path.denominator, dx, v, ok, int(newton), int(want_v))
    return dx, v, ok


def track_linear(plan, X, tau, tau1, step, v, status, steps, rejected, member, path, o) -> None:
    """:func:`~synthesis.homotopy.tracker.track` along s = 1 - τ for every row whose
    ``status`` is running, in place (``X``, ``v`` (N, nx) complex, ``tau``, ``step``
    float, ``status``, ``steps``, ``rejected`` int64, all C-contiguous; ``tau1`` the
    ends, ``member`` each row's instance, ``o`` the
    :class:`~synthesis.homotopy.tracker.TrackerOptions`)."""
    for a, kind in ((X, complex), (v, complex), (tau, float), (step, float), (status, np.int64), (steps, np.int64),
                    (rejected, np.int64)):
        if a.dtype != kind or not a.flags.c_contiguous:
            raise TypeError(f"track_linear: an array of {a.dtype} (C-contiguous: {a.flags.c_contiguous}); expected {kind}")
    _kernels.track(plan, X, tau, np.ascontiguousarray(tau1, dtype=float), step, v, status, steps, rejected,
                   np.ascontiguousarray(member, dtype=np.int64), path.numerator, path.denominator,
                   float(o.tol), float(o.target_error), float(o.max_first_correction), float(o.min_step),
                   float(o.max_step), int(o.max_newton), int(o.max_steps))


def dd_sums(levels, n_monomials: int, x: tuple, term_mono, coef: tuple, starts, rows) -> tuple:
    """The kernel of :func:`synthesis.homotopy.extended._dd_sums`: sums of terms
    coef[rows[i], t] x_i^{e_t} in complex double-double, one sum per group of terms
    (``_ddkernels.dd_residual``, eight points at a time in the vector lanes: the operations
    of the numpy formulas, in their order, on every lane)."""
    N = x[0].shape[0]
    G = len(starts)
    out = tuple(np.empty((N, G)) for _ in range(4))
    f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    _ddkernels.dd_residual(*_levels(levels), i64(term_mono), i64(starts), int(n_monomials), *(f64(v) for v in x),
                         *(f64(v) for v in coef), i64(rows), *out)
    return out


_LEVELS: dict = {}


def _levels(levels):
    key = id(levels)
    flat = _LEVELS.get(key)
    if flat is None or flat[0] is not levels:
        flat = (levels, _flat_levels(levels))
        _LEVELS[key] = flat
    return flat[1]


def jacobian_terms(c, x: np.ndarray, coef: np.ndarray, d_coef: np.ndarray, n_equations: int, n_variables: int,
                   rows: np.ndarray | None = None):
    """The kernel of :meth:`~synthesis.homotopy.system.System.jacobian_terms` (``c`` the
    system's compiled index arrays, ``d_coef`` the coefficient of each differentiated
    term): the same products, summed in the same order as ``np.add.reduceat``. With
    ``rows`` (N,), point i takes the coefficients ``coef[rows[i]]`` of the table ``coef``
    (R, K) (the result of ``coef[rows]``, without that copy). Computed by
    ``_ddkernels.jacobian``, eight points at a time in the vector lanes."""
    N = x.shape[0]
    coef = np.asarray(coef, dtype=complex)
    if rows is None:
        rows = np.arange(N, dtype=np.int64) if coef.ndim == 2 else np.zeros(N, dtype=np.int64)
    J = np.empty((N, n_equations * n_variables), dtype=complex)
    i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    rows = i64(rows)
    _ddkernels.jacobian(*_levels(c.levels), int(c.n_monomials), int(coef.shape[-1]), i64(d_coef), np.ascontiguousarray(c.d_factor, dtype=float),
                      i64(c.d_mono), i64(c.d_starts), i64(c.d_targets), np.ascontiguousarray(x, dtype=complex),
                      np.ascontiguousarray(np.atleast_2d(coef)), rows, J)
    return J.reshape(N, n_equations, n_variables)

__all__ = ["available", "dd_available", "make_plan", "linearized_solve", "track_linear", "dd_sums", "jacobian_terms"]
