"""synthesis.drives against seed 001 §3.2 and Tables 7-11 (printed numbers at printed precision,
or the documented disagreement with the computation that shows it)."""
from __future__ import annotations

import math
from decimal import ROUND_HALF_UP, Decimal

import numpy as np
import pytest

from synthesis import drives
from synthesis.errors import InputError
from synthesis.experiments import published
from synthesis.experiments.published import (
    SEED001_TABLE7,
    SEED001_TABLE8,
    SEED001_TABLE9,
    SEED001_TABLE10,
    SEED001_TABLE11_S,
)



def half_up(x: float, digits: int) -> float:
    """Round half away from zero, as printed tables do (Python's round() rounds 98.125 to 98.12)."""
    return float(Decimal(repr(float(x))).quantize(Decimal(1).scaleb(-digits), rounding=ROUND_HALF_UP))


# Printed in seed 001 and typed here from the paper (expected values are not taken from the
# package under test): Tables 3 and 4, double-incision duckbill, simulated resistance (N), and
# the "Average value" rows of Tables 7 and 8.
SEED001_TABLE3_DOUBLE = (259.5, 261.4, 275.9, 285.7, 303.6)
SEED001_TABLE4_DOUBLE = (225.3, 246.8, 278.9, 339.3, 368.4)
TABLE7_PRINTED_AVERAGE = (259.5, 261.4, 275.9, 285.7, 303.6)
TABLE8_PRINTED_AVERAGE = (259.5, 238.5, 255.1, 271.3, 309.9)


def test_the_package_carries_the_printed_tables():
    assert published.SEED001_TABLE3_DOUBLE == SEED001_TABLE3_DOUBLE
    assert published.SEED001_TABLE4_DOUBLE == SEED001_TABLE4_DOUBLE
    assert published.SEED001_TABLE7["printed_average"] == TABLE7_PRINTED_AVERAGE
    assert published.SEED001_TABLE8["printed_average"] == TABLE8_PRINTED_AVERAGE


# Table 9 printed rates (%), depth averages, overall; Table 10 CVs; Table 11 mean; efficiency
T9_RATES = [97.03, 96.09, 95.15, 98.13, 95.90, 96.41, 96.72, 97.97, 95.31]
T9_DEPTH_AVG = {60: 96.09, 70: 96.81, 80: 96.97}
T9_OVERALL = 96.62
T10_DEPTH_CV = {60: 3.46, 70: 3.61, 80: 3.59}
T10_OVERALL = 3.55
T11_MEAN = 322.9
EFFICIENCY = 7135


def test_screw_force_383_28_needs_a_in_m_s2():
    """Printed F_m = 383.28 N follows with a = 0.5 m/s^2 (and g = 9.8); the printed
    'a = 0.5 g m/s^2' would give 10.4 x 4.9 - 10.4 x 9.8 + 480 = 429.04 N."""
    assert drives.total_resistance_n(60, 8) == 480
    f = drives.screw_force_n(10.4, 480, 0.5)
    assert round(f, 2) == 383.28
    assert f == pytest.approx(10.4 * 0.5 - 10.4 * 9.8 + 480)
    as_printed = drives.screw_force_n(10.4, 480, 0.5 * 9.8)
    assert round(as_printed, 2) == 429.04 and abs(as_printed - 383.28) > 40
    assert round(drives.screw_force_n(10.4, 480, 0.5, g=9.80665), 2) != 383.28   # the paper used g = 9.8


def test_screw_lead_slenderness_torque_power():
    drive = drives.size_screw_drive()
    assert drive.lead_mm == pytest.approx(10.0)                 # eq. (4): 60 x 500 / 3000
    assert drive.slender_enough                                 # eq. (5): 15 x 60 = 900 > 400
    assert not drives.screw_slender_enough(15, 400, ratio=6)    # the paper's substitution "15 x 6 > 400"
    assert round(drive.torque_nm, 2) == 0.61                    # eq. (6)
    # eq. (7) is garbled; P = 2 pi n T / 60 = F v (closed form): 383.28 N x 0.5 m/s = 191.64 W
    assert drive.power_kw * 1000 == pytest.approx(383.28 * 0.5, rel=1e-9)
    assert round(drive.power_kw, 2) == 0.19 and round(drive.power_kw, 2) != 0.20   # printed 0.20 kW
    assert drive.power_kw < 0.4 and drive.torque_nm < 1.3       # the HG-KR43J motor: 0.4 kW, 1.3 N m


