"""Homotopies: the systems H(X, t) the tracker follows from t = 0 to t = 1.

A homotopy here works in homogeneous coordinates ``X = (x, h_0, ..., h_{m-1})`` of a
multi-projective space, made affine by one random linear patch per group
(``a_g . (x_g, h_g) = 1``). Paths that diverge in the original unknowns stay bounded
in X: their h_g goes to 0.

The tracker only needs :meth:`evaluate`, which returns H, dH/dX and dH/dt for a batch
of points with one (complex) t each.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .start import LinearProductStart
from .system import System


def patch_tangent_basis(P: np.ndarray, n: int) -> np.ndarray:
    """An orthonormal basis Q (K, n) of the null space of the patch rows P (m, K), each
    row acting on its own group's coordinates: updates dX = Q y keep P X fixed."""
    K = P.shape[1]
    Q = np.zeros((K, n), dtype=complex)
    col = 0
    for g in range(P.shape[0]):
        cols = np.nonzero(P[g])[0]
        _, _, Vh = np.linalg.svd(P[g, cols][None, :])
        basis = Vh[1:].conj().T  # (len(cols), len(cols) - 1)
        Q[np.ix_(cols, range(col, col + basis.shape[1]))] = basis
        col += basis.shape[1]
    return Q


def sparse_tangent_basis(P: np.ndarray, n: int) -> np.ndarray:
    """A basis Q (K, n) of the null space of the patch rows P (m, K) with two non-zeros
    per column: for the group of row p, its largest entry p_k (the pivot) and, for each
    other coordinate i of the group, the unit column (e_i - (p_i / p_k) e_k) / norm.
    Each column is orthogonal to p's conjugate by construction (p . q = 0), and since
    |p_i / p_k| <= 1 every column is well scaled (its entries at most 1 in modulus, the
    basis's condition number at most sqrt(2 (k + 1)) for a group of k + 1 coordinates).
    Updates dX = Q y keep P X fixed as :func:`patch_tangent_basis`'s do, with a third of
    the non-zeros for the 2R system's groups (24 against 66), which is what the batched
    parameter homotopy's Jacobian product H_X Q costs."""
    K = P.shape[1]
    Q = np.zeros((K, n), dtype=complex)
    col = 0
    for g in range(P.shape[0]):
        cols = np.nonzero(P[g])[0]
        k = cols[int(np.argmax(np.abs(P[g, cols])))]
        for i in cols:
            if i == k:
                continue
            v = -P[g, i] / P[g, k]
            nrm = np.sqrt(1.0 + abs(v) ** 2)
            Q[i, col] = 1.0 / nrm
            Q[k, col] = v / nrm
            col += 1
    return Q


@dataclass(frozen=True)
class StraightLineHomotopy:
    """H(X, s) = s γ G(X) + (1 - s) F(X) on the random patches of the start system.

    s = 1 - t runs from 1 (the start system G) to 0 (the target F); F is the
    homogenized target (``System.homogenize``), each of its equations divided by the
    2-norm of its coefficients (which changes no solution and evens out the speeds
    of the paths); G is a linear-product start system with the same multidegrees;
    γ is a random complex number of modulus one (the "gamma trick": for all but
    finitely many γ no path meets a singularity for s in (0, 1], Sommese & Wampler
    2005, Lemma 7.1.3).

    The patches ``P X = 1`` are linear and hold exactly along every path, so they are
    not part of the equations the tracker solves: every update is taken in their
    tangent space, ``dX = Q y`` with Q an orthonormal basis of the null space of P,
    and :meth:`evaluate` returns the square Jacobian ``H_X Q``. :meth:`lift` maps y
    back to dX.
    """

    target: System
    start: LinearProductStart
    gamma: complex
    parameters: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.target.n_variables

    @property
    def n_equations(self) -> int:
        return self.target.n_equations

    def _compiled(self):
        """The target's sparse matrices, the reduced Jacobian operator and Q (cached)."""
        v = self.__dict__.get("_cc")
        if v is None:
            from scipy import sparse

            tb = self.target.bind(self.parameters)
            ne, K = tb.n_equations, tb.n_variables
            scale = 1.0 / np.sqrt(np.asarray(abs(tb.C).power(2).sum(axis=1)).ravel())
            C = (sparse.diags(scale) @ tb.C).tocsr()
            D = (sparse.diags(np.repeat(scale, K)) @ tb.D).tocsr()
            Q = patch_tangent_basis(self.start.patches, ne)
            # rows (i, k) of H_X flattened -> rows (i, j) of H_X Q
            J = sparse.hstack([D, self.start.derivative_matrix]).tocsr()
            Jq = (sparse.kron(sparse.identity(ne, format="csr"), sparse.csr_matrix(Q.T)) @ J).tocsr()
            Jq.eliminate_zeros()
            v = (tb, C, Jq, Q, np.ascontiguousarray(Q.T))
            object.__setattr__(self, "_cc", v)
        return v

    def evaluate(self, X: np.ndarray, s: np.ndarray, need_t: bool = True, need_h: bool = True):
        """(H, H_X Q, H_s) at points X (N, K) and parameters s (N,): shapes (N, ne),
        (N, ne, ne), (N, ne); H_s is None when not needed (``need_h`` is accepted for the
        tracker's interface; H costs nothing extra here)."""
        tb, C, Jq, Q, QT = self._compiled()
        s = np.asarray(s, dtype=complex)
        N = X.shape[0]
        ne = tb.n_equations
        XT = np.ascontiguousarray(X.T)
        mono = tb.monomials_T(XT)
        G, others = self.start.products_T(XT)
        a = s * self.gamma
        b = 1.0 - s
        F = C @ mono
        H = F * b
        H += a * G
        scaled = np.concatenate([mono * b, others * a], axis=0)
        A = np.ascontiguousarray((Jq @ scaled).T).reshape(N, ne, ne)
        Hs = (self.gamma * G - F).T if need_t else None
        return H.T, A, Hs

    def lift(self, y: np.ndarray) -> np.ndarray:
        """dX = Q y for a batch y (N, ne) -> (N, K)."""
        return y @ self._compiled()[4]

    def target_residual(self, X: np.ndarray) -> np.ndarray:
        """||F(X)||_inf of the homogenized target at points X (N, n)."""
        return np.max(np.abs(self.target.bind(self.parameters).evaluate(X)), axis=1)


__all__ = ["StraightLineHomotopy", "patch_tangent_basis", "sparse_tangent_basis"]
