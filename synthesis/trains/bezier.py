"""Pitch curves of the differential train (seed 000 §2.3, eqs. (1)-(4)) and their meshes.

A :class:`PitchCurve` is a closed curve that is star-shaped about the gear's axis
(the origin of its body frame), given by its polar radius ``r(alpha)`` at body polar
angle ``alpha`` (rad, counter-clockwise). Families: Bezier (Table 1 of seed 000),
ellipse (pivot at a focus), Fourier series, circle; every family goes through the
same :func:`conjugate` and the same train code.

Eleven control points and a closed curve
----------------------------------------
Seed 000 gives eleven control points in polar form ``(r_i, theta_i)`` (Table 1),
eq. (1) turns curve points ``(p_x, p_y)`` into polar form, and nothing says how the
eleven points close. The constructions that are geometrically possible, each a
value of ``closure`` (``P_i = r_i (cos theta_i, sin theta_i)``, ``r_i < 0`` meaning the
opposite ray, as polar coordinates do):

``"closed"``
    one Bezier curve of degree 11 on ``P_1 .. P_11, P_1``: the control polygon is
    closed by repeating the first point. Closed, only C0 at ``P_1`` (a corner unless
    ``P_11, P_1, P_2`` are collinear). Faithful to eq. (1): a Cartesian Bezier curve
    turned into polar form.
``"closed_c1"``
    degree 12 on ``P_1 .. P_11, 2 P_1 - P_2, P_1``: the added point mirrors ``P_2``
    through ``P_1`` so that the closed curve is also tangent-continuous (C1) there.
``"closed_midpoint"``
    degree 12 on ``M, P_1 .. P_11, M`` with ``M = (P_1 + P_11) / 2``: the curve starts and
    ends at the midpoint of the first and last points, where the two end tangents
    ``12 (P_1 - M)`` and ``12 (M - P_11)`` are equal, so it is tangent-continuous (C1)
    there without moving or adding a free point -- the usual closure of an open control
    polygon whose end points are free. Under Table 1 it is convex and star-shaped.
``"cyclic"``
    the periodic analogue of a Bezier curve (Roth, Juhasz, Schicho, Hoffmann, CAGD 26,
    2009, "cyclic curves"): ``C(u) = sum_i c_n (1 + cos(u - 2 pi i/(2n+1)))^n P_i``
    with ``2n + 1 = 11`` points (n = 5), ``c_n = 2^n / ((2n+1) binom(2n, n))``. C-infinity
    and closed; each point pulls the curve near ``u = 2 pi i / 11``.
``"periodic_bspline"``
    the closed uniform cubic B-spline of the closed control polygon (a chain of
    cubic Bezier pieces joined C2, the usual "closed composite curve").
``"polar_chart"``
    a Bezier curve drawn in the ``(theta, r)`` chart rather than in the plane:
    ``theta(t)`` and ``r(t)`` are the Bernstein blends of the ``theta_i`` and ``r_i``, closed by
    the end point ``(theta_1 + 360 deg, r_1)`` (degree 11). Negative ``r_i`` are then plain
    control ordinates; the curve is ``r(theta)``.
``"mirrored"``
    the open Bezier curve ``P_1 .. P_11`` is one half; the other half is its mirror
    image about the line through the centre and ``P_1``. Closed only when ``P_11`` lies
    on that line on the far side of the centre (``theta_11 = theta_1 + 180 deg`` for
    positive radii); Table 1 has 31 deg and 287 deg, so the construction is not possible
    there and :func:`bezier_pitch_curve` says so.

``angle_sense="cw"`` reads the ``theta_i`` clockwise (the mirror image), since seed 000
takes the clockwise carrier as its negative direction without saying how Table 1's
angles are counted. A construction whose polar angle is not monotone is not a pitch
curve (a ray from the axis would cut it twice) and is refused with a GearError.

Meshes (eqs. (2)-(4))
---------------------
:func:`conjugate` builds the driven gear of one external 1:1 mesh: the centre
distance by bisection on eq. (2) (:func:`synthesis.gears.planar.centre_distance_for_pitch_curve`,
``method="bisect"``), the pair by :func:`synthesis.gears.planar.planar_pair_from_pitch_curve`,
the driven body curve ``r2 = a - r1`` at ``theta2 = integral r1/r2 dtheta1`` (eqs. (3)-(4)).
``fast=True`` does the same on a uniform grid (periodic trapezoid rule, bisection,
cumulative sums), about a hundred times faster, for the optimiser; the two agree
to about 1e-7 rad (checked by a test).

Worked example: the circle ``r = 30`` mm meshes 1:1 with a circle of 30 mm at a centre
distance of 60 mm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable, Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import GearError, InputError
from ..gears.planar import PlanarPair, planar_pair_from_pitch_curve

TWO_PI = 2.0 * math.pi

#: Control points of the sun gear pitch curve, seed 000 Table 1: (r_i mm, theta_i deg).
TABLE1_R_MM = (50.0, 8.0, 51.0, 67.0, -4.0, -43.0, 113.0, 50.0, 24.0, 10.0, 31.0)
TABLE1_THETA_DEG = (31.0, 96.0, 34.0, 182.0, 285.0, 240.0, 175.0, 235.0, 280.0, 305.0, 287.0)

CLOSURES = ("closed", "closed_c1", "closed_midpoint", "cyclic", "periodic_bspline", "polar_chart", "mirrored")
ANGLE_SENSES = ("ccw", "cw")


# -----------------------------------------------------------------------------
# the curve
# -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PitchCurve:
    """A closed pitch curve, star-shaped about its axis (body frame, mm, rad).

    ``radius_function`` is vectorised and 2 pi periodic; ``family`` and
    ``construction`` say where the curve came from, ``parameters`` the numbers
    (degrees where a person wrote them), ``control_points`` the Cartesian Bezier
    points if any.
    """

    family: str
    construction: str
    radius_function: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    parameters: dict = field(default_factory=dict)
    control_points: np.ndarray | None = field(default=None, repr=False)

    def r(self, alpha) -> np.ndarray:
        """Polar radius (mm) at body polar angle ``alpha`` (rad, any real)."""
        alpha = np.asarray(alpha, dtype=float)
        return np.asarray(self.radius_function(np.mod(alpha, TWO_PI)), dtype=float) * np.ones_like(alpha)

    def points(self, n: int = 2048) -> np.ndarray:
        """``(n, 2)`` points of the curve in its body frame, counter-clockwise from alpha = 0."""
        a = np.linspace(0.0, TWO_PI, n, endpoint=False)
        r = self.r(a)
        return np.column_stack([r * np.cos(a), r * np.sin(a)])

    def samples(self, n: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """``(alpha, r)`` on ``n`` equal steps of one turn."""
        a = np.linspace(0.0, TWO_PI, n, endpoint=False)
        return a, self.r(a)

    @property
    def min_radius(self) -> float:
        return float(self.samples(65536)[1].min())

    @property
    def max_radius(self) -> float:
        return float(self.samples(65536)[1].max())

    def rotated(self, angle: float) -> "PitchCurve":
        """The same curve turned by ``angle`` (rad, counter-clockwise) in its body frame."""
        f = self.radius_function
        return PitchCurve(self.family, self.construction + f", turned {math.degrees(angle):.6g} deg",
                          lambda x, f=f, c=float(angle): np.asarray(f(np.mod(x - c, TWO_PI)), dtype=float),
                          dict(self.parameters), self.control_points)


def _periodic_function(alpha: np.ndarray, r: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """Periodic cubic spline r(alpha) through samples of one turn (alpha increasing, span < 2 pi)."""
    a = np.asarray(alpha, dtype=float)
    v = np.asarray(r, dtype=float)
    a0 = a[0]
    spline = CubicSpline(np.append(a, a0 + TWO_PI), np.append(v, v[0]), bc_type="periodic")
    return lambda x, s=spline, a0=a0: s(a0 + np.mod(np.asarray(x, dtype=float) - a0, TWO_PI))


def _check_radius(curve: PitchCurve) -> PitchCurve:
    _, r = curve.samples(8192)
    if not np.all(np.isfinite(r)) or r.min() <= 0:
        raise GearError(f"{curve.family} pitch curve ({curve.construction}) has radius down to "
                        f"{np.nanmin(r):.6g} mm; a gear needs a radius > 0 all round, change its parameters")
    return curve


# -----------------------------------------------------------------------------
# Bezier
# -----------------------------------------------------------------------------
def control_points(r_mm: Sequence[float], theta_deg: Sequence[float], *, angle_sense: str = "ccw") -> np.ndarray:
    """Cartesian control points ``P_i = r_i (cos theta_i, +-sin theta_i)`` (mm), ``(n, 2)``."""
    r = np.asarray(r_mm, dtype=float).ravel()
    t = np.radians(np.asarray(theta_deg, dtype=float).ravel())
    if r.size != t.size or r.size < 3:
        raise InputError(f"Bezier control points need as many radii as angles, at least 3; got {r.size} "
                         f"radii and {t.size} angles; give r_mm and theta_deg of equal length")
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(t))):
        raise InputError("Bezier control points must be finite numbers; check r_mm and theta_deg")
    if angle_sense not in ANGLE_SENSES:
        raise InputError(f"angle_sense must be 'ccw' or 'cw', got {angle_sense!r}")
    s = 1.0 if angle_sense == "ccw" else -1.0
    return np.column_stack([r * np.cos(t), s * r * np.sin(t)])


def bernstein(n: int, t: np.ndarray) -> np.ndarray:
    """Bernstein basis of degree ``n`` at ``t`` in [0, 1], shape ``(len(t), n + 1)``."""
    t = np.asarray(t, dtype=float)
    if t.ndim == 1 and t.size > 64 and t[0] == 0.0 and t[-1] == 1.0 and np.allclose(np.diff(t), 1.0 / (t.size - 1)):
        return _bernstein_uniform(int(n), t.size)        # the uniform tables every curve uses: computed once
    return _bernstein(n, t)


@lru_cache(maxsize=32)
def _bernstein_uniform(n: int, size: int) -> np.ndarray:
    B = _bernstein(n, np.linspace(0.0, 1.0, size))
    B.setflags(write=False)
    return B


def _bernstein(n: int, t: np.ndarray) -> np.ndarray:
    t = np.asarray(t, dtype=float)[:, None]
    k = np.arange(n + 1)[None, :]
    binom = np.array([math.comb(n, i) for i in range(n + 1)], dtype=float)[None, :]
    return binom * t ** k * (1.0 - t) ** (n - k)


def bezier(points: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of the Bezier curve with control points ``points`` (``(m, d)``) at parameters ``t``."""
    P = np.asarray(points, dtype=float)
    return bernstein(len(P) - 1, t) @ P


