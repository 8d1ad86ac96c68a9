"""The report's interactive figures as plotly JSON: the rig in 3D over time, and the linked time series.

:func:`rig_figure` draws a :class:`~motionbase.report.content.RigMotion`: the
base, the platform and its six legs, one animation frame per shown sample,
each leg coloured by the share of its stroke in use (:func:`use_colour`).
:func:`series_figure` lays out a report's panels as subplots on a shared time
axis with a time cursor in each.  Both return plain dicts (plotly's figure
JSON), embedded in the page by :mod:`motionbase.report.render`; no plotly
Python objects are built.

The 3D coordinates are the rig's base frame {B} (x forward, y right, z down),
drawn with the y and z axes reversed so that up is up on screen.
"""

from __future__ import annotations

import base64
import html
import math
from typing import Any

import numpy as np

from motionbase.cueing import quality as cq
from motionbase.platform.kinematics import inverse_kinematics
from motionbase.platform.rig import StewartRig
from motionbase.report.content import Panel, RigMotion

__all__ = [
    "BEYOND_LIMIT_COLOUR",
    "MAX_FRAMES",
    "MAX_POINTS",
    "USE_COLOURS",
    "frame_samples",
    "rig_figure",
    "series_figure",
    "stroke_use",
    "use_colour",
]

#: Default number of 3D animation frames and of points per time-series trace.
MAX_FRAMES = 300
MAX_POINTS = 6000

#: Stroke use (fraction of the travel available on that side of neutral) → colour,
#: green at neutral through yellow to red at the limit; beyond the limit is dark red.
USE_COLOURS = ((0.0, (26, 152, 80)), (0.5, (254, 224, 139)), (0.8, (252, 141, 89)), (1.0, (215, 48, 39)))
BEYOND_LIMIT_COLOUR = (127, 0, 0)


# ----------------------------------------------------------------------------- 3D view


