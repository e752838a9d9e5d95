"""Parameter homotopy: from the solutions at one parameter point to those at another.

For a family F(x; p) of square systems, the isolated solutions of one generic member
p0 (found once, by :func:`~synthesis.homotopy.solve` or by monodromy) are tracked along a
path p(s) in parameter space, s from 1 (p0) to 0 (the target p1):

    H(X, s) = F(X; p(s)).

For p0 generic (random complex) the path avoids, with probability one, the parameters
where solutions meet (a complex hypersurface), and every isolated solution at p1 is the
end of one of the paths (Morgan & Sommese, *Appl. Math. Comput.* 29, 1989; Sommese &
Wampler 2005, Thm 7.1.1). Only as many paths as generic solutions are tracked: 24 for
the spatial 2R system instead of 264, six with its sign symmetry.

The path is linear in p by default; a family whose parameters live on a curved set
(rotation matrices, say) passes its own ``path(s) -> (p, dp/ds)``. Tracking, endgame,
classification and retry are those of :func:`~synthesis.homotopy.solve`.

:func:`monodromy` finds the solutions of a generic member from one known solution by
loops in parameter space, and so confirms a generic root count.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..errors import SolverError
from . import kernels
from .homotopy import patch_tangent_basis, sparse_tangent_basis
from .result import REGULAR, Result
from .solve import SolveOptions, _resolve_groups, run_paths
from .system import System, runs

PathFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def linear_path(p0, p1) -> PathFn:
    """p(s) = s p0 + (1 - s) p1: s = 1 is the start, s = 0 the target."""
    p0 = np.asarray(p0, dtype=complex)
    p1 = np.asarray(p1, dtype=complex)
    d = p0 - p1

    def path(s):
        s = np.asarray(s, dtype=complex)[:, None]
        return s * p0 + (1.0 - s) * p1, np.broadcast_to(d, (s.shape[0], d.size))

    return path


class _FusedTerms:
    """H(X; p) = sum_k c_k(p) x^{e_k} with c_k(p) = sum_t a_t p^{f_t}, evaluated as one
    sum over the (coefficient term, system term) pairs: no coefficient vector is
    formed, and H, H_s (through dp) and the Jacobian each cost a gather, a product and
    a reduction, whatever the number of terms."""

    def __init__(self, system: System, pm):
        c = system._compiled
        inv = np.empty_like(c.term_order)
        inv[c.term_order] = np.arange(c.term_order.size)  # original term -> sorted position
        # pairs: coefficient term t (monomial pm.term_mono[t], value a_t) of system term k
        k_sorted = inv[pm.rows]  # sorted position of the system term of each pair
        eq = system.eq_index[pm.rows]
        order = np.lexsort((k_sorted, eq))
        self.p_mono = pm.term_mono[order]
        self.x_mono = c.term_mono[k_sorted[order]]
        self.a = pm.coeffs.real[order].astype(float)
        eqs = eq[order]
        self.eq_present, self.eq_starts = runs(eqs)
        # jacobian pairs: for each pair, each derivative term of its system term
        d_by_term: dict[int, list[int]] = {}
        for j, kpos in enumerate(c.d_term):
            d_by_term.setdefault(int(kpos), []).append(j)
        n = system.n_variables
        rows = []
        for j in range(order.size):
            kpos = int(k_sorted[order[j]])
            for dj in d_by_term.get(kpos, ()):
                rows.append((int(c.d_targets[np.searchsorted(c.d_starts, dj, side="right") - 1]), j, dj))
        rows.sort()
        tgt = np.array([r[0] for r in rows], dtype=np.int64)
        jj = np.array([r[1] for r in rows], dtype=np.int64)
        dd = np.array([r[2] for r in rows], dtype=np.int64)
        self.j_p_mono = self.p_mono[jj]
        self.j_x_mono = c.d_mono[dd]
        self.j_a = self.a[jj] * c.d_factor[dd]
        self.j_present, self.j_starts = runs(tgt)
        self.n_eq = system.n_equations
        self.n = n
        self.x_levels = c.levels
        self.n_x_mono = c.n_monomials
        self.pm = pm

    def evaluate(self, X, p, dp=None, need_h=True):
        N = X.shape[0]
        mp, dmp = self.pm._monomials(p, dp)
        mx = np.empty((N, self.n_x_mono), dtype=complex)
        mx[:, 0] = 1.0
        for idx, parent, var in self.x_levels:
            mx[:, idx] = mx[:, parent] * X[:, var]
        xm = mx[:, self.x_mono] * self.a
        H = None
        if need_h:
            H = np.zeros((N, self.n_eq), dtype=complex)
            H[:, self.eq_present] = np.add.reduceat(mp[:, self.p_mono] * xm, self.eq_starts, axis=1)
        Hs = None
        if dmp is not None:
            Hs = np.zeros((N, self.n_eq), dtype=complex)
            Hs[:, self.eq_present] = np.add.reduceat(dmp[:, self.p_mono] * xm, self.eq_starts, axis=1)
        J = np.zeros((N, self.n_eq * self.n), dtype=complex)
        J[:, self.j_present] = np.add.reduceat(
            mp[:, self.j_p_mono] * mx[:, self.j_x_mono] * self.j_a, self.j_starts, axis=1
        )
        return H, J.reshape(N, self.n_eq, self.n), Hs


@dataclass(frozen=True)
class ParameterHomotopy:
    """H(X, s) = F(X; p(s)) for the homogenized ``system``, on random patches.

    Same interface as :class:`~synthesis.homotopy.homotopy.StraightLineHomotopy`:
    :meth:`evaluate` returns H, the Jacobian in the patches' tangent space and H_s.
    """

    system: System
    path: PathFn
    patches: np.ndarray
    #: optional s -> (c(p(s)), dc/ds): the term coefficients along the path computed
    #: directly (e.g. from an exact interpolant), bypassing p(s) and c(p)
    coefficients_of_s: Callable | None = None

    def _q(self):
        v = self.__dict__.get("_qq")
        if v is None:
            Q = patch_tangent_basis(self.patches, self.system.n_equations)
            v = (Q, np.ascontiguousarray(Q.T))
            object.__setattr__(self, "_qq", v)
        return v

    def _fused(self):
        v = self.__dict__.get("_fz")
        if v is None:
            from .system import PolynomialMap

            cache = self.system.__dict__  # built once per (homogenized) system
            v = cache.get("_fused_terms")
            if v is None:
                pm = getattr(self.system._coeff_fn, "__self__", None)
                v = _FusedTerms(self.system, pm) if isinstance(pm, PolynomialMap) else False
                cache["_fused_terms"] = v
            object.__setattr__(self, "_fz", v)
        return v

    def evaluate(self, X: np.ndarray, s: np.ndarray, need_t: bool = True, need_h: bool = True):
        Q, _ = self._q()
        S = self.system
        if self.coefficients_of_s is not None:
            coef, dcoef = self.coefficients_of_s(np.asarray(s, dtype=complex))
            M = S.monomials(X)
            H = S.evaluate_terms(X, coef, M) if need_h else None
            Hs = S.evaluate_terms(X, dcoef, M) if need_t else None
            return H, S.jacobian_terms(X, coef, M) @ Q, Hs
        p, dp = self.path(np.asarray(s, dtype=complex))
        fused = self._fused()
        if fused:
            H, J, Hs = fused.evaluate(X, p, dp if need_t else None, need_h)
            return H, J @ Q, Hs
        M = S.monomials(X)
        if need_t:
            coef, dcoef = S.coefficients_and_derivative(p, dp)
            Hs = S.evaluate_terms(X, dcoef, M)
        else:
            coef, Hs = S.coefficients(p), None
        H = S.evaluate_terms(X, coef, M)
        A = S.jacobian_terms(X, coef, M) @ Q
        return H, A, Hs

    def lift(self, y: np.ndarray) -> np.ndarray:
        return y @ self._q()[1]


@dataclass(frozen=True)
class RationalPaths:
    """B paths in a space of k values (parameters or coefficients), each value a rational
    function of the path parameter s: for path b and value j,

        p_bj(s) = N_bj(s) / D_{b, u_j}(s)^e,

    ``numerator`` (B, m + 1, k) and ``denominator`` (B, r + 1, G) hold the polynomial
    coefficients by increasing power of s, ``uses`` (k,) the denominator of each value
    and ``power`` the exponent e. Called with s (P,) and the path of each row,
    ``member`` (P,), it returns (p, dp/ds), both (P, k), by Horner's rule (the
    derivative with it: q' <- q' s + q, q <- q s + a_j) and the quotient rule
    d(N / D^e) = (N' - e N D' / D) / D^e; every operation is row by row, so a row's
    values do not depend on the other rows.
    """

    numerator: np.ndarray
    denominator: np.ndarray
    uses: np.ndarray
    power: int = 1

    @property
    def n_members(self) -> int:
        return int(self.numerator.shape[0])

    def take(self, members) -> "RationalPaths":
        """Some of the paths."""
        members = np.asarray(members)
        return RationalPaths(self.numerator[members], self.denominator[members], self.uses, self.power)

    @staticmethod
    def _horner(a: np.ndarray, member: np.ndarray, s: np.ndarray):
        """Values and s-derivatives of the polynomials a[member] (P, deg + 1, k) at s (P,)."""
        sc = s[:, None]
        deg = a.shape[1] - 1
        val = a[member, deg]
        der = np.zeros_like(val)
        for j in range(deg - 1, -1, -1):
            der = der * sc + val
            val = val * sc + a[member, j]
        return val, der

    def __call__(self, s: np.ndarray, member: np.ndarray):
        s = np.asarray(s, dtype=complex)
        num, dnum = self._horner(self.numerator, member, s)
        den, dden = self._horner(self.denominator, member, s)
        inv = (1.0 / den)[:, self.uses]
        e = self.power
        w = inv if e == 1 else inv**e
        return num * w, (dnum - e * num * dden[:, self.uses] * inv) * w


@dataclass(frozen=True)
class BatchParameterHomotopy:
    """H(X, s) = F(X; p_b(s)) for many instances b of one family at once, on the same
    random patches: path i belongs to instance ``member[i]``, whose parameters move along
    ``path`` (:class:`RationalPaths`, s = 1 the start, s = 0 the target).

    The interface of :class:`ParameterHomotopy` (``evaluate``, ``lift``), plus
    :meth:`subset`, the homotopy of some of the rows (the tracker calls it for the active
    paths, :func:`~synthesis.homotopy.tracker.restrict`), and :meth:`linearized`, the
    evaluation and the linear solve of a predictor stage or Newton iteration in one call
    (compiled, :mod:`synthesis.homotopy.kernels`, when the extension is built).
    """

    system: System
    patches: np.ndarray
    path: RationalPaths
    member: np.ndarray
    shared: dict | None = None  # tangent basis and kernel plan, built once for all subsets

    def _shared(self) -> dict:
        if self.shared is None:
            from .system import PolynomialMap

            Q = sparse_tangent_basis(self.patches, self.system.n_equations)
            pm = getattr(self.system._coeff_fn, "__self__", None)
            plan = kernels.make_plan(self.system, pm, Q, self.path) if isinstance(pm, PolynomialMap) else None
            object.__setattr__(self, "shared", {"Q": Q, "QT": np.ascontiguousarray(Q.T), "plan": plan})
        return self.shared

    def subset(self, idx: np.ndarray) -> "BatchParameterHomotopy":
        return BatchParameterHomotopy(self.system, self.patches, self.path, self.member[idx], self._shared())

    def evaluate(self, X: np.ndarray, s: np.ndarray, need_t: bool = True, need_h: bool = True):
        Q = self._shared()["Q"]
        S = self.system
        p, dp = self.path(np.asarray(s, dtype=complex), self.member)
        if need_t:
            coef, dcoef = S.coefficients_and_derivative(p, dp)
        else:
            coef, dcoef = S.coefficients(p), None
        M = S.monomials(X)
        H = S.evaluate_terms(X, coef, M) if need_h else None
        Hs = S.evaluate_terms(X, dcoef, M) if need_t else None
        return H, S.jacobian_terms(X, coef, M) @ Q, Hs

    def linearized(self, X: np.ndarray, s: np.ndarray, ds: np.ndarray | None, newton: bool):
        """One evaluation and linear solve at the rows (X, s): with ``newton``, the Newton
        correction dX = -Q (H_X Q)^-1 H and, when ``ds`` (ds/dτ) is given, the velocity
        v = -Q (H_X Q)^-1 H_s ds; without, the velocity only. Returns (dx, v, ok)."""
        from .tracker import solve_batch

        sh = self._shared()
        want_v = ds is not None
        if sh["plan"] is not None:
            from .kernels import linearized_solve

            return linearized_solve(sh["plan"], X, s, ds, self.member, self.path, newton, want_v)
        H, A, Hs = self.evaluate(X, s, need_t=want_v or not newton, need_h=newton)
        if newton:
            rhs = np.stack([-H, -Hs * ds[:, None]], axis=2) if want_v else -H[..., None]
        else:
            rhs = (-Hs * ds[:, None])[..., None]
        y, ok = solve_batch(A, rhs)
        if newton:
            return self.lift(y[:, :, 0]), (self.lift(y[:, :, 1]) if want_v else None), ok
        return None, self.lift(y[:, :, 0]), ok

    def lift(self, y: np.ndarray) -> np.ndarray:
        return y @ self._shared()["QT"]

    def track_linear(self, X, tau, tau1, step, v, status, steps, rejected, options) -> bool:
        """The whole of :func:`~synthesis.homotopy.tracker.track` along its ``Linear`` curve
        (s = 1 - τ) in the compiled kernel, when it is built (False otherwise, and nothing
        is touched): the same predictor, corrector and step control, path by path (the
        arrays, as ``track`` holds them, are updated in place)."""
        plan = self._shared()["plan"]
        if plan is None:
            return False
        from .kernels import track_linear

        track_linear(plan, X, tau, tau1, step, v, status, steps, rejected, self.member, self.path, options)
        return True


def _start_points(system: System, start_solutions) -> np.ndarray:
    """The start solutions as a complex (S, n) array, checked against the system."""
    if not system.is_square:
        raise SolverError(f"the system has {system.n_equations} equations in {system.n_variables} unknowns; it must be square")
    x0 = np.atleast_2d(np.asarray(start_solutions, dtype=complex))
    if x0.shape[1] != system.n_variables:
        raise SolverError(f"start solutions have {x0.shape[1]} coordinates; the system has {system.n_variables} unknowns")
    return x0


def _random_patches(gidx, n: int, seed: int) -> np.ndarray:
    """One random unit complex patch per group (rows (m, n + m)), drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    m = len(gidx)
    patches = np.zeros((m, n + m), dtype=complex)
    for g, cols in enumerate(gidx):
        full = list(cols) + [n + g]
        z = rng.standard_normal(len(full)) + 1j * rng.standard_normal(len(full))
        patches[g, full] = z / np.linalg.norm(z)
    return patches


