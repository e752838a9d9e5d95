"""Issue 14: the batched synthesis against one-by-one ``synthesize``, and against the
mechanisms that generated the poses; the compiled kernel against its numpy formulas;
sweeps cut into chunks.

The references: ``synthesize`` called on each triple alone (the batch must not change
any triple's answer), forward kinematics of the constructed mechanism (recall), the numpy
evaluation of the same homotopy (the kernel), a sweep in chunks of one sample.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from synthesis.errors import DegeneratePosesError, PoseError
from synthesis.homotopy import kernels
from synthesis.spatial2r import random_mechanism, synthesize, synthesize_batch

from conftest import nearly_planar_family

REF = json.loads((Path(__file__).parent / "data" / "phc_2r_reference.json").read_text())


def _triples(n, seed):
    """n random solvable triples: a random mechanism, random joint angles, its poses."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        m = random_mechanism(rng)
        ang = np.radians(rng.uniform(20, 160, (2, 2)) * rng.choice([-1, 1], (2, 2)))
        out.append((m, [m.T1] + [m.forward(a, b) for a, b in ang]))
    return out


def _same_content(a, b):
    """Mechanisms, certification and path counts of two results: equal (the floats to the bit,
    with the compiled kernels; the numpy formulas' stacked products and sums round by the
    batch's size, so without them the floats agree to rounding)."""
    if not (kernels.available() and kernels.dd_available()):
        return _same_to_rounding(a, b)
    assert len(a.mechanisms) == len(b.mechanisms)
    assert a.solve.counts == b.solve.counts
    assert [q.fate for q in a.solve.paths] == [q.fate for q in b.solve.paths]
    assert a.real_solutions == b.real_solutions and a.fell_back == b.fell_back and a.notes == b.notes
    assert (a.detour_solve is None) == (b.detour_solve is None) and (a.full_solve is None) == (b.full_solve is None)
    for u, v in zip(a.mechanisms, b.mechanisms):
        for name in ("F", "B", "W1", "P1"):
            assert np.array_equal(getattr(u, name), getattr(v, name)), name
        assert np.array_equal(u.joint_angles, v.joint_angles)
        assert u.certified == v.certified and u.certificate_radius == v.certificate_radius
        assert u.paths == v.paths and u.condition == v.condition and u.equation_residual == v.equation_residual


def _same_to_rounding(a, b):
    assert len(a.mechanisms) == len(b.mechanisms) and a.solve.counts == b.solve.counts
    assert [q.fate for q in a.solve.paths] == [q.fate for q in b.solve.paths]
    for u, v in zip(a.mechanisms, b.mechanisms):
        for name in ("F", "W1", "B", "P1"):
            assert np.allclose(getattr(u, name), getattr(v, name), rtol=1e-12, atol=1e-12), name
        assert u.certified == v.certified and u.paths == v.paths
        assert np.isclose(u.condition, v.condition, rtol=1e-6) and abs(u.equation_residual - v.equation_residual) < 1e-28


@pytest.fixture(scope="module")
def batch_200():
    cases = _triples(200, seed=1414)
    return cases, synthesize_batch([p for _, p in cases])


def test_batch_of_200_equals_one_by_one_synthesize(batch_200):
    cases, batch = batch_200
    assert len(batch) == 200
    for (_, poses), r in zip(cases, batch):
        _same_content(synthesize(poses), r)


def test_batch_recovers_every_generating_mechanism_certified(batch_200):
    """Recall against the constructed mechanisms, and forward kinematics of every answer."""
    cases, batch = batch_200
    for (m, poses), r in zip(cases, batch):
        assert any(np.max(np.abs(s.F - m.F)) < 1e-6 and np.max(np.abs(s.W1 - m.W1)) < 1e-6
                   and np.max(np.abs(s.B - m.B)) < 3e-4 and np.max(np.abs(s.P1 - m.P1)) < 3e-4 for s in r.mechanisms)
        for s in r.mechanisms:
            assert s.certified
            T = s.mechanism.forward(s.joint_angles[:, 0], s.joint_angles[:, 1])
            assert np.max(np.abs(T - np.array(poses))) < 1e-6


