"""``python -m synthesis.motion``: the seed-002 motion design, before and after tuning, as Markdown.

Synthesises the bundled poses (synthesis/data/wpst_poses.toml), takes mechanism 1,
builds the linear-law curve, tunes it and prints the nodes and the requirement
tables (docs/motion_seed002.md was made with it). Argument parsing and printing only;
the work is :func:`seed002_motion_report`.
"""
from __future__ import annotations

import argparse
import math
import sys
from importlib.resources import files

import numpy as np

from ..errors import InputError, SynthesisError
from .curve import key_nodes, linear_law_curve
from .ratio import TotalRatio
from .requirements import Criteria, default_scene, section_deviation
from .trajectory import replay
from .tuning import TuningOptions, tune

#: seed 002 §4.1: plane N at 493.4847 mm from B (the arms' root point b).
SEED002_PLANE_N = 493.4847


def seed002_motion_report(result=None, *, mechanism: int = 0, criteria: Criteria = Criteria(),
                          options: TuningOptions = TuningOptions(root_distance=SEED002_PLANE_N)) -> str:
    """The Markdown report of the seed-002 motion design; ``result`` a ``SynthesisResult`` of the
    bundled poses (synthesised here when None)."""
    res = result
    if res is None:
        from ..poses import read_poses
        from ..spatial2r import synthesize

        res = synthesize(read_poses(files("synthesis") / "data" / "wpst_poses.toml").poses)
    if not 0 <= mechanism < len(res.mechanisms):
        raise InputError(f"mechanism {mechanism + 1} does not exist; the poses give {len(res.mechanisms)} (use 1..{len(res.mechanisms)})")
    sm = res.mechanisms[mechanism]
    m = sm.mechanism
    key = key_nodes(sm.joint_angles)
    curve = linear_law_curve(sm.joint_angles)
    scene = default_scene(m.T1)
    out = []
    out.append(f"mechanism {mechanism + 1}: F = {np.round(m.F, 4).tolist()}, alpha = {math.degrees(m.alpha):.4f} deg, "
               f"L1 = {m.L1:.4f} mm; carrier direction s = {key.direction:+d}, arm turns per period k = {key.arm_turns:+d}")
    out.append("")
    out.append("| node | theta1 (deg) | theta2 (deg) | theta1 + theta2 (deg) | fixed |")
    out.append("|---|---|---|---|---|")
    for row in curve.degrees():
        out.append(f"| {row['node']} | {row['theta1_deg']:.4f} | {row['theta2_deg']:.4f} | "
                   f"{row['theta1_deg'] + row['theta2_deg']:.4f} | {'yes' if row['fixed'] else ''} |")
    out.append("")
    out.append(f"box plane: point {np.round(scene.box_point, 4).tolist()}, normal {np.round(scene.box_normal, 5).tolist()}")
    out.append("")
    result = tune(m, curve, scene, criteria, options)
    out.append(f"tuning: seed {options.seed}, {result.starts} starts, {result.evaluations} replays, "
               f"{result.elapsed_s:.1f} s; stage-1 tau = {result.tau:.4f}, limited by {', '.join(result.limiting)}; "
               f"let down to tau - {options.margin_slack:g} for a smoother ratio: {', '.join(result.at_floor) or 'none'}"
               + (f"; {result.message}" if result.message else ""))
    out.append("")
    out.append(result.markdown())
    out.append("")
    for label, d in (("before", result.before), ("after", result.after)):
        tr = replay(m, d.curve, options.report_samples, root_distance=options.root_distance)
        lo, hi = TotalRatio(d.curve).extremes()
        out.append(f"{label}: ratio i in [{lo:.4f}, {hi:.4f}], roughness {d.roughness:.4f}, smallest rate {d.rate_min:.4f}, "
                   f"section 2-4 strays {section_deviation(tr, scene):.2f} mm from its chord")
    out.append("")
    out.append("| node | theta2 before (deg) | theta2 after (deg) |")
    out.append("|---|---|---|")
    for i, (a, b) in enumerate(zip(result.before.curve.theta2, result.after.curve.theta2)):
        out.append(f"| {i + 1} | {math.degrees(a):.4f} | {math.degrees(b):.4f} |")
    return "\n".join(out)


