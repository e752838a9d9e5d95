"""What a solve returns: every path's fate, the distinct solutions, counts and timing."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

REGULAR, SINGULAR, AT_INFINITY, FAILED = "regular", "singular", "at_infinity", "failed"
FATES = (REGULAR, SINGULAR, AT_INFINITY, FAILED)


@dataclass(frozen=True)
class PathResult:
    """The fate of one path.

    ``fate`` is one of "regular" (Newton's method with double-double residuals converges
    quadratically there: an isolated, non-singular root, whatever its condition number),
    "singular" (backward error within ``singular_backward_tol`` but no quadratic
    convergence: a singular or non-isolated solution), "at_infinity" (a homogenising
    coordinate vanished) or "failed" (the tracker or the endgame lost it, or its end is
    not a solution; ``message`` says why). ``solution`` is the affine endpoint (None at infinity or on failure
    when no estimate exists); ``projective`` the endpoint in homogeneous coordinates.
    """

    index: int
    fate: str
    start: np.ndarray = field(repr=False)
    projective: np.ndarray = field(repr=False)
    solution: np.ndarray | None
    residual: float
    condition: float
    winding_number: int
    is_real: bool
    steps: int
    rejected_steps: int
    message: str = ""
    #: componentwise backward error of the solution (relative change of the coefficients
    #: that makes it an exact root); NaN where there is no solution
    backward_error: float = float("nan")

    @property
    def is_finite(self) -> bool:
        return self.fate in (REGULAR, SINGULAR)


@dataclass(frozen=True)
class Solution:
    """One distinct finite solution, with the paths that reached it."""

    x: np.ndarray
    fate: str
    is_real: bool
    residual: float
    condition: float
    path_indices: tuple[int, ...]
    winding_numbers: tuple[int, ...]
    backward_error: float = float("nan")

    @property
    def multiplicity(self) -> int:
        """Number of paths that ended here (the multiplicity of a singular root; 1 for a regular one)."""
        return len(self.path_indices)


@dataclass(frozen=True)
class Result:
    """The result of :func:`synthesis.homotopy.solve`.

    ``paths`` lists every path (nothing is dropped), ``solutions`` the distinct finite
    endpoints; ``real_solutions`` are the regular ones whose imaginary parts are within
    ``real_tol`` (relative). ``success`` is True when every path reached a
    classified end (no failed paths) and no regular solution was reached twice
    (which would betray a path jump).
    """

    variables: tuple[str, ...]
    paths: tuple[PathResult, ...] = field(repr=False)
    solutions: tuple[Solution, ...] = field(repr=False)
    start_system: str
    groups: tuple[tuple[str, ...], ...]
    bezout_number: int
    seed: int
    gamma: complex
    real_tol: float
    elapsed_s: float
    timings: dict = field(default_factory=dict)
    #: groups of paths whose regular ends are one solution, or symmetric copies of one
    #: when the solve was told the start points represent distinct orbits (path jumps)
    collisions: tuple[tuple[int, ...], ...] = ()

    # -- counts ---------------------------------------------------------------------
    def count(self, fate: str) -> int:
        return sum(1 for p in self.paths if p.fate == fate)

    @property
    def counts(self) -> dict:
        """Path counts by fate, as in the CLI's JSON contract."""
        finite = [p for p in self.paths if p.is_finite]
        return {
            "tracked": len(self.paths),
            "finite": len(finite),
            "regular": self.count(REGULAR),
            "real": sum(1 for p in self.paths if p.fate == REGULAR and p.is_real),
            "at_infinity": self.count(AT_INFINITY),
            "singular": self.count(SINGULAR),
            "failed": self.count(FAILED),
        }

    @property
    def regular_solutions(self) -> tuple[Solution, ...]:
        return tuple(s for s in self.solutions if s.fate == REGULAR)

    @property
    def real_solutions(self) -> np.ndarray:
        """The distinct real regular solutions as a real array (k, n)."""
        xs = [s.x.real for s in self.solutions if s.fate == REGULAR and s.is_real]
        return np.array(xs).reshape(len(xs), len(self.variables))

    @property
    def jumped(self) -> tuple[Solution, ...]:
        """Regular solutions reached by more than one path (a sign of path jumping)."""
        return tuple(s for s in self.regular_solutions if s.multiplicity > 1)

    @property
    def success(self) -> bool:
        return self.count(FAILED) == 0 and not self.jumped and not self.collisions

    @property
    def message(self) -> str:
        c = self.counts
        parts = [
            f"{c['tracked']} paths ({self.start_system}, Bézout number {self.bezout_number}): "
            f"{c['regular']} regular, {c['singular']} singular, {c['at_infinity']} at infinity, {c['failed']} failed; "
            f"{len(self.real_solutions)} distinct real regular solutions"
        ]
        if self.jumped:
            parts.append(f"{len(self.jumped)} regular solutions were reached by more than one path (path jumping)")
        elif self.collisions:
            parts.append(f"paths {list(self.collisions)} ended on symmetric copies of one solution (path jumping)")
        return "; ".join(parts)

    def __str__(self) -> str:
        return f"Result({self.message}; {self.elapsed_s:.3f} s)"


__all__ = ["PathResult", "Solution", "Result", "FATES", "REGULAR", "SINGULAR", "AT_INFINITY", "FAILED"]
