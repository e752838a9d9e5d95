"""Automatic tuning of the nine free nodes on seed 002: reproducible, improving, constraints held."""
import numpy as np
import pytest

from synthesis.errors import InputError
from synthesis.motion import (
    Criteria,
    TuningOptions,
    default_scene,
    fixed_requirements,
    linear_law_curve,
    monotonicity,
    replay,
    evaluate,
    tune,
)

OPTS = TuningOptions(seed=7, n_starts=2, samples=180, report_samples=720, maxiter=60)


@pytest.fixture(scope="module")
def problem(seed002_result):
    sm = seed002_result.mechanisms[0]
    m = sm.mechanism
    return m, linear_law_curve(sm.joint_angles), default_scene(m.T1)


@pytest.fixture(scope="module")
def tuned(problem):
    m, c, scene = problem
    return tune(m, c, scene, Criteria(), OPTS)


def test_tuning_improves_the_smallest_margin_and_keeps_the_fixed_nodes(problem, tuned):
    m, c, scene = problem
    before, after = tuned.before, tuned.after
    assert tuned.improved
    assert after.tunable_margin(tuned.fixed) > before.tunable_margin(tuned.fixed) + 0.5
    # the linear law misses requirement 3; the tuned curve meets every requirement the curve can change
    assert not before.table["clamping_lateral_displacement"].passed
    assert all(r.passed for r in after.table.rows if r.name not in tuned.fixed)
    np.testing.assert_array_equal(after.curve.theta2[list(c.fixed)], c.theta2[list(c.fixed)])
    np.testing.assert_array_equal(after.curve.theta1, c.theta1)
    assert monotonicity(after.curve).rate_min >= OPTS.min_rate * (1 - 1e-6)


def test_tuned_clamping_displacement_by_direct_forward_kinematics(problem, tuned):
    # requirement 3 recomputed without the motion package's replay: z of the tip from
    # Mechanism.forward over a fine grid of the section from node 1 to node 2
    m, _, _ = problem
    c = tuned.after.curve
    th1 = np.linspace(c.theta1[0], c.theta1[1], 4001)
    z = m.forward(th1, c(th1))[:, 2, 3]
    d1 = z.max() - z.min()
    assert d1 < 3.0
    assert abs(d1 - tuned.after.table["clamping_lateral_displacement"].value) < 0.05


def test_fixed_requirements_are_the_ones_the_key_poses_decide(problem):
    m, c, scene = problem
    table = evaluate(replay(m, c, 90), scene)
    assert set(fixed_requirements(table, scene, c)) == {"clamping_angle", "pushing_angle",
                                                        "pushing_lateral_angle", "lateral_offset"}
    rng_curve = c.with_free(np.array(c.theta2)[list(c.free)] + np.linspace(-0.05, 0.05, 9))
    other = evaluate(replay(m, rng_curve, 90), scene)
    for name in fixed_requirements(table, scene, c):
        assert other[name].value == pytest.approx(table[name].value, abs=1e-9)


def test_tuning_is_reproducible_with_a_seed(problem, tuned):
    m, c, scene = problem
    again = tune(m, c, scene, Criteria(), OPTS)
    np.testing.assert_array_equal(again.after.curve.theta2, tuned.after.curve.theta2)
    assert again.evaluations == tuned.evaluations


def test_tuning_options_are_validated():
    with pytest.raises(InputError, match="min_rate"):
        TuningOptions(min_rate=0.0)
    with pytest.raises(InputError, match="n_starts"):
        TuningOptions(n_starts=0)


def test_seed002_report_command_prints_the_tables(seed002_result):
    from synthesis.motion.__main__ import SEED002_PLANE_N, seed002_motion_report

    text = seed002_motion_report(seed002_result, options=TuningOptions(n_starts=1, samples=90, report_samples=180,
                                                                       maxiter=20, root_distance=SEED002_PLANE_N))
    assert "carrier direction s = -1, arm turns per period k = +1" in text
    assert "| 13 | -360.0000 | 360.0000 | 0.0000 | yes |" in text
    assert "| 6 | pushing_angle | [45, 65] deg | 54.375 |" in text  # |psi at T3|, the definition of alpha1
    with pytest.raises(InputError, match="mechanism 3 does not exist"):
        seed002_motion_report(seed002_result, mechanism=2)
