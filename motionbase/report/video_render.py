"""Drawing a SCENE off-screen with matplotlib, for the video export (:mod:`motionbase.report.video`).

:class:`SceneRenderer` builds one figure for a scene and moves its artists to
frame ``k`` in place (``set_segments``, ``set_verts``, ``set_position``); the
parts that never move are drawn once and restored each frame (blitting), so a
frame costs drawing only what moves.  What is drawn, and how the cameras are
defined, is the report page's (``scene3d.js``): the scene's fills, lines,
markers and labels, each body moved by its pose; the actuators coloured by
stroke use (:func:`motionbase.report.plotly_figures.use_colour`) with a mark
where their stroke starts and ends; the actuator numbers last, with a white
halo; a floor grid; the time; an axis triad (x forward, y right, z down);
stroke-use bars per channel; and, with the vehicle's attitude, a small
artificial horizon.

The projection is a pinhole one in NumPy (matplotlib's 3D axes can neither take
a camera position nor draw fast): an orbit camera looks at ``scene["target"]``
from its preset's ``direction`` with its ``up``, at the distance that fits every
point drawn in any frame; the pilot camera rides on its body, looking
:data:`PILOT_LOOK_DOWN_DEG` below its forward axis; the near plane is clipped.

This module is at the top layer (it imports the report's colour scale).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from matplotlib import patheffects
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import to_rgba
from matplotlib.patches import Circle, Polygon, Rectangle
from scipy.spatial.transform import Rotation

from motionbase.errors import ConfigError
from motionbase.report.figures import new_figure
from motionbase.report.plotly_figures import use_colour
from motionbase.report.scene import decode_typed

__all__ = [
    "DPI",
    "Camera",
    "SceneRenderer",
    "clip_polygon",
    "clip_polyline",
    "css_rgba",
    "magnified",
    "orbit_camera",
    "pilot_camera",
]

# The lenses and the fit are scene3d.js's (the report page's renderer), so that a video looks like the page.
ORBIT_FOV_DEG = 30.0  # field of view across the picture's shorter side: a narrow lens, little distortion
PILOT_FOV_DEG = 84.0  # a wide lens from the pilot's eye, as in a cockpit
PILOT_LOOK_DOWN_DEG = 35.0  # below the horizon: the platform and the base ahead are in view, and the floor
FIT_MARGIN = 0.85  # everything drawn fills at most this share of the picture
NEAR_M = 0.02  # near clipping plane, m in front of the eye
REFERENCE_HEIGHT = 720  # the scene's widths (px) are for a picture this high; others scale
DPI = 100

BACKGROUND = "#f7f8fa"
TEXT = "#1f2933"
STROKE_MARK = "#111111"
GHOST = (0.35, 0.38, 0.42, 0.55)
TRIAD = (("x forward", "#c0392b"), ("y right", "#1e8449"), ("z down", "#1f5fa8"))
SKY, GROUND = "#5b9bd5", "#a0703c"
FLOOR = (0.36, 0.39, 0.44, 0.35)
HORIZON_SCALE_DEG = 40.0  # pitch at the rim of the artificial horizon


# ----------------------------------------------------------------------------- colours


def css_rgba(colour: str) -> tuple[float, float, float, float]:
    """A CSS colour (``#rgb``, ``#rrggbb``, ``rgb()``, ``rgba()``, a name) as matplotlib's RGBA in 0..1.

    Examples
    --------
    >>> css_rgba("rgba(255,0,0,0.5)")
    (1.0, 0.0, 0.0, 0.5)
    """
    m = re.fullmatch(r"\s*rgba?\(([^)]*)\)\s*", colour)
    if m is None:
        return to_rgba(colour)
    parts = [float(v) for v in m.group(1).replace("/", ",").replace(" ", ",").split(",") if v]
    r, g, b = (min(max(v / 255.0, 0.0), 1.0) for v in parts[:3])
    return (r, g, b, parts[3] if len(parts) > 3 else 1.0)


# ----------------------------------------------------------------------------- camera and projection


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: ``eye`` and an orthonormal ``right``, ``up``, ``forward`` in {B}; focal length in px."""

    eye: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    focal_px: float
    centre: tuple[float, float]

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Points (..., 3) in {B} → camera coordinates (right, up, depth)."""
        d = np.asarray(points, dtype=float) - self.eye
        return np.stack([d @ self.right, d @ self.up, d @ self.forward], axis=-1)

    def to_pixels(self, cam: np.ndarray) -> np.ndarray:
        """Camera coordinates (..., 3) with depth > 0 → pixels (..., 2), y up (matplotlib's axes)."""
        z = cam[..., 2:3]
        return np.asarray(self.centre) + self.focal_px * cam[..., :2] / z


def _basis(forward: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right, up, forward unit vectors: ``up`` made orthogonal to ``forward``; right = forward × up."""
    f = np.asarray(forward, dtype=float)
    f = f / np.linalg.norm(f)
    u = np.asarray(up, dtype=float)
    u = u - (u @ f) * f
    if np.linalg.norm(u) < 1e-9:  # up along the view: any perpendicular will do
        u = np.cross(f, [1.0, 0.0, 0.0] if abs(f[0]) < 0.9 else [0.0, 1.0, 0.0])
    u = u / np.linalg.norm(u)
    # {B} is right-handed (x forward × y right = z down), so forward × up points to the picture's right.
    return np.cross(f, u), u, f


def _focal(fov_deg: float, size: tuple[int, int]) -> float:
    return 0.5 * min(size) / np.tan(np.radians(fov_deg) / 2)


def orbit_camera(preset: dict, target: np.ndarray, points: np.ndarray, size: tuple[int, int]) -> Camera:
    """The orbit camera of a preset: looking at ``target`` from ``direction``, as close as fits ``points``.

    For every point, with camera coordinates (x, y, z) relative to the target,
    the distance ``d`` must satisfy ``|x| ≤ tan(fov_x / 2) · m · (d + z)`` (and
    likewise for y); the smallest such ``d`` frames everything drawn.
    """
    width, height = size
    right, up, forward = _basis(-np.asarray(preset["direction"], dtype=float), preset["up"])
    focal = _focal(ORBIT_FOV_DEG, size)
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - target
    x, y, z = rel @ right, rel @ up, rel @ forward
    tx, ty = FIT_MARGIN * 0.5 * width / focal, FIT_MARGIN * 0.5 * height / focal
    need = np.maximum(np.abs(x) / tx - z, np.abs(y) / ty - z)
    distance = max(float(need.max(initial=0.0)), float(np.max(-z, initial=0.0)) + 10 * NEAR_M, 0.1)
    return Camera(target - distance * forward, right, up, forward, focal, (width / 2, height / 2))


def pilot_camera(preset: dict, rotation: np.ndarray, position: np.ndarray, size: tuple[int, int]) -> Camera:
    """The pilot's-eye camera: ``eye``, ``forward`` and ``up`` given in its body's frame, moved by the body's pose."""
    width, height = size
    eye = rotation @ np.asarray(preset["eye"], dtype=float) + position
    forward, up = (rotation @ np.asarray(preset[key], dtype=float) for key in ("forward", "up"))
    right, up, forward = _basis(forward, up)
    down = np.radians(PILOT_LOOK_DOWN_DEG)
    forward, up = np.cos(down) * forward - np.sin(down) * up, np.cos(down) * up + np.sin(down) * forward
    return Camera(eye, right, up, forward, _focal(PILOT_FOV_DEG, size), (width / 2, height / 2))


def clip_polyline(cam: np.ndarray) -> list[np.ndarray]:
    """The parts of a polyline (n, 3) in camera coordinates in front of the near plane (each ≥ 2 points)."""
    front = cam[:, 2] >= NEAR_M
    if front.all():
        return [cam]
    parts: list[np.ndarray] = []
    run: list[np.ndarray] = []
    for a, b, fa, fb in zip(cam[:-1], cam[1:], front[:-1], front[1:], strict=True):
        if fa and not run:
            run.append(a)
        if fa != fb:  # crosses the near plane: cut there
            cut = a + (NEAR_M - a[2]) / (b[2] - a[2]) * (b - a)
            run.append(cut)
            if fa:
                parts.append(np.array(run))
                run = []
        if fb:
            run.append(b)
    if len(run) >= 2:
        parts.append(np.array(run))
    return [p for p in parts if len(p) >= 2]


def clip_polygon(cam: np.ndarray) -> np.ndarray:
    """A convex polygon (n, 3) in camera coordinates cut to the near plane (Sutherland–Hodgman, one plane)."""
    front = cam[:, 2] >= NEAR_M
    if front.all():
        return cam
    out = []
    for i in range(len(cam)):
        a, b = cam[i], cam[(i + 1) % len(cam)]
        if front[i]:
            out.append(a)
        if front[i] != front[(i + 1) % len(cam)]:
            out.append(a + (NEAR_M - a[2]) / (b[2] - a[2]) * (b - a))
    return np.array(out) if len(out) >= 3 else np.empty((0, 3))


# ----------------------------------------------------------------------------- the scene's arrays


def _rows_to_transforms(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 12) rows → rotations (..., 3, 3), positions (..., 3)."""
    rows = np.asarray(rows, dtype=float)
    return rows[..., :9].reshape(rows.shape[:-1] + (3, 3)), rows[..., 9:12]


def magnified(rows: np.ndarray, neutral: np.ndarray, factor: float) -> np.ndarray:
    """Poses (F, M, 12) with their offset from ``neutral`` (M, 12) scaled by ``factor``.

    Positions move ``factor`` times as far from neutral; rotations turn
    ``factor`` times as far about the same axis (R' = exp(m · log(R R₀ᵀ)) R₀).
    """
    if factor == 1.0:
        return np.asarray(rows, dtype=float)
    rotation, position = _rows_to_transforms(rows)
    r0, p0 = _rows_to_transforms(neutral)
    relative = np.einsum("fmij,mkj->fmik", rotation, r0)
    vec = Rotation.from_matrix(relative.reshape(-1, 3, 3)).as_rotvec() * factor
    turned = Rotation.from_rotvec(vec).as_matrix().reshape(relative.shape)
    out_r = np.einsum("fmij,mjk->fmik", turned, r0)
    out_p = p0 + factor * (position - p0)
    return np.concatenate([out_r.reshape(out_r.shape[:-2] + (9,)), out_p], axis=-1)


def _neutral_rows(scene: dict, rows: np.ndarray) -> np.ndarray:
    """The moving bodies' neutral poses (M, 12): the scene's ``neutral_pose``, else identity at the first position."""
    given = scene.get("neutral_pose")
    if given is not None:
        return np.asarray(given, dtype=float).reshape(rows.shape[1], 12)
    eye = np.tile(np.eye(3).ravel(), (rows.shape[1], 1))
    return np.concatenate([eye, rows[0, :, 9:12]], axis=1)


@dataclass(frozen=True)
class _Prims:
    """Everything the scene draws, as (body, local points) with styles (widths in px of the output)."""

    fills: list[tuple[int, np.ndarray, tuple]]
    lines: list[tuple[int, np.ndarray, tuple, float, bool, bool]]  # body, points, rgba, width, dash, ghost
    markers: list[tuple[int, np.ndarray, tuple, float]]
    labels: list[tuple[int, np.ndarray, str]]
    links: list[tuple[int, np.ndarray, int, np.ndarray, float, tuple[float, float] | None]]


def _closed(points: np.ndarray, closed: bool) -> np.ndarray:
    return np.vstack([points, points[:1]]) if closed and len(points) > 2 else points


def _primitives(scene: dict, scale: float, ghost: bool) -> _Prims:
    """The scene's bodies, neutral outlines and links, gathered per kind of artist."""
    fills, lines, markers, labels = [], [], [], []
    for b, body in enumerate(scene["bodies"]):
        for f in body.get("fills", []):
            fills.append((b, np.asarray(f["points"], dtype=float), css_rgba(f["color"])))
        for ln in body.get("lines", []):
            pts = _closed(np.asarray(ln["points"], dtype=float), ln.get("closed", False))
            width = scale * float(ln.get("width", 2))
            lines.append((b, pts, css_rgba(ln["color"]), width, bool(ln.get("dash", False)), False))
            if ghost and body.get("moving"):  # the reference pose's outline (rotary), drawn under the body
                lines.append((b, pts, GHOST, max(width * 0.6, 0.8), True, True))
        for mk in body.get("markers", []):
            markers.append((b, np.asarray(mk["point"], dtype=float), css_rgba(mk["color"]), scale * mk.get("size", 4)))
        for lb in body.get("labels", []):
            labels.append((b, np.asarray(lb["point"], dtype=float), str(lb["text"])))
    for ln in scene.get("neutral", []):
        pts = _closed(np.asarray(ln["points"], dtype=float), ln.get("closed", True))
        width = scale * float(ln.get("width", 2))
        lines.append((0, pts, css_rgba(ln.get("color", "#8a94a0")), width, bool(ln.get("dash", True)), False))
    links = []
    body_texts = {text for _, _, text in labels}
    for link in scene.get("links", []):
        (b0, p0), (b1, p1) = link["from"], link["to"]
        stroke = tuple(link["stroke"]) if link.get("stroke") else None
        links.append((int(b0), np.asarray(p0, dtype=float), int(b1), np.asarray(p1, dtype=float),
                      scale * float(link.get("width", 5)), stroke))  # fmt: skip
        if link.get("label") and str(link["label"]) not in body_texts:  # one number per actuator, never two
            # Body -n: along link n - 1 (placed on its leg each frame).
            labels.append((-len(links), np.zeros(3), str(link["label"])))
    return _Prims(fills, lines, markers, labels, links)


def _grid_step(span: float) -> float:
    """Grid spacing (m) for a floor span: about 6 to 16 lines across (scene_geometry.js's gridStep)."""
    return 1.0 if span > 6 else 0.5 if span > 2 else 0.25 if span > 0.8 else 0.1


def _floor_grid(scene: dict, pilot: bool) -> tuple[list, float]:
    """The floor grid under everything (body 0, at the largest z: z is down) and its spacing, as in scene_geometry.js.

    Orbit cameras: the bounds and 8 % more.  The pilot's eye: six spans
    round the target at twice the spacing, so the floor reaches the horizon and
    shows the platform's roll and pitch.
    """
    lo, hi = np.asarray(scene["bounds"], dtype=float)
    span = max(hi[0] - lo[0], hi[1] - lo[1], 0.2)
    step = _grid_step(span)
    if pilot:
        step *= 2
        target = np.asarray(scene["target"], dtype=float)
        x0, y0 = np.floor((target[:2] - 3 * span) / step) * step
        n = int(np.ceil(6 * span / step))
        xs, ys = x0 + step * np.arange(n + 1), y0 + step * np.arange(n + 1)
    else:
        (x0, y0), (x1, y1) = (
            np.floor((lo[:2] - 0.08 * span) / step) * step,
            np.ceil((hi[:2] + 0.08 * span) / step) * step,
        )
        xs, ys = np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step)
    z = hi[2]
    lines = [np.array([[x, ys[0], z], [x, ys[-1], z]]) for x in xs]
    lines += [np.array([[xs[0], y, z], [xs[-1], y, z]]) for y in ys]
    return lines, step


# ----------------------------------------------------------------------------- the renderer


class SceneRenderer:
    """One matplotlib figure drawing a scene's frames: build once, then :meth:`draw` frame ``k`` in place.

    Parameters
    ----------
    scene : a SCENE (:mod:`motionbase.report.scene`) with ``frames``.
    size : (width, height) of the picture, px.
    camera : one of the scene's cameras (:data:`CAMERA_NAMES`).
    magnify : motion magnified about neutral (1 = true motion); drawn as a label when not 1.
    """

    def __init__(self, scene: dict, size: tuple[int, int], camera: str = "iso", magnify: float = 1.0):
        if camera not in scene["cameras"]:
            raise ConfigError(f"camera: expected one of {', '.join(scene['cameras'])}, got {camera!r}")
        frames = scene["frames"]
        self.scene, self.size, self.camera_name, self.magnify = scene, size, camera, float(magnify)
        self.t = np.asarray(decode_typed(frames["t"]), dtype=float)
        rows = np.asarray(decode_typed(frames["poses"]), dtype=float)
        neutral = _neutral_rows(scene, rows)
        self.rows = magnified(rows, neutral, self.magnify)
        self.ghost = magnified(decode_typed(frames["ghost"]), neutral, self.magnify) if "ghost" in frames else None
        self.use = np.asarray(decode_typed(frames["use"]), dtype=float).reshape(len(self.t), -1)
        self.attitude = np.asarray(decode_typed(frames["attitude"]), dtype=float) if "attitude" in frames else None
        self.moving = [b for b, body in enumerate(scene["bodies"]) if body.get("moving")]
        self.scale = size[1] / REFERENCE_HEIGHT
        self.pt = 72.0 / DPI  # px → pt
        self.prims = _primitives(scene, self.scale, self.ghost is not None)
        self.segments = sorted((float(t0), str(name)) for t0, name in scene.get("segments", []))
        self.fixed_camera = None if camera == "pilot" else self._fit_orbit()
        self.grid, self.grid_step = _floor_grid(scene, camera == "pilot")
        self._build_figure()

    @property
    def frame_count(self) -> int:
        return len(self.t)

    # -- geometry

    def _transforms(self, rows: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per body (index = body id): rotation and position of frame rows (M, 12); the ground is fixed."""
        out = [(np.eye(3), np.zeros(3)) for _ in self.scene["bodies"]]
        for m, b in enumerate(self.moving):
            r, p = _rows_to_transforms(rows[m])
            out[b] = (r, p)
        return out

    def _world(self, body: int, points: np.ndarray, tf: list) -> np.ndarray:
        r, p = tf[body]
        return points @ r.T + p

    def _fit_orbit(self) -> Camera:
        """The orbit camera fitted to every point drawn in any frame (magnified motion included).

        The points themselves, not the corners of ``scene["bounds"]``: a box's
        corners project well outside a rig seen at an angle, and leave it small.
        """
        local = [(b, p) for b, p, *_ in self.prims.lines] + [(b, p[None]) for b, p, *_ in self.prims.markers]
        local += [(b, p[None]) for b, p, _ in self.prims.labels if b >= 0]
        pts = [p for b, p in local if b not in self.moving]
        for m, b in enumerate(self.moving):
            mine = np.vstack([p for body, p in local if body == b] or [np.zeros((1, 3))])
            r, pos = _rows_to_transforms(self.rows[:, m])
            pts.append((np.einsum("fij,nj->fni", r, mine) + pos[:, None, :]).reshape(-1, 3))
        target = np.asarray(self.scene["target"], dtype=float)
        return orbit_camera(self.scene["cameras"][self.camera_name], target, np.vstack(pts), self.size)

    def _camera(self, tf: list) -> Camera:
        if self.fixed_camera is not None:
            return self.fixed_camera
        preset = self.scene["cameras"]["pilot"]
        r, p = tf[int(preset.get("body", 1))]
        return pilot_camera(preset, r, p, self.size)

    # -- the figure

    def _build_figure(self) -> None:
        w, h = self.size
        s, pt = self.scale, self.pt
        self.fig = fig = new_figure((w / DPI, h / DPI), constrained_layout=False)
        self.canvas = cast(FigureCanvasAgg, fig.canvas)
        fig.set_dpi(DPI)
        fig.patch.set_facecolor(BACKGROUND)
        ax = self.ax = fig.add_axes((0, 0, 1, 1))
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
        ax.set_axis_off()
        self.grid_art = LineCollection([], colors=[FLOOR], linewidths=max(0.8 * s, 0.5) * pt, zorder=0.5)
        ax.add_collection(self.grid_art)
        self.fill_art = PolyCollection([], edgecolors="none", zorder=1)
        self.ghost_art = LineCollection([], linestyles=(0, (4, 3)), zorder=1.5, capstyle="round")
        self.line_art = LineCollection([], zorder=2, capstyle="round", joinstyle="round")
        self.dash_art = LineCollection([], linestyles=(0, (5, 4)), zorder=2)
        self.leg_art = LineCollection([], zorder=3, capstyle="round")
        self.mark_art = LineCollection([], colors=STROKE_MARK, linewidths=2.0 * s * pt, zorder=4)
        for art in (self.fill_art, self.ghost_art, self.line_art, self.dash_art, self.leg_art, self.mark_art):
            ax.add_collection(art)
        self.marker_art = ax.scatter(np.zeros(0), np.zeros(0), s=[], zorder=4.5, linewidths=0)
        self.moving_art: list[Any] = [self.fill_art, self.ghost_art, self.line_art, self.dash_art, self.leg_art]
        self.moving_art += [self.mark_art, self.marker_art]
        halo = [patheffects.withStroke(linewidth=4 * s, foreground="white")]
        style: dict[str, Any] = dict(fontsize=13 * s, fontweight="bold", color=TEXT, ha="center", va="center", zorder=6)
        self.label_art = [ax.text(0, 0, text, path_effects=halo, **style) for _, _, text in self.prims.labels]
        self.moving_art += self.label_art
        big, small = 18 * s, 12 * s
        self.time_art = ax.text(16 * s, h - 14 * s, "", fontsize=big, color=TEXT, va="top", family="monospace")
        self.segment_art = ax.text(16 * s, h - 44 * s, "", fontsize=small, color=TEXT, va="top")
        self.moving_art += [self.time_art, self.segment_art]
        note = f"camera: {self.camera_name}   grid {self.grid_step:g} m"
        note += f"   ×{self.magnify:g} motion" if self.magnify != 1 else ""
        ax.text(16 * s, 14 * s, note, fontsize=small, color=TEXT, va="bottom")
        self._build_triad()
        self._build_bars()
        self.horizon = _Horizon(fig, self.size, s) if self.attitude is not None else None
        self.moving_art += self.horizon.moving if self.horizon is not None else []
        for art in self.moving_art:  # drawn each frame over the still picture (blitting)
            art.set_animated(True)
        self._still: Any = None

    def _build_triad(self) -> None:
        s = self.scale
        self.triad_origin = np.array([self.size[0] - 150 * s, 70 * s])
        self.triad_len = 42 * s
        colours = [c for _, c in TRIAD]
        self.triad_art = LineCollection([], colors=colours, linewidths=3 * s * self.pt, zorder=7, capstyle="round")
        self.ax.add_collection(self.triad_art)
        style: dict[str, Any] = dict(fontsize=10 * s, ha="center", va="center", zorder=7)
        self.triad_text = [self.ax.text(0, 0, name, color=c, **style) for name, c in TRIAD]
        if self.camera_name == "pilot":  # the triad and the floor turn with the pilot's camera; else still
            self.moving_art += [self.triad_art, *self.triad_text, self.grid_art]

    def _build_bars(self) -> None:
        """Stroke use per channel: one bar each, its full length the limit (100 %)."""
        s, w = self.scale, self.size[0]
        channels = self.scene.get("channels", [])
        top = self.size[1] - 40 * s - (220 * s if self.attitude is not None else 0)  # under the horizon
        x0, full, step = w - 250 * s, 120 * s, 16 * s
        self.bar_geom = (x0, top, full, step)
        self.bar_art, self.bar_text = [], []
        for i, ch in enumerate(channels):
            y = top - i * step
            self.ax.add_patch(Rectangle((x0, y - 0.35 * step), full, 0.7 * step, fc="#e4e7eb", ec="none", zorder=6))
            bar = Rectangle((x0, y - 0.35 * step), 0, 0.7 * step, fc="#1a9850", ec="none", zorder=6.5)
            self.ax.add_patch(bar)
            self.bar_art.append(bar)
            self.moving_art.append(bar)
            name = str(ch.get("name", i + 1)).replace("actuator ", "")
            self.ax.text(x0 - 6 * s, y, name, fontsize=9 * s, color=TEXT, ha="right", va="center", zorder=6)
            self.bar_text.append(self.ax.text(x0 + full + 6 * s, y, "", fontsize=9 * s, color=TEXT, va="center"))
            self.moving_art.append(self.bar_text[-1])
        if channels:
            self.ax.text(x0, top + 0.9 * step, "stroke use", fontsize=9 * s, color=TEXT, va="bottom")

    # -- one frame

    def render(self, k: int) -> memoryview:
        """Frame ``k`` as the canvas's RGBA pixels (height, width, 4): the still picture, then what moves.

        The still parts (background, fixed texts, the bars' tracks, the
        horizon's sky) are drawn once and restored each frame, so only what
        moves costs drawing time.
        """
        self.draw(k)
        canvas = self.canvas
        if self._still is None:
            if self.fixed_camera is not None:
                self._draw_triad(self.fixed_camera)
                self._draw_grid(self.fixed_camera)
            canvas.draw()  # animated artists are left out of a plain draw
            self._still = canvas.copy_from_bbox(self.fig.bbox)
        else:
            canvas.restore_region(self._still)
        for art in sorted(self.moving_art, key=lambda a: (a.axes is not self.ax, a.get_zorder())):
            art.axes.draw_artist(art)
        return canvas.buffer_rgba()

    def draw(self, k: int) -> None:
        """Move every artist to frame ``k`` (the caller draws the canvas)."""
        tf = self._transforms(self.rows[k])
        cam = self._camera(tf)
        self._draw_fills(cam, tf)
        self._draw_lines(cam, tf, self._transforms(self.ghost[k]) if self.ghost is not None else None)
        ends = self._draw_links(cam, tf, self.use[k])
        self._draw_markers(cam, tf)
        self._draw_labels(cam, tf, ends)
        if self.fixed_camera is None:  # the pilot's camera moves: so do the floor and the triad
            self._draw_triad(cam)
            self._draw_grid(cam)
        self._draw_bars(self.use[k])
        self.time_art.set_text(f"t = {self.t[k]:.2f} s")
        self.segment_art.set_text(self._segment(self.t[k]))
        if self.horizon is not None and self.attitude is not None:
            self.horizon.draw(*self.attitude[k])

    def _segment(self, t: float) -> str:
        name = ""
        for t0, seg in self.segments:
            if t0 <= t + 1e-9:
                name = seg
        return name

    def _draw_fills(self, cam: Camera, tf: list) -> None:
        polys, colours, depth = [], [], []
        for b, pts, rgba in self.prims.fills:
            c = clip_polygon(cam.to_camera(self._world(b, pts, tf)))
            if len(c):
                polys.append(cam.to_pixels(c))
                colours.append(rgba)
                depth.append(float(c[:, 2].mean()))
        order = np.argsort(depth)[::-1]  # painter's order: the farthest first
        self.fill_art.set_verts([polys[i] for i in order])
        self.fill_art.set_facecolor([colours[i] for i in order] or "none")

    def _draw_grid(self, cam: Camera) -> None:
        self.grid_art.set_segments([cam.to_pixels(c) for pts in self.grid for c in clip_polyline(cam.to_camera(pts))])

    def _draw_lines(self, cam: Camera, tf: list, ghost_tf: list | None) -> None:
        groups: dict[str, tuple[list, list, list]] = {"line": ([], [], []), "dash": ([], [], []), "ghost": ([], [], [])}
        for b, pts, rgba, width, dash, is_ghost in self.prims.lines:
            if is_ghost and ghost_tf is None:
                continue
            where = ghost_tf if is_ghost and ghost_tf is not None else tf
            key = "ghost" if is_ghost else ("dash" if dash else "line")
            segs, cols, widths = groups[key]
            for part in clip_polyline(cam.to_camera(self._world(b, pts, where))):
                segs.append(cam.to_pixels(part))
                cols.append(rgba)
                widths.append(width * self.pt)
        for key, art in (("line", self.line_art), ("dash", self.dash_art), ("ghost", self.ghost_art)):
            segs, cols, widths = groups[key]
            art.set_segments(segs)
            art.set_color(cols or "none")
            art.set_linewidth(widths or 1.0)

    def _draw_links(self, cam: Camera, tf: list, use: np.ndarray) -> list[tuple[np.ndarray, np.ndarray] | None]:
        """Legs coloured by stroke use, with a tick across each where its stroke starts and ends."""
        segs, cols, widths, marks = [], [], [], []
        ends: list[tuple[np.ndarray, np.ndarray] | None] = []
        tick = 9.0 * self.scale
        for j, (b0, p0, b1, p1, width, stroke) in enumerate(self.prims.links):
            a, b = self._world(b0, p0, tf), self._world(b1, p1, tf)
            parts = clip_polyline(cam.to_camera(np.stack([a, b])))
            if not parts:
                ends.append(None)
                continue
            px = cam.to_pixels(parts[0])
            segs.append(px)
            cols.append(css_rgba(use_colour(float(use[j])) if j < len(use) else "grey"))
            widths.append(width * self.pt)
            ends.append((px[0], px[-1]))
            if stroke is None:
                continue
            axis = (b - a) / max(float(np.linalg.norm(b - a)), 1e-12)
            for length in stroke:  # the marks: where the leg's end would be at each stroke end
                c = cam.to_camera(a + length * axis)
                c_next = cam.to_camera(a + (length + 0.01) * axis)
                if c[2] < NEAR_M or c_next[2] < NEAR_M:
                    continue
                m, m2 = cam.to_pixels(c), cam.to_pixels(c_next)
                d = m2 - m
                n = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-12)
                marks.append(np.stack([m - tick * n, m + tick * n]))
        self.leg_art.set_segments(segs)
        self.leg_art.set_color(cols or "none")
        self.leg_art.set_linewidth(widths or 1.0)
        self.mark_art.set_segments(marks)
        return ends

    def _draw_markers(self, cam: Camera, tf: list) -> None:
        offsets, colours, sizes = [], [], []
        for b, p, rgba, size in self.prims.markers:
            c = cam.to_camera(self._world(b, p, tf))
            if c[2] >= NEAR_M:
                offsets.append(cam.to_pixels(c))
                colours.append(rgba)
                sizes.append((size * self.pt) ** 2)
        self.marker_art.set_offsets(np.array(offsets).reshape(-1, 2))
        self.marker_art.set_facecolor(colours or "none")
        self.marker_art.set_sizes(sizes)

    def _draw_labels(self, cam: Camera, tf: list, ends: list) -> None:
        for art, (b, p, _) in zip(self.label_art, self.prims.labels, strict=True):
            if b < 0:  # a link's number, 40 % of the way up its leg
                end = ends[-1 - b] if -1 - b < len(ends) else None
                if end is None:
                    art.set_visible(False)
                    continue
                art.set_position(tuple(end[0] + 0.4 * (end[1] - end[0])))
                art.set_visible(True)
                continue
            c = cam.to_camera(self._world(b, p, tf))
            art.set_visible(bool(c[2] >= NEAR_M))
            if c[2] >= NEAR_M:
                art.set_position(tuple(cam.to_pixels(c)))

    def _draw_triad(self, cam: Camera) -> None:
        """{B}'s axes as the camera sees them (orthographic), in a corner."""
        o, segs = self.triad_origin, []
        for i, text in enumerate(self.triad_text):
            axis = np.eye(3)[i]
            d = np.array([axis @ cam.right, axis @ cam.up])
            tip = o + self.triad_len * d
            segs.append(np.stack([o, tip]))
            n = float(np.linalg.norm(d))
            # An axis pointing at the viewer has no length on screen: its name sits just off the origin.
            text.set_position(tuple(tip + 16 * self.scale * (d / n if n > 0.2 else np.array([0.7, -0.7]))))
        self.triad_art.set_segments(segs)

    def _draw_bars(self, use: np.ndarray) -> None:
        x0, top, full, step = self.bar_geom
        for bar, text, u in zip(self.bar_art, self.bar_text, use, strict=False):
            bar.set_width(full * min(max(float(u), 0.0), 1.0))
            bar.set_facecolor(css_rgba(use_colour(float(u))))
            text.set_text(f"{100 * u:.0f} %")


class _Horizon:
    """A small artificial horizon (sky over ground, rolled and pitched, a pitch ladder) with the heading as text."""

    def __init__(self, fig: Any, size: tuple[int, int], scale: float):
        w, h = size
        side = 150 * scale
        ax = self.ax = fig.add_axes((1 - (side + 16 * scale) / w, 1 - (side + 34 * scale) / h, side / w, side / h))
        ax.set_xlim(-1.05, 1.05)
        ax.set_ylim(-1.05, 1.05)
        ax.set_aspect("equal")
        ax.set_axis_off()
        rim = Circle((0, 0), 1.0, transform=ax.transData)
        ax.add_patch(Circle((0, 0), 1.0, fc=SKY, ec="none", zorder=0))
        self.ground = Polygon(np.zeros((4, 2)), closed=True, fc=GROUND, ec="white", lw=1.2 * scale, zorder=1)
        ax.add_patch(self.ground)
        self.ground.set_clip_path(rim)
        self.ladder = LineCollection([], colors="white", linewidths=1.0 * scale, zorder=2)
        ax.add_collection(self.ladder)
        self.ladder.set_clip_path(rim)
        ring = ax.add_patch(Circle((0, 0), 1.0, fc="none", ec="#30363d", lw=2 * scale, zorder=4))
        wing = [[-0.62, 0], [-0.22, 0], [-0.1, -0.1], [0, 0], [0.1, -0.1], [0.22, 0], [0.62, 0]]
        (symbol,) = ax.plot(*np.array(wing).T, color="#ffb000", lw=3 * scale, zorder=5, solid_capstyle="round")
        self.text = ax.text(0, -1.12, "", ha="center", va="top", fontsize=10 * scale, color=TEXT, family="monospace")
        # Over the moving ground: the rim and the aircraft symbol are redrawn each frame too.
        self.moving = [self.ground, self.ladder, ring, symbol, self.text]
        ax.text(0, 1.1, "aircraft", ha="center", va="bottom", fontsize=10 * scale, color=TEXT)

    def draw(self, roll: float, pitch: float, yaw: float) -> None:
        """Roll right turns the horizon anticlockwise; pitch up moves it down (as seen from the cockpit)."""
        c, s = np.cos(roll), np.sin(roll)
        turn = np.array([[c, -s], [s, c]])
        shift = -np.degrees(pitch) / HORIZON_SCALE_DEG
        ground = np.array([[-3.0, shift], [3.0, shift], [3.0, shift - 6], [-3.0, shift - 6]])
        self.ground.set_xy(ground @ turn.T)
        rungs = []
        for deg in (-20, -10, 10, 20):
            y = shift + deg / HORIZON_SCALE_DEG
            half = 0.25 if abs(deg) == 10 else 0.4
            rungs.append(np.array([[-half, y], [half, y]]) @ turn.T)
        self.ladder.set_segments(rungs)
        heading = np.degrees(yaw) % 360.0
        roll_deg, pitch_deg = (int(round(np.degrees(v))) + 0 for v in (roll, pitch))  # + 0: no "-0"
        self.text.set_text(f"roll {roll_deg:+d}° pitch {pitch_deg:+d}°\nheading {round(heading) % 360:03d}°")