def seed002_points_file(*, mechanism: int = 0, options: TuningOptions = TuningOptions(root_distance=SEED002_PLANE_N)) -> str:
    """The 13-point poses file of seed 002 (issue 15): the paw at every node of the tuned
    curve of mechanism ``mechanism`` (0-based) of the bundled poses; whole poses at points 1, 4,
    8 with the tolerance boxes of T1, T2, T3 in the bundled sweep file, positions elsewhere
    (:func:`synthesis.motion.points.points_problem`)."""
    import tomllib

    from ..poses import poses_toml, read_poses
    from ..spatial2r import synthesize
    from .points import KEY_POINTS, points_problem

    data = files("synthesis") / "data"
    ps = read_poses(data / "wpst_poses.toml")
    res = synthesize(ps.poses)
    if not 0 <= mechanism < len(res.mechanisms):
        raise InputError(f"mechanism {mechanism + 1} does not exist; the poses give {len(res.mechanisms)}")
    sm = res.mechanisms[mechanism]
    m = sm.mechanism
    tuned = tune(m, linear_law_curve(sm.joint_angles), default_scene(m.T1), Criteria(), options)
    boxes = tomllib.loads((data / "wpst_sweep.toml").read_text())["sweep"]["tolerance"]
    tol = {k: boxes[p.name] for k, p in zip(KEY_POINTS, ps.poses) if p.name in boxes}
    poses = points_problem(m, tuned.after.curve, key_tolerances=tol)
    notes = [f"key pose {ps.poses[KEY_POINTS.index(k)].name} (tolerance box of the sweep file)" if k in KEY_POINTS
             else ("the period end: point 1 again" if k == len(poses) else "position read off the tuned trajectory")
             for k in range(1, len(poses) + 1)]
    head = (f"# Seed 002 as a 13-point problem (issue 15), written by `python -m synthesis.motion --points`:\n"
            f"# the paw at the 13 nodes of the tuned displacement curve of mechanism {mechanism + 1} of wpst_poses.toml\n"
            f"# (tuning seed {options.seed}, {options.n_starts} starts, {options.samples} samples a turn, plane N at "
            f"{options.root_distance} mm).\n# Whole poses at points 1, 4, 8 (T1, T2, T3, with the tolerance boxes of "
            "wpst_sweep.toml), positions alone\n# (orientation_weight = 0) at the others.\n")
    return head + poses_toml(poses, description="Seed 002 trajectory points 1-13 (tuned curve, mechanism 1)", notes=notes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m synthesis.motion", description=__doc__.splitlines()[0])
    p.add_argument("--mechanism", type=int, default=1, help="mechanism number (1-based), default 1")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--starts", type=int, default=4)
    p.add_argument("--samples", type=int, default=360, help="samples per turn during the search")
    p.add_argument("--pushing-offset-deg", type=float, default=0.0,
                   help="subtracted from the paw yaw for alpha3 (0: the definition of alpha1; 15: Table 2's reading)")
    p.add_argument("--plane-n", type=float, default=SEED002_PLANE_N, help="plane-N distance of the arms' root (mm)")
    p.add_argument("--points", metavar="FILE", default=None,
                   help="write the 13-point poses file of the tuned curve (issue 15) to FILE instead of the report")
    a = p.parse_args(argv)
    try:
        if a.points is not None:
            from ..atomic import write_text

            text = seed002_points_file(mechanism=a.mechanism - 1, options=TuningOptions(
                seed=a.seed, n_starts=a.starts, samples=a.samples, root_distance=a.plane_n))
            write_text(a.points, text)
            print(f"wrote {a.points}")
            return 0
        text = seed002_motion_report(
            mechanism=a.mechanism - 1, criteria=Criteria(pushing_offset_deg=a.pushing_offset_deg),
            options=TuningOptions(seed=a.seed, n_starts=a.starts, samples=a.samples, root_distance=a.plane_n))
    except SynthesisError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