def cyclic_curve(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Cyclic curve of Roth et al. (2009) with ``2n+1`` control points at ``u`` in [0, 2 pi)."""
    P = np.asarray(points, dtype=float)
    m = len(P)
    if m % 2 == 0:
        raise InputError(f"the cyclic construction needs an odd number of control points (2n+1), got {m}; "
                         "add or drop one point, or choose another closure")
    n = (m - 1) // 2
    phi = TWO_PI * np.arange(m) / m
    c = 2.0 ** n / (m * math.comb(2 * n, n))
    B = c * (1.0 + np.cos(np.asarray(u, dtype=float)[:, None] - phi[None, :])) ** n
    return B @ P


def periodic_bspline(points: np.ndarray, u: np.ndarray, degree: int = 3) -> np.ndarray:
    """Closed uniform B-spline of the closed control polygon at ``u`` in [0, 1)."""
    from scipy.interpolate import BSpline

    P = np.asarray(points, dtype=float)
    m = len(P)
    ext = np.vstack([P, P[:degree]])
    knots = np.arange(-degree, m + degree + 1, dtype=float)
    return BSpline(knots, ext, degree)(np.asarray(u, dtype=float) * m)


def _polar_of_parametric(xy: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Polar samples (alpha sorted in one turn, r) of a closed parametric curve, checked star-shaped."""
    xy = np.asarray(xy, dtype=float)
    r = np.hypot(xy[:, 0], xy[:, 1])
    if r.min() <= 1e-9 * max(1.0, r.max()):
        raise GearError(f"the {what} passes through the gear axis (radius {r.min():.3g} mm); "
                        "it cannot be a pitch curve, move the control points away from the centre")
    ang = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    d = np.diff(ang)
    winding = (ang[-1] - ang[0]) / TWO_PI
    if not (np.all(d > 0) or np.all(d < 0)) or abs(abs(winding) - 1.0) > 1e-6:
        back = float(np.degrees(np.max(-np.sign(winding) * d))) if d.size else 0.0
        raise GearError(f"the {what} is not star-shaped about the gear axis (its polar angle turns back, "
                        f"winding {winding:.3f} turns); it cannot be a pitch curve, choose another closure "
                        f"or move the control points (largest backward step {back:.3g} deg)")
    if winding < 0:
        ang, r = ang[::-1], r[::-1]
    a = np.mod(ang, TWO_PI)
    k = int(np.argmin(a))
    a = np.roll(a, -k)
    r = np.roll(r, -k)
    # a closed curve repeats its first point at the end: drop duplicates of one turn
    keep = np.concatenate([[True], np.diff(a) > 1e-12])
    a, r = a[keep], r[keep]
    if a[-1] - a[0] >= TWO_PI - 1e-12:
        a, r = a[:-1], r[:-1]
    return a, r


def bezier_curve_points(r_mm, theta_deg, *, closure: str = "closed", angle_sense: str = "ccw",
                        n: int = 16384) -> np.ndarray:
    """Dense points ``(n, 2)`` of the closed curve that ``closure`` builds from the control points.

    For ``"polar_chart"`` the points are those of the curve r(theta) in the plane.
    """
    if closure not in CLOSURES:
        raise InputError(f"unknown closure {closure!r}; use one of {', '.join(CLOSURES)}")
    P = control_points(r_mm, theta_deg, angle_sense=angle_sense)
    t = np.linspace(0.0, 1.0, n + 1)
    if closure == "closed":
        return bezier(np.vstack([P, P[:1]]), t)
    if closure == "closed_c1":
        return bezier(np.vstack([P, 2 * P[0] - P[1], P[:1]]), t)
    if closure == "closed_midpoint":
        M = 0.5 * (P[:1] + P[-1:])
        return bezier(np.vstack([M, P, M]), t)
    if closure == "cyclic":
        return cyclic_curve(P, np.linspace(0.0, TWO_PI, n + 1))
    if closure == "periodic_bspline":
        return periodic_bspline(P, t)
    if closure == "polar_chart":
        th = np.radians(np.asarray(theta_deg, dtype=float).ravel())
        rr = np.asarray(r_mm, dtype=float).ravel()
        Q = np.column_stack([np.append(th, th[0] + TWO_PI), np.append(rr, rr[0])])
        c = bezier(Q, t)
        if not np.all(np.diff(c[:, 0]) > 0):
            raise GearError("the polar_chart construction gives a polar angle that turns back; it cannot be "
                            "a pitch curve, reorder the theta_deg values or choose another closure")
        s = 1.0 if angle_sense == "ccw" else -1.0
        return np.column_stack([c[:, 1] * np.cos(c[:, 0]), s * c[:, 1] * np.sin(c[:, 0])])
    # mirrored
    p0, p1 = P[0], P[-1]
    cross = p0[0] * p1[1] - p0[1] * p1[0]
    if abs(cross) > 1e-9 * np.linalg.norm(p0) * np.linalg.norm(p1) or np.dot(p0, p1) >= 0:
        a0 = math.degrees(math.atan2(p0[1], p0[0])) % 360
        a1 = math.degrees(math.atan2(p1[1], p1[0])) % 360
        raise GearError(f"the mirrored construction needs the first and last control points on one line "
                        f"through the centre, on opposite sides; they are at {a0:.6g} deg and {a1:.6g} deg "
                        f"(180 deg apart is needed), choose another closure")
    half = bezier(P, t)
    u = p0 / np.linalg.norm(p0)
    refl = 2 * np.outer(half @ u, u) - half
    return np.vstack([half, refl[-2:0:-1], half[:1]])


def bezier_pitch_curve(r_mm, theta_deg, *, closure: str = "closed", angle_sense: str = "ccw",
                       n: int = 16384) -> PitchCurve:
    """The sun gear's pitch curve from Bezier control points in polar form (seed 000 Table 1, eq. (1)).

    ``closure`` picks one of the constructions of the module docstring; a curve that
    is not star-shaped about the axis raises GearError. The radius is a periodic
    cubic spline through ``n`` points of the curve (eq. (1): ``r = sqrt(p_x^2 + p_y^2)``,
    ``theta = atan2(p_y, p_x)``).
    """
    xy = bezier_curve_points(r_mm, theta_deg, closure=closure, angle_sense=angle_sense, n=n)
    a, r = _polar_of_parametric(xy, f"{closure} Bezier curve")
    params = {"r_mm": [float(x) for x in np.ravel(r_mm)], "theta_deg": [float(x) for x in np.ravel(theta_deg)],
              "closure": closure, "angle_sense": angle_sense}
    return _check_radius(PitchCurve("bezier", closure, _periodic_function(a, r), params,
                                    control_points(r_mm, theta_deg, angle_sense=angle_sense)))


def bezier_radius_samples(r_mm, theta_deg, *, closure: str = "closed", angle_sense: str = "ccw",
                          n_curve: int = 4096, n_grid: int = 2048) -> np.ndarray:
    """The same radius on ``n_grid`` equal angle steps, by linear interpolation (fast path of the optimiser)."""
    xy = bezier_curve_points(r_mm, theta_deg, closure=closure, angle_sense=angle_sense, n=n_curve)
    a, r = _polar_of_parametric(xy, f"{closure} Bezier curve")
    g = np.linspace(0.0, TWO_PI, n_grid, endpoint=False)
    return np.interp(g, np.append(a, a[0] + TWO_PI), np.append(r, r[0]), period=TWO_PI)


def closure_matrix(closure: str, n_points: int) -> np.ndarray:
    """The matrix ``E`` that makes the full control polygon ``E @ P`` of a closed Bezier curve from its
    ``n_points`` free points ``P`` (``closed``, ``closed_c1``, ``closed_midpoint``: the closures linear in P)."""
    m = n_points
    if closure == "closed":
        E = np.zeros((m + 1, m))
        E[:m] = np.eye(m)
        E[m, 0] = 1.0
    elif closure == "closed_c1":
        E = np.zeros((m + 2, m))
        E[:m] = np.eye(m)
        E[m, 0], E[m, 1] = 2.0, -1.0
        E[m + 1, 0] = 1.0
    elif closure == "closed_midpoint":
        E = np.zeros((m + 2, m))
        E[1:m + 1] = np.eye(m)
        E[0, 0] = E[0, m - 1] = E[m + 1, 0] = E[m + 1, m - 1] = 0.5
    else:
        raise InputError(f"closure {closure!r} is not a Bezier closure linear in the control points; "
                         "use closed, closed_c1 or closed_midpoint")
    return E


def bezier_fit_matrix(closure: str, n_points: int = 11, samples: int = 256, smoothing: float = 1e-3) -> np.ndarray:
    """``G`` (``n_points`` x ``samples``): the free control points ``P = G @ T`` whose closed Bezier curve
    passes nearest (least squares) to the points ``T`` given at the parameters ``t_j = (j + 1/2) / samples``,
    with ``smoothing`` times the squared second differences of the closed control polygon added (degree-12
    Bernstein fits are ill-conditioned, condition number 1.7e3: without it the points run off to metres)."""
    E = closure_matrix(closure, n_points)
    t = (np.arange(samples) + 0.5) / samples
    A = bernstein(E.shape[0] - 1, t) @ E
    q = E.shape[0] - 1                        # distinct points of the closed polygon (the last repeats the first)
    D = np.zeros((q, q))
    for i in range(q):
        D[i, i], D[i, (i - 1) % q], D[i, (i + 1) % q] = -2.0, 1.0, 1.0
    R = D @ E[:q]
    return np.linalg.solve(A.T @ A + smoothing * R.T @ R, A.T)


def polar_control_values(points: np.ndarray, *, angle_sense: str = "ccw") -> tuple[list[float], list[float]]:
    """``(r_mm, theta_deg)`` of Cartesian control points (the inverse of :func:`control_points`; theta in [0, 360))."""
    P = np.asarray(points, dtype=float)
    s = 1.0 if angle_sense == "ccw" else -1.0
    r = np.hypot(P[:, 0], P[:, 1])
    th = np.degrees(np.arctan2(s * P[:, 1], P[:, 0])) % 360.0
    return [float(v) for v in r], [float(v) for v in th]


# -----------------------------------------------------------------------------
# other families
# -----------------------------------------------------------------------------
def circle_pitch_curve(radius: float) -> PitchCurve:
    """A circular pitch curve of ``radius`` mm."""
    R = float(radius)
    if not (np.isfinite(R) and R > 0):
        raise InputError(f"circle radius must be > 0 mm, got {radius!r}")
    return PitchCurve("circle", "circle", lambda x, R=R: np.full(np.shape(x), R), {"radius_mm": R})


def ellipse_pitch_curve(semi_major: float, eccentricity: float) -> PitchCurve:
    """An ellipse turning about a focus: ``r = A (1 - e^2) / (1 - e cos alpha)`` (far vertex at alpha = 0).

    Two such ellipses mesh 1:1 at a centre distance of ``2 A`` (Litvin, *Noncircular Gears*, ch. 3).
    """
    A = float(semi_major)
    e = float(eccentricity)
    if not (np.isfinite(A) and A > 0):
        raise InputError(f"ellipse semi-major axis must be > 0 mm, got {semi_major!r}")
    if not (0.0 <= e < 1.0):
        raise InputError(f"ellipse eccentricity must be in [0, 1), got {eccentricity!r}; 0.1 .. 0.3 is usual")
    return PitchCurve("ellipse", "focus pivot",
                      lambda x, A=A, e=e: A * (1 - e * e) / (1 - e * np.cos(x)),
                      {"semi_major_mm": A, "eccentricity": e})


def fourier_pitch_curve(r0: float, cos_mm: Sequence[float] = (), sin_mm: Sequence[float] = ()) -> PitchCurve:
    """``r = r0 + sum_k (a_k cos k alpha + b_k sin k alpha)``, k = 1, 2, ... (mm)."""
    a = np.asarray(cos_mm, dtype=float).ravel()
    b = np.asarray(sin_mm, dtype=float).ravel()
    r0 = float(r0)
    if not (np.isfinite(r0) and r0 > 0) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise InputError(f"Fourier pitch curve needs r0 > 0 mm and finite coefficients, got r0 = {r0!r}")
    K = max(a.size, b.size)
    a = np.pad(a, (0, K - a.size))
    b = np.pad(b, (0, K - b.size))
    k = np.arange(1, K + 1)

    def f(x, r0=r0, a=a, b=b, k=k):
        x = np.asarray(x, dtype=float)
        kx = x[..., None] * k
        return r0 + np.cos(kx) @ a + np.sin(kx) @ b

    return _check_radius(PitchCurve("fourier", f"{K} harmonics", f,
                                    {"r0_mm": r0, "cos_mm": a.tolist(), "sin_mm": b.tolist()}))


def sampled_pitch_curve(alpha, r, *, family: str = "samples", construction: str = "samples") -> PitchCurve:
    """A pitch curve through samples ``(alpha, r)`` of one turn (alpha increasing, span < 2 pi)."""
    a = np.asarray(alpha, dtype=float).ravel()
    v = np.asarray(r, dtype=float).ravel()
    if a.size != v.size or a.size < 4 or not np.all(np.diff(a) > 0) or a[-1] - a[0] >= TWO_PI:
        raise InputError("pitch-curve samples need at least 4 increasing angles within one turn and as many radii")
    return _check_radius(PitchCurve(family, construction, _periodic_function(a, v)))


# -----------------------------------------------------------------------------
# one mesh
# -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Mesh:
    """One external 1:1 mesh of the train.

    ``driver``/``driven`` are body-frame pitch curves. At the start (carrier angle 0)
    the driver touches the driven gear at its body angle ``contact_offset`` and the
    driven gear at its body angle pi; turning the driver by ``gamma`` (counter-clockwise)
    turns the driven gear by :meth:`driven_angle` ``(gamma)`` (clockwise, so negative
    for gamma > 0). ``pair`` is the :class:`~synthesis.gears.planar.PlanarPair` of the
    full path (None on the fast path), whose driver radius is ``driver.r(contact_offset - phi)``.
    """

    driver: PitchCurve
    driven: PitchCurve
    centre_distance: float
    iterations: int
    closure_error: float
    contact_offset: float
    method: str
    pair: PlanarPair | None = field(default=None, repr=False)
    _phi2: Callable[[np.ndarray], np.ndarray] | None = field(default=None, repr=False)

    def driven_angle(self, gamma) -> np.ndarray:
        """Rotation of the driven gear (rad, counter-clockwise) when the driver has turned ``gamma``."""
        gamma = np.asarray(gamma, dtype=float)
        if self.pair is not None:
            return -self.pair.phi2(gamma)
        return -self._phi2(gamma)


def conjugate(driver: PitchCurve, *, contact_offset: float = 0.0, method: str = "bisect",
              fast: bool = False, n: int = 8192) -> Mesh:
    """The 1:1 mesh driven by ``driver``: centre distance by eq. (2), conjugate by eqs. (3)-(4).

    Full path: :func:`synthesis.gears.planar.planar_pair_from_pitch_curve` with the
    driver radius ``r1(phi) = driver.r(contact_offset - phi)`` (the contact point runs
    backwards over the driver's body as it turns forwards), centre distance by
    ``method`` ("bisect", the dichotomy of seed 000, or "brentq"); the pair closes to
    1e-9 rad or raises GearError. The driven body curve is ``r2(phi2)`` drawn at
    ``pi + phi2`` (contact at its body angle pi at the start), resampled on ``n``
    points by a periodic spline. ``fast=True``: the same on ``n`` grid points.
    """
    if fast:
        return _conjugate_fast(driver, contact_offset, n)
    f = driver.radius_function
    off = float(contact_offset)

    def r1(phi, f=f, off=off):
        return np.asarray(f(np.mod(off - np.asarray(phi, dtype=float), TWO_PI)), dtype=float)

    pair = planar_pair_from_pitch_curve(r1, driven_turns=1.0, method=method, refine_on_table=True)
    phi2 = np.linspace(0.0, TWO_PI, n, endpoint=False)
    r2 = pair.r2(phi2)
    alpha = np.mod(np.pi + phi2, TWO_PI)
    k = int(np.argmin(alpha))
    alpha, r2 = np.roll(alpha, -k), np.roll(r2, -k)
    driven = PitchCurve("conjugate", f"conjugate of {driver.family} ({driver.construction})",
                        _periodic_function(alpha, r2), {"centre_distance_mm": pair.centre_distance})
    return Mesh(driver=driver, driven=driven, centre_distance=pair.centre_distance,
                iterations=pair.centre_distance_iterations, closure_error=pair.closure_error,
                contact_offset=off, method=pair.method, pair=pair)


def _bisect_centre_distance(r: np.ndarray, tol: float = 1e-12) -> tuple[float, int]:
    """Eq. (2) on a uniform grid: mean of r/(a - r) = 1, by bisection. Returns (a, iterations)."""
    rmax = float(r.max())
    lo, hi = rmax * (1.0 + 1e-12), 2.0 * rmax
    g_lo = np.mean(r / (lo - r)) - 1.0
    if not g_lo > 0:
        raise GearError(f"no centre distance closes this pitch curve (max r = {rmax:.6g} mm)")
    it = 0
    while hi - lo > tol * rmax and it < 200:
        mid = 0.5 * (lo + hi)
        if np.mean(r / (mid - r)) - 1.0 > 0:
            lo = mid
        else:
            hi = mid
        it += 1
    return 0.5 * (lo + hi), it


def _conjugate_fast(driver: PitchCurve, contact_offset: float, n: int) -> Mesh:
    phi = np.linspace(0.0, TWO_PI, n, endpoint=False)
    r1 = driver.r(contact_offset - phi)
    a, it = _bisect_centre_distance(r1)
    w = r1 / (a - r1)
    h = TWO_PI / n
    cum = np.concatenate([[0.0], np.cumsum(0.5 * h * (w + np.roll(w, -1)))])
    total = cum[-1]
    nodes = np.append(phi, TWO_PI)

    def phi2(x, nodes=nodes, cum=cum, total=total):
        x = np.asarray(x, dtype=float)
        k = np.floor(x / TWO_PI)
        return k * total + np.interp(x - k * TWO_PI, nodes, cum)

    # driven body curve: radius a - r1 at body angle pi + phi2
    alpha = np.mod(np.pi + cum[:-1], TWO_PI)
    r2 = a - r1
    order = np.argsort(alpha)
    alpha, r2 = alpha[order], r2[order]
    grid = np.linspace(0.0, TWO_PI, n, endpoint=False)
    r2g = np.interp(grid, alpha, r2, period=TWO_PI)
    driven = PitchCurve("conjugate", f"conjugate of {driver.family} (grid)",
                        lambda x, g=grid, v=r2g: np.interp(np.asarray(x, dtype=float), g, v, period=TWO_PI),
                        {"centre_distance_mm": a})
    return Mesh(driver=driver, driven=driven, centre_distance=a, iterations=it,
                closure_error=float(total - TWO_PI), contact_offset=float(contact_offset),
                method="grid bisection (fast)", pair=None, _phi2=phi2)


def grid_pitch_curve(r_grid: np.ndarray, *, family: str = "bezier", construction: str = "grid") -> PitchCurve:
    """A pitch curve given on a uniform grid of one turn, linear in between (fast path)."""
    v = np.asarray(r_grid, dtype=float)
    g = np.linspace(0.0, TWO_PI, v.size, endpoint=False)
    if v.min() <= 0 or not np.all(np.isfinite(v)):
        raise GearError(f"{family} pitch curve has radius down to {np.nanmin(v):.6g} mm; a gear needs r > 0")
    return PitchCurve(family, construction,
                      lambda x, g=g, v=v: np.interp(np.asarray(x, dtype=float), g, v, period=TWO_PI))


# -----------------------------------------------------------------------------
# geometry of a pitch curve (curvature, length) on a uniform grid
# -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CurveGeometry:
    """Arc length (mm), smallest convex radius of curvature and smallest concave |radius| (mm, inf if none),
    radius range, the largest pressure-angle deviation ``|90 deg - mu|`` (deg, ``tan mu = r / |dr/dalpha|``,
    as :mod:`synthesis.gears.checks`), and the signed curvature (1/mm, > 0 convex) at the ``n`` sample angles."""

    arc_length: float
    min_convex_radius_of_curvature: float
    min_concave_radius_of_curvature: float
    min_radius: float
    max_radius: float
    max_pressure_deviation_deg: float = math.nan
    curvature: np.ndarray | None = field(default=None, repr=False)


def curve_geometry(curve: PitchCurve, n: int = 4096, *, lowpass: int | None = None) -> CurveGeometry:
    """Curvature by five-point periodic differences of r(alpha) on ``n`` points, length by the trapezoid rule.

    ``lowpass``: take r, r' and r'' from the Fourier series of the samples instead, cut after that many
    harmonics (the fast path's grid curves are linear in between: differencing them twice amplifies the
    interpolation error, which the cut removes; ``n // 16`` agrees with the full path to about 0.5 %).
    """
    from ..gears.planar import polar_curvature

    _, r = curve.samples(n)
    h = TWO_PI / n
    if lowpass is not None:
        c = np.fft.rfft(r)
        k = np.arange(c.size)
        c[k > lowpass] = 0.0
        r = np.fft.irfft(c, n)
        dr = np.fft.irfft(1j * k * c, n)
        d2r = np.fft.irfft(-(k * k) * c, n)
    else:
        rp1, rm1, rp2, rm2 = np.roll(r, -1), np.roll(r, 1), np.roll(r, -2), np.roll(r, 2)
        dr = (rm2 - 8 * rm1 + 8 * rp1 - rp2) / (12 * h)
        d2r = (-rm2 + 16 * rm1 - 30 * r + 16 * rp1 - rp2) / (12 * h * h)
    kappa = polar_curvature(r, dr, d2r)
    length = float(np.mean(np.sqrt(r * r + dr * dr)) * TWO_PI)
    convex = kappa > 0
    rho_cx = float((1.0 / kappa[convex]).min()) if convex.any() else math.inf
    rho_cc = float((-1.0 / kappa[~convex]).min()) if (~convex).any() else math.inf
    dev = float(np.degrees(np.max(np.abs(0.5 * np.pi - np.arctan2(r, np.abs(dr))))))
    return CurveGeometry(length, rho_cx, rho_cc, float(r.min()), float(r.max()), dev, kappa)


def train_geometry(gears, *, fast: bool, n: int | None = None) -> list[CurveGeometry]:
    """:func:`curve_geometry` of each gear: 8192 points by differences on the full path, 2048 points
    with a 1/16 low-pass on the fast path."""
    n = n or (2048 if fast else 8192)
    return [curve_geometry(g, n, lowpass=n // 16 if fast else None) for g in gears]


__all__ = [
    "PitchCurve", "Mesh", "CurveGeometry", "CLOSURES", "ANGLE_SENSES", "TABLE1_R_MM", "TABLE1_THETA_DEG",
    "control_points", "bernstein", "bezier", "cyclic_curve", "periodic_bspline", "bezier_curve_points",
    "bezier_pitch_curve", "bezier_radius_samples", "circle_pitch_curve", "ellipse_pitch_curve",
    "fourier_pitch_curve", "sampled_pitch_curve", "grid_pitch_curve", "conjugate", "curve_geometry",
    "train_geometry", "closure_matrix", "bezier_fit_matrix", "polar_control_values",
]
