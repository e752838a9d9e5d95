"""Tooth profiles of planar non-circular gears by simulated rack-cutter generation.

A straight-sided rack (pressure angle alpha0, pitch ``p = pi m``) rolls without
slip along the gear's closed pitch curve: at arc length s its pitch line is the
tangent at P(s) and its point ``u = s`` touches P(s). Every rack placement is
subtracted from the blank (the pitch curve offset outwards by the addendum
``ha* m``); what survives is the envelope of the rack flanks, i.e. the
generated tooth (Litvin, *Noncircular Gears*, ch. 7: generation by a rack
cutter). The boolean work is done by Shapely/GEOS. On a circle this reproduces
the involute of the base circle ``r cos alpha0`` (checked by a test), and
undercut, where the pitch curve is too sharp, appears as it would on a hobbing
machine. The rack is limited to ``rack_teeth`` teeth around the pitch point so
that remote rack teeth do not cut across concave stretches; concave stretches
still need a shaper cutter (see :mod:`synthesis.gears.checks`).

The cutter here has sharp tips (no tip fillet), so roots are trochoidal with a
corner; tooth count and module: ``L = z p = z pi m`` for the pitch-curve length L.

Profile shift x moves the rack's reference line out by ``x m`` and backlash j thickens
the rack tooth so that each gear tooth is ``j/2`` thinner on the pitch curve
(:class:`RackProfile`, ISO 21771): on a circle the tooth is ``m (pi/2 + 2 x tan alpha0) - j/2``
thick, the tip at ``(1 + x) m`` and the root at ``(1.25 - x) m`` from the pitch circle, and
the flank is still the involute of the base circle (checked by a test). The pair keeps its
pitch curves as rolling curves, so its backlash is ``j - 2 m (x1 + x2) tan alpha0``.

Worked example: a pitch curve 240 mm long with ``module_min = 2.5`` takes
``teeth_for_module(240, 2.5) = 30`` teeth of module 2.546 mm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
from scipy.interpolate import CubicSpline
from shapely.geometry import Polygon

from ..errors import GearError, InputError
from .planar import PlanarPair, pitch_curve_properties


def teeth_for_module(length: float, module_min: float) -> int:
    """The largest whole tooth count whose module ``length / (pi z)`` is at least ``module_min``."""
    _check_module(module_min)
    z = int(math.floor(length / (math.pi * module_min) * (1 + 1e-12)))
    if z < 3:
        raise GearError(f"a pitch curve {length:.6g} mm long holds fewer than 3 teeth of module "
                        f">= {module_min:g} mm; make the gear bigger or the module smaller")
    return z


def _check_module(module: float) -> None:
    if not (isinstance(module, (int, float, np.floating, np.integer)) and np.isfinite(module) and module > 0):
        raise InputError(f"module must be a number > 0 mm, got {module!r}; seed 000 asks for at least 2.5")


@dataclass(frozen=True, eq=False)
class ToothedGear:
    """A generated gear outline in its body frame (mm): ``outline`` (N, 2), ``holes`` (bore rings)."""

    name: str
    outline: np.ndarray
    holes: tuple[np.ndarray, ...]
    pitch_curve: np.ndarray
    teeth: int
    module: float
    pressure_angle: float
    addendum: float
    dedendum: float
    phase: float
    method: str
    profile_shift: float = 0.0
    backlash: float = 0.0

    @property
    def polygon(self) -> Polygon:
        return Polygon(self.outline, [h for h in self.holes])


@dataclass(frozen=True, eq=False)
class ToothedPair:
    """Driver and driven gears of a planar pair with teeth; the driven centre is at (centre_distance, 0)."""

    pair: PlanarPair
    driver: ToothedGear
    driven: ToothedGear

    @property
    def centre_distance(self) -> float:
        return self.pair.centre_distance

    @property
    def module(self) -> float:
        return self.driver.module


def _arc_spline(points: np.ndarray):
    pts = np.asarray(points, dtype=float)
    closed = np.vstack([pts, pts[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    spline = CubicSpline(s, closed, bc_type="periodic", axis=0)
    x, y = pts[:, 0], pts[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return spline, float(s[-1]), (1.0 if area > 0 else -1.0)


@dataclass(frozen=True)
class RackProfile:
    """The straight-sided generating rack in its own coordinates (mm), shared by the planar rack and
    the crown rack of :mod:`.crown`.

    ``u`` runs along the rolling line (the gear's pitch curve), ``v`` away from the
    gear (outwards). The rack's reference line (tooth = space = p/2) lies at
    ``v = x m`` (profile shift x > 0: the rack backs away from the gear), and the
    rack tooth, which cuts a space of the gear, is ``backlash/2`` wider than
    standard, so its half-width at height v is ``w(v) = p/4 + backlash/4 + (v - x m) tan alpha0``.
    The rack tip (the gear's root) is at ``v_lo = (x - hf*) m``, its top
    ``v_hi = (ha* + x + 1/2) m`` above the blank, which is the addendum curve at ``(ha* + x) m``.
    On the rolling line the generated gear tooth is ``s = p - 2 w(0) = m (pi/2 + 2 x tan alpha0)
    - backlash/2`` thick (ISO 21771 with the thinning for backlash).
    """

    pitch: float
    module: float
    alpha: float
    v_lo: float
    v_hi: float
    w_lo: float
    w_hi: float
    w0: float
    blank: float

    @property
    def tooth_thickness(self) -> float:
        """Gear tooth thickness on the pitch curve, ``p - 2 w(0)`` (mm)."""
        return self.pitch - 2 * self.w0


def rack_profile(pitch: float, *, pressure_angle_deg: float = 20.0, addendum: float = 1.0,
                 dedendum: float = 1.25, profile_shift: float = 0.0, backlash: float = 0.0) -> RackProfile:
    """Check the cutting parameters and lay out the rack tooth for a pitch ``p = pi m`` (mm).

    Worked example: ``m = 2.5``, ``x = 0.3``, ``backlash = 0.1`` give a gear tooth of
    ``2.5 (pi/2 + 0.6 tan 20 deg) - 0.05 = 4.4231`` mm on the pitch curve, tip at
    ``1.3 m = 3.25`` mm above it and root at ``0.95 m = 2.375`` mm below it.
    """
    if not (0.0 < pressure_angle_deg < 45.0):
        raise InputError(f"rack pressure angle must be in (0, 45) deg, got {pressure_angle_deg!r}; 20 is usual")
    if addendum <= 0 or dedendum <= addendum:
        raise InputError(f"need 0 < addendum < dedendum (coefficients of m), got {addendum!r}, {dedendum!r}")
    x = float(profile_shift)
    if not (np.isfinite(x) and -addendum < x < dedendum):
        raise InputError(f"profile shift must lie in (-{addendum:g}, {dedendum:g}) (a coefficient of m), "
                         f"got {profile_shift!r}; 0 to 0.6 is usual")
    bl = float(backlash)
    if not (np.isfinite(bl) and bl >= 0):
        raise InputError(f"backlash must be a length >= 0 mm, got {backlash!r}; about 0.04 m is usual")
    m = pitch / math.pi
    alpha = math.radians(pressure_angle_deg)
    tan_a = math.tan(alpha)
    w0 = pitch / 4 + bl / 4 - x * m * tan_a
    v_lo, v_hi = (x - dedendum) * m, (addendum + x + 0.5) * m
    w_lo, w_hi = w0 + v_lo * tan_a, w0 + v_hi * tan_a
    if w_lo <= 0:
        raise GearError(f"rack tooth tip vanishes (dedendum {dedendum} m, backlash {bl:g} mm, pressure angle "
                        f"{pressure_angle_deg} deg); lower the dedendum or the pressure angle")
    if pitch - 2 * w0 <= 0:
        raise GearError(f"a backlash of {bl:g} mm leaves no tooth on the pitch curve (module {m:.4g} mm, "
                        f"profile shift {x:g}); use a backlash below {pitch + 4 * x * m * tan_a:.4g} mm")
    return RackProfile(pitch=pitch, module=m, alpha=alpha, v_lo=v_lo, v_hi=v_hi, w_lo=w_lo, w_hi=w_hi, w0=w0,
                       blank=(addendum + x) * m)


def generate(blank_ring: np.ndarray, quads: np.ndarray, name: str) -> Polygon:
    """The blank (a closed ring of points) minus the union of all cutter placements (quads ``(k, 4, 2)``).

    Kept is the largest piece that survives (a sharp pitch curve may shear off slivers);
    Shapely/GEOS does the Boolean work. Shared by the rack of :func:`rack_cut` and the crown
    rack of :mod:`.crown` (there in the gnomonic plane).
    """
    blank = shapely.make_valid(Polygon(blank_ring))
    if blank.geom_type != "Polygon":
        blank = max(getattr(blank, "geoms", [blank]), key=lambda g: g.area)
    cutter = shapely.union_all(shapely.polygons(np.concatenate([quads, quads[:, :1]], axis=1)))
    gear = blank.difference(cutter)
    if gear.geom_type != "Polygon":
        parts = [g for g in getattr(gear, "geoms", []) if g.geom_type == "Polygon"]
        if not parts:
            raise GearError(f"cutting removed the whole blank of {name}; the pitch curve is too "
                            "sharp for this module, use more teeth or a smoother curve")
        gear = max(parts, key=lambda g: g.area)
    return gear


def rack_cut(pitch_curve: np.ndarray, teeth: int, *, pressure_angle_deg: float = 20.0,
             addendum: float = 1.0, dedendum: float = 1.25, phase: float = 0.0,
             steps_per_tooth: int = 24, rack_teeth: int = 5, bore_radius: float | None = None,
             name: str = "gear", profile_shift: float = 0.0, backlash: float = 0.0) -> ToothedGear:
    """Generate the toothed outline of one closed pitch curve (body frame, dense ``(n, 2)`` points).

    The tooth centres sit at arc lengths ``(k + phase) p`` from the first point
    (phase 0: a tooth at the first point; 0.5: a space there, for the mate).
    ``addendum``/``dedendum`` are coefficients of the module (1 and 1.25, ISO 53).
    ``profile_shift`` x moves the rack's reference line out by ``x m`` (tip at
    ``(ha* + x) m``, root at ``(hf* - x) m`` from the pitch curve), ``backlash`` (mm)
    thins each tooth by ``backlash/2`` on the pitch curve (see :class:`RackProfile`):
    on a circle the tooth is ``s = m (pi/2 + 2 x tan alpha0) - backlash/2`` thick, and two
    gears cut with the same backlash and ``x1 + x2 = 0`` have a circumferential backlash
    of ``backlash`` on their rolling pitch curves (``backlash - 2 m (x1 + x2) tan alpha0`` in general,
    since the pitch curves, and so the centre distance, stay those of the pair).
    """
    if not isinstance(teeth, (int, np.integer)) or teeth < 3:
        raise InputError(f"teeth must be a whole number >= 3, got {teeth!r}")
    spline, L, orient = _arc_spline(pitch_curve)
    p = L / teeth
    rk = rack_profile(p, pressure_angle_deg=pressure_angle_deg, addendum=addendum, dedendum=dedendum,
                      profile_shift=profile_shift, backlash=backlash)
    m = rk.module
    alpha = rk.alpha

    def frame(s):
        P = spline(s)
        d = spline(s, 1)
        T = d / np.linalg.norm(d, axis=-1, keepdims=True)
        N = orient * np.stack([T[..., 1], -T[..., 0]], axis=-1)
        return P, T, N

    # blank: the addendum curve
    s_dense = np.linspace(0.0, L, max(len(pitch_curve), 64 * teeth), endpoint=False)
    P, T, N = frame(s_dense)
    blank_ring = P + rk.blank * N

    # rack placements
    steps = teeth * steps_per_tooth
    s_j = np.arange(steps) * (L / steps)
    Pj, Tj, Nj = frame(s_j)
    half = rack_teeth // 2
    k_c = np.round(s_j / p - 0.5 - phase)
    ks = k_c[:, None] + np.arange(-half, half + 1)[None, :]
    u_k = (ks + 0.5 + phase) * p                       # rack-tooth centres (u = arc length)
    du = np.array([-rk.w_lo, rk.w_lo, rk.w_hi, -rk.w_hi])[None, None, :]
    dv = np.array([rk.v_lo, rk.v_lo, rk.v_hi, rk.v_hi])[None, None, :]
    uu = (u_k[..., None] + du) - s_j[:, None, None]
    quads = (Pj[:, None, None, :] + uu[..., None] * Tj[:, None, None, :]
             + dv[..., None] * Nj[:, None, None, :])
    quads = quads.reshape(-1, 4, 2)
    gear = generate(blank_ring, quads, name)
    holes: list[np.ndarray] = []
    if bore_radius is not None:
        if not (np.isfinite(bore_radius) and bore_radius > 0):
            raise InputError(f"bore radius must be > 0 mm, got {bore_radius!r}")
        root_min = float(np.min(np.linalg.norm(P, axis=1))) + rk.v_lo
        if bore_radius >= root_min - m:
            raise GearError(f"bore radius {bore_radius:g} mm leaves less than one module of rim under the "
                            f"roots of {name} (root radius {root_min:.3f} mm); choose a smaller bore")
        gear = gear.difference(shapely.Point(0.0, 0.0).buffer(bore_radius, quad_segs=64))
    gear = shapely.geometry.polygon.orient(gear, 1.0)
    outline = np.asarray(gear.exterior.coords)[:-1]
    holes = [np.asarray(r.coords)[:-1] for r in gear.interiors]
    return ToothedGear(name=name, outline=outline, holes=tuple(holes), pitch_curve=np.asarray(pitch_curve),
                       teeth=int(teeth), module=m, pressure_angle=alpha, addendum=addendum,
                       dedendum=dedendum, phase=phase,
                       method=f"simulated rack cutter, {steps_per_tooth} placements per tooth, "
                              f"{2 * half + 1}-tooth rack, Shapely/GEOS booleans",
                       profile_shift=float(profile_shift), backlash=float(backlash))


def pair_teeth(length_driver: float, length_driven: float, teeth_driver, module_min: float,
               tol: float = 1e-6) -> tuple[int, int]:
    """Tooth counts ``(z1, z2)`` of a pair with one module: ``z1`` given or the most with module >=
    ``module_min`` on the driver's pitch curve, ``z2 = z1 L2 / L1``, which must be whole within ``tol``."""
    z1 = teeth_for_module(length_driver, module_min) if teeth_driver is None else teeth_driver
    if not isinstance(z1, (int, np.integer)) or z1 < 3:
        raise InputError(f"teeth_driver must be a whole number >= 3, got {teeth_driver!r}")
    z2_real = z1 * length_driven / length_driver
    z2 = int(round(z2_real))
    if abs(z2_real - z2) > tol or z2 < 3:
        raise GearError(f"the driven pitch curve would hold {z2_real:.6f} teeth with {z1} on the driver; "
                        "choose a driver tooth count that makes it whole")
    return int(z1), z2


def shift_pair(profile_shift) -> tuple[float, float]:
    """``(x_driver, x_driven)`` from a pair of numbers (a single number is refused: say both)."""
    try:
        x1, x2 = (float(v) for v in profile_shift)
    except (TypeError, ValueError):
        raise InputError(f"profile_shift must be a pair (x_driver, x_driven), got {profile_shift!r}; "
                         "e.g. (0.3, -0.3) keeps the backlash as designed") from None
    return x1, x2


def cut_planar_pair(pair: PlanarPair, teeth_driver: int | None = None, *, module_min: float = 2.5,
                    pressure_angle_deg: float = 20.0, addendum: float = 1.0, dedendum: float = 1.25,
                    steps_per_tooth: int = 24, n_points: int = 8192,
                    bore_radius: float | None = None, profile_shift=(0.0, 0.0),
                    backlash: float = 0.0) -> ToothedPair:
    """Teeth for both gears of a planar pair with one module.

    ``teeth_driver`` defaults to the most teeth with module >= ``module_min``. The
    driven gear gets ``z1 * L2 / L1`` teeth, which must be whole (for a pair that
    turns 1:1 per period it is z1). The driver has a tooth, the driven gear a
    space, at the pitch point of pose 1, so the two mesh as placed.
    ``profile_shift = (x1, x2)`` and ``backlash`` (mm, each gear thinned by half of it)
    as in :func:`rack_cut`; the pair then has a circumferential backlash of
    ``backlash - 2 m (x1 + x2) tan alpha0`` on its pitch curves (negative: the teeth
    interfere), so a shift that must not change the mesh is ``x2 = -x1``.
    """
    _check_module(module_min)
    x1, x2 = shift_pair(profile_shift)
    L1 = pitch_curve_properties(pair, "driver").arc_length
    L2 = pitch_curve_properties(pair, "driven").arc_length
    z1, z2 = pair_teeth(L1, L2, teeth_driver, module_min)
    kw = dict(pressure_angle_deg=pressure_angle_deg, addendum=addendum, dedendum=dedendum,
              steps_per_tooth=steps_per_tooth, bore_radius=bore_radius, backlash=backlash)
    drv = rack_cut(pair.driver_points(n_points), z1, phase=0.0, name="driver", profile_shift=x1, **kw)
    dvn = rack_cut(pair.driven_points(n_points), z2, phase=0.5, name="driven", profile_shift=x2, **kw)
    return ToothedPair(pair=pair, driver=drv, driven=dvn)


def assembled_outlines(tp: ToothedPair, phi1: float) -> tuple[Polygon, Polygon]:
    """Both toothed gears in the pair frame at driver angle phi1 (driver +phi1, driven -phi2 about (a, 0))."""
    phi2 = float(tp.pair.phi2(np.array([phi1]))[0])
    a = tp.pair.centre_distance
    g1 = shapely.affinity.rotate(tp.driver.polygon, phi1, origin=(0.0, 0.0), use_radians=True)
    g2 = shapely.affinity.rotate(tp.driven.polygon, -phi2, origin=(0.0, 0.0), use_radians=True)
    g2 = shapely.affinity.translate(g2, xoff=a)
    return g1, g2


__all__ = [
    "RackProfile",
    "rack_profile",
    "generate",
    "pair_teeth",
    "shift_pair",
    "ToothedGear",
    "ToothedPair",
    "rack_cut",
    "cut_planar_pair",
    "teeth_for_module",
    "assembled_outlines",
]