def test_cylinder_force_eq12():
    """F = 10 P d^2 pi / 4 (bar, cm); closed form p x area in N/mm^2 x mm^2."""
    assert drives.cylinder_force_n(4, 40) == pytest.approx(0.4 * math.pi * 20 ** 2)
    assert round(drives.cylinder_pressure_bar(500, 40), 2) == 3.98   # 500 N of the SDA 40 x 10
    assert drives.cylinder_force_n(drives.cylinder_pressure_bar(500, 40), 40) == pytest.approx(500)


def test_opening_angle_chain_of_eqs_9_10_and_printed_eq11():
    em2, d1e, om1 = 30.0, 25.0, 35.0   # illustrative lengths: Fig. 6 is not in the text
    L = 8.0
    m1m2 = L * em2 / d1e                                    # eq. (9)
    m1n1 = 2 * m1m2
    half = math.asin(m1n1 / (2 * om1))                      # eq. (10)
    cos_theta = 1 - 2 * math.sin(half) ** 2
    theta = drives.opening_angle(L, em2, d1e, om1)
    assert math.cos(theta) == pytest.approx(cos_theta)
    assert drives.stroke_for_opening_angle(theta, em2, d1e, om1) == pytest.approx(L)
    # printed eq. (11) lacks the square and so differs
    printed = drives.opening_angle_as_printed(L, em2, d1e, om1)
    assert math.cos(printed) == pytest.approx(1 - 2 * L * em2 / (d1e * om1))
    assert abs(printed - theta) > 0.1
    # the paper's pair, 40 deg at 10 mm, fixes only EM2 / (D1E OM1)
    # the ratios of the docstring: 40 deg at 10 mm needs EM2/(D1E OM1) = 0.0342 /mm (0.0117 /mm as printed)
    assert math.degrees(drives.opening_angle(10, 0.0342, 1, 1)) == pytest.approx(40, abs=0.01)
    assert math.degrees(drives.opening_angle_as_printed(10, 0.0117, 1, 1)) == pytest.approx(40, abs=0.02)
    with pytest.raises(InputError):
        drives.opening_angle(100, em2, d1e, om1)


def test_planting_cycle_timing():
    """6000-8000 plants/h with 8 rows: cycles of 4.8-3.6 s, 'about 4 s', phases 'about 1 s';
    the field tests: 640 plants = 80 cycles in 322.9 s, 4.04 s a cycle."""
    slow, fast = drives.planting_cycle(6000), drives.planting_cycle(8000)
    assert slow.cycle_s == pytest.approx(4.8) and fast.cycle_s == pytest.approx(3.6)
    mid = drives.planting_cycle(7200)
    assert mid.cycle_s == pytest.approx(4.0) and mid.phase_s == pytest.approx(1.0)
    assert 300 <= mid.descent_speed_mm_s <= 500                 # the planting speeds tested
    field = drives.planting_cycle(drives.planting_efficiency(640, T11_MEAN))
    assert round(field.cycle_s, 2) == 4.04 == round(T11_MEAN / 80, 2)  # 80 cycles of 8 plants


def test_table9_success_rates():
    """Eq. (13) per group. Disagreements: groups 3 and 5 print 95.15 and 95.90 % where
    609/640 = 95.16 % and 614/640 = 95.94 %; group 7's failure counts add to 19 (621 plants,
    97.03 %) but 619 successes are printed (96.72 %); the 80 mm average prints 96.97 % where its
    three rates give 96.67 %; the overall 96.62 % follows from the printed depth averages,
    the counts give 5560/5760 = 96.53 %."""
    from_counts, from_success = [], []
    for depth, z, ok, missed, exposed, lodged, replanted in SEED001_TABLE9:
        from_counts.append(100 * drives.planting_success_rate(z, exposed, missed, lodged, replanted))
        from_success.append(100 * ok / z)
    matches = [half_up(r, 2) == p for r, p in zip(from_success, T9_RATES)]
    assert matches == [True, True, False, True, False, True, True, True, True]
    assert round(from_success[2], 2) == 95.16 and round(from_success[4], 2) == 95.94
    consistent = [abs(a - b) < 1e-9 for a, b in zip(from_counts, from_success)]
    assert consistent == [True] * 6 + [False, True, True]
    assert round(from_counts[6], 2) == 97.03
    avg = {d: np.mean(T9_RATES[3 * k:3 * k + 3]) for k, d in enumerate((60, 70, 80))}
    assert round(avg[60], 2) == T9_DEPTH_AVG[60] and round(avg[70], 2) == T9_DEPTH_AVG[70]
    assert round(avg[80], 2) == 96.67 != T9_DEPTH_AVG[80]
    assert round(np.mean(list(T9_DEPTH_AVG.values())), 2) == T9_OVERALL
    total_ok = sum(r[2] for r in SEED001_TABLE9)
    assert round(100 * total_ok / (640 * 9), 2) == 96.53