def _homogeneous_start(x: np.ndarray, gidx, patches: np.ndarray, n: int) -> np.ndarray:
    """Affine points (S, n) -> homogeneous coordinates on the patches (S, n + m)."""
    S = x.shape[0]
    m = len(gidx)
    X = np.zeros((S, n + m), dtype=complex)
    for g, cols in enumerate(gidx):
        block = np.concatenate([x[:, cols], np.ones((S, 1))], axis=1)
        full = list(cols) + [n + g]
        scale = block @ patches[g, full]
        X[:, full] = block / scale[:, None]
    return X


def solve_parameter(
    system: System,
    start_parameters,
    start_solutions: np.ndarray,
    target_parameters=None,
    *,
    path: PathFn | None = None,
    groups=None,
    seed: int = 0,
    endgame: bool = True,
    coefficients_of_s: Callable | None = None,
    symmetries: Sequence[Callable[[np.ndarray], np.ndarray]] = (),
    options: SolveOptions = SolveOptions(),
) -> Result:
    """The isolated solutions of ``system`` at ``target_parameters`` by tracking
    ``start_solutions`` (affine, (S, n)) from ``start_parameters``.

    ``endgame=False`` tracks straight to the target first, for targets whose solutions
    are expected to be regular: faster; a path that fails there is tracked again with
    the power-series endgame (:func:`~synthesis.homotopy.solve.run_paths`).
    ``symmetries`` (maps of a solution to a solution) say that the start solutions are
    representatives of distinct orbits: paths ending on symmetric copies of one solution
    are a path jump, reported in ``Result.collisions`` after a retry.
    ``coefficients_of_s(s) -> (c, dc/ds)`` may give the term coefficients along the
    path directly (see :class:`ParameterHomotopy`); the endpoints are still refined
    and classified with the system's own coefficients at ``target_parameters``.

    ``path`` replaces the straight segment between the two parameter points (then
    ``target_parameters`` is only used to classify the endpoints, and must be p(0)).
    ``groups`` choose the multi-projective patches (as in :func:`solve`); ``seed``
    draws the patches. Returns a :class:`Result` with ``start_system="parameter"``.
    """
    t0 = time.perf_counter()
    x0 = _start_points(system, start_solutions)
    if path is None:
        if target_parameters is None:
            raise SolverError("give target_parameters or a path")
        path = linear_path(start_parameters, target_parameters)
    if target_parameters is None:
        target_parameters = path(np.zeros(1))[0][0]
    gidx = _resolve_groups(system, groups)
    n = system.n_variables
    patches = _random_patches(gidx, n, seed)
    hom = ParameterHomotopy(system.homogenize(gidx), path, patches, coefficients_of_s)
    S = _homogeneous_start(x0, gidx, patches, n)
    t_setup = time.perf_counter()
    p1 = np.asarray(target_parameters, dtype=complex)
    paths, sols, collisions = run_paths(system, p1, hom, S, gidx, options, endgame=endgame, symmetries=symmetries)
    t_done = time.perf_counter()
    return Result(
        variables=tuple(system.variable_names),
        paths=paths,
        solutions=sols,
        start_system="parameter",
        groups=tuple(tuple(system.variable_names[i] for i in g) for g in gidx),
        bezout_number=x0.shape[0],
        seed=seed,
        gamma=complex("nan"),
        real_tol=options.real_tol,
        elapsed_s=t_done - t0,
        timings={"setup_s": t_setup - t0, "track_s": t_done - t_setup},
        collisions=collisions,
    )


