"""A meshcat scene of the train with its animation, written as a static HTML file.

Built with meshcat's own ``Visualizer``, geometry and animation objects, on a
window that keeps the scene in memory instead of talking to a ZeroMQ server
(:class:`StaticWindow`); ``Visualizer.static_html()`` then returns the page, with
meshcat's viewer script inlined, exactly as the server would.

Scene (units: metres, as three.js expects; the train's plane is x-y, +z towards
the viewer): the seven gears (their toothed outlines when the teeth are cut, else the
pitch curves, as plates), the carrier line, both arms as boxes from the planet centre
to the tip, both relative trajectories (arm I's in magenta, #ff00ff, the colour seed
002's scene gives its trajectory and uses nowhere else), and an animation of one carrier
turn in which every gear turns about its own axis on the turning carrier.
"""
from __future__ import annotations

import base64
import math
from pathlib import Path

import numpy as np

from .export import GEAR_NAMES, gear_poses, write_text_atomic
from .kinematics import ArmParameters, Train, train_motion

MM = 1e-3
#: Arm I's tip trajectory: magenta, as in seed 002's scene (tests/test_browser.py looks for it).
TRAJECTORY = 0xFF00FF
COLOURS = {"sun": 0xC0392B, "I": 0x2980B9, "II": 0x27AE60, "planet_I": 0x8E44AD,
           "III": 0x2980B9, "IV": 0x27AE60, "planet_II": 0x8E44AD}


class StaticWindow:
    """Stands in for meshcat's ``ViewerWindow``: records commands, builds the static page."""

    def __init__(self):
        self.commands: list[tuple[str, str, bytes]] = []
        self.data: list[dict] = []           # the same commands as meshcat's dicts (for tests and tools)

    def send(self, command):
        import umsgpack

        data = command.lower()
        self.data.append(data)
        self.commands.append((data["type"], data.get("path", ""), umsgpack.packb(data)))

    def get_scene(self) -> str:
        import meshcat

        # the viewer script the meshcat server inlines (meshcat/servers/zmqserver.py, VIEWER_ROOT)
        script = Path(meshcat.__file__).with_name("viewer").joinpath("dist", "main.min.js").read_text(encoding="utf-8")
        calls = "".join(
            'fetch("data:application/octet-binary;base64,{}").then(r => r.arrayBuffer())'
            ".then(b => viewer.handle_command_bytearray(new Uint8Array(b)));\n".format(
                base64.b64encode(blob).decode("ascii"))
            for _, _, blob in self.commands)
        return ("<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>differential Bezier train</title></head>"
                "<body><div id=\"meshcat-pane\"></div><script>" + script + "</script><script>"
                "var viewer = new MeshCat.Viewer(document.getElementById(\"meshcat-pane\"));\n" + calls +
                "</script><style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}"
                "</style></body></html>\n")


def _solid(outline_mm: np.ndarray, thickness_mm: float, z_mm: float):
    """A plate over a toothed outline (Shapely's constrained triangulation, as the STL files)."""
    import meshcat.geometry as g
    from shapely.geometry import Polygon

    from ..gears.export import extrude_polygon

    mesh = extrude_polygon(Polygon(outline_mm), thickness_mm)
    v = np.asarray(mesh.vertices, dtype=float) * MM
    v[:, 2] += z_mm * MM
    return g.TriangularMeshGeometry(v, np.asarray(mesh.faces, dtype=np.uint32))


def _plate(points_mm: np.ndarray, thickness_mm: float, z_mm: float):
    """A thin prism over a closed polygon (fan triangulation from the centroid; star-shaped curves)."""
    import meshcat.geometry as g

    p = np.asarray(points_mm, dtype=float) * MM
    n = len(p)
    c = p.mean(axis=0)
    z0, z1 = z_mm * MM, (z_mm + thickness_mm) * MM
    verts = np.vstack([np.column_stack([p, np.full(n, z0)]), np.column_stack([p, np.full(n, z1)]),
                       [[c[0], c[1], z0], [c[0], c[1], z1]]])
    bc, tc = 2 * n, 2 * n + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [[bc, j, i], [tc, n + i, n + j], [i, j, n + j], [i, n + j, n + i]]
    return g.TriangularMeshGeometry(verts, np.asarray(faces, dtype=np.uint32))


def _tf(centre_mm, angle, z_mm: float = 0.0) -> np.ndarray:
    import meshcat.transformations as tf

    T = tf.rotation_matrix(angle, [0, 0, 1])
    T[:3, 3] = [centre_mm[0] * MM, centre_mm[1] * MM, z_mm * MM]
    return T


