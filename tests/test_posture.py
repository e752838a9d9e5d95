"""Posture angles of seed 002 (Table 2): what reproduces, what does not, and the definitions."""
import math
import os

import numpy as np
import pytest

from synthesis.poses import read_poses
import synthesis.posture as posture
from synthesis.posture import (
    candidate_angles,
    lateral_angle,
    line_angle,
    paw_yaw,
    posture_angles,
    table2_matches,
    zxy_angles,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Seed 002 as printed (typed here from the paper, not taken from the package under test):
# Table 2's theoretical posture angles, the arm's design angle (§5.1, "The design angle of the
# transplanting arm structure was 15°") and the requirements of §2 (2), (6).
TABLE2_THEORETICAL_DEG = {"clamping": 9.44, "extracting": 19.13, "pushing": 69.37, "lateral": 4.94}
ARM_DESIGN_ANGLE_DEG = 15.0
REQUIREMENT_RANGES_DEG = {"clamping": (-5.0, 15.0), "pushing": (45.0, 65.0), "lateral": (-20.0, 20.0)}


def test_the_package_carries_the_printed_table2_and_requirements():
    assert posture.TABLE2_THEORETICAL_DEG == TABLE2_THEORETICAL_DEG
    assert posture.ARM_DESIGN_ANGLE_DEG == ARM_DESIGN_ANGLE_DEG
    assert posture.REQUIREMENT_RANGES_DEG == REQUIREMENT_RANGES_DEG


@pytest.fixture(scope="module")
def poses():
    return [p.matrix for p in read_poses(os.path.join(ROOT, "synthesis/data/wpst_poses.toml")).poses]


def _R(axis, t):
    c, s = math.cos(t), math.sin(t)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def test_zxy_angles_recover_a_constructed_rotation():
    rng = np.random.default_rng(51)
    psi = rng.uniform(-3, 3, 30)
    beta = rng.uniform(-1.4, 1.4, 30)
    gamma = rng.uniform(-3, 3, 30)
    R = np.array([_R("z", a) @ _R("x", b) @ _R("y", c) for a, b, c in zip(psi, beta, gamma)])
    T = np.tile(np.eye(4), (30, 1, 1))
    T[:, :3, :3] = R
    p, b, g = zxy_angles(T)  # vectorised over poses
    assert np.allclose(p, psi, atol=1e-12) and np.allclose(b, beta, atol=1e-12) and np.allclose(g, gamma, atol=1e-12)
    assert np.allclose(paw_yaw(R), psi) and np.allclose(lateral_angle(R), beta)
    # the geometric reading: psi is the angle of the y axis projected on xy, from world y
    y = R[:, :, 1]
    assert np.allclose(np.arctan2(-y[:, 0], y[:, 1]), psi, atol=1e-12)
    assert np.allclose(np.arcsin(y[:, 2]), beta, atol=1e-12)


def test_clamping_and_lateral_angles_reproduce_table2(poses):
    a = posture_angles(*poses).degrees()
    assert round(a["clamping"], 2) == TABLE2_THEORETICAL_DEG["clamping"]  # 9.44
    assert round(a["lateral"], 2) == TABLE2_THEORETICAL_DEG["lateral"]  # 4.94


def test_extracting_and_pushing_angles_differ_from_table2_by_the_arms_15_degrees(poses):
    """The documented disagreement: psi gives 34.13 and -54.37 deg at points 4 and 8; Table 2
    prints 19.13 and 69.37, which psi - 15 deg (the arm's design angle, §5.1) reproduces, but that
    offset turns the clamping angle into -5.56 deg."""
    a = posture_angles(*poses).degrees()
    assert a["extracting"] == pytest.approx(34.13, abs=0.005)
    assert a["pushing"] == pytest.approx(-54.37, abs=0.005)
    assert a["extracting"] - TABLE2_THEORETICAL_DEG["extracting"] == pytest.approx(ARM_DESIGN_ANGLE_DEG, abs=0.005)
    assert -a["pushing"] + ARM_DESIGN_ANGLE_DEG == pytest.approx(TABLE2_THEORETICAL_DEG["pushing"], abs=0.006)
    b = posture_angles(*poses, paw_offset=math.radians(ARM_DESIGN_ANGLE_DEG)).degrees()
    assert round(b["extracting"], 2) == 19.13 and round(abs(b["pushing"]), 2) == 69.37
    assert b["clamping"] == pytest.approx(-5.56, abs=0.005)
    # with psi the paper's own requirements hold (alpha1 in [-5, 15], alpha3 in [45, 65]); 69.37 would not
    lo, hi = REQUIREMENT_RANGES_DEG["pushing"]
    assert lo <= abs(a["pushing"]) <= hi and not lo <= TABLE2_THEORETICAL_DEG["pushing"] <= hi
    lo, hi = REQUIREMENT_RANGES_DEG["clamping"]
    assert lo <= a["clamping"] <= hi


def test_exactly_these_candidates_reproduce_table2(poses):
    """The findings of docs/posture_and_plane_n.md: every candidate tried, and which ones match."""
    hits = {q: sorted((name, off) for name, off, _ in h) for q, h in table2_matches(*poses).items()}
    assert hits["clamping"] == [("y: 3D to y", 0.0), ("y: out of plane ⊥ x", 0.0), ("y: proj xy from y", 0.0),
                                ("zxy: psi", 0.0)]
    assert hits["extracting"] == [("y: proj xy from y", 15.0), ("zxy: psi", 15.0)]
    assert hits["pushing"] == [("y: proj xy from y", 15.0), ("zxy: psi", 15.0)]
    assert hits["lateral"] == [("y: out of plane ⊥ z", 0.0), ("zxy: beta", 0.0)]
    # so no single definition (one candidate, one offset) reproduces all four
    sets = [set(h) for h in hits.values()]
    assert not set.intersection(*sets)


def test_candidate_angles_are_what_they_say():
    R = _R("z", 0.5) @ _R("y", 0.2)
    c = candidate_angles(R)
    x = R[:, 0]
    assert c["x: proj xy from x"] == pytest.approx(math.degrees(math.atan2(x[1], x[0])))
    assert c["x: 3D to x"] == pytest.approx(math.degrees(math.acos(x[0])))
    assert c["x: out of plane ⊥ z"] == pytest.approx(math.degrees(math.asin(x[2])))
    assert len(c) == 3 * 12 + 3
    assert line_angle(170.0) == pytest.approx(10.0) and line_angle(-100.0) == pytest.approx(80.0)
    with pytest.raises(ValueError):
        candidate_angles(np.eye(5))
