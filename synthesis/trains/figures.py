"""Figures of a train design: trajectories, the gears in place, the ten targets as bars.

Each function returns a ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, no
global state); :func:`save_figure` writes a PNG through a temporary file renamed into place.
"""
from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .export import BASE, GEAR_NAMES, gear_poses
from .kinematics import ArmParameters, Train, TrainMotion
from .targets import TargetReport


#: The tip trajectory's colour, as in seed 002's figures and scenes (magenta is used nowhere else, so a
#: screenshot can be checked for it: tests/test_browser.py).
TRAJECTORY = "#ff00ff"


def _figure(w: float = 7.0, h: float = 5.0) -> Figure:
    fig = Figure(figsize=(w, h), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def plot_trajectories(motion: TrainMotion, report: TargetReport | None = None, ax=None):
    """Relative trajectories of both tips (eqs. 18-19) with the key positions; returns the axes' figure."""
    fig = ax.figure if ax is not None else _figure()
    ax = ax or fig.add_subplot(1, 1, 1)
    ax.plot(*motion.arm1.J.T, color=TRAJECTORY, lw=1.5, label="tip J, arm I")
    ax.plot(*motion.arm2.J.T, color="0.6", lw=1.0, ls="--", label="tip J, arm II")
    ax.plot(*motion.arm1.G.T, color="tab:orange", lw=0.8, label="inflection point G")
    ax.plot([0], [0], "k+", ms=10)
    if report is not None:
        from .kinematics import _arm_motion

        pos = report.positions
        for key, col in (("picking", "tab:green"), ("pushing", "tab:red"), ("lowest", "tab:blue")):
            m = _arm_motion(motion.train, motion.arm, np.array([pos[key]]), 0.0, 0.0)
            ax.plot([m.G[0, 0], m.J[0, 0]], [m.G[0, 1], m.J[0, 1]], color=col, lw=2, label=key)
        P = pos["roller_centre"]
        r = report["roller_clearance"].lower
        t = np.linspace(0, 2 * math.pi, 200)
        ax.plot(P[0] + 60.0 * np.cos(t), P[1] + 60.0 * np.sin(t), color="tab:brown", lw=0.8, label="roller")
        ax.plot(P[0] + r * np.cos(t), P[1] + r * np.sin(t), color="tab:brown", lw=0.5, ls=":")
        ax.axhline(pos["ground_y"], color="tab:olive", lw=0.8, label="ground")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    ax.set_title("relative trajectories")
    return fig


def plot_absolute(motion: TrainMotion, ax=None):
    """Absolute trajectories (eqs. 21-22) over the turns given."""
    fig = ax.figure if ax is not None else _figure(8, 4)
    ax = ax or fig.add_subplot(1, 1, 1)
    ax.plot(*motion.arm1.J_abs.T, color="k", lw=1.2, label="arm I")
    ax.plot(*motion.arm2.J_abs.T, color="0.6", lw=1.0, ls="--", label="arm II")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm), machine advancing +x")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"absolute trajectories, plant spacing {motion.plant_spacing:g} mm")
    return fig


def plot_gears(train: Train, arm: ArmParameters, psi: float = 0.0, ax=None):
    """The seven pitch curves in place at carrier angle ``psi`` (rad)."""
    fig = ax.figure if ax is not None else _figure(6, 6)
    ax = ax or fig.add_subplot(1, 1, 1)
    poses = gear_poses(train, arm, psi)
    base = dict(zip(GEAR_NAMES, (0, 1, 2, 3, 1, 2, 3)))
    for name in GEAR_NAMES:
        c, ang = poses[name]
        p = train.gears[base[name]].points(720)
        rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        q = p @ rot.T + c
        ax.plot(*np.vstack([q, q[:1]]).T, lw=1.0)
        ax.plot([c[0], c[0] + q[0, 0] - c[0]], [c[1], q[0, 1]], lw=0.5, color="0.5")
        ax.text(c[0], c[1], name, fontsize=7, ha="center")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    a = train.centre_distances
    ax.set_title(f"pitch curves at carrier angle {math.degrees(psi):.0f} deg; a = {a[0]:.3f} mm")
    return fig


