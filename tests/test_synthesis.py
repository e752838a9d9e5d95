"""synthesize() on the paper's example (Table 1, §4.1) and on round trips of random mechanisms."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from conftest import SEED002_POSES, TABLE1
from synthesis.errors import PoseError
from synthesis.poses import Pose
from synthesis.spatial2r import constraint_equations, displacement_parameters, random_mechanism, synthesize

# §4.1 of seed 002
PAPER_ALPHA_DEG, PAPER_L1, PAPER_L2 = 7.6073, 48.0938, 556.2360


def _printed_matrices():
    with open(SEED002_POSES, "rb") as f:
        return [np.array(e["matrix"], dtype=float) for e in tomllib.load(f)["poses"]]


def _quantities(raw, x0, eq):
    """(F, B, W1, P1, alpha_deg, L1, L2) of the solution near x0 for the printed
    matrices ``raw``: projection, displacements, Newton's method on equations (4)-(9)
    (sympy-lambdified, independent of the homotopy solver)."""
    poses = [Pose.from_matrix(T).matrix for T in raw]
    p = displacement_parameters(poses)
    x = x0.copy()
    for _ in range(30):
        dx = np.linalg.solve(eq.jacobian(x, p), -eq.residual(x, p))
        x += dx
        if np.max(np.abs(dx)) < 1e-13 * (1 + np.max(np.abs(x))):
            break
    F, W = x[0:3], x[6:9]
    return np.r_[x, np.degrees(np.arccos(F @ W)), np.linalg.norm(x[9:12] - x[3:6]), np.linalg.norm(poses[0][:3, 3] - x[9:12])]


def _rounding_bounds(x0):
    """First-order worst-case change of every quantity when each printed entry of T1, T2,
    T3 moves by up to half a unit of its fourth decimal (finite differences)."""
    eq = constraint_equations()
    raw = _printed_matrices()
    q0 = _quantities(raw, x0, eq)
    grad = []
    h = 1e-6
    for j in range(3):
        for a in range(3):
            for b in range(4):
                rr = [T.copy() for T in raw]
                rr[j][a, b] += h
                grad.append((_quantities(rr, x0, eq) - q0) / h)
    return q0, np.abs(np.array(grad)).sum(axis=0) * 5e-5


def test_exactly_two_mechanisms_as_in_table_1(seed002_result, seed002_poses):
    r = seed002_result
    assert len(r.mechanisms) == 2
    assert r.real_solutions == 8  # 2 mechanisms x 4 sign copies, as PHCpack finds
    assert r.method == "parameter" and not r.fell_back
    assert r.paths["tracked"] == 6 and r.paths["regular"] == 6  # one path per sign orbit
    assert all(m.certified for m in r.mechanisms)
    # the full 264-path homotopy gives the same two mechanisms
    full = synthesize(seed002_poses.poses, method="multihomogeneous")
    assert full.paths["tracked"] == 264 and full.paths["regular"] == 24 and full.real_solutions == 8
    for a, b in zip(full.mechanisms, r.mechanisms):
        assert np.allclose(a.B, b.B, atol=1e-9) and np.allclose(a.P1, b.P1, atol=1e-9)
        assert np.allclose(a.F, b.F, atol=1e-12) and np.allclose(a.W1, b.W1, atol=1e-12)


@pytest.mark.parametrize("k", [0, 1])
def test_table_1_within_the_rounding_of_the_printed_poses(seed002_result, k):
    m = seed002_result.mechanisms[k]
    t = TABLE1[k]
    x0 = np.r_[m.F, m.B, m.W1, m.P1]
    table = np.r_[t["F"], t["B"], t["W1"], t["P1"]]
    # the tolerances: about 1 mm on points, 3e-3 on unit vectors
    assert np.max(np.abs(m.F - t["F"])) < 3e-3 and np.max(np.abs(m.W1 - t["W1"])) < 3e-3
    assert np.max(np.abs(m.B - t["B"])) < 1.0 and np.max(np.abs(m.P1 - t["P1"])) < 1.0
    # sharper: inside the first-order worst case of the 4-decimal rounding (plus the
    # table's own rounding), computed without the homotopy solver
    q0, bound = _rounding_bounds(x0)
    assert np.allclose(q0[:12], x0, atol=1e-9)  # Newton stays on our solution
    assert np.all(np.abs(x0 - table) <= bound[:12] + 5e-5), (x0 - table, bound[:12])


def test_alpha_L1_L2_of_section_4_1(seed002_result):
    m = seed002_result.mechanisms[0]
    x0 = np.r_[m.F, m.B, m.W1, m.P1]
    q0, bound = _rounding_bounds(x0)
    assert q0[12] == pytest.approx(m.alpha_deg, abs=1e-9)
    for ours, paper, b in zip((m.alpha_deg, m.L1, m.L2), (PAPER_ALPHA_DEG, PAPER_L1, PAPER_L2), bound[12:]):
        assert abs(ours - paper) <= b + 5e-5, (ours, paper, b)
    assert m.L1 == pytest.approx(PAPER_L1, abs=0.1) and m.alpha_deg == pytest.approx(PAPER_ALPHA_DEG, abs=0.02)


def test_the_two_dyads_form_a_bennett_linkage(seed002_result):
    # independent of any solver: three poses give two RR dyads that close a Bennett
    # linkage (equal crank lengths and twists; fixed axes as far apart and at the same
    # angle as the moving axes)
    a, b = (m.mechanism for m in seed002_result.mechanisms)
    chk = a.bennett_partner_check(b)
    assert chk["L1"][0] == pytest.approx(chk["L1"][1], rel=1e-9)
    assert chk["alpha"][0] == pytest.approx(chk["alpha"][1], abs=1e-10)
    assert chk["fixed_axes"][0] == pytest.approx(chk["moving_axes"][0], rel=1e-9)
    assert chk["fixed_axes"][1] == pytest.approx(chk["moving_axes"][1], abs=1e-10)


def test_joint_angles_reach_every_pose_and_sign_convention(seed002_result):
    for m in seed002_result.mechanisms:
        assert np.all(m.joint_angles[0] == 0)
        for j, pose in enumerate(seed002_result.poses):
            T = m.mechanism.forward(*m.joint_angles[j])
            assert np.allclose(T, pose.matrix, atol=1e-9)
        assert m.pose_residual < 1e-9
        assert np.dot(m.F, m.W1) > 0 and m.F[np.argmax(np.abs(m.F))] > 0
    # the first mechanism turns clockwise about +z from pose 1 to pose 2, as §3 says
    assert seed002_result.mechanisms[0].joint_angles[1, 0] < 0


def test_result_as_dict_follows_the_json_contract(seed002_result):
    d = seed002_result.as_dict()
    assert set(d) >= {"poses", "projection_deviation", "mechanisms", "paths", "elapsed_s"}
    assert set(d["paths"]) >= {"tracked", "finite", "real", "at_infinity", "singular", "failed"}
    m = d["mechanisms"][0]
    assert set(m) >= {"F", "B", "W1", "P1", "alpha_deg", "L1", "L2", "joint_angles_deg", "pose_residual", "certified"}
    assert np.array(m["joint_angles_deg"]).shape == (3, 2)


ROUND_TRIP_SEEDS = range(50)


@pytest.mark.parametrize("seed", ROUND_TRIP_SEEDS)
def test_round_trip_finds_the_generating_mechanism(seed):
    rng = np.random.default_rng(1000 + seed)
    m = random_mechanism(rng)
    angles = np.radians(rng.uniform(20.0, 160.0, (2, 2)) * rng.choice([-1.0, 1.0], (2, 2)))
    poses = [m.T1] + [m.forward(a, b) for a, b in angles]
    # every fifth round trip with the full homotopy, the others with the parameter homotopy
    r = synthesize(poses, seed=seed, method="multihomogeneous" if seed % 5 == 0 else "parameter")
    assert all(s.certified for s in r.mechanisms)
    scale = 300.0
    hits = [
        s
        for s in r.mechanisms
        if np.max(np.abs(s.F - m.F)) < 1e-6
        and np.max(np.abs(s.W1 - m.W1)) < 1e-6
        and np.max(np.abs(s.B - m.B)) < 1e-6 * scale
        and np.max(np.abs(s.P1 - m.P1)) < 1e-6 * scale
    ]
    assert len(hits) == 1, (seed, r.paths, len(r.mechanisms))
    assert np.allclose(hits[0].joint_angles[1:], angles, atol=1e-7)


def test_wrong_number_of_poses_is_a_pose_error(seed002_poses):
    with pytest.raises(PoseError, match="at least 3 key poses, got 2"):
        synthesize(seed002_poses.poses[:2])


def test_same_seed_same_mechanisms(seed002_poses, seed002_result):
    again = synthesize(seed002_poses.poses, seed=0)
    for a, b in zip(again.mechanisms, seed002_result.mechanisms):
        assert np.array_equal(a.B, b.B) and np.array_equal(a.W1, b.W1)
    other = synthesize(seed002_poses.poses, seed=7, method="multihomogeneous")
    assert len(other.mechanisms) == 2
    for a, b in zip(other.mechanisms, seed002_result.mechanisms):
        assert np.allclose(a.B, b.B, atol=1e-8) and np.allclose(a.W1, b.W1, atol=1e-10)
