"""The paw's poses at the numbered points of a trajectory: seed 002 as an n-pose problem (issue 15).

Seed 002's trajectory has 13 numbered points (Fig. 2): the nodes of the displacement curve
(:mod:`synthesis.motion.curve`). Its requirements fix the paw's *pose* at points 1, 4 and 8
(the key poses T1, T2, T3 of §4.1) and constrain *positions* elsewhere. :func:`node_poses`
reads the paw's pose at every node off a mechanism's trajectory (``Mechanism.forward`` at
the node's joint angles, the same as :func:`synthesis.motion.replay` at the node);
:func:`points_problem` turns them into the poses of an approximate synthesis
(:func:`synthesis.spatial2r.approximate.synthesize_approximate`): whole poses at the key
points, positions alone (``orientation_weight = 0``) at the others. Point 13 ends the period
and is point 1 again (θ1 = 2π s, θ2 = 2π k): it is kept, so that the numbering stays the
paper's, and counts as a second look at point 1.

``python -m synthesis.motion --points FILE`` writes the bundled
``synthesis/data/wpst_13_points.toml`` (mechanism 1 of the bundled poses, the tuned curve of
docs/motion_seed002.md).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import InputError
from ..poses import Pose
from ..spatial2r.mechanism import Mechanism
from .curve import DisplacementCurve

#: The points of seed 002 whose whole pose is prescribed (§2, §4.1): T1, T2, T3.
KEY_POINTS = (1, 4, 8)


def node_poses(mechanism: Mechanism, curve: DisplacementCurve) -> np.ndarray:
    """The paw's pose (N, 4, 4) at every node of ``curve``, in travel order (node 1 first):
    ``T(θ1_k, θ2_k)`` of the mechanism's forward kinematics."""
    return mechanism.forward(np.asarray(curve.theta1), np.asarray(curve.theta2))


def points_problem(mechanism: Mechanism, curve: DisplacementCurve, *, key_points: Sequence[int] = KEY_POINTS,
                   key_tolerances: dict | None = None, decimals: int | None = None) -> list[Pose]:
    """The poses of the n-pose problem read off a trajectory: one per node, named
    ``point k``; the whole pose at ``key_points`` (1-based), the position alone elsewhere
    (``orientation_weight = 0``; the rotation is kept for reference and for the seeds).

    ``key_tolerances`` maps a key point to its tolerance box (a mapping as in a poses file,
    :class:`~synthesis.poses.PoseTolerance`); ``decimals`` rounds the positions read off the
    non-key points (mm), as a designer reading a drawing would (None: full precision).
    """
    T = node_poses(mechanism, curve)
    n = T.shape[0]
    keys = sorted(set(int(k) for k in key_points))
    if not keys or keys[0] < 1 or keys[-1] > n or 1 not in keys:
        raise InputError(f"key_points = {list(key_points)!r} must be node numbers 1..{n} including 1 (the reference)")
    tol = dict(key_tolerances or {})
    unknown = sorted(set(tol) - set(keys))
    if unknown:
        raise InputError(f"key_tolerances names point {unknown[0]!r}, which is not a key point {keys}")
    out = []
    for k in range(1, n + 1):
        M = np.array(T[k - 1])
        key = k in keys
        if decimals is not None and not key:
            M[:3, 3] = np.round(M[:3, 3], int(decimals))
        p = Pose.from_matrix(M, name=f"point {k}")
        out.append(p.with_fit(orientation_weight=1.0 if key else 0.0, tolerance=tol.get(k)))
    return out


__all__ = ["KEY_POINTS", "node_poses", "points_problem"]
