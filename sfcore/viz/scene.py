"""The meshcat scene: the arm from its URDF visuals, the path, singular-vector glyphs along it,
the ball with its hit radius, Monte Carlo loci, and an animation with meshcat's play controls.

Only this module imports meshcat. ``ArmScene.static_html()`` exports one self-contained HTML file
(meshcat's ``static_html``) that opens in any browser or inline in a notebook.
"""

from __future__ import annotations

import contextlib
import html
import io
from collections.abc import Sequence
from pathlib import Path

import meshcat
import meshcat.geometry as g
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from pinocchio.visualize import MeshcatVisualizer

from ..arguments import as_vector, real_number
from ..controllability import output_controllability_along
from ..exceptions import SfcoreError
from ..model import Arm
from ..simulation import Rollouts
from ..trajectory import Trajectory
from .figures import COLORS

ROOT = "sfcore"


def _hex(color: str) -> int:
    return int(color.lstrip("#"), 16)


def _line_segments(starts: np.ndarray, ends: np.ndarray) -> g.PointsGeometry:
    points = np.empty((2 * len(starts), 3))
    points[0::2], points[1::2] = starts, ends
    return g.PointsGeometry(points.T.astype(np.float32))


class ArmScene:
    """A meshcat scene of one arm.

    Args:
        arm: The arm; its URDF visuals are loaded with Pinocchio (``package://`` URIs resolved
            through example-robot-data and the URDF's folders), off-chain joints locked as in the arm.
        visualizer: An existing ``meshcat.Visualizer``; default: start a local meshcat server.
    """

    def __init__(self, arm: Arm, visualizer: meshcat.Visualizer | None = None):
        if arm.urdf_path is None:
            raise SfcoreError("the arm has no URDF file to take visuals from")
        self.arm = arm
        if visualizer is None:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
                visualizer = meshcat.Visualizer()
        self.vis = visualizer
        self.vis[ROOT].delete()
        self.vis["/Grid"].set_property("visible", False)  # the arm's own scale is ~0.1-1 m
        self.vis["/Axes"].set_property("visible", False)  # world axes would cross the task
        self.legend_entries: list[tuple[str, str]] = []
        self._legend_place: tuple[Sequence[float], float] = ((0.0, -0.15, 0.0), 0.2)
        full_visual = _visual_model(arm)
        if arm.locked_joints:
            _, (self.visual_model,) = pin.buildReducedModel(arm.full_model, [full_visual], arm.locked_joints,
                                                            arm.reference_q)
        else:
            self.visual_model = full_visual
        self.visual_data = self.visual_model.createData()
        self._viz = MeshcatVisualizer(arm.model, self.visual_model, self.visual_model)
        self._viz.initViewer(viewer=self.vis)
        self._viz.loadViewerModel(rootNodeName=f"{ROOT}/arm")
        self.display(arm.q_home)

    # ------------------------------------------------------------------------- content
    def display(self, q: np.ndarray) -> None:
        """Show the arm at posture ``q`` (shape ``(n,)``, plain angles)."""
        self._viz.display(self.arm.pin_q(self.arm.check_q(q)))

    def _node_transforms(self, q: np.ndarray) -> dict[str, np.ndarray]:
        data = self.arm.model.createData()
        pin.forwardKinematics(self.arm.model, data, self.arm.pin_q(q))
        pin.updateGeometryPlacements(self.arm.model, data, self.visual_model, self.visual_data)
        out = {}
        for i, obj in enumerate(self.visual_model.geometryObjects):
            transform = self.visual_data.oMg[i].homogeneous @ np.diag(np.append(obj.meshScale, 1.0))
            out[self._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)] = transform
        return out

    def add_path(self, trajectory: Trajectory, name: str = "path", color: str = COLORS["path"]) -> None:
        """The nominal end-point path as a line, drawn above the glyphs and the loci (three.js
        draws transparent objects after opaque ones; without the depth test nothing hides it).
        """
        points = self.arm.world_position_batch(trajectory.q)
        material = g.LineBasicMaterial(color=_hex(color), linewidth=3, transparent=True, opacity=1.0, depthTest=False)
        self.vis[f"{ROOT}/{name}"].set_object(g.Line(g.PointsGeometry(points.T.astype(np.float32)), material))

    def add_singular_glyphs(self, trajectory: Trajectory, count: int = 16, length: float | None = None,
                            ellipses: bool = True, until: float | None = None) -> None:
        """Singular-vector glyphs at ``count`` samples along the path.

        Each glyph is a segment through the end point along ±u_N1 with half-length proportional
        to σ_N1 (``length`` [m] for the largest σ_N1 on the path; default 8 % of the path's
        extent); with ``ellipses``, the image of the unit ball under N (all singular values) is
        drawn too: an ellipse in the output plane for a planar arm, an ellipsoid for a 3-D arm.
        """
        end = trajectory.duration if until is None else until
        idx = trajectory.index_at(np.linspace(0.0, end, count))
        path = output_controllability_along(self.arm, trajectory.q[idx])
        centres = self.arm.world_position_batch(trajectory.q[idx])
        extent = np.ptp(self.arm.world_position_batch(trajectory.q), axis=0).max()
        length = length if length is not None else 0.08 * max(extent, 0.05)
        scale = length / path.sigma1.max()
        half = self.arm.embed(path.u1) * (scale * path.sigma1)[:, None]
        self.vis[f"{ROOT}/glyphs/u1"].set_object(g.LineSegments(
            _line_segments(centres - half, centres + half),
            g.LineBasicMaterial(color=_hex(COLORS["glyph"]), linewidth=4)))
        if not ellipses:
            return
        for k in range(len(idx)):
            axes = self.arm.embed(path.U[k].T).T * (scale * path.S[k])  # columns: scaled singular vectors
            self._ellipse(f"{ROOT}/glyphs/ellipse_{k:02d}", centres[k], axes, COLORS["glyph"])

    def _ellipse(self, node: str, centre: np.ndarray, axes: np.ndarray, color: str) -> None:
        """An ellipse (planar arm) or ellipsoid (3-D arm) with semi-axes the columns of ``axes`` (3, m)."""
        if self.arm.m == 2:
            angle = np.linspace(0, 2 * np.pi, 61)
            ring = centre + np.cos(angle)[:, None] * axes[:, 0] + np.sin(angle)[:, None] * axes[:, 1]
            self.vis[node].set_object(g.Line(g.PointsGeometry(ring.T.astype(np.float32)),
                                             g.LineBasicMaterial(color=_hex(color), linewidth=2)))
        else:
            self.vis[node].set_object(g.Sphere(1.0), g.MeshLambertMaterial(color=_hex(color), opacity=0.3,
                                                                           transparent=True))
            transform = np.eye(4)
            transform[:3, :3] = axes + 1e-9 * np.eye(3)  # a flat ellipsoid must stay invertible
            transform[:3, 3] = centre
            self.vis[node].set_transform(transform)

    def add_error_ellipses(self, trajectory: Trajectory, covariance: np.ndarray, times: Sequence[float] | np.ndarray,
                           n_sigma: float = 2.0, color: str = COLORS["prediction"]) -> None:
        """Predicted error ellipses (planar arms) or ellipsoids (3-D) at the given times; they join
        the legend.

        Args:
            trajectory: The nominal motion.
            covariance: End-point covariance at every sample, shape ``(T, m, m)`` [m^2].
            times: Where to draw them [s].
            n_sigma: Size in standard deviations.
            color: Their colour.
        """
        for k in trajectory.index_at(np.asarray(times)):
            eigval, eigvec = np.linalg.eigh(covariance[k])
            axes = self.arm.embed(eigvec.T).T * (n_sigma * np.sqrt(np.maximum(eigval, 0.0)))
            centre = self.arm.world_position_batch(trajectory.q[k:k + 1])[0]
            self._ellipse(f"{ROOT}/prediction/{k:05d}", centre, axes, color)
        entry = (f"predicted error, {n_sigma:g} σ", color)
        if entry not in self.legend_entries:
            self.add_legend([*self.legend_entries, entry], *self._legend_place)

    def add_ball(self, target: np.ndarray, radius: float, ball_radius: float | None = None) -> None:
        """The ball at ``target`` (output coordinates [m]) and the sphere of the hit radius."""
        centre = self.arm.embed(np.asarray(target, dtype=float))
        if ball_radius:
            ball = g.MeshLambertMaterial(color=_hex(COLORS["ball"]))
            self.vis[f"{ROOT}/ball/ball"].set_object(g.Sphere(ball_radius), ball)
            self.vis[f"{ROOT}/ball/ball"].set_transform(tf.translation_matrix(centre))
        self.vis[f"{ROOT}/ball/hit_radius"].set_object(
            g.Sphere(radius), g.MeshLambertMaterial(color=_hex(COLORS["ball"]), opacity=0.25, transparent=True))
        self.vis[f"{ROOT}/ball/hit_radius"].set_transform(tf.translation_matrix(centre))

    def add_loci(self, rollouts: Rollouts, max_trials: int = 40) -> None:
        """Monte Carlo end-point loci, one thin line per trial."""
        for trial in range(min(max_trials, rollouts.trials)):
            points = self.arm.embed(rollouts.p[trial, ::2])
            self.vis[f"{ROOT}/loci/{trial:03d}"].set_object(
                g.Line(g.PointsGeometry(points.T.astype(np.float32)),
                       g.LineBasicMaterial(color=_hex(COLORS["loci"]), opacity=0.35, transparent=True)))

    def add_legend(self, entries: Sequence[tuple[str, str]], position: Sequence[float] = (0.0, -0.15, 0.0),
                   width: float = 0.2) -> None:
        """A legend drawn by matplotlib onto a plane in the scene: (label, colour) pairs; the
        exported page (`static_html`) also carries it as a fixed HTML overlay, readable
        whatever the camera.
        """
        self.legend_entries = list(entries)
        self._legend_place = (tuple(position), width)
        import matplotlib.pyplot as plt
        from matplotlib.lines import Line2D

        fig = plt.figure(figsize=(3.4, 0.28 * len(entries) + 0.2), dpi=150)
        fig.legend(handles=[Line2D([], [], color=c, lw=3, label=label) for label, c in entries],
                   loc="center", frameon=False, fontsize=9)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", transparent=False, facecolor="white")
        plt.close(fig)
        height = width * fig.get_figheight() / fig.get_figwidth()
        material = g.MeshBasicMaterial(map=g.ImageTexture(image=g.PngImage(buffer.getvalue())))
        self.vis[f"{ROOT}/legend"].set_object(g.Box([width, height, 1e-4]), material)  # a flat card
        # Face the default oblique camera of look_at: turn the card's up towards +x -y... away from
        # the camera, and tilt it up so that it reads like a sign.
        facing = tf.rotation_matrix(np.pi / 4, [0, 0, 1]) @ tf.rotation_matrix(np.radians(55), [1, 0, 0])
        self.vis[f"{ROOT}/legend"].set_transform(tf.translation_matrix(position) @ facing)

    def look_at(self, centre: Sequence[float], distance: float, from_above: bool = True) -> None:
        """Aim meshcat's default camera at ``centre`` [m] from ``distance`` [m]; from above suits
        planar arms, an oblique view 3-D arms.
        """
        self.vis["/Cameras/default"].set_transform(tf.translation_matrix(np.asarray(centre, dtype=float)))
        # The camera's own frame is three.js's, y up: (x, y, z) here is (x, z, -y) in the world.
        offset = [0.0, distance, 0.05 * distance] if from_above else [0.7 * distance, 0.5 * distance, 0.7 * distance]
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", offset)

    def animate(self, trajectory: Trajectory, fps: int = 30, slowdown: float = 4.0) -> None:
        """An animation of the motion, ``slowdown`` times slower than real time, with play controls."""
        animation = Animation(default_framerate=fps)
        times = np.arange(0.0, trajectory.duration * slowdown + 1e-9, 1.0 / fps) / slowdown
        for frame, k in enumerate(trajectory.index_at(np.minimum(times, trajectory.duration))):
            with animation.at_frame(self.vis, frame) as f:
                for node, transform in self._node_transforms(trajectory.q[k]).items():
                    f[node].set_transform(transform)
        self.vis.set_animation(animation, play=False)

    # ------------------------------------------------------------------------- export
    def static_html(self) -> str:
        """One self-contained HTML page of the scene (meshcat's ``static_html``), with the legend
        as an HTML overlay in the top-left corner.
        """
        if not self.legend_entries:
            return self.vis.static_html()
        # the page has the legend as an overlay, readable at any width: the 3-D card would be a
        # second copy, cut off by the frame at some widths, so it is hidden in the export
        self.vis[f"{ROOT}/legend"].set_property("visible", False)
        try:
            page = self.vis.static_html()
        finally:
            self.vis[f"{ROOT}/legend"].set_property("visible", True)
        items = "".join(
            f'<div style="margin:3px 0"><span style="display:inline-block;width:26px;height:8px;'
            f'background:{colour};margin-right:8px;vertical-align:middle"></span>{html.escape(label)}</div>'
            for label, colour in self.legend_entries)
        overlay = (f'<div id="sfcore-legend" style="position:fixed;top:12px;left:12px;z-index:10;'
                   f'background:rgba(255,255,255,0.92);padding:8px 12px;border:1px solid #999;'
                   f'font:15px sans-serif;color:#111">{items}</div>')
        return page.replace("</body>", overlay + "</body>", 1) if "</body>" in page else page + overlay

    def save_html(self, path: str | Path) -> Path:
        """Write `static_html` to ``path``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.static_html())
        return path

    def _repr_html_(self) -> str:
        """Inline display in Jupyter: the static page in an iframe (works without a server)."""
        page = html.escape(self.static_html())
        return f'<iframe srcdoc="{page}" style="width: 100%; height: 480px; border: none"></iframe>'

    @property
    def url(self) -> str:
        """The live viewer's address (open it in a browser while the scene is alive)."""
        return str(self.vis.url())

    def close(self) -> None:
        """Stop the meshcat server this scene started (meshcat 0.3 has no close of its own)."""
        proc = getattr(self.vis.window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)


