"""The stages of a ``spatial_2r`` design and the run that chains them (``synthesis design``).

key poses -> :func:`synthesis.spatial2r.synthesize` -> one mechanism, re-dimensioned by
plane N -> the 13-node displacement curve, the WPST requirements and their tuning
(:mod:`synthesis.motion`) -> the two-stage gear train (:mod:`synthesis.gears`) -> URDF, gear
CSV/DXF/STL, figures, the meshcat scene, the report and ``result.json``.

A requirement no curve can meet (decided by the key poses, or still failing after tuning)
is a :class:`~synthesis.errors.DesignError` naming it: lower its bound, waive it in
``requirements.waive`` or change the poses.
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DesignError, GearError, InputError, MechanismError
from .outputs import DesignResult, _staged_output, _write_gear_files, _write_text
from .progress import Progress
from .report import seed002_reproduction
from .spec import EXAMPLE, REQUIREMENT_KEYS, SCHEMA, DesignSpec, _short, design_kind, load_design


@dataclass(frozen=True, eq=False)
class GearStage:
    """The gear train of a design with its checks (built by synthesis.gears.build.gear_train_for)."""

    train: object
    checks: tuple
    planar_teeth: tuple
    planar_module: float
    bevel_teeth: tuple
    bevel_module: float
    toothed: object
    builder: str
    params: dict = field(default_factory=dict)
    design: object = field(default=None, repr=False)  # the GearTrainDesign of synthesis.gears.build, if it built it

    @property
    def split(self):
        return self.train.split

    @property
    def planar(self):
        return self.train.planar

    @property
    def bevel(self):
        return self.train.bevel

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def rows(self) -> list[dict]:
        return [g.as_dict() for g in self.checks]

    def parameters(self) -> dict:
        pl = self.train.placement
        th = np.linspace(0.0, 2 * math.pi, 2048, endpoint=False)

        def rng(f):
            v = f(th)
            return [float(np.min(v)), float(np.max(v))]

        base = {"builder": self.builder, "split": self.split.strategy,
                "total_ratio": rng(self.split.total), "stage1_ratio": rng(self.split.stage1),
                "stage2_ratio": rng(self.split.stage2_of_theta1),
                "centre_distance_mm": float(self.planar.centre_distance),
                "sphere_radius_mm": float(self.bevel.sphere_radius), "shaft_angle_deg": math.degrees(pl.alpha),
                "planar_offset_mm": float(pl.planar_offset), "apex_offset_mm": float(pl.apex_offset),
                "planar_teeth": list(self.planar_teeth), "planar_module_mm": self.planar_module,
                "bevel_teeth": list(self.bevel_teeth), "bevel_module_mm": self.bevel_module,
                "teeth_cut": self.toothed is not None}
        if self.params:
            base["details"] = self.params
        return base


def _gear_stage(sm, curve, spec: DesignSpec, plane_n: float, progress: Progress) -> tuple[GearStage, list[str]]:
    from ..gears import build

    g = spec.gears
    notes: list[str] = []
    turns = 1 if g["intermediate_turns"] == "1" else g["intermediate_turns"]
    opts = build.GearTrainOptions(
        plane_n=plane_n, strategy=g["split"], weight=g["split_weight"], intermediate_turns=turns,
        apex_offset=g["apex_offset_mm"], module_min=g["module_min_mm"], pressure_angle_deg=g["pressure_angle_deg"],
        hub_radius=g["hub_radius_mm"], max_pressure_deviation_deg=g["max_pressure_deviation_deg"],
        planar_face_width=g["planar_face_width_mm"], bevel_face_width=g["bevel_face_width_mm"],
        gear_top=g["gear_top_mm"], cut_teeth=False,
    )
    with progress.ticking("split, pitch curves, tooth counts, checks"):
        d = build.gear_train_for(sm, curve, opts, source=f"design file {spec.source}")
    stage = GearStage(train=d.train, checks=tuple(d.checks), planar_teeth=tuple(d.planar_teeth),
                      planar_module=float(d.planar_module), bevel_teeth=tuple(d.bevel_teeth),
                      bevel_module=float(d.bevel_module), toothed=None,
                      builder="synthesis.gears.build.gear_train_for", params=d.parameters(), design=d)
    if g["teeth"]:
        from ..gears.teeth import cut_planar_pair

        try:
            toothed = cut_planar_pair(stage.planar, int(stage.planar_teeth[0]), module_min=g["module_min_mm"],
                                      pressure_angle_deg=g["pressure_angle_deg"])
            stage = dataclasses.replace(stage, toothed=toothed)
        except (GearError, InputError, AttributeError, ValueError) as exc:
            notes.append(f"planar teeth not cut ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); "
                         "the gear DXF/STL files hold the pitch curves only")
    return stage, notes



def run_design(source=None, out_dir="out", *, progress: bool = True, stream=None):
    """Run a design file (path, mapping, or None for the bundled seed-002 example) into ``out_dir``.

    ``kind = "spatial_2r"``: returns a :class:`DesignResult`; ``"differential_bezier"``: the result of
    :func:`synthesis.trains.design.run_design`. Progress goes to ``stream`` (stderr) when ``progress``.
    """
    kind = design_kind(source)
    with _staged_output(out_dir) as (out, tmp):
        if kind == "differential_bezier":
            try:
                from ..trains.design import run_design as trains_run
            except ImportError as exc:
                raise DesignError(f"kind = \"differential_bezier\" needs synthesis.trains.design, which is not "
                                  f"importable here ({exc}); install the trains module or use kind = "
                                  "\"spatial_2r\"") from None
            src = EXAMPLE if source is None else source
            if progress:
                print("[1/1] differential Bezier train (synthesis.trains.design.run_design) ...",
                      file=stream or sys.stderr, flush=True)
            result = trains_run(src if isinstance(src, dict) else str(src), tmp, progress=progress)
        else:
            result = _run_spatial_2r(source, out, tmp, progress=progress, stream=stream)
    return result


def _run_spatial_2r(source, out: Path, tmp: Path, *, progress: bool, stream) -> DesignResult:
    from ..motion import default_scene, evaluate, fixed_requirements, linear_law_curve, replay, tune
    from ..spatial2r import synthesize
    from ..urdf import mechanism_urdf

    t_start = time.perf_counter()
    prog = Progress(10, stream=stream, enabled=progress)
    notes: list[str] = []
    with prog.step("design file"):
        spec = load_design(source)
    with prog.step(f"synthesis of the spatial 2R mechanisms ({spec.synthesis['method']} homotopy)"):
        res = synthesize(spec.poses, seed=spec.synthesis["seed"], method=spec.synthesis["method"])
        n = len(res.mechanisms)
        k = spec.synthesis["mechanism"]
        if n == 0:
            raise DesignError("synthesis.mechanism: no real mechanism reaches these three poses; change the poses")
        if k > n:
            raise DesignError(f"synthesis.mechanism = {k} does not exist: the poses give {n} mechanism"
                              f"{'s' if n != 1 else ''}; choose 1..{n}")
        sm = res.mechanisms[k - 1]
        m = sm.mechanism
    with prog.step("plane N, displacement curve, requirements before tuning"):
        d_spec = spec.synthesis["plane_n_mm"]
        d = m.plane_n_through_tip() if d_spec == "tip" else float(d_spec)
        try:
            plane = m.plane_n(d)
        except MechanismError as exc:
            raise DesignError(f"synthesis.plane_n_mm = {_short(d_spec)}: {exc}") from None
        d_tip = m.plane_n_through_tip()
        win = spec.synthesis["plane_n_window_mm"]
        if abs(d - d_tip) > win:
            raise DesignError(f"synthesis.plane_n_mm = {d:g} puts plane N {d - d_tip:+.1f} mm from the tip at pose 1, "
                              f"outside the +-{win:g} mm window (seed 002 §4.1); give a distance in "
                              f"[{d_tip - win:.1f}, {d_tip + win:.1f}], \"tip\", or widen "
                              "synthesis.plane_n_window_mm")
        curve0 = linear_law_curve(sm.joint_angles)
        sc = spec.scene
        scene = default_scene(m.T1, pot_depth=sc["pot_depth_mm"], box_offset=sc["box_offset_mm"])
        criteria = spec.criteria()
        opts = spec.tuning_options(d)
        traj0 = replay(m, curve0, spec.motion["samples"], second_arm=spec.motion["second_arm"], root_distance=d)
        table0 = evaluate(traj0, scene, criteria)
        fixed = fixed_requirements(table0, scene, curve0)
        _refuse_unreachable(table0, spec, only=fixed, why="fixed by the key poses, so no curve can change it")
    tuning = None
    with prog.step("tuning the nine free nodes" if spec.tuning["enabled"] else "linear-law curve (tuning off)"):
        if spec.tuning["enabled"]:
            with prog.ticking(f"SLSQP, {opts.n_starts} start{'s' if opts.n_starts != 1 else ''}, "
                              f"{opts.samples} samples/turn"):
                tuning = tune(m, curve0, scene, criteria, opts)
            curve = tuning.after.curve
            if tuning.message:
                notes.append(f"tuning: {tuning.message}")
        else:
            curve = curve0
        traj = replay(m, curve, spec.motion["samples"], second_arm=spec.motion["second_arm"], root_distance=d)
        table = evaluate(traj, scene, criteria)
        if tuning is not None:
            _refuse_unreachable(table, spec, only=None, why="still failing after tuning the curve")
        else:
            _refuse_unreachable(table, spec, only=None, why="failing with the linear-law curve",
                                extra="set tuning.enabled = true")
    stage = None
    with prog.step("gear train: ratio split, pitch curves, teeth, checks" if spec.gears["enabled"] else
                   "gear train (off)"):
        if spec.gears["enabled"]:
            try:
                stage, gnotes = _gear_stage(sm, curve, spec, d, prog)
            except GearError as exc:
                raise DesignError(f"gears: {exc}; change the [gears] options (split, apex_offset_mm, "
                                  "gear_top_mm, module_min_mm)") from None
            notes += gnotes
    files: list[Path] = []
    fig_files: dict[str, list[str]] = {}
    with prog.step("figures (matplotlib)"):
        from ..viz.figures import design_figures, save_figure

        if tuning is not None:
            trajs, before = [("linear law (before tuning)", traj0), ("tuned", traj)], curve0
        else:
            trajs, before = traj, None
        figs = design_figures(trajs, curve, before=before, scene=scene, split=stage.split if stage else None,
                              train=stage.train if stage else None)
        if stage is not None:
            from ..viz import gear_figures as gf

            if stage.toothed is not None:
                figs["gear_planar_teeth"] = gf.plot_planar_pair(stage.toothed)
            figs["gear_nonconical_3d"] = gf.plot_spherical_pair(stage.bevel)
            if stage.design is not None and hasattr(gf, "plot_gear_box"):
                figs["gear_box"] = gf.plot_gear_box(stage.design)
                figs["gear_train_vs_curve"] = gf.plot_train_vs_curve(stage.design)
        for stem, fig in prog.bar(figs.items(), "figures", total=len(figs)):
            paths = save_figure(fig, tmp / stem, spec.output["figures"])
            fig_files[stem] = [p.name for p in paths]
            files += paths
    with prog.step("meshcat scene (static HTML, animated)" if spec.output["scene"] else "meshcat scene (off)"):
        if spec.output["scene"]:
            from ..viz.scene import build_scene

            sc3 = build_scene(m, curve, plane_n=d, key_poses=spec.poses, scene=scene, ground_y=sc["ground_y_mm"],
                              train=stage.train if stage else None, frames=sc["frames"], fps=sc["fps"],
                              samples=spec.motion["samples"])
            files.append(sc3.save_html(tmp / "scene.html"))
    with prog.step("URDF and gear files (CSV, DXF, STL)"):
        if spec.output["urdf"]:
            text = mechanism_urdf(m, d, name="wpst_design",
                                  note=f"exported by: synthesis design {spec.source}, mechanism {k}, plane-n {d!r}")
            files.append(_write_text(tmp / "mechanism.urdf", text))
        if stage is not None:
            files += _write_gear_files(tmp, stage, spec.gears)
    repro: list[dict] = []
    with prog.step("reproduction of seed 002" if spec.compare_with == "seed002" else "reproduction (not asked)"):
        if spec.compare_with == "seed002":
            repro = seed002_reproduction(res, index=k - 1, tuning=tuning, stage=stage)
    with prog.step("result.json and report.html"):
        result = DesignResult(spec=spec, synthesis=res, index=k - 1, plane_n=d, plane=plane, scene=scene,
                              criteria=criteria, curve_before=curve0, curve=curve, table_before=table0, table=table,
                              fixed=tuple(fixed), tuning=tuning, gears=stage, trajectory=traj,
                              reproduction=tuple(repro), out_dir=out,
                              files=tuple(out / Path(f).name for f in files) + (out / "result.json",
                                                                                out / "report.html"),
                              notes=tuple(notes),
                              timings=dict(prog.timings), elapsed_s=time.perf_counter() - t_start)
        doc = result.as_dict()
        _write_text(tmp / "result.json", json.dumps(doc, indent=2) + "\n")
        from ..viz.report import report_html

        _write_text(tmp / "report.html", report_html(doc, fig_files))
    return result


def _refuse_unreachable(table, spec: DesignSpec, *, only, why: str, extra: str = "") -> None:
    """DesignError for the failing requirements (of ``only``, or all) that are not waived.

    The message names first the requirement whose bound the design file changed from its
    default (the likely cause; else the one furthest from its bound), then lists the others.
    """
    waived = set(spec.requirements["waive"])
    failing = [r for r in table.rows
               if not r.passed and r.name not in waived and (only is None or r.name in only)]
    if not failing:
        return

    def key_value(r):
        key = REQUIREMENT_KEYS[r.name][0]
        sec, kname = key.split(".")
        value = (spec.scene if sec == "scene" else spec.requirements)[kname]
        return key, value, value != SCHEMA[sec][kname].default

    failing.sort(key=lambda r: (not key_value(r)[2], r.normalized_margin))
    r = failing[0]
    key, current, _ = key_value(r)
    fix = REQUIREMENT_KEYS[r.name][1]
    d = r.as_dict()
    also = ""
    if len(failing) > 1:
        also = " (also failing: " + ", ".join(f"{x.name} [{key_value(x)[0]}]" for x in failing[1:]) + ")"
    raise DesignError(
        f"{key} = {_short(current)}: {r.name} is {d['value']:.4g} {r.unit} (bound {d['bound']}), {why}; "
        + (f"{extra}, " if extra else "")
        + f"{fix}, add \"{r.name}\" to requirements.waive, or change the key poses{also}")
