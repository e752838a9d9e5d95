"""Teeth of non-conical (non-circular bevel) gears, generated on the pitch sphere by a crown rack.

The generating tool is the crown rack of octoidal bevel-gear generation (Gleason's
straight-bevel generators; Litvin & Fuentes, *Gear Geometry and Applied Theory*,
2nd ed., §17.2 "octoidal" straight bevel gears; Shtipelman, *Design and Manufacture
of Hypoid Gears*, ch. 2): a crown gear, i.e. a bevel gear of pitch-cone angle
90 deg, whose pitch surface is a plane through the apex and whose flanks are
**planes through the apex**. On the pitch sphere of radius R its pitch curve is a
great circle and each flank a great circle inclined by the pressure angle alpha0 to
the crown's axis: the spherical counterpart of the straight-sided rack, and the
tool of :func:`synthesis.gears.teeth.rack_cut` carried over from the plane to the sphere.

Generation, exactly as :func:`~synthesis.gears.teeth.rack_cut` does it in the plane:
the crown's pitch plane is the plane tangent to the gear's pitch cone along the
instantaneous generatrix, so on the sphere its great circle is tangent to the gear's
spherical pitch curve at P(s) and rolls on it without slip (the crown point at arc
length ``u = s`` touches P(s)). At each of ``steps_per_tooth`` rolling positions per
tooth the crown rack's tooth quads (``rack_teeth`` of them around the pitch point) are
placed on the sphere in the gear's body frame and subtracted from the blank. Because
the two gears of the pair are cut by complementary copies of the same crown gear,
which rolls on both pitch cones at once (it is tangent to both along their common
instantaneous axis), their teeth are conjugate: an octoidal pair.

The Boolean work is done by Shapely in the **gnomonic projection** from the apex onto
the plane ``z = R`` perpendicular to the gear axis: ``(x, y, z) -> R (x/z, y/z)``. It
maps every great circle to a straight line, so each crown-rack tooth, whose four
edges are great-circle arcs (flanks; tip and top taken as great circles through the
corners, which differ from the crown's circles of latitude by about
``v w^2 / (2 R^2)`` = 6e-6 mm for the seed-002 size), is an exact quadrilateral there,
and the generated outline is exact up to the rolling steps. A point (X, Y) of the
outline is the ray through (X, Y, R), so the solid of the gear (:func:`spherical_gear_mesh`)
is the outline's cone from the apex cut by the spheres ``R -+ b/2``: every tooth
surface is conical, as on a straight bevel gear.

Tooth sizes are those of the planar pair (:class:`~synthesis.gears.teeth.RackProfile`)
measured on the pitch sphere: pitch ``p = pi m`` along the spherical pitch curve,
addendum ``(ha* + x) m`` and dedendum ``(hf* - x) m`` as arcs of great circles normal
to it (so the tip cone is ``delta + (ha* + x) m / R``, the root cone ``delta - (hf* - x) m / R``),
tooth thickness ``m (pi/2 + 2 x tan alpha0) - backlash/2`` along the pitch curve.

Worked example (a circular bevel pair, checked by the tests): shaft angle 90 deg,
ratio 2, R = 100 mm, 20 teeth on the driver: ``delta1 = atan(1/2) = 26.565 deg``,
pitch radius ``R sin delta1 = 44.72`` mm, module ``2 pi 44.72 / (20 pi) = 4.472`` mm, tip cone
``26.565 + 4.472/100 rad = 29.128 deg``; Tredgold's back cone has radius ``R tan delta1 = 50`` mm
and ``z / cos delta1 = 22.36`` virtual teeth, and the generated tooth matches that
virtual spur gear's involute to a few micrometres of the module.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.interpolate import CubicSpline
from shapely.geometry import Polygon

from ..errors import GearError, InputError
from .spherical import SphericalPair
from .teeth import _check_module, generate, pair_teeth, rack_profile, shift_pair


# -----------------------------------------------------------------------------
# gnomonic projection
# -----------------------------------------------------------------------------
def gnomonic(points: np.ndarray, radius: float) -> np.ndarray:
    """Gnomonic projection from the apex onto the plane ``z = radius``: ``(..., 3) -> (..., 2)``.

    Points must lie in the open half-space z > 0 (the gear's side of the apex).
    ``gnomonic([[3, 4, 5]], 10)`` gives ``[[6, 8]]``.
    """
    p = np.asarray(points, dtype=float)
    z = p[..., 2]
    if np.any(z <= 1e-9 * np.linalg.norm(p, axis=-1)):
        raise GearError("a tooth reaches 90 deg from its gear axis, where the gnomonic projection fails; "
                        "use a pair with smaller pitch-cone angles or a smaller module")
    return radius * p[..., :2] / z[..., None]


def ungnomonic(xy: np.ndarray, radius: float, to_radius: float | None = None) -> np.ndarray:
    """Inverse of :func:`gnomonic`: the ray through ``(X, Y, radius)`` met on the sphere ``to_radius``."""
    xy = np.asarray(xy, dtype=float)
    v = np.concatenate([xy, np.full(xy.shape[:-1] + (1,), float(radius))], axis=-1)
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return v * (radius if to_radius is None else to_radius)


def spherical_polygon_solid_angle(xy: np.ndarray, radius: float) -> float:
    """Solid angle (sr) of the spherical polygon whose gnomonic image (plane ``z = radius``) is ``xy``.

    Its edges are great-circle arcs, so it is the signed sum of the spherical
    triangles (pole, v_i, v_i+1) by Van Oosterom & Strackee's formula
    ``tan(Omega/2) = a . (b x c) / (1 + a.b + b.c + c.a)``. A cap of half-angle d (drawn
    densely) gives ``2 pi (1 - cos d)``.
    """
    v = ungnomonic(np.asarray(xy, dtype=float), radius, 1.0)
    a = np.array([0.0, 0.0, 1.0])
    b, c = v, np.roll(v, -1, axis=0)
    num = np.cross(b, c) @ a
    den = 1.0 + b @ a + np.einsum("ij,ij->i", b, c) + c @ a
    return float(np.sum(2.0 * np.arctan2(num, den)))


# -----------------------------------------------------------------------------
# the toothed gear
# -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SphericalToothedGear:
    """A crown-rack-generated gear on its pitch sphere (body frame: apex at the origin, axis +z).

    ``outline`` (N, 2) is the gnomonic image of the toothed outline on the plane
    ``z = sphere_radius``; consecutive points are joined by great-circle arcs.
    ``pitch_curve`` (n, 3) the spherical pitch curve on the sphere R; ``teeth``,
    ``module`` (on the pitch sphere, mm), ``pressure_angle`` (rad), ``addendum`` and
    ``dedendum`` (coefficients of m), ``profile_shift``, ``backlash`` (mm), ``phase``
    as in :class:`~synthesis.gears.teeth.ToothedGear`; ``face_width`` b (mm, along the
    generatrix, the solid spans the spheres ``R -+ b/2``), ``bore_radius`` (mm or None).
    """

    name: str
    outline: np.ndarray
    sphere_radius: float
    pitch_curve: np.ndarray
    teeth: int
    module: float
    pressure_angle: float
    addendum: float
    dedendum: float
    profile_shift: float
    backlash: float
    phase: float
    face_width: float
    bore_radius: float | None
    method: str

    @property
    def polygon(self) -> Polygon:
        """The outline as a Shapely polygon in the gnomonic plane (exact: its edges are great circles)."""
        return Polygon(self.outline)

    def outline_on_sphere(self, radius: float | None = None) -> np.ndarray:
        """The outline's points on the sphere of ``radius`` (default R), ``(N, 3)`` mm."""
        return ungnomonic(self.outline, self.sphere_radius, self.sphere_radius if radius is None else radius)

    def cone_angles(self) -> np.ndarray:
        """Polar angle (rad) of each outline point from the gear axis (tip cone = max, root cone = min)."""
        r = np.hypot(self.outline[:, 0], self.outline[:, 1])
        return np.arctan2(r, self.sphere_radius)

    def offset_outline(self, distance: float, n: int = 4096) -> np.ndarray:
        """Gnomonic image of the pitch curve offset on the sphere by ``distance`` (mm, + outwards)."""
        frame = _SphereCurve(self.pitch_curve)
        s = np.linspace(0.0, frame.length, n, endpoint=False)
        u, _, N = frame(s)
        d = distance / frame.radius
        return gnomonic(math.cos(d) * u + math.sin(d) * N, self.sphere_radius)

    def mesh(self):
        """The watertight solid (:func:`spherical_gear_mesh`)."""
        return spherical_gear_mesh(self)


@dataclass(frozen=True, eq=False)
class SphericalToothedPair:
    """Driver and driven gears of a non-conical pair with crown-rack teeth (pair frame of :class:`SphericalPair`)."""

    pair: SphericalPair
    driver: SphericalToothedGear
    driven: SphericalToothedGear

    @property
    def module(self) -> float:
        return self.driver.module

    @property
    def shaft_angle(self) -> float:
        return self.pair.shaft_angle


class _SphereCurve:
    """A closed curve on a sphere by arc length: unit point u(s), tangent T(s), outward normal N(s).

    ``N = T x u`` for a curve running counter-clockwise about +z (seen from +z), so N
    points away from the gear axis; the curve is reversed in sign if clockwise.
    """

    def __init__(self, points: np.ndarray):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 16:
            raise InputError(f"a spherical pitch curve must be (n >= 16, 3) points, got {pts.shape}")
        rad = np.linalg.norm(pts, axis=1)
        self.radius = float(np.mean(rad))
        if np.ptp(rad) > 1e-6 * self.radius:
            raise InputError(f"pitch-curve points are not on one sphere (radius {rad.min():.6g} .. "
                             f"{rad.max():.6g} mm); give points of a SphericalPair's pitch curve")
        u = pts / rad[:, None]
        closed = np.vstack([u, u[:1]])
        ang = np.arccos(np.clip(np.einsum("ij,ij->i", closed[:-1], closed[1:]), -1.0, 1.0))
        s = np.concatenate([[0.0], np.cumsum(ang)]) * self.radius
        self.length = float(s[-1])
        self.spline = CubicSpline(s, closed, bc_type="periodic", axis=0)
        xy = gnomonic(u, 1.0)
        x, y = xy[:, 0], xy[:, 1]
        self.orient = 1.0 if 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) > 0 else -1.0

    def __call__(self, s):
        s = np.mod(np.asarray(s, dtype=float), self.length)
        u = self.spline(s)
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        d = self.spline(s, 1)
        d -= np.einsum("...i,...i->...", d, u)[..., None] * u
        T = d / np.linalg.norm(d, axis=-1, keepdims=True)
        N = self.orient * np.cross(T, u)
        return u, T, N