def test_batch_with_hard_triples_falls_back_per_triple():
    """Hard triples in a batch between easy ones: the stored nearly planar triple of issue 17
    (its two orbits at infinity now end on the fast path), and a nearly planar one (tilt 1e-5)
    with a path whose last endgame samples do not converge, which still takes the detour and
    the full solve. Only that one falls back, and every answer equals the one-by-one answer."""
    easy = [p for _, p in _triples(3, seed=7)]
    hard = [np.array(T) for T in REF["triples"]["nearly_planar"]["poses"]]
    tilt, _, lost = nearly_planar_family(10)[6]
    assert abs(tilt - 1e-5) < 1e-12
    cases = [easy[0], hard, easy[1], lost, easy[2]]
    batch = synthesize_batch(cases)
    assert batch[3].detour_solve is not None and batch[3].fell_back
    assert all(batch[k].detour_solve is None and not batch[k].fell_back for k in (0, 1, 2, 4))
    assert [q.fate for q in batch[1].solve.paths].count("at_infinity") == 2
    for poses, r in zip(cases, batch):
        _same_content(synthesize(poses), r)


def test_batch_inputs_and_errors():
    (_, a), (_, b) = _triples(2, seed=3)
    arr = synthesize_batch(np.array([a, b]))
    lst = synthesize_batch([a, b])
    for u, v in zip(arr, lst):
        _same_content(u, v)
    bad = [a[0], a[0], a[2]]  # two equal poses: infinitely many dyads, refused as synthesize refuses it
    with pytest.raises(DegeneratePosesError):
        synthesize_batch([a, bad])
    out = synthesize_batch([a, bad, b, a[:2]], errors="return")
    assert isinstance(out[1], DegeneratePosesError) and isinstance(out[3], PoseError)
    _same_content(out[0], synthesize(a))
    _same_content(out[2], synthesize(b))
    assert synthesize_batch([]) == []
    for u, v in zip(synthesize_batch([a, b, a], chunk_size=2), synthesize_batch([a, b, a])):
        _same_content(u, v)
    with pytest.raises(PoseError):
        synthesize_batch(np.zeros((2, 3, 4)))


@pytest.mark.skipif(not (kernels.available() and kernels.dd_available()), reason="the compiled kernels are not built")
def test_compiled_kernel_agrees_with_the_numpy_formulas(monkeypatch):
    """The C kernel and the numpy evaluation of the same batched homotopy: the same steps
    solve the same Newton systems, so the solutions agree to rounding and every fate,
    certificate and count is the same; the double-double residuals (the same algorithms in
    the same order) agree to the bit, the Jacobians to rounding."""
    from synthesis.homotopy import extended
    from synthesis.spatial2r import two_r_system

    S = two_r_system()
    cases = [p for _, p in _triples(6, seed=21)]
    compiled = synthesize_batch(cases)
    rng = np.random.default_rng(5)
    x = rng.standard_normal((12, 12)) + 1j * rng.standard_normal((12, 12))
    p = np.repeat(rng.standard_normal((2, 24)), 6, axis=0)
    res_c = extended.ExtendedEvaluator(S, p).residual(extended.cdd(x))
    jac_c = S.jacobian_terms(x, S.coefficients(p))
    monkeypatch.setattr(kernels, "_kernels", None)
    monkeypatch.setattr(kernels, "_ddkernels", None)
    assert not kernels.available() and not kernels.dd_available()
    plain = synthesize_batch(cases)
    res_n = extended.ExtendedEvaluator(S, p).residual(extended.cdd(x))
    jac_n = S.jacobian_terms(x, S.coefficients(p))
    for a, b in zip(res_c, res_n):
        assert np.array_equal(a, b)
    assert np.allclose(jac_c, jac_n, rtol=1e-13, atol=1e-13)
    for a, b in zip(compiled, plain):
        assert a.solve.counts == b.solve.counts and len(a.mechanisms) == len(b.mechanisms)
        for u, v in zip(a.mechanisms, b.mechanisms):
            assert u.certified == v.certified
            for name in ("F", "W1"):
                assert np.allclose(getattr(u, name), getattr(v, name), rtol=0, atol=1e-9)
            for name in ("B", "P1"):
                assert np.allclose(getattr(u, name), getattr(v, name), rtol=0, atol=1e-7)


def _straight_paths(n_triples, seed):
    """The homotopy and the start points of the direct parameter paths of n random triples
    (as synthesize_batch builds them)."""
    from synthesis.homotopy.parameter import BatchParameterHomotopy, _homogeneous_start, _random_patches
    from synthesis.homotopy.solve import _resolve_groups
    from synthesis.spatial2r.precomputed import load_start, rotation_paths
    from synthesis.spatial2r.synthesize import GROUPS, _prepare, displacement_quaternions, two_r_system

    S = two_r_system()
    st = load_start()
    x0 = st.solutions[st.representatives]
    qd = [displacement_quaternions(_prepare(p, None).params) for _, p in _triples(n_triples, seed)]
    paths = rotation_paths(st.q0, st.d0, np.array([q for q, _ in qd]), np.array([d for _, d in qd]))
    gidx = _resolve_groups(S, GROUPS)
    patches = _random_patches(gidx, S.n_variables, 0)
    member = np.repeat(np.arange(n_triples), len(x0))
    hom = BatchParameterHomotopy(S.homogenize(gidx), patches, paths, member)
    return hom, np.tile(_homogeneous_start(x0, gidx, patches, S.n_variables), (n_triples, 1))