def plot_targets(report: TargetReport, ax=None):
    """Each target as a bar of its normalised margin (green met, red not), value and bound written on it."""
    fig = ax.figure if ax is not None else _figure(7, 4.5)
    ax = ax or fig.add_subplot(1, 1, 1)
    names = [t.name for t in report.targets]
    m = np.array([np.clip(t.normalised_margin, -2.0, 2.0) for t in report.targets])
    y = np.arange(len(names))[::-1]
    ax.barh(y, m, color=["tab:green" if t.passed else "tab:red" for t in report.targets])
    for yy, t, mm in zip(y, report.targets, m):
        ax.text(0.02 if mm < 0 else -0.02, yy, f"{t.value:.2f} {t.unit}  ({t.bound})", va="center",
                ha="left" if mm < 0 else "right", fontsize=7)
    ax.set_yticks(y)
    ax.set_yticklabels(names, fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlim(-2.05, 2.05)
    ax.set_xlabel("normalised margin (clipped to +-2)")
    ax.set_title(f"targets: {sum(t.passed for t in report.targets)}/10 met, smallest margin {report.min_margin:+.3f}")
    return fig


def plot_teeth(train: Train, arm: ArmParameters, cut, psi: float = 0.0, ax=None):
    """The seven toothed gears in place at carrier angle ``psi`` (rad), ``cut`` = gears 1-4 from
    :func:`synthesis.trains.export.cut_train` (arm II's are congruent copies)."""
    fig = ax.figure if ax is not None else _figure(7, 7)
    ax = ax or fig.add_subplot(1, 1, 1)
    poses = gear_poses(train, arm, psi)
    colours = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for name, b in zip(GEAR_NAMES, BASE):
        c, ang = poses[name]
        rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        q = cut[b].outline @ rot.T + c
        ax.fill(*q.T, color=colours[b], alpha=0.35, lw=0)
        ax.plot(*np.vstack([q, q[:1]]).T, color=colours[b], lw=0.6)
        p = train.gears[b].points(720) @ rot.T + c
        ax.plot(*np.vstack([p, p[:1]]).T, color="0.3", lw=0.4, ls=":")
        ax.text(c[0], c[1], name, fontsize=7, ha="center")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    g = cut[0]
    ax.set_title(f"teeth: {g.teeth} per gear, module {g.module:.3f} mm, carrier at {math.degrees(psi):.0f} deg")
    return fig


def plot_meshing(meshes, ax=None):
    """Each mesh over one turn of its driver: smallest clearance, backlash range and contact ratio
    (the :class:`~synthesis.gears.meshing.MeshReport` of each)."""
    fig = ax.figure if ax is not None else _figure(8, 6)
    axs = [ax] if ax is not None else [fig.add_subplot(3, 1, k + 1) for k in range(3)]
    for rep in meshes:
        deg = np.degrees(rep.driver_angle)
        axs[0].plot(deg, rep.clearance, lw=0.8, label=rep.name)
        if len(axs) > 1:
            axs[1].plot(deg, rep.backlash, lw=0.8, label=rep.name)
            axs[2].plot(deg, rep.contact_ratio_forward, lw=0.8, label=rep.name)
    axs[0].axhline(0.0, color="tab:red", lw=0.8)
    axs[0].set_ylabel("clearance (mm)")
    axs[0].legend(fontsize=7, loc="upper right")
    axs[0].set_title("meshing over one carrier turn (< 0: interference)")
    if len(axs) > 1:
        axs[1].set_ylabel("backlash (mm)")
        axs[2].set_ylabel("contact ratio")
        axs[2].axhline(1.2, color="tab:red", lw=0.8, ls="--")
        axs[2].set_xlabel("driver angle (deg)")
    for a in axs:
        a.grid(True, alpha=0.3)
    return fig


def save_figure(fig: Figure, path) -> Path:
    """PNG through a temporary file renamed into place."""
    from ..atomic import write_bytes

    path = Path(path)
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    return write_bytes(path, buf.getvalue())


__all__ = ["TRAJECTORY", "plot_trajectories", "plot_absolute", "plot_gears", "plot_targets", "plot_teeth",
           "plot_meshing", "save_figure"]