def solve_parameter_batch(
    system: System,
    start_solutions: np.ndarray,
    paths: RationalPaths,
    target_parameters: np.ndarray,
    *,
    groups=None,
    seed: int = 0,
    symmetries: Sequence[Callable[[np.ndarray], np.ndarray]] = (),
    options: SolveOptions = SolveOptions(),
) -> list[Result]:
    """:func:`solve_parameter` (``endgame=False``) for B instances of one family at once:
    the S start solutions are tracked along the B parameter paths ``paths``
    (:class:`RationalPaths`, s = 1 the start, s = 0 the target) to the B targets
    (``target_parameters`` (B, n_p), p_b(0), used to classify the endpoints), all S B
    paths in one loop (:func:`~synthesis.homotopy.solve.run_paths_batch`).

    Returns one :class:`Result` per instance, equal to what :func:`solve_parameter` with
    the same ``seed`` (patches) and that instance's coefficients gives; ``elapsed_s`` and
    ``timings`` are those of the whole batch divided by B.
    """
    from .solve import run_paths_batch

    t0 = time.perf_counter()
    x0 = _start_points(system, start_solutions)
    P1 = np.atleast_2d(np.asarray(target_parameters, dtype=complex))
    B = P1.shape[0]
    if paths.n_members != B:
        raise SolverError(f"{paths.n_members} parameter paths for {B} targets; give one path per target")
    gidx = _resolve_groups(system, groups)
    n = system.n_variables
    patches = _random_patches(gidx, n, seed)
    Ns = x0.shape[0]
    member = np.repeat(np.arange(B), Ns)
    hom = BatchParameterHomotopy(system.homogenize(gidx), patches, paths, member)
    S = np.tile(_homogeneous_start(x0, gidx, patches, n), (B, 1))
    t_setup = time.perf_counter()
    out = run_paths_batch(system, P1[member], hom, S, gidx, options, [Ns] * B, symmetries=symmetries)
    t_done = time.perf_counter()
    names = tuple(system.variable_names)
    grp = tuple(tuple(system.variable_names[i] for i in g) for g in gidx)
    return [
        Result(
            variables=names, paths=paths, solutions=sols, start_system="parameter", groups=grp,
            bezout_number=Ns, seed=seed, gamma=complex("nan"), real_tol=options.real_tol,
            elapsed_s=(t_done - t0) / B,
            timings={"setup_s": (t_setup - t0) / B, "track_s": (t_done - t_setup) / B},
            collisions=collisions,
        )
        for paths, sols, collisions in out
    ]