@pytest.mark.skipif(not kernels.available(), reason="the compiled kernel is not built")
def test_compiled_tracker_follows_the_numpy_tracker():
    """The whole tracker in C (BatchParameterHomotopy.track_linear) against tracker.py's loop
    on the same 240 paths: the same steps and rejections path by path, the same end points
    to rounding; and a path's result does not depend on its neighbours (lanes of 8 paths,
    refilled as paths end: a subset of rows, in another order, gives the same bits)."""
    from synthesis.homotopy.tracker import DONE, Linear, TrackerOptions, track

    hom, X0 = _straight_paths(40, seed=77)
    N = X0.shape[0]
    o = TrackerOptions()
    c = track(hom, X0, np.zeros(N), np.ones(N), Linear, None, o)
    plain = type(hom).track_linear
    try:
        type(hom).track_linear = lambda self, *args: False
        p = track(hom, X0, np.zeros(N), np.ones(N), Linear, None, o)
    finally:
        type(hom).track_linear = plain
    assert np.all(c["status"] == DONE) and np.all(p["status"] == DONE)
    assert np.array_equal(c["steps"], p["steps"]) and np.array_equal(c["rejected"], p["rejected"])
    scale = 1.0 + np.max(np.abs(p["X"]), axis=1)
    assert np.max(np.max(np.abs(c["X"] - p["X"]), axis=1) / scale) < 1e-12
    rows = np.array([N - 1, 3, 17, 100, 5])  # fewer rows than a lane group, out of order
    sub = track(hom.subset(rows), X0[rows], np.zeros(5), np.ones(5), Linear, None, o)
    assert np.array_equal(sub["X"], c["X"][rows]) and np.array_equal(sub["steps"], c["steps"][rows])


def test_sweep_rows_do_not_depend_on_the_chunks():
    from synthesis.sweep import SweepSpec, auto_chunk_size, sweep

    spec = SweepSpec.from_mapping({"n": 10, "tolerance": {"T1": {"rz": [-3, 3]}, "T3": {"dz": [-2, 2]}},
                                   "requirements": False})
    one = sweep(spec, progress=False, chunk_size=1)
    many = sweep(spec, progress=False, chunk_size=4)
    assert one.equals(many)
    assert auto_chunk_size(10_000, 2) == 1024 and auto_chunk_size(64, 2) == 8 and auto_chunk_size(1000, 2) == 125


def test_paths_started_near_the_sweeps_nominal_poses_reach_the_same_mechanisms_in_fewer_steps():
    """``near=``: 200 samples of the bundled sweep solved from a complex member next to the
    nominal poses give the mechanisms the stored start member gives (equal to 1e-12 mm, the
    same certification), and their paths take fewer tracker steps (measured on 1024 samples:
    a median of 4 against 16.5)."""
    from dataclasses import replace

    import synthesis.sweep as sw
    from synthesis.errors import InputError
    from synthesis.spatial2r.synthesize import near_start

    spec = replace(sw.read_sweep(Path(sw.__file__).parent / "data" / "wpst_sweep.toml"), n=200, tune=False)
    poses = [sw.perturbed_poses(spec, o) for o in sw.samples(spec)]
    nominal = [np.array(T, dtype=float) for T in spec.poses]
    plain = synthesize_batch(poses)
    near = synthesize_batch(poses, near=nominal)
    steps = lambda rs: np.median([q.steps for r in rs for q in r.solve.paths])  # noqa: E731
    assert steps(near) < 0.5 * steps(plain)
    for a, b in zip(plain, near):
        assert len(a.mechanisms) == len(b.mechanisms) == 2 and a.real_solutions == b.real_solutions == 8
        for u, v in zip(a.mechanisms, b.mechanisms):
            for name in ("F", "W1", "B", "P1"):
                assert np.max(np.abs(getattr(u, name) - getattr(v, name))) < 1e-12 * (1 + np.max(np.abs(getattr(u, name))))
            assert u.certified == v.certified
    q, d, x = near_start(nominal)
    assert q.shape == (2, 4) and d.shape == (2, 3) and x.shape == (6, 12) and np.all(np.abs(x.imag).max(axis=1) > 1e-3)
    with pytest.raises(InputError, match="eps = 0.0"):
        near_start(nominal, eps=0.0)  # a real member: the paths from it to real triples may meet singularities
