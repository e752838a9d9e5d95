"""Planar rack cutting with profile shift and backlash, against the closed forms on a circle (ISO 21771)."""
import math

import numpy as np
import pytest
import shapely

from synthesis.errors import GearError, InputError
from synthesis.gears import cut_planar_pair, planar_pair
from synthesis.gears.teeth import rack_cut, rack_profile

A0 = math.radians(20.0)


def inv(a):
    return np.tan(a) - a


def thickness_on_circle(polygon, r, n=20000):
    """Arc lengths of the pieces of the circle of radius r inside the polygon (one per tooth)."""
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    probe = np.linspace(0.0, 2 * math.pi, 997, endpoint=False)
    outside = ~shapely.contains_xy(polygon, r * np.cos(probe), r * np.sin(probe))
    start = probe[np.argmax(outside)]  # start the circle in a space, so no tooth is split
    ring = shapely.LineString(np.column_stack([r * np.cos(t + start), r * np.sin(t + start)]))
    pieces = ring.intersection(polygon)
    return np.array([g.length for g in getattr(pieces, "geoms", [pieces])])


@pytest.fixture(scope="module")
def shifted():
    m, z, x, bl = 2.5, 30, 0.3, 0.1
    tp = cut_planar_pair(planar_pair(1.0, m * z), z, profile_shift=(x, -x), backlash=bl)
    return tp, m, z, x, bl


@pytest.mark.parametrize("which, sign", [("driver", 1.0), ("driven", -1.0)])
def test_shift_and_backlash_against_closed_forms(shifted, which, sign):
    tp, m, z, x0, bl = shifted
    x = sign * x0
    g = getattr(tp, which)
    assert g.profile_shift == x and g.backlash == bl
    r = m * z / 2
    rho = np.hypot(g.outline[:, 0], g.outline[:, 1])
    assert rho.max() == pytest.approx(r + (1 + x) * m, abs=1e-3)       # tip circle
    assert rho.min() == pytest.approx(r - (1.25 - x) * m, abs=1e-2)    # root circle
    s0 = m * (math.pi / 2 + 2 * x * math.tan(A0)) - bl / 2
    s = thickness_on_circle(g.polygon, r)
    assert len(s) == z
    assert np.max(np.abs(s - s0)) < 2e-3  # mm, on the pitch circle (arc ~ chord at this size)
    # the flank is the involute of the base circle: half thickness at radius rho
    rb = r * math.cos(A0)
    th = np.arctan2(g.outline[:, 1], g.outline[:, 0])
    sel = (rho > max(rb, r - 0.2 * m) + 0.05) & (rho < rho.max() - 0.1 * m)
    half = s0 / (2 * r) + inv(A0) - inv(np.arccos(rb / rho[sel]))
    phase = 0.0 if which == "driver" else math.pi / z  # the driven gear has a space at angle pi (its 0)
    from_centre = np.abs(np.angle(np.exp(1j * z * (th[sel] - phase)))) / z
    assert sel.sum() > 10 * z
    assert np.max(np.abs(from_centre - half) * rho[sel]) < 2e-3


def test_zero_shift_and_backlash_is_the_plain_rack_cut():
    pts = 30.0 * np.column_stack([np.cos(np.linspace(0, 2 * math.pi, 2048, endpoint=False)),
                                  np.sin(np.linspace(0, 2 * math.pi, 2048, endpoint=False))])
    plain = rack_cut(pts, 24)
    explicit = rack_cut(pts, 24, profile_shift=0.0, backlash=0.0)
    assert np.array_equal(plain.outline, explicit.outline)
    assert plain.profile_shift == 0.0 and plain.backlash == 0.0


def test_rack_profile_numbers():
    rk = rack_profile(math.pi * 2.5, profile_shift=0.3, backlash=0.1)
    assert rk.tooth_thickness == pytest.approx(2.5 * (math.pi / 2 + 0.6 * math.tan(A0)) - 0.05, rel=1e-12)
    assert rk.blank == pytest.approx(1.3 * 2.5) and rk.v_lo == pytest.approx(-0.95 * 2.5)


@pytest.mark.parametrize("kw", [dict(profile_shift=1.3), dict(profile_shift=-1.0), dict(backlash=-0.1),
                                dict(profile_shift=float("nan"))])
def test_bad_shift_or_backlash_is_refused(kw):
    with pytest.raises(InputError) as exc:
        rack_profile(math.pi * 2.5, **kw)
    assert "\n" not in str(exc.value)
    assert ("profile shift" in str(exc.value)) or ("backlash" in str(exc.value))


def test_too_much_backlash_and_single_shift():
    with pytest.raises(GearError, match="backlash"):
        rack_profile(math.pi * 2.5, backlash=8.0)
    with pytest.raises(InputError, match="pair"):
        cut_planar_pair(planar_pair(1.0, 75.0), 30, profile_shift=0.3)