def frame_samples(n: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Indices of the samples shown as animation frames: evenly spaced, first and last included."""
    return np.unique(np.round(np.linspace(0, n - 1, min(n, max_frames))).astype(int))


def stroke_use(rig: StewartRig, lengths: np.ndarray) -> np.ndarray:
    """Stroke use (N, 6) as a fraction of the travel available on each side of neutral.

    The per-sample form of :func:`motionbase.cueing.quality.stroke_use_report`'s
    definition (its peak over the run is the summary's ``peak_stroke_use_pct``).
    """
    lim = rig.limits
    return (
        np.array([cq.stroke_use(row[None, :], lim.min_length, lim.max_length, rig.neutral_lengths) for row in lengths])
        / 100.0
    )


def _rgb(c: tuple[int, ...]) -> str:
    return "rgb({},{},{})".format(*c)


def use_colour(use: float) -> str:
    """Colour of a stroke use (fraction): green at 0, yellow, orange, red at 1, dark red beyond."""
    if use > 1.0:
        return _rgb(BEYOND_LIMIT_COLOUR)
    use = max(use, 0.0)
    for (u0, c0), (u1, c1) in zip(USE_COLOURS, USE_COLOURS[1:], strict=False):
        if use <= u1:
            w = (use - u0) / (u1 - u0)
            return _rgb(tuple(round(a + w * (b - a)) for a, b in zip(c0, c1, strict=True)))
    return _rgb(USE_COLOURS[-1][1])


def _r(a, digits: int = 6) -> list:
    """Coordinates rounded to a micrometre for the embedded JSON."""
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def _loop(points: np.ndarray) -> np.ndarray:
    """The points with the first repeated at the end (a closed outline)."""
    return np.vstack([points, points[:1]])


def _ring(joints: np.ndarray) -> np.ndarray:
    """Joint indices in order of azimuth about their centre, in their own frame's x-y plane."""
    d = joints[:, :2] - joints[:, :2].mean(axis=0)
    return np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")


def _scene_layout(pts: np.ndarray) -> dict:
    """The 3D view's layout: axes fitted round the points drawn (m, {B}), y and z reversed."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = float(np.max(hi - lo))
    centre = (lo + hi) / 2
    half = np.maximum((hi - lo) / 2 + 0.08 * span, 0.05 * span)
    ranges = np.stack([centre - half, centre + half], axis=1)
    aspect = half / half.max()
    axis = dict(backgroundcolor="#f3f5f8", gridcolor="#d5dae1", zerolinecolor="#aab2bd", showspikes=False)
    layout = {
        "margin": {"l": 0, "r": 0, "t": 0, "b": 0},
        "paper_bgcolor": "white",
        "showlegend": True,
        "legend": {"x": 0.01, "y": 0.99, "bgcolor": "rgba(255,255,255,0.75)", "font": {"size": 11}},
        "scene": {
            # y and z reversed: on screen {B} is turned 180° about x, so "down" is down
            # and the drawing stays right-handed.
            "xaxis": {**axis, "title": {"text": "x forward (m)"}, "range": ranges[0].tolist()},
            "yaxis": {**axis, "title": {"text": "y right (m)"}, "range": ranges[1][::-1].tolist()},
            "zaxis": {**axis, "title": {"text": "z down (m)"}, "range": ranges[2][::-1].tolist()},
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", aspect.tolist(), strict=True)),
            "camera": {
                "up": {"x": 0, "y": 0, "z": 1},
                "eye": {"x": 1.3, "y": -1.1, "z": 0.85},
                "center": {"x": 0, "y": 0, "z": -0.08},
            },
            "dragmode": "turntable",
        },
        "uirevision": "rig",
    }
    return layout


def rig_figure(motion: RigMotion, max_frames: int = MAX_FRAMES) -> dict:
    """The 3D figure (plotly JSON) with one frame per shown sample.

    Trace order: base plate, base outline, neutral platform, platform plate,
    platform outline, forward axis, pilot's head, legs 1-6, actuator numbers,
    stroke-use colour bar.  Frame ``k`` (named ``str(k)``) updates the moving
    traces, listed in its ``traces``.  Coordinates are the base frame {B}
    (x forward, y right, z down), m; the y and z axes are drawn reversed so that up is up.
    """
    rig = motion.rig
    idx = frame_samples(len(motion.t), max_frames)
    ik = inverse_kinematics(rig, motion.pose[idx])
    joints = ik.position[:, None, :] + ik.arms  # (F, 6, 3) platform joints in {B}
    base = rig.base_joints
    use = stroke_use(rig, ik.lengths)
    radius = float(np.max(np.linalg.norm(rig.platform_joints[:, :2], axis=1)))
    forward = ik.position + 0.6 * radius * ik.rotation[:, :, 0]
    head = ik.position + ik.rotation @ rig.reference_point
    # Outlines and plates go round the joints by azimuth, whatever order the rig lists them in.
    base_ring = _ring(rig.base_joints)
    plat_ring = _ring(rig.platform_joints)
    neutral = rig.neutral_position + rig.platform_joints
    fan = {"i": [0] * 4, "j": [1, 2, 3, 4], "k": [2, 3, 4, 5]}

    def xyz(p):
        p = np.asarray(p)
        return {"x": _r(p[..., 0]), "y": _r(p[..., 1]), "z": _r(p[..., 2])}

    def moving(f):
        legs = []
        for j in range(6):
            ends = np.array([base[j], joints[f, j]])
            legs.append(
                {
                    "type": "scatter3d",
                    **xyz(ends),
                    "line": {"color": use_colour(use[f, j]), "width": 11},
                    "hovertext": [f"actuator {j + 1}: {ik.lengths[f, j]:.3f} m, {100 * use[f, j]:.0f} % of stroke"] * 2,
                }
            )
        return [
            {"type": "mesh3d", **xyz(joints[f][plat_ring])},
            {"type": "scatter3d", **xyz(_loop(joints[f][plat_ring]))},
            {"type": "scatter3d", **xyz(np.array([ik.position[f], forward[f]]))},
            {"type": "scatter3d", **xyz(head[f][None, :])},
            *legs,
        ]

    first = moving(0)
    static = {"hoverinfo": "skip", "showlegend": False}
    data = [
        {
            "type": "mesh3d",
            **xyz(base[base_ring]),
            **fan,
            "color": "#b8bec6",
            "opacity": 0.55,
            "flatshading": True,
            "name": "base",
            **static,
        },
        {
            "type": "scatter3d",
            **xyz(_loop(base[base_ring])),
            "mode": "lines+markers",
            "name": "base",
            "line": {"color": "#5b6470", "width": 4},
            "marker": {"size": 4, "color": "#5b6470"},
            "showlegend": False,
            "hovertext": [f"base joint {j + 1}" for j in _loop(base_ring[:, None])[:, 0]],
            "hoverinfo": "text",
        },
        {
            "type": "scatter3d",
            **xyz(_loop(neutral[plat_ring])),
            "mode": "lines",
            "name": "platform at neutral",
            "line": {"color": "#8a94a0", "width": 2, "dash": "dot"},
            "hoverinfo": "skip",
        },
        {**first[0], **fan, "color": "#4a7fb5", "opacity": 0.6, "flatshading": True, "name": "platform", **static},
        {
            **first[1],
            "mode": "lines+markers",
            "name": "platform",
            "line": {"color": "#1d4f85", "width": 5},
            "marker": {"size": 4, "color": "#1d4f85"},
            "hoverinfo": "skip",
        },
        {
            **first[2],
            "mode": "lines",
            "name": "forward (platform x)",
            "line": {"color": "#111111", "width": 6},
            "hoverinfo": "skip",
        },
        {
            **first[3],
            "mode": "markers",
            "name": "pilot's head",
            "marker": {"size": 5, "color": "#e377c2", "symbol": "diamond"},
            "hoverinfo": "name",
        },
        *(
            {**leg, "mode": "lines", "name": f"actuator {j + 1}", "showlegend": False, "hoverinfo": "text"}
            for j, leg in enumerate(first[4:])
        ),
        {
            "type": "scatter3d",
            **xyz(base * 1.12),
            "mode": "text",
            "text": [str(j + 1) for j in range(6)],
            "textfont": {"size": 13, "color": "#222"},
            "name": "actuator numbers",
            **static,
        },
        {
            "type": "scatter3d",
            "x": [None],
            "y": [None],
            "z": [None],
            "mode": "markers",
            "name": "stroke use",
            "marker": {
                "color": [0],
                "cmin": 0,
                "cmax": 100,
                "showscale": True,
                "colorscale": [[u, _rgb(c)] for u, c in USE_COLOURS],
                "colorbar": {
                    "title": {"text": "stroke use (%)", "side": "right"},
                    "len": 0.55,
                    "thickness": 14,
                    "x": 1.0,
                    "y": 0.5,
                },
            },
            **static,
        },
    ]
    moving_traces = [3, 4, 5, 6, *range(7, 13)]
    frames = [{"name": str(k), "data": moving(k), "traces": moving_traces} for k in range(len(idx))]

    layout = _scene_layout(np.concatenate([base, joints.reshape(-1, 3), head, neutral]))
    return {
        "data": data,
        "layout": layout,
        "frames": frames,
        "meta": {
            "frame_samples": idx.tolist(),
            "frame_times": _r(motion.t[idx]),
            "moving_traces": moving_traces,
            "leg_traces": list(range(7, 13)),
        },
    }


# ----------------------------------------------------------------------------- time series


def _typed(a: np.ndarray, dtype: str = "f4") -> dict:
    """A plotly.js typed-array spec: base64 of little-endian floats (a quarter the size of JSON text)."""
    a = np.ascontiguousarray(np.asarray(a, dtype="<" + dtype))
    return {"dtype": dtype, "bdata": base64.b64encode(a.tobytes()).decode("ascii")}


def _grid(panels: tuple[Panel, ...]) -> list[list[int]]:
    """Rows of panel indices: wide panels alone, the others two per row in order."""
    rows: list[list[int]] = []
    pending: list[int] = []
    for i, p in enumerate(panels):
        if p.wide:
            if pending:
                rows.append(pending)
                pending = []
            rows.append([i])
        else:
            pending.append(i)
            if len(pending) == 2:
                rows.append(pending)
                pending = []
    if pending:
        rows.append(pending)
    return rows


def series_figure(
    t: np.ndarray, panels: tuple[Panel, ...], max_points: int = MAX_POINTS, row_height: int = 190
) -> dict:
    """The linked time-series figure (plotly JSON): one subplot per panel, a shared x axis,
    a time-cursor shape in each subplot (the first ``len(panels)`` shapes).

    A panel's :attr:`~motionbase.report.content.Panel.shaded` intervals follow
    the cursors as rectangles spanning the subplot's height, drawn below the
    lines (``meta["shaded_shapes"]`` of them); the first rectangle of each
    shading carries its legend entry, and a shading with no intervals gets a
    legend-only entry.
    """
    stride = max(1, math.ceil(len(t) / max_points))
    t_shown = t[::stride]
    dt = np.diff(t_shown)
    uniform = len(t_shown) > 2 and np.allclose(dt, dt[0], rtol=1e-6, atol=1e-9)
    rows = _grid(panels)
    gap_px, top_px, bottom_px = 84, 56, 45  # room for a title line and a legend line above each panel
    height = top_px + bottom_px + len(rows) * row_height + (len(rows) - 1) * gap_px
    data: list[dict] = []
    shapes: list[dict] = []  # the cursors, one per panel, first (report.js moves them)
    shaded: list[dict] = []
    annotations: list[dict] = []
    layout: dict[str, Any] = {}
    n_axis = 0
    for r, row in enumerate(rows):
        y_top = 1 - (top_px + r * (row_height + gap_px)) / height
        y_bottom = y_top - row_height / height
        for c, pi in enumerate(row):
            p = panels[pi]
            n_axis += 1
            suffix = "" if n_axis == 1 else str(n_axis)
            x0, x1 = (0.0, 1.0) if len(row) == 1 and p.wide else ((0.0, 0.46) if c == 0 else (0.54, 1.0))
            layout[f"xaxis{suffix}"] = {
                "domain": [x0, x1],
                "anchor": f"y{suffix}",
                "showgrid": True,
                "gridcolor": "#e6e9ee",
                "zeroline": False,
                "range": [float(t[0]), float(t[-1])],
                **({} if n_axis == 1 else {"matches": "x"}),
                **({"title": {"text": "t (s)", "standoff": 4}} if r == len(rows) - 1 else {}),
            }
            layout[f"yaxis{suffix}"] = {
                "domain": [y_bottom, y_top],
                "anchor": f"x{suffix}",
                "title": {"text": p.unit},
                "gridcolor": "#e6e9ee",
                "zerolinecolor": "#c9ced6",
            }
            legend = "legend" if n_axis == 1 else f"legend{n_axis}"
            layout[legend] = {
                "orientation": "h",
                "x": x0,
                "xanchor": "left",
                "y": y_top,
                "yanchor": "bottom",
                "bgcolor": "rgba(0,0,0,0)",
                "font": {"size": 11},
                "itemwidth": 30,
                "tracegroupgap": 0,
            }
            annotations.append(
                {
                    "text": f"<b>{html.escape(p.title)}</b> ({html.escape(p.unit)})",
                    "x": x0,
                    "xref": "paper",
                    "xanchor": "left",
                    "y": y_top,
                    "yref": "paper",
                    "yanchor": "bottom",
                    "showarrow": False,
                    "font": {"size": 13},
                    "yshift": 24 if p.legend else 4,
                }
            )
            shapes.append(
                {
                    "type": "line",
                    "xref": f"x{suffix}",
                    "yref": f"y{suffix} domain",
                    "x0": float(t[0]),
                    "x1": float(t[0]),
                    "y0": 0,
                    "y1": 1,
                    "line": {"color": "#222", "width": 1.5, "dash": "dot"},
                }
            )
            shown: set[str] = set()
            for s in p.series:
                group = f"{n_axis}:{s.group or s.name}"
                trace = {
                    "type": "scatter",
                    "mode": "lines",
                    "name": s.name,
                    "xaxis": f"x{suffix}",
                    "yaxis": f"y{suffix}",
                    "line": {
                        "width": 1.4,
                        **({"color": s.color} if s.color else {}),
                        **({"dash": s.dash} if s.dash else {}),
                    },
                    "legend": legend,
                    "legendgroup": group,
                    "showlegend": p.legend and group not in shown,
                    "hovertemplate": f"{html.escape(s.name)}: %{{y:.4g}} {html.escape(p.unit)}<extra></extra>",
                }
                shown.add(group)
                if s.t is not None:
                    trace.update(x=np.asarray(s.t, float).tolist(), y=np.asarray(s.y, float).tolist(), hoverinfo="skip")
                    trace.pop("hovertemplate")
                else:
                    trace["y"] = _typed(s.y[::stride])
                    if uniform:
                        trace.update(x0=float(t_shown[0]), dx=float(dt[0]))
                    else:
                        trace["x"] = _typed(t_shown, "f8")
                data.append(trace)
            for b, band in enumerate(p.shaded):
                group = f"{n_axis}:shaded:{b}"
                common = {"name": band.name, "legend": legend, "legendgroup": group}
                for k, (t0, t1) in enumerate(band.intervals):
                    shaded.append(
                        {
                            "type": "rect",
                            "xref": f"x{suffix}",
                            "yref": f"y{suffix} domain",
                            "x0": float(t0),
                            "x1": float(t1),
                            "y0": 0,
                            "y1": 1,
                            "fillcolor": band.color,
                            "line": {"width": 0},
                            "layer": "below",
                            **common,
                            "showlegend": p.legend and k == 0,
                        }
                    )
                if not band.intervals and p.legend:  # nothing shaded: the legend still says what would be
                    data.append(
                        {
                            "type": "scatter",
                            "mode": "markers",
                            "x": [None],
                            "y": [None],
                            "xaxis": f"x{suffix}",
                            "yaxis": f"y{suffix}",
                            "marker": {"symbol": "square", "size": 11, "color": band.color},
                            "hoverinfo": "skip",
                            **common,
                            "showlegend": True,
                        }
                    )
    n_cursors = len(shapes)
    layout.update(
        {
            "height": height,
            "margin": {"l": 60, "r": 20, "t": 10, "b": 10},
            "template": None,
            "paper_bgcolor": "white",
            "plot_bgcolor": "white",
            "font": {"family": "system-ui, -apple-system, 'Segoe UI', Roboto, 'DejaVu Sans', sans-serif", "size": 12},
            "hovermode": "x",
            "shapes": shapes + shaded,
            "annotations": annotations,
        }
    )
    return {
        "data": data,
        "layout": layout,
        "meta": {"stride": stride, "cursor_shapes": n_cursors, "shaded_shapes": len(shaded)},
    }