def crown_cut(pitch_curve: np.ndarray, teeth: int, *, pressure_angle_deg: float = 20.0,
              addendum: float = 1.0, dedendum: float = 1.25, phase: float = 0.0, steps_per_tooth: int = 24,
              rack_teeth: int = 5, profile_shift: float = 0.0, backlash: float = 0.0,
              face_width: float = 10.0, bore_radius: float | None = None,
              name: str = "gear") -> SphericalToothedGear:
    """Generate the teeth of one closed spherical pitch curve (``(n, 3)`` points on a sphere, body frame).

    Tooth centres at arc lengths ``(k + phase) p`` from the first point (phase 0: a
    tooth there; 0.5: a space, for the mate); the other parameters as in
    :func:`~synthesis.gears.teeth.rack_cut`, measured on the pitch sphere.
    """
    if not isinstance(teeth, (int, np.integer)) or teeth < 3:
        raise InputError(f"teeth must be a whole number >= 3, got {teeth!r}")
    if not (isinstance(steps_per_tooth, (int, np.integer)) and steps_per_tooth >= 4):
        raise InputError(f"steps_per_tooth must be a whole number >= 4, got {steps_per_tooth!r}; 24 is usual")
    curve = _SphereCurve(pitch_curve)
    R, L = curve.radius, curve.length
    b = float(face_width)
    if not (np.isfinite(b) and 0 < b < R):
        raise InputError(f"face width must be in (0, R = {R:.6g}) mm, got {face_width!r}; about R/4 at most is usual")
    p = L / teeth
    rk = rack_profile(p, pressure_angle_deg=pressure_angle_deg, addendum=addendum, dedendum=dedendum,
                      profile_shift=profile_shift, backlash=backlash)
    m, alpha = rk.module, rk.alpha

    # blank: the addendum curve, the pitch curve offset along the sphere by (ha* + x) m
    s_dense = np.linspace(0.0, L, max(len(pitch_curve), 64 * teeth), endpoint=False)
    u, T, N = curve(s_dense)
    hb = rk.blank / R
    blank_ring = gnomonic(math.cos(hb) * u + math.sin(hb) * N, R)

    # crown-rack placements: great circle tangent at P(s_j), rolled by arc length
    steps = teeth * steps_per_tooth
    s_j = np.arange(steps) * (L / steps)
    uj, Tj, Nj = curve(s_j)
    half = rack_teeth // 2
    k_c = np.round(s_j / p - 0.5 - phase)
    ks = k_c[:, None] + np.arange(-half, half + 1)[None, :]
    centre = ((ks + 0.5 + phase) * p - s_j[:, None]) / R              # crown angle of each rack tooth
    ca, sa = math.cos(alpha), math.sin(alpha)
    corners = []
    for sgn in (-1.0, 1.0):                                            # left and right flank
        th = centre + sgn * rk.w0 / R
        c, s = np.cos(th)[..., None], np.sin(th)[..., None]
        f0 = c * uj[:, None, :] + s * Tj[:, None, :]                   # flank on the crown pitch circle
        t0 = -s * uj[:, None, :] + c * Tj[:, None, :]
        d = ca * Nj[:, None, :] + sgn * sa * t0                        # up the flank plane
        pts = []
        for v in (rk.v_lo, rk.v_hi):
            sig = math.asin(math.sin(v / R) / ca)
            pts.append(math.cos(sig) * f0 + math.sin(sig) * d)
        corners.append(pts)
    (l_lo, l_hi), (r_lo, r_hi) = corners
    quads = np.stack([l_lo, r_lo, r_hi, l_hi], axis=2).reshape(-1, 4, 3)
    gear = shapely.geometry.polygon.orient(generate(blank_ring, gnomonic(quads, R), name), 1.0)
    outline = np.asarray(gear.exterior.coords)[:-1]
    if bore_radius is not None:
        rb = float(bore_radius)
        root = math.atan2(float(np.hypot(outline[:, 0], outline[:, 1]).min()), R)
        if not (np.isfinite(rb) and rb > 0):
            raise InputError(f"bore radius must be > 0 mm, got {bore_radius!r}")
        rim = (R - b / 2) * math.sin(root)
        if rb >= rim - m:
            raise GearError(f"bore radius {rb:g} mm leaves less than one module of rim under the roots of "
                            f"{name} (root radius {rim:.3f} mm on the inner sphere); choose a smaller bore")
    return SphericalToothedGear(
        name=name, outline=outline, sphere_radius=R, pitch_curve=np.asarray(pitch_curve, dtype=float),
        teeth=int(teeth), module=m, pressure_angle=alpha, addendum=float(addendum), dedendum=float(dedendum),
        profile_shift=float(profile_shift), backlash=float(backlash), phase=float(phase), face_width=b,
        bore_radius=None if bore_radius is None else float(bore_radius),
        method=f"simulated crown rack (plane flanks through the apex, octoidal), {steps_per_tooth} placements "
               f"per tooth, {2 * half + 1}-tooth rack, gnomonic projection, Shapely/GEOS booleans")