@dataclass(frozen=True)
class MonodromyResult:
    """Solutions of one member of a family found by monodromy loops."""

    parameters: object  # the base point (parameters, or what ``path_between`` takes)
    solutions: np.ndarray  # (k, n) distinct solutions
    loops: int
    loops_without_new: int
    history: tuple[int, ...]  # number of known solutions after each loop


def monodromy(
    system: System,
    parameters,
    solution,
    *,
    groups=None,
    symmetries: Sequence[Callable[[np.ndarray], np.ndarray]] = (),
    random_point: Callable[[np.random.Generator], np.ndarray] | None = None,
    path_between: Callable[[np.ndarray, np.ndarray], PathFn] | None = None,
    stop_after: int = 10,
    max_loops: int = 100,
    seed: int = 0,
    options: SolveOptions = SolveOptions(),
) -> MonodromyResult:
    """Solutions of ``system`` at ``parameters`` reachable from one known ``solution``.

    ``parameters`` is the base point: a parameter vector, or any object that
    ``random_point`` returns and ``path_between`` takes (for a curved family).

    Each loop goes from the parameters to a random point of the family and back along
    another one (a triangle p -> a -> b -> p), tracking every known solution; the ends
    are new solutions whenever the loop permutes them. ``random_point(rng)`` draws the
    corners (default: complex Gaussian entries of the size of p) and
    ``path_between(p0, p1)`` joins them (default: the straight segment); a family on a
    curved parameter set gives both. Known solutions are closed under ``symmetries``
    (maps of a solution to another solution). Stops after ``stop_after`` loops without
    a new solution (the root count is then confirmed with high probability) or
    ``max_loops``.
    """
    rng = np.random.default_rng(seed)
    p = parameters
    if random_point is None:
        pa = np.asarray(parameters, dtype=complex)
        size = 1.0 + float(np.max(np.abs(pa)))

        def random_point(g):
            return size * (g.standard_normal(pa.shape) + 1j * g.standard_normal(pa.shape)) / np.sqrt(2)

    if path_between is None:
        path_between = linear_path
    known = [np.asarray(solution, dtype=complex)]

    def add(x) -> bool:
        scale = 1.0 + np.max(np.abs(x))
        if any(np.max(np.abs(x - k)) <= 1e-8 * scale for k in known):
            return False
        known.append(x)
        return True

    def close_under_symmetry():
        changed = True
        while changed:
            changed = False
            for k in list(known):
                for f in symmetries:
                    if add(f(k)):
                        changed = True

    close_under_symmetry()
    history = []
    quiet = 0
    loops = 0
    while loops < max_loops and quiet < stop_after:
        loops += 1
        a = random_point(rng)
        b = random_point(rng)
        ends = np.array(known)
        for q0, q1 in ((p, a), (a, b), (b, p)):
            r = solve_parameter(
                system, None, ends, None, path=path_between(q0, q1), groups=groups,
                seed=int(rng.integers(1 << 31)), options=options,
            )
            ok = [path.fate == REGULAR for path in r.paths]
            ends = np.array([path.solution for path, good in zip(r.paths, ok) if good])
            if ends.size == 0:
                break
        before = len(known)
        for x in np.atleast_2d(ends):
            if x.size:
                add(x)
        close_under_symmetry()
        history.append(len(known))
        quiet = quiet + 1 if len(known) == before else 0
    return MonodromyResult(
        parameters=p,
        solutions=np.array(known),
        loops=loops,
        loops_without_new=quiet,
        history=tuple(history),
    )


__all__ = ["ParameterHomotopy", "BatchParameterHomotopy", "RationalPaths", "linear_path", "solve_parameter",
           "solve_parameter_batch", "monodromy", "MonodromyResult"]