def _visual_model(arm: Arm) -> pin.GeometryModel:
    """The arm's visual geometry; visuals whose mesh file cannot be found are left out, with a
    warning naming them (the arm itself loads without them, so the scene should too).
    """
    dirs = [str(p) for p in arm.package_dirs]
    urdf = Path(str(arm.urdf_path))
    try:
        return pin.buildGeomFromUrdf(arm.full_model, str(urdf), pin.GeometryType.VISUAL, package_dirs=dirs)
    except ValueError:
        pass
    import tempfile
    import warnings
    import xml.etree.ElementTree as ET

    from ..exceptions import SfcoreError, SfcoreWarning
    from ..robots import resolve_uri

    root = ET.parse(urdf).getroot()
    missing = []
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            try:
                found = resolve_uri(mesh.get("filename", ""), urdf).exists()
            except SfcoreError:
                found = False
            if not found:
                missing.append(f"{link.get('name')}: {mesh.get('filename')}")
                link.remove(visual)
    warnings.warn(f"{urdf}: {len(missing)} visual mesh(es) not found, drawn without them: "
                  + "; ".join(missing[:5]) + (" ..." if len(missing) > 5 else ""), SfcoreWarning, stacklevel=3)
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", dir=urdf.parent, delete=True) as copy:
        copy.write(ET.tostring(root, encoding="unicode"))
        copy.flush()
        return pin.buildGeomFromUrdf(arm.full_model, copy.name, pin.GeometryType.VISUAL, package_dirs=dirs)