def cut_spherical_pair(pair: SphericalPair, teeth_driver: int | None = None, *, module_min: float = 2.5,
                       pressure_angle_deg: float = 20.0, addendum: float = 1.0, dedendum: float = 1.25,
                       profile_shift=(0.0, 0.0), backlash: float = 0.0, steps_per_tooth: int = 24,
                       n_points: int = 8192, face_width: float = 10.0,
                       bore_radius: float | None = None) -> SphericalToothedPair:
    """Crown-rack teeth for both gears of a non-conical pair, one module on the pitch sphere.

    As :func:`~synthesis.gears.teeth.cut_planar_pair`: ``teeth_driver`` defaults to the
    most teeth of module >= ``module_min`` on the driver's spherical pitch curve; the
    driven gear gets ``z1 L2 / L1`` teeth, which must be whole; the driver has a tooth and
    the driven gear a space at the contact point of driver angle 0, so they mesh as placed.
    ``profile_shift = (x1, x2)``, ``backlash`` (mm), ``face_width`` (mm along the generatrix)
    and ``bore_radius`` (mm) as there; the circumferential backlash on the pitch curves is
    ``backlash - 2 m (x1 + x2) tan alpha0``.
    """
    if not isinstance(pair, SphericalPair):
        raise InputError(f"cut_spherical_pair needs a SphericalPair (spherical_pair(...)), got {type(pair).__name__}")
    _check_module(module_min)
    x1, x2 = shift_pair(profile_shift)
    P1, P2 = pair.driver_points(n_points), pair.driven_points(n_points)
    L1, L2 = _SphereCurve(P1).length, _SphereCurve(P2).length
    z1, z2 = pair_teeth(L1, L2, teeth_driver, module_min, tol=1e-5)
    kw = dict(pressure_angle_deg=pressure_angle_deg, addendum=addendum, dedendum=dedendum,
              steps_per_tooth=steps_per_tooth, backlash=backlash, face_width=face_width, bore_radius=bore_radius)
    drv = crown_cut(P1, z1, phase=0.0, profile_shift=x1, name="driver", **kw)
    dvn = crown_cut(P2, z2, phase=0.5, profile_shift=x2, name="driven", **kw)
    return SphericalToothedPair(pair=pair, driver=drv, driven=dvn)


