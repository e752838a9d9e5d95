"""A plain (mu/mu_w, lambda) CMA-ES, seeded, in numpy: the search engine of :mod:`synthesis.trains.optimise`.

The algorithm and every constant are those of N. Hansen, *The CMA Evolution Strategy: A
Tutorial* (arXiv:1604.00772, 2016), Table 1 and Fig. 7 ("purecma"): weighted recombination of the
best half, cumulative step-size adaptation, rank-one and rank-mu covariance updates. It
minimises; the caller maps its own box and penalties into the objective. Randomness comes
only from the ``numpy.random.Generator`` it is given, so a seed repeats a run exactly.

Worked example (a rotated ellipsoid, minimum 0 at the origin)::

    >>> import numpy as np
    >>> es = CMAES(np.ones(4), 0.5, np.random.default_rng(0))
    >>> for _ in range(150):
    ...     X = es.ask()
    ...     es.tell(X, [float(x @ np.diag([1, 10, 100, 1000]) @ x) for x in X])
    >>> bool(np.linalg.norm(es.mean) < 1e-3)
    True
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError


class CMAES:
    """One CMA-ES run: :meth:`ask` a population, :meth:`tell` it its objective values (lower is better)."""

    def __init__(self, mean, sigma: float, rng: np.random.Generator, popsize: int | None = None):
        m = np.asarray(mean, dtype=float).ravel()
        n = m.size
        if n < 1 or not np.all(np.isfinite(m)):
            raise InputError(f"CMA-ES needs a finite start vector, got {mean!r}")
        if not (math.isfinite(sigma) and sigma > 0):
            raise InputError(f"CMA-ES step size must be > 0, got {sigma!r}")
        self.n = n
        self.lam = int(popsize) if popsize else 4 + int(3 * math.log(n))
        if self.lam < 2:
            raise InputError(f"CMA-ES population must be >= 2, got {popsize!r}")
        self.mu = self.lam // 2
        w = math.log(self.mu + 0.5) - np.log(np.arange(1, self.mu + 1))
        self.weights = w / w.sum()
        self.mueff = float(1.0 / np.sum(self.weights ** 2))
        self.cc = (4 + self.mueff / n) / (n + 4 + 2 * self.mueff / n)
        self.cs = (self.mueff + 2) / (n + self.mueff + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + self.mueff)
        self.cmu = min(1 - self.c1, 2 * (self.mueff - 2 + 1 / self.mueff) / ((n + 2) ** 2 + self.mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((self.mueff - 1) / (n + 1)) - 1) + self.cs
        self.chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
        self.mean = m.copy()
        self.sigma = float(sigma)
        self.pc = np.zeros(n)
        self.ps = np.zeros(n)
        self.B = np.eye(n)
        self.D = np.ones(n)
        self.C = np.eye(n)
        self.rng = rng
        self.generation = 0

    def ask(self) -> np.ndarray:
        """``(lambda, n)`` candidates drawn from N(mean, sigma^2 C)."""
        z = self.rng.standard_normal((self.lam, self.n))
        return self.mean + self.sigma * (z * self.D) @ self.B.T

    def tell(self, X, values) -> None:
        """Update the distribution from the candidates ``X`` and their objective ``values``."""
        X = np.asarray(X, dtype=float)
        f = np.asarray(values, dtype=float)
        f = np.where(np.isfinite(f), f, np.inf)
        n = self.n
        best = X[np.argsort(f, kind="stable")[:self.mu]]
        old = self.mean
        self.mean = self.weights @ best
        y = (best - old) / self.sigma
        ymean = (self.mean - old) / self.sigma
        c_inv_sqrt = (self.B / self.D) @ self.B.T
        self.ps = (1 - self.cs) * self.ps + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * (c_inv_sqrt @ ymean)
        self.generation += 1
        norm_ps = float(np.linalg.norm(self.ps))
        hsig = norm_ps / math.sqrt(1 - (1 - self.cs) ** (2 * self.generation)) / self.chi_n < 1.4 + 2 / (n + 1)
        self.pc = (1 - self.cc) * self.pc + hsig * math.sqrt(self.cc * (2 - self.cc) * self.mueff) * ymean
        self.C = ((1 - self.c1 - self.cmu) * self.C
                  + self.c1 * (np.outer(self.pc, self.pc) + (not hsig) * self.cc * (2 - self.cc) * self.C)
                  + self.cmu * (y.T * self.weights) @ y)
        self.sigma *= math.exp(min(1.0, (self.cs / self.damps) * (norm_ps / self.chi_n - 1)))
        self.C = np.triu(self.C) + np.triu(self.C, 1).T
        d2, self.B = np.linalg.eigh(self.C)
        self.D = np.sqrt(np.maximum(d2, 1e-30))


__all__ = ["CMAES"]