def test_table10_spacing_cv():
    cvs = [100 * drives.spacing_cv_from_summary(m, s) for _, _, m, s in SEED001_TABLE10]
    depth = {d: np.mean(cvs[3 * k:3 * k + 3]) for k, d in enumerate((60, 70, 80))}
    for d, printed in T10_DEPTH_CV.items():
        assert round(depth[d], 2) == printed
    assert round(np.mean([depth[d] for d in depth]), 2) == T10_OVERALL
    # eqs. (14)-(16) on raw spacings: sample standard deviation (closed form)
    x = [98.0, 101.0, 103.0, 97.0, 101.0]
    assert drives.spacing_cv(x) == pytest.approx(np.std(x, ddof=1) / np.mean(x))


def test_table11_efficiency():
    mean_t = np.mean(SEED001_TABLE11_S)
    assert round(mean_t, 1) == T11_MEAN
    assert round(drives.planting_efficiency(640, T11_MEAN)) == EFFICIENCY
    assert 6000 <= drives.planting_efficiency(640, mean_t) <= 8000


def test_tables7_8_bench_against_simulation():
    """§4.2. Table 7's 'Average value' row is Table 3's simulation, not the mean of the repeats;
    the text's 21.2 N at 500 mm/s follows from the means, its 6.98 % from the rounded 21.2 N
    (21.23 N gives 6.99 %). Table 8's row is shifted by one
    column (259.5 prepended, the 80 mm mean 355.4 dropped); the text's 29.4 N at 75 mm uses the
    printed 309.9 (the mean, 309.97, cut to one decimal: 29.3 N); its 8.67 % is neither 29.4/339.3
    = 8.66 % nor 29.33/339.3 = 8.65 %; and at 60 mm the error is 5.86 %,
    not 'below 5 %'."""
    m7 = np.mean(SEED001_TABLE7["repeats"], axis=0)
    assert not np.allclose(m7, TABLE7_PRINTED_AVERAGE, atol=0.05)
    assert round(m7[-1] - SEED001_TABLE3_DOUBLE[-1], 1) == 21.2
    err7 = 100 * drives.relative_error(m7, SEED001_TABLE3_DOUBLE)
    assert round(err7[-1], 2) == 6.99 and np.all(err7[:-1] < 5)        # unrounded: 21.23 / 303.6
    printed7 = 100 * drives.relative_error(np.array(SEED001_TABLE3_DOUBLE) + 21.2, SEED001_TABLE3_DOUBLE)
    assert round(printed7[-1], 2) == 6.98                              # printed: from the rounded 21.2 N
    m8 = np.mean(SEED001_TABLE8["repeats"], axis=0)
    printed8 = TABLE8_PRINTED_AVERAGE
    assert np.allclose(np.round(m8[:3], 1), printed8[1:4], atol=1e-9)
    assert 0 < m8[3] - printed8[4] < 0.1                               # 309.97 printed as 309.9
    err8 = 100 * drives.relative_error(m8, SEED001_TABLE4_DOUBLE)
    from_printed = 100 * drives.relative_error(np.array(printed8[1:]), np.array(SEED001_TABLE4_DOUBLE[:4]))
    assert round(from_printed[3], 2) == 8.66                           # printed 8.67 %: off by 0.01
    assert round(SEED001_TABLE4_DOUBLE[3] - m8[3], 1) == 29.3 and round(err8[3], 2) == 8.65
    assert round(err8[0], 2) == 5.86


def test_bad_inputs():
    with pytest.raises(InputError):
        drives.screw_lead_mm(0, 500)
    with pytest.raises(InputError):
        drives.planting_success_rate(10, 5, 5, 1, 0)
    with pytest.raises(InputError):
        drives.size_screw_drive(resistance_n=0, acceleration_m_s2=0.0)