def scene_for(arm: Arm, trajectory: Trajectory, rollouts: Rollouts | None = None, target: np.ndarray | None = None,
              radius: float | None = None, ball_radius: float | None = 0.005, glyphs: int = 16,
              visualizer: meshcat.Visualizer | None = None) -> ArmScene:
    """A complete scene of one motion: arm, path, glyphs, ball, loci, legend and animation.

    ``target`` is the ball's centre, shape ``(m,)`` [m], and ``radius`` the hit radius [m].
    """
    target = None if target is None else as_vector(target, "target", arm.m)  # checked before the scene opens
    radius = None if radius is None else real_number(radius, "radius", positive=True)
    scene = ArmScene(arm, visualizer)
    scene.display(trajectory.q[0])
    scene.add_path(trajectory)
    until = trajectory.hit_time
    scene.add_singular_glyphs(trajectory, count=glyphs, until=until)
    entries = [("end-point path", COLORS["path"]), ("singular vector u_N1 (length ∝ σ_N1)", COLORS["glyph"])]
    if target is not None and radius is not None:
        scene.add_ball(target, radius, ball_radius)
        entries.append(("ball and hit radius", COLORS["ball"]))
    if rollouts is not None:
        scene.add_loci(rollouts)
        entries.append(("Monte Carlo loci", COLORS["loci"]))
    reach = np.linalg.norm(arm.world_position_batch(trajectory.q), axis=1).max()
    scene.add_legend(entries, position=(-0.1 * reach, -0.6 * reach, 0.0), width=0.8 * reach)
    # Frame the task, the path and the ball: the camera aims at their bounding box's centre from
    # about 1.2 times its largest side, so that the box fills about half of the view's width.
    points = arm.world_position_batch(trajectory.q)
    if target is not None:
        ball = points.mean(axis=0)
        ball[list(arm.axes_index)] = np.asarray(target, dtype=float)
        points = np.vstack([points, ball])
    low, high = points.min(axis=0), points.max(axis=0)
    extent = max(float(np.max(high - low)), 4 * (radius or 0.0), 0.05)
    # meshcat's page orbits its camera about the world origin, so the scene moves instead: the
    # task's centre is put at the origin, and the camera placed 1.1 * extent away along the oblique
    scene.vis[ROOT].set_transform(tf.translation_matrix(-0.5 * (low + high)))
    scene.look_at((0.0, 0.0, 0.0), distance=1.1 * extent, from_above=False)
    scene.animate(trajectory)
    return scene
