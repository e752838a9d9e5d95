"""The paper's figures from our data (seed 002 Figs. 6, 10, 11, 12), with matplotlib (Agg).

* :func:`plot_trajectory_views` — the static trajectory of the paw tip in the two views of
  Figs. 6b/6c: the front view (x along the travel, y up; the beak shape) and the side
  view (z across the rows, y up; the lateral offset), with the 13 points numbered,
  the key poses marked and the seedling-box plane and the ground traced;
* :func:`plot_displacement_curve` — the relative angular displacement curve θ2 against
  the carrier angle turned from pose 1 (Fig. 6a/10a), with its 13 nodes (fixed nodes
  1, 4, 8, 13 as squares), optionally the curve before tuning;
* :func:`plot_transmission_ratio` — the total ratio i = -dθ1/dθ2 and its two-stage split
  i = i1 i2 (Fig. 11) over the same abscissa;
* :func:`plot_pitch_curves` — both gear pairs' pitch curves to scale (Fig. 12): the planar
  pair assembled at pose 1 and the non-conical pair seen along its axes.

Abscissa. seed 002's carrier turns clockwise about F = +z, so θ1 decreases in time
(docs/motion_seed002.md); the figures plot against the angle the carrier has *turned*,
u = s θ1 in [0°, 360°] (s = -1 in seed 002), which is how the paper's θ1 axis runs.
Ratios, which the gears module defines on θ1 in [0, 2π), are evaluated at the carrier
angle θ1 = s u (mod 2π) of each abscissa.

Every function returns a ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, no
global state); :func:`save_figure` writes PNG and SVG through temporary files renamed
into place. The trajectory is drawn in :data:`TRAJECTORY_COLOUR` (the magenta of the
meshcat scene), which nothing else uses, so a screenshot can be checked for it.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import InputError
from ..motion.curve import TWO_PI, DisplacementCurve

#: The trajectory's colour in every figure and in the meshcat scene.
TRAJECTORY_COLOUR = "#ff00ff"
BEFORE_COLOUR = "#7f7f7f"
FORMATS = ("png", "svg")


def _figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _as_list(trajectories) -> list[tuple[str, object]]:
    if isinstance(trajectories, (list, tuple)):
        out = []
        for item in trajectories:
            if isinstance(item, tuple) and len(item) == 2:
                out.append((str(item[0]), item[1]))
            else:
                out.append(("", item))
        return out
    return [("", trajectories)]


def plot_trajectory_views(trajectories, scene=None, *, numbered: bool = True, title: str | None = None) -> Figure:
    """Front (x-y) and side (z-y) views of the tip's static trajectory (Figs. 6b, 6c), mm.

    ``trajectories`` one :class:`~synthesis.motion.Trajectory` or a list of ``(label,
    trajectory)``; the last is drawn in the trajectory colour with its points numbered,
    the others dashed grey (e.g. before tuning). ``scene`` (a
    :class:`~synthesis.motion.Scene`) adds the seedling-box plane and the ground line
    through point 8.
    """
    items = _as_list(trajectories)
    if not items:
        raise InputError("plot_trajectory_views needs at least one trajectory")
    fig = _figure(11.0, 5.2)
    ax_front = fig.add_subplot(1, 2, 1)
    ax_side = fig.add_subplot(1, 2, 2, sharey=ax_front)
    views = ((ax_front, 0, "x (mm), direction of travel", "front view (Fig. 6b): x-y"),
             (ax_side, 2, "z (mm), across the rows", "side view (Fig. 6c): z-y"))
    main_label, main = items[-1]
    for k, (label, tr) in enumerate(items):
        last = k == len(items) - 1
        tip = np.asarray(tr.tip)
        for ax, col, _, _ in views:
            ax.plot(tip[:, col], tip[:, 1], color=TRAJECTORY_COLOUR if last else BEFORE_COLOUR,
                    lw=2.2 if last else 1.2, ls="-" if last else "--", label=label or None, zorder=3 if last else 2)
    tip = np.asarray(main.tip)
    idx = list(main.node_index)
    fixed_nodes = {1, 4, 8, 13}
    for ax, col, xl, tl in views:
        for n, i in enumerate(idx, start=1):
            is_key = n in fixed_nodes
            ax.plot(tip[i, col], tip[i, 1], marker="s" if is_key else "o", ms=7 if is_key else 4.5,
                    mfc="white" if is_key else "k", mec="k", zorder=4)
            if numbered and n != 13:
                ax.annotate(str(n), (tip[i, col], tip[i, 1]), textcoords="offset points", xytext=(5, 4),
                            fontsize=8, zorder=5)
        ax.set_xlabel(xl)
        ax.set_title(tl, fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    ax_front.set_ylabel("y (mm), up")
    if scene is not None:
        n = np.asarray(scene.box_normal, dtype=float)
        p0 = np.asarray(scene.box_point, dtype=float)
        dirv = np.array([-n[1], n[0]])
        if np.linalg.norm(dirv) > 1e-9:
            dirv /= np.linalg.norm(dirv)
            span = 0.6 * float(np.ptp(tip[:, 1]))
            seg = np.array([p0[:2] - 0.15 * span * dirv, p0[:2] + span * dirv])
            if seg[1, 1] < seg[0, 1]:
                seg = np.array([p0[:2] + 0.15 * span * dirv, p0[:2] - span * dirv])
            ax_front.plot(seg[:, 0], seg[:, 1], color="#8b5a2b", lw=3, alpha=0.7, label="seedling-box plane")
        y8 = float(tip[main.node(scene.node_of(8)), 1])
        for ax in (ax_front, ax_side):
            ax.axhline(y8, color="#556b2f", lw=1.5, alpha=0.7, ls="-.", label="ground (point 8)" if ax is ax_front else None)
    if ax_front.get_legend_handles_labels()[1]:
        ax_front.legend(loc="best", fontsize=8)
    fig.suptitle(title or "Static trajectory of the paw tip, arm 1 (arm 2 follows it half a turn later)", fontsize=11)
    fig.tight_layout()
    return fig


def plot_displacement_curve(curve: DisplacementCurve, before: DisplacementCurve | None = None,
                            n: int = 721, labels: tuple[str, str] = ("linear law (before tuning)", "tuned curve")
                            ) -> Figure:
    """θ2 against the carrier angle turned, u = s θ1 (deg), with the 13 nodes (Figs. 6a, 10a); ``labels`` of the
    curve before and of the curve shown."""
    fig = _figure(7.5, 5.0)
    ax = fig.add_subplot(1, 1, 1)
    u = np.linspace(0.0, TWO_PI, n)
    for c, colour, ls, label in ((before, BEFORE_COLOUR, "--", labels[0]),
                                 (curve, "tab:blue", "-", labels[1])):
        if c is None:
            continue
        ax.plot(np.degrees(u), np.degrees(c(c.direction * u)), color=colour, ls=ls, lw=1.6 if c is curve else 1.2,
                label=label if before is not None else "displacement curve")
        if c is before:
            ax.plot(np.degrees(c.travel), np.degrees(c.theta2), "o", color=colour, ms=3.5)
    for k, (x, y) in enumerate(zip(curve.travel, curve.theta2)):
        fixed = k in curve.fixed
        ax.plot(math.degrees(x), math.degrees(y), marker="s" if fixed else "o", ms=7 if fixed else 5,
                mfc="white" if fixed else "tab:blue", mec="k", zorder=4)
        ax.annotate(str(k + 1), (math.degrees(x), math.degrees(y)), textcoords="offset points", xytext=(5, -11),
                    fontsize=8)
    ax.set_xlabel("carrier angle turned from pose 1, u = s theta1 (deg)")
    ax.set_ylabel("theta2, arm relative to carrier (deg)")
    ax.set_xlim(0, 360)
    ax.set_xticks(np.arange(0, 361, 60))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Relative angular displacement curve: 13 nodes, fixed nodes 1, 4, 8, 13 (squares)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_transmission_ratio(split, curve: DisplacementCurve, n: int = 721) -> Figure:
    """Total ratio i and the stage ratios i1 (planar), i2 (non-conical), i = i1 i2, against u (Fig. 11).

    ``split`` a :class:`synthesis.gears.StageSplit`; ``curve`` gives the carrier's sense s
    and the key poses (vertical lines).
    """
    u = np.linspace(0.0, TWO_PI, n)
    th = np.mod(curve.direction * u, TWO_PI)
    fig = _figure(7.5, 4.8)
    ax = fig.add_subplot(1, 1, 1)
    deg = np.degrees(u)
    ax.plot(deg, split.total(th), color="k", lw=2.0, label="total i = i1 i2")
    ax.plot(deg, split.stage1(th), color="tab:blue", lw=1.4, label="stage 1, planar i1 (sun / gear I)")
    ax.plot(deg, split.stage2_of_theta1(th), color="tab:red", lw=1.4, label="stage 2, non-conical i2 (gear II / planet)")
    for k in curve.fixed[:-1]:
        x = math.degrees(curve.travel[k])
        ax.axvline(x, color="0.5", lw=0.8, ls=":")
        ax.annotate(f"node {k + 1}", (x, ax.get_ylim()[1]), textcoords="offset points", xytext=(3, -12), fontsize=8,
                    color="0.35")
    ax.set_xlabel("carrier angle turned from pose 1, u = s theta1 (deg)")
    ax.set_ylabel("ratio, sun to planet relative to the carrier")
    ax.set_xlim(0, 360)
    ax.set_xticks(np.arange(0, 361, 60))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"Transmission ratio and its two-stage split ({split.strategy})", fontsize=10)
    fig.tight_layout()
    return fig


def plot_pitch_curves(train, n: int = 1024) -> Figure:
    """Both pairs to scale (mm): the planar pair assembled at pose 1, the non-conical pair seen along its axes."""
    pp, bp = train.planar, train.bevel
    fig = _figure(11.0, 5.0)
    ax1 = fig.add_subplot(1, 2, 1)
    a = pp.centre_distance
    phi2 = float(pp.phi2(np.array([0.0]))[0])
    d = pp.driver_points(n)
    v = pp.driven_points(n)
    c, s = math.cos(-phi2), math.sin(-phi2)
    v = v @ np.array([[c, -s], [s, c]]).T + np.array([a, 0.0])
    for q, col, lab in ((d, "tab:blue", "sun (fixed)"), (v, "tab:green", "intermediate gear I")):
        q = np.vstack([q, q[:1]])
        ax1.plot(q[:, 0], q[:, 1], color=col, lw=1.5, label=lab)
    ax1.plot([0, a], [0, 0], "k+", ms=10)
    ax1.set_aspect("equal")
    ax1.grid(True, alpha=0.3)
    ax1.set_xlabel("mm")
    ax1.set_ylabel("mm")
    ax1.legend(fontsize=8, loc="upper right")
    ax1.set_title(f"stage 1, planar: centre distance {a:.2f} mm", fontsize=10)
    ax2 = fig.add_subplot(1, 2, 2)
    phi = np.linspace(0.0, TWO_PI, n, endpoint=False)
    R = bp.sphere_radius
    r1 = R * np.sin(bp.delta1(phi))
    r2 = R * np.sin(bp.delta2(phi))
    off = float(R * (np.sin(bp.delta1(0.0)) + np.sin(bp.delta2_at(0.0))))
    for x, y, col, lab in ((r1 * np.cos(-phi), r1 * np.sin(-phi), "tab:cyan", "intermediate gear II"),
                           (off + r2 * np.cos(np.pi + phi), r2 * np.sin(np.pi + phi), "tab:purple", "planet")):
        ax2.plot(np.append(x, x[0]), np.append(y, y[0]), color=col, lw=1.5, label=lab)
    ax2.set_aspect("equal")
    ax2.grid(True, alpha=0.3)
    ax2.set_xlabel("mm (distance from each gear's axis)")
    ax2.legend(fontsize=8, loc="upper right")
    ax2.set_title(f"stage 2, non-conical: shaft angle {math.degrees(bp.shaft_angle):.3f} deg, sphere R = {R:.1f} mm",
                  fontsize=10)
    fig.suptitle("Pitch curves (Fig. 12), to scale", fontsize=11)
    fig.tight_layout()
    return fig


def _save_one(fig: Figure, path: Path, fmt: str) -> Path:
    from ..atomic import write_atomic

    meta = {"Date": None} if fmt == "svg" else None
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, metadata=meta))


def save_figure(fig: Figure, stem, formats: Iterable[str] = FORMATS) -> list[Path]:
    """Write ``fig`` as ``stem.png``, ``stem.svg`` (the ``formats``), each atomically; returns the paths."""
    out = []
    stem = Path(stem)
    for fmt in formats:
        if fmt not in ("png", "svg", "pdf"):
            raise InputError(f"figure format {fmt!r} is not supported; use png, svg or pdf")
        out.append(_save_one(fig, stem.with_name(f"{stem.name}.{fmt}"), fmt))
    return out


def design_figures(trajectories, curve: DisplacementCurve, *, before: DisplacementCurve | None = None, scene=None,
                   split=None, train=None, curve_labels: tuple[str, str] | None = None) -> dict[str, Figure]:
    """The report's figures by file stem: ``trajectory``, ``displacement``, and with gears ``ratio``, ``pitch_curves``."""
    kw = {} if curve_labels is None else {"labels": curve_labels}
    figs = {"trajectory": plot_trajectory_views(trajectories, scene),
            "displacement": plot_displacement_curve(curve, before, **kw)}
    if split is not None:
        figs["ratio"] = plot_transmission_ratio(split, curve)
    if train is not None:
        figs["pitch_curves"] = plot_pitch_curves(train)
    return figs


def save_figures(figs: dict[str, Figure], out_dir, formats: Sequence[str] = FORMATS) -> dict[str, list[Path]]:
    """Save each figure as ``out_dir/<stem>.<fmt>``; returns the paths by stem."""
    out = Path(out_dir)
    return {stem: save_figure(fig, out / stem, formats) for stem, fig in figs.items()}


__all__ = ["TRAJECTORY_COLOUR", "FORMATS", "plot_trajectory_views", "plot_displacement_curve",
           "plot_transmission_ratio", "plot_pitch_curves", "save_figure", "design_figures", "save_figures"]