# -----------------------------------------------------------------------------
# the solid
# -----------------------------------------------------------------------------
def spherical_gear_mesh(gear: SphericalToothedGear, *, tolerance: float = 0.005, bore_segments: int = 96):
    """The gear as a watertight solid (``trimesh.Trimesh``, mm, body frame).

    The gnomonic outline is extruded to a thin prism (manifold3d), its caps refined to
    edges of about ``L = sqrt(2 R tolerance)`` in the gnomonic plane (which only shrinks on the
    sphere): a facet of edge L lies within ``L^2 / (6 R) = tolerance / 3`` of its sphere, so even
    facets half as long again stay within ``tolerance`` (mm): 2.2 mm edges on R = 500 mm for
    5 um. Then every vertex
    ``(X, Y, t)`` is moved to the ray through ``(X, Y, R)`` at the distance
    ``R - b/2 + t b`` from the apex: the cone of the outline between the spheres
    ``R -+ b/2``, every tooth surface a cone through the apex. A cylinder of
    ``bore_radius`` along the axis (``bore_segments`` sides) is then subtracted
    (manifold3d's exact Boolean), so the result is a closed 2-manifold.
    """
    import manifold3d
    import trimesh

    R, b = gear.sphere_radius, gear.face_width
    poly = shapely.geometry.polygon.orient(gear.polygon, 1.0)
    cs = manifold3d.CrossSection([np.asarray(poly.exterior.coords)[:-1]])
    h = 1e-3 * R
    solid = manifold3d.Manifold.extrude(cs, h)
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"mesh tolerance must be > 0 mm, got {tolerance!r}; 0.005 is usual")
    solid = solid.refine_to_length(math.sqrt(2.0 * R * float(tolerance)))
    r_in = R - 0.5 * b

    def warp(v):
        v = np.asarray(v, dtype=float)
        d = np.column_stack([v[:, 0], v[:, 1], np.full(len(v), R)])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return d * (r_in + np.clip(v[:, 2] / h, 0.0, 1.0) * b)[:, None]

    solid = solid.warp_batch(warp)
    if gear.bore_radius is not None:
        rb = gear.bore_radius
        cyl = manifold3d.Manifold.cylinder(R + b + 2.0, rb, rb, int(bore_segments)).translate((0.0, 0.0, -1.0))
        solid = solid - cyl
    if solid.status() != manifold3d.Error.NoError or solid.is_empty():
        raise GearError(f"building the solid of {gear.name} failed ({solid.status()}); recut its teeth")
    mesh = solid.to_mesh64() if hasattr(solid, "to_mesh64") else solid.to_mesh()
    tm = trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True)
    if not (tm.is_watertight and tm.is_volume):
        raise GearError(f"the solid of {gear.name} is not watertight; recut its teeth with more placements")
    return tm


def write_spherical_gear_stl(path, gear: SphericalToothedGear, **kw):
    """The solid of a crown-rack gear (:func:`spherical_gear_mesh`) as binary STL (mm), written atomically."""
    from ..atomic import write_bytes

    mesh = spherical_gear_mesh(gear, **kw)
    return write_bytes(path, mesh.export(file_type="stl"))


__all__ = [
    "SphericalToothedGear",
    "SphericalToothedPair",
    "crown_cut",
    "cut_spherical_pair",
    "gnomonic",
    "ungnomonic",
    "spherical_polygon_solid_angle",
    "spherical_gear_mesh",
    "write_spherical_gear_stl",
]
