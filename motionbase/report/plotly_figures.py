"""The report's interactive time series as plotly JSON, and the stroke-use colour scale.

:func:`series_figure` lays out a report's panels as subplots on a shared time
axis with a time cursor in each; it returns a plain dict (plotly's figure
JSON), embedded in the page by :mod:`motionbase.report.render`; no plotly
Python objects are built.  The rig itself is no longer a plotly figure: the
page draws the SCENE (:mod:`motionbase.report.scene`) on a canvas with
``static/scene3d.js``.

:func:`use_colour` is the stroke-use colour scale (green at neutral, red at a
limit) shared by the tables' tinted cells and the renderers.
"""

from __future__ import annotations

import base64
import html
import math
from typing import Any

import numpy as np

from motionbase.report.content import Panel, Series

# The stroke-use colour scale is the scene's (one scale for the page, the video and the dashboard).
from motionbase.report.scene import BEYOND_LIMIT_COLOUR, USE_COLOURS

__all__ = [
    "BEYOND_LIMIT_COLOUR",
    "MAX_POINTS",
    "OFF_SCALE_FACTOR",
    "PLOTLY_CONFIG",
    "USE_COLOURS",
    "off_scale",
    "series_figure",
    "use_colour",
]

#: Default number of points per time-series trace.
MAX_POINTS = 6000

#: A panel's constant line (a limit) is drawn only when it lies within this many times the data's range
#: of the data; farther, it would squash the data into a flat line, so the title names it instead.
OFF_SCALE_FACTOR = 5.0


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


#: The plotly.js configuration of the page's plots: nothing that can send the data off the machine
#: (plotly.js 4 shows a "Share chart…" button, uploading to Plotly Cloud, unless told not to).
PLOTLY_CONFIG = {
    "responsive": True,
    "displaylogo": False,
    "scrollZoom": False,
    "showSendToCloud": False,
    "showEditInChartStudio": False,
    "modeBarButtonsToRemove": ["sendDataToCloud", "sendChartToCloud", "editInChartStudio", "lasso2d", "select2d"],
    "plotlyServerURL": "",
}


def _data_range(series: tuple[Series, ...], stride: int) -> tuple[float, float] | None:
    """Finite min and max of a panel's series on the run's time base (not its own-time lines), or None."""
    finite = [y[np.isfinite(y)] for y in (np.asarray(s.y[::stride], float) for s in series if s.t is None)]
    finite = [y for y in finite if y.size]
    if not finite:
        return None
    return float(min(y.min() for y in finite)), float(max(y.max() for y in finite))


def off_scale(line: Series, data: tuple[float, float] | None, factor: float = OFF_SCALE_FACTOR) -> bool:
    """Whether a constant line (own time base, e.g. a limit) lies too far from the data to share its axis.

    Too far: more than ``factor`` times the data's range (or, for flat data, its
    magnitude) beyond it, where fitting both would leave the data a flat line
    (the actuator accelerations of a gentle run against their ±15 m/s² limit).
    """
    if line.t is None or data is None:
        return False
    lo, hi = data
    span = hi - lo if hi > lo else max(abs(lo), abs(hi), 1e-12)
    y = np.asarray(line.y, float)
    distance = np.maximum(lo - y, y - hi)
    return bool(np.all(distance > factor * span))


def _off_scale_note(lines: list[Series], unit: str) -> str:
    """The title's note for the lines not drawn: "limit ±15 m/s² off scale"."""
    by_name: dict[str, list[float]] = {}
    for s in lines:
        by_name.setdefault(s.group or s.name, []).extend(float(v) for v in np.unique(np.asarray(s.y, float)))
    parts = []
    for name, values in by_name.items():
        v = sorted(set(values))
        text = f"±{v[1]:.3g}" if len(v) == 2 and math.isclose(v[0], -v[1]) else ", ".join(f"{x:.3g}" for x in v)
        parts.append(f"{name} {text} {unit} off scale")
    return "; ".join(parts)


def _legend_lines(panel: Panel) -> int:
    """Lines the panel's legend takes (an estimate: about 5 entries fit a wide panel's line, 3 a half one's)."""
    if not panel.legend:
        return 0
    entries = len({s.group or s.name for s in panel.series}) + len(panel.shaded)
    per_line = 5 if panel.wide else 3
    return max(1, math.ceil(entries / per_line))