def build_scene(train: Train, arm: ArmParameters, *, frames: int = 120, fps: int = 30, cut=None):
    """The meshcat ``Visualizer`` (on a :class:`StaticWindow`) with the train and its animation;
    ``cut``: gears 1-4 with teeth (:func:`synthesis.trains.export.cut_train`), drawn instead of the pitch curves."""
    import warnings

    with warnings.catch_warnings():        # meshcat imports its ZeroMQ server module (pyzmq deprecation)
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
    import meshcat.geometry as g
    from meshcat.animation import Animation

    vis = meshcat.Visualizer(window=StaticWindow())
    base = (0, 1, 2, 3, 1, 2, 3)
    layer = {"sun": 0.0, "I": 0.0, "II": 6.0, "planet_I": 0.0, "III": 0.0, "IV": 6.0, "planet_II": 0.0}
    solids = [_solid(c.outline, 4.0, 0.0) for c in cut] if cut is not None else None
    for name, b in zip(GEAR_NAMES, base):
        if solids is not None:
            geom = _solid(cut[b].outline, 4.0, layer[name]) if layer[name] else solids[b]
        else:
            geom = _plate(train.gears[b].points(512), 4.0, layer[name])
        vis["train"][name].set_object(geom, g.MeshLambertMaterial(color=COLOURS[name], opacity=0.85,
                                                                  transparent=True))
    reach = float(train.centre_offsets[3])
    vis["train"]["carrier"].set_object(g.Box([2 * reach * MM, 6 * MM, 2 * MM]),
                                       g.MeshLambertMaterial(color=0x7F8C8D, opacity=0.5, transparent=True))
    for k in (1, 2):
        vis["train"][f"arm_{k}"].set_object(g.Box([arm.S * MM, 8 * MM, 8 * MM]),
                                            g.MeshLambertMaterial(color=0xE67E22))
    mo = train_motion(train, arm, n=721)
    for k, a in ((1, mo.arm1), (2, mo.arm2)):
        pts = np.column_stack([a.J * MM, np.full(len(a.J), 12 * MM)]).T.astype(np.float32)
        vis["trajectory"][f"J{k}"].set_object(g.Line(g.PointsGeometry(pts),
                                                     g.LineBasicMaterial(color=TRAJECTORY if k == 1 else 0x555555)))
        if k == 1:      # a thin tube as well: WebGL draws lines one pixel wide
            from ..viz.scene import tube_mesh

            verts, faces = tube_mesh(np.column_stack([a.J * MM, np.full(len(a.J), 12 * MM)])[::4], 2.0 * MM,
                                     closed=True)
            vis["trajectory"]["J1_tube"].set_object(g.TriangularMeshGeometry(verts, faces),
                                                    g.MeshBasicMaterial(color=TRAJECTORY))
    anim = Animation(default_framerate=fps)
    psi = np.linspace(0.0, 2 * math.pi, frames + 1)
    rel_mo = train_motion(train, arm, psi)
    for f, x in enumerate(psi):
        poses = gear_poses(train, arm, float(x))
        with anim.at_frame(vis, f) as frame:
            for name in GEAR_NAMES:
                c, ang = poses[name]
                frame["train"][name].set_transform(_tf(c, ang))
            frame["train"]["carrier"].set_transform(_tf((0.0, 0.0), arm.phi_H0 - x, -3.0))
            for k, a in ((1, rel_mo.arm1), (2, rel_mo.arm2)):
                mid = a.centres[3][f] + 0.5 * arm.S * np.array([math.cos(a.beta[f]), math.sin(a.beta[f])])
                frame["train"][f"arm_{k}"].set_transform(_tf(mid, float(a.beta[f]), 12.0))
    vis.set_animation(anim, play=True, repetitions=0)
    # the train's plane upright, as the paper draws it: (x, y) -> meshcat's (x, z), +z towards the camera
    import meshcat.transformations as tf

    upright = tf.rotation_matrix(0.5 * math.pi, [1, 0, 0])
    vis["train"].set_transform(upright)
    vis["trajectory"].set_transform(upright)
    vis["/Grid"].set_property("visible", False)       # meshcat's ground grid and axes would cut through it
    vis["/Axes"].set_property("visible", False)
    J = np.vstack([mo.arm1.J, mo.arm2.J]) * MM
    extent = float(np.max(np.ptp(J, axis=0)))
    dist = max(0.4, 1.2 * extent / math.tan(math.radians(75.0) / 2.0))
    eye = dist * np.array([0.2, -0.95, 0.15]) / np.linalg.norm([0.2, -0.95, 0.15])
    # meshcat's camera lives in the frame "/Cameras/default/rotated" (y up): (x, y, z)_zup -> (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    return vis


def write_scene_html(path, train: Train, arm: ArmParameters, *, frames: int = 120, cut=None) -> Path:
    """The static meshcat page of the animated train, written atomically."""
    vis = build_scene(train, arm, frames=frames, cut=cut)
    return write_text_atomic(path, vis.static_html())


__all__ = ["StaticWindow", "build_scene", "write_scene_html"]
