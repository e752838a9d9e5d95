"""synthesis.feeding against seed 003 (eq. (1) force balance, geometry, eqs. (2)-(3), Tables 4-5)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from synthesis import feeding
from synthesis.errors import InputError
from synthesis.experiments.published import SEED003_TABLE5

T5_RATES = (92.5, 92, 92.54)
T5_AVERAGE = 92.35
T5_COUNT_AVERAGES = (200.33, 3.33, 3.67, 5.33, 3)


def test_minimum_tooth_force_2_27():
    """n = 4, G from 2 kg, theta = 50.14 deg, mu = 0.8 / 0.441 / 0.7: F = 2.27 N under the reading
    F_n2 = (tan theta - mu3) G cos theta of the garbled fifth line of eq. (1)."""
    sol = feeding.tooth_force()
    assert round(sol.force_n, 2) == 2.27
    assert round(feeding.tooth_force(g=9.81).force_n, 2) == 2.27
    # closed form: F = G (sin th - mu3 cos th + sin th - mu1 cos th) / (n (mu1 + mu2))
    G, th = 2 * 9.8, math.radians(50.14)
    expect = G * (2 * math.sin(th) - 0.7 * math.cos(th) - 0.8 * math.cos(th)) / (4 * (0.8 + 0.441))
    assert sol.force_n == pytest.approx(expect)


def test_force_balance_residuals_vanish():
    """Put the solution back into the five lines of eq. (1)."""
    s = feeding.tooth_force()
    th = math.radians(50.14)
    G = s.weight_n
    assert s.f_f1 + s.f_f2 - s.f_n2 - G * math.sin(th) == pytest.approx(0, abs=1e-12)
    assert s.f_n1 - 4 * s.force_n - G * math.cos(th) == pytest.approx(0, abs=1e-12)
    assert s.f_f1 == pytest.approx(0.8 * s.f_n1)
    assert s.f_f2 == pytest.approx(4 * 0.441 * s.force_n)
    assert s.f_n2 == pytest.approx((math.tan(th) - 0.7) * G * math.cos(th))


def test_literal_reading_of_the_garbled_line_does_not_give_2_27():
    lit = feeding.tooth_force(reading="one-minus-mu3")
    assert round(lit.force_n, 2) == 1.77
    with pytest.raises(InputError):
        feeding.tooth_force(reading="mu3")


def test_more_teeth_need_proportionally_less_force():
    f4, f8 = feeding.tooth_force(teeth=4).force_n, feeding.tooth_force(teeth=8).force_n
    assert f8 == pytest.approx(f4 / 2)


def test_geometric_limits():
    g = feeding.feeder_geometry()
    assert g.max_span_mm == pytest.approx(20 * math.pi)          # pi D / 2, printed "C < 62 mm"
    assert math.floor(g.max_span_mm) == 62 and g.span_ok
    assert round(g.belt_length_mm) == 486                        # "about 486 mm"
    assert g.teeth_per_column == 8                               # "a maximum of 8"
    assert feeding.teeth_per_column(486, 60, gap_mm=20) == 6     # 6 with room for bonding
    with pytest.raises(InputError):
        feeding.belt_length_mm(40, 30)


def test_uniformity_coefficient_eq2_closed_form():
    s = [16.0, 18.0, 17.0, 19.5, 15.0]
    x = np.abs(17.0 - np.array(s))
    assert feeding.uniformity_coefficient(s) == pytest.approx(np.std(x))      # population std
    assert feeding.uniformity_coefficient([17.0, 17.0]) == 0.0
    assert feeding.uniformity_coefficient([15.0, 19.0]) == 0.0                # both 2 mm off


def test_qualified_rate_eq3():
    assert feeding.qualified_rate(47, 50) == pytest.approx(94.0)
    with pytest.raises(InputError):
        feeding.qualified_rate(51, 50)


def test_table5_field_qualified_planting_rate():
    rates = [feeding.qualified_planting_rate(n, *fails) for n, *fails in SEED003_TABLE5]
    for r, p in zip(rates, T5_RATES):
        assert round(r, 2) == p
    assert round(np.mean(rates), 2) == T5_AVERAGE
    counts = np.mean(np.array(SEED003_TABLE5, dtype=float), axis=0)
    assert np.allclose(np.round(counts, 2), T5_COUNT_AVERAGES)