def _title_html(panel: Panel, note: str = "") -> str:
    """A panel's title: ``<b>title</b> (unit)``, its parenthesis and ``note`` smaller and grey.

    A half-width panel without a legend has the legend's line free under its
    title: the parenthesis, or what follows a " · " ("limit ±15, off scale"), and the note go there,
    so that a long title does not run into its neighbour's.
    """
    title, aside = panel.title, ""
    if " · " in title:
        title, aside = title.split(" · ", 1)
    elif " (" in title and title.endswith(")"):
        title, aside = title.split(" (", 1)
        aside = "(" + aside
    extra = " · ".join(x for x in (aside, note) if x)
    head = f"<b>{html.escape(title)}</b> ({html.escape(panel.unit)})"
    if not extra:
        return head
    small = f'<span style="font-size:11px;color:#5f6b7a">{html.escape(extra)}</span>'
    return head + ("<br>" if not panel.wide and not panel.legend else " ") + small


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

    A constant line of a panel (a limit, :attr:`Series.t` set) that lies far
    off the data's scale (:func:`off_scale`) is legend-only (the y axis fits
    the data) and the panel's title says so ("limit ±15 m/s² off scale").
    Hover is unified per subplot, titled with the time and its unit; the y
    axes are fixed to the data (``report.js`` refits them to the time window
    when the plots are zoomed in time).  ``config`` is :data:`PLOTLY_CONFIG`.
    """
    stride = max(1, math.ceil(len(t) / max_points))
    t_shown = t[::stride]
    dt = np.diff(t_shown)
    uniform = len(t_shown) > 2 and np.allclose(dt, dt[0], rtol=1e-6, atol=1e-9)
    rows = _grid(panels)
    gap_px, top_px, bottom_px, line_px = 84, 56, 45, 17  # room for a title line and a legend line above each panel
    # A legend of more lines gets more room above its row (it grows upwards from the panel's top).
    extra = [line_px * max(0, max(_legend_lines(panels[i]) for i in row) - 1) for row in rows]
    offsets = np.cumsum([0, *extra])
    height = top_px + bottom_px + len(rows) * row_height + (len(rows) - 1) * gap_px + int(offsets[-1])
    data: list[dict] = []
    shapes: list[dict] = []  # the cursors, one per panel, first (report.js moves them)
    shaded: list[dict] = []
    annotations: list[dict] = []
    layout: dict[str, Any] = {}
    n_axis = 0
    for r, row in enumerate(rows):
        y_top = 1 - (top_px + r * (row_height + gap_px) + offsets[r + 1]) / height
        y_bottom = y_top - row_height / height
        for c, pi in enumerate(row):
            p = panels[pi]
            data_range = _data_range(p.series, stride)
            hidden = [s for s in p.series if off_scale(s, data_range)]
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
                "hoverformat": ".2f",
                "unifiedhovertitle": {"text": "t = %{x:.2f} s"},
                **({} if n_axis == 1 else {"matches": "x"}),
                **({"title": {"text": "t (s)", "standoff": 4}} if r == len(rows) - 1 else {}),
            }
            layout[f"yaxis{suffix}"] = {
                "domain": [y_bottom, y_top],
                "anchor": f"x{suffix}",
                "title": {"text": p.unit},
                "fixedrange": True,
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
                "font": {"size": 10},
                "itemwidth": 30,
                "tracegroupgap": 0,
            }
            annotations.append(
                {
                    "text": _title_html(p, _off_scale_note(hidden, p.unit) if hidden else ""),
                    "x": x0,
                    "xref": "paper",
                    "xanchor": "left",
                    "align": "left",
                    "y": y_top,
                    "yref": "paper",
                    "yanchor": "bottom",
                    "showarrow": False,
                    "font": {"size": 12},
                    "yshift": 4 + 20 * _legend_lines(p) if p.legend else 4,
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
                    **({"visible": "legendonly"} if any(s is h for h in hidden) else {}),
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
            # Fixed margins: the legends sit inside the figure, over their panels; left to push the margins
            # they would shrink every panel by the width of the longest legend.
            "margin": {"l": 56, "r": 12, "t": 10, "b": 10, "autoexpand": False},
            "template": None,
            "paper_bgcolor": "white",
            "plot_bgcolor": "white",
            "font": {"family": "system-ui, -apple-system, 'Segoe UI', Roboto, 'DejaVu Sans', sans-serif", "size": 12},
            "hovermode": "x unified",
            "dragmode": "zoom",
            "shapes": shapes + shaded,
            "annotations": annotations,
        }
    )
    return {
        "data": data,
        "layout": layout,
        "config": PLOTLY_CONFIG,
        "meta": {"stride": stride, "cursor_shapes": n_cursors, "shaded_shapes": len(shaded)},
    }
