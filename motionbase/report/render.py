"""HTML rendering: one self-contained page from a :class:`~motionbase.report.content.ReportContent`.

:func:`render_html` writes a single document that opens offline: the rig's
SCENE (:func:`motionbase.report.scene.build_scene`, plain JSON), its canvas
renderer (``static/scene3d.js`` and the scripts it needs, ``static/attitude.js``:
:func:`motionbase.report.assets.scene_scripts`), the page's style and
script (``static/report.css``, ``static/report.js``, read with
:func:`motionbase.report.assets.static_text`) and all data are embedded;
images are data URIs; nothing is fetched.

The rig and its controls work as soon as the page is parsed: the renderer is a
few kB of Canvas 2D.  plotly.js (about 4.8 MB), needed only for the time
series, is embedded gzip-compressed and base64-encoded in a ``<script
type="application/octet-stream">`` element; ``report.js`` decompresses it
(``DecompressionStream``, no network) and runs it after the first paint, with
a loading indicator over the plots meanwhile.  A page with no time series
carries no plotly.js at all.

The script links the rig and the time series: a cursor follows the animation,
a click on any plot moves the animation to that time; it exposes
``window.motionbaseReport`` (``ready``, ``seek``, ``play``, ...), which the
browser tests drive.
"""

from __future__ import annotations

import base64
import gzip
import html
import json
from functools import cache

from motionbase import __version__
from motionbase.report.assets import scene_scripts, static_text
from motionbase.report.content import Cell, Picture, ReportContent, RotaryMotion, Table
from motionbase.report.plotly_figures import MAX_POINTS, series_figure, use_colour
from motionbase.report.scene import build_scene

__all__ = ["FRAME_RATE_HZ", "MAX_FRAMES", "picture_html", "plotly_payload", "render_html", "table_html"]

#: The rig's animation: one frame per 1/FRAME_RATE_HZ s of run (the nearest sample), at most MAX_FRAMES.
FRAME_RATE_HZ = 50.0
MAX_FRAMES = 5000

_SPEEDS = (("0.25", "¼×"), ("0.5", "½×"), ("1", "1×"), ("2", "2×"), ("4", "4×"), ("8", "8×"))
_CAMERAS = (
    ("iso", "iso", "isometric view"),
    ("front", "front", "from ahead, looking aft"),
    ("side", "side", "from the right"),
    ("top", "top", "from above, forward up"),
    ("pilot", "pilot", "from the pilot's eye"),
)
_MAGNIFY = ("1", "2", "5", "10")


def _rig_pane(attitude: bool, rotary: bool, plots: bool) -> str:
    """The rig's pane: the canvas (and the attitude indicator), the playback bar, the view bar, the hint."""
    speeds = "".join(f'<option value="{v}"{" selected" if v == "1" else ""}>{label}</option>' for v, label in _SPEEDS)
    cameras = "".join(
        f'<button type="button" data-camera="{name}" title="camera: {title}" class="{"on" if name == "iso" else ""}"'
        f' aria-pressed="{"true" if name == "iso" else "false"}">{label}</button>'
        for name, label, title in _CAMERAS
    )
    magnify = "".join(f'<option value="{m}">×{m}</option>' for m in _MAGNIFY)
    indicator = (
        '<figure class="attitude"><figcaption>aircraft attitude</figcaption>'
        '<canvas id="mb-attitude" aria-label="aircraft attitude: horizon, heading, roll and pitch"></canvas></figure>'
        if attitude
        else ""
    )
    what = "rotary rig" if rotary else "rig"
    colours = "" if rotary else "Legs coloured by stroke use; "
    clicks = "click any plot to jump to that time; " if plots else ""
    return f"""
<div class="rig-pane">
  <div class="stage{" with-attitude" if attitude else ""}">
    <canvas id="mb-rig" class="rig" aria-label="the {what} in 3D"></canvas>{indicator}
  </div>
  <div class="controls playbar">
    <button id="mb-back" type="button" class="step" title="step back one frame (← key)">◀▮</button>
    <button id="mb-play" type="button" class="play" title="play / pause (space)">▶ play</button>
    <button id="mb-forward" type="button" class="step" title="step forward one frame (→ key)">▮▶</button>
    <button id="mb-loop" type="button" class="toggle" title="loop: start again at the end"
      aria-pressed="false">⟲ loop</button>
    <input id="mb-slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">
    <span id="mb-time" class="time">t = 0.00 s</span>
  </div>
  <div class="controls viewbar">
    <label>speed <select id="mb-speed" title="playback speed">{speeds}</select></label>
    <span class="cameras" role="group" aria-label="camera">{cameras}</span>
    <label title="magnify the motion about neutral (the rig drawn ×m its true displacement)">magnify
      <select id="mb-magnify">{magnify}</select></label>
    <span id="mb-segment" class="segment"></span>
  </div>
  <p class="hint">Drag to turn, wheel to zoom, double-click to reset. {colours}{clicks}space plays, ←/→ step.</p>
</div>"""


@cache
def plotly_payload() -> str:
    """plotly.js, gzip-compressed (deterministic: no timestamp) and base64-encoded, for the page to unpack."""
    from plotly.offline import get_plotlyjs

    return base64.b64encode(gzip.compress(get_plotlyjs().encode("utf-8"), compresslevel=9, mtime=0)).decode("ascii")


def _script(text: str) -> str:
    """An inline script element of ``text`` (a package file; nothing in it may close the element)."""
    return "<script>\n" + text.replace("</script", "<\\/script") + "</script>\n"


def _json_for_script(obj: object) -> str:
    """JSON safe inside a <script> element: ``<``, ``>`` and ``&`` as JSON escapes, so no text of a run (a
    title, a segment's name) can close the element or open a comment (``<!--<script>``) that swallows the next."""
    text = json.dumps(obj, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _cell_html(cell: object) -> str:
    if isinstance(cell, Cell):
        style = ""
        if cell.use is not None:
            style = f' style="background:{use_colour(cell.use).replace("rgb", "rgba").replace(")", ",0.35)")}"'
        cls = (' class="text long"' if len(cell.text) > 60 else ' class="text"') if cell.wrap else ""
        return f"<td{cls}{style}>{html.escape(cell.text)}</td>"
    if isinstance(cell, float):
        cell = format(cell, ".4g")
    return f"<td>{html.escape(str(cell))}</td>"


def table_html(table: Table) -> str:
    """One table as HTML (title, header, rows, note)."""
    # A column of prose is headed on the left, like its cells.
    prose = [
        any(isinstance(r[i], Cell) and r[i].wrap for r in table.rows if i < len(r)) for i in range(len(table.header))
    ]
    head = (
        "".join(
            ('<th class="text">' if prose[i] else "<th>") + f"{html.escape(h)}</th>" for i, h in enumerate(table.header)
        )
        if any(table.header)
        else ""
    )
    body = "".join("<tr>" + "".join(_cell_html(c) for c in row) + "</tr>" for row in table.rows)
    note = f'<p class="note">{html.escape(table.note)}</p>' if table.note else ""
    inner = (f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>" if table.rows else "") + note
    cls = "kv" if not any(table.header) else ""
    if table.collapsed:
        return f'<details class="table {cls}"><summary>{html.escape(table.title)}</summary>{inner}</details>'
    return f'<section class="table {cls}"><h3>{html.escape(table.title)}</h3>{inner}</section>'


def picture_html(picture: Picture) -> str:
    """One static figure, its image inline as a data URI (nothing to fetch)."""
    data = base64.b64encode(picture.data).decode("ascii")
    caption = (
        f"<figcaption><b>{html.escape(picture.title)}</b>"
        + (f" <span>{html.escape(picture.caption)}</span>" if picture.caption else "")
        + "</figcaption>"
    )
    return (
        f'<figure class="picture"><img alt="{html.escape(picture.title, quote=True)}" '
        f'src="data:{picture.mime};base64,{data}">{caption}</figure>'
    )


def _cards_html(content: ReportContent) -> str:
    return "".join(
        f'<div class="card {cls}"><div class="label">{html.escape(label)}</div>'
        f'<div class="value">{html.escape(value)}</div></div>'
        for label, value, cls in content.headline
    )


def render_html(
    content: ReportContent,
    max_frames: int = MAX_FRAMES,
    max_points: int = MAX_POINTS,
    frame_rate_hz: float = FRAME_RATE_HZ,
) -> str:
    """The whole report as one HTML document (scene, renderer, data and, when there are plots, plotly.js).

    Parameters
    ----------
    content : what to show.
    max_frames : at most this many frames of the rig's animation.
    max_points : at most this many points per time-series trace.
    frame_rate_hz : frames per second of run (each the nearest sample).
    """
    series = series_figure(content.t, content.panels, max_points) if content.panels else None
    scene = (
        build_scene(content.motion, content.attitude, frame_rate_hz=frame_rate_hz, max_frames=max_frames)
        if content.motion is not None
        else None
    )
    results = "".join(table_html(t) for t in content.tables)
    config = "".join(table_html(t) for t in content.config)
    motion = ""
    if scene is not None or series is not None:
        rig_pane = (
            _rig_pane("attitude" in scene["frames"], isinstance(content.motion, RotaryMotion), series is not None)
            if scene is not None
            else ""
        )
        series_pane = (
            '<div class="series-pane"><div id="mb-plots-loading" class="loading" role="status">'
            '<span class="spinner"></span>loading the plots…</div><div id="mb-series"></div></div>'
            if series is not None
            else ""
        )
        motion = f"""<h2>Motion</h2>
<div class="viewer{"" if scene is not None else " no-rig"}{"" if series is not None else " no-plots"}">{rig_pane}
{series_pane}
</div>"""
    figures = ""
    if content.figures:
        figures = (
            '<h2>Figures</h2>\n<div class="figures">' + "".join(picture_html(p) for p in content.figures) + "</div>"
        )
    # The rig's data and scripts first: it is drawn while the browser still parses the plots' (larger) part.
    scripts = ""
    if scene is not None:
        scripts += f'<script type="application/json" id="mb-scene">{_json_for_script(scene)}</script>\n'
        scripts += "".join(_script(static_text(name)) for name in scene_scripts("attitude" in scene["frames"]))
    if scene is not None or series is not None:
        scripts += _script(static_text("report.js"))
    if series is not None:
        scripts += f'<script type="application/json" id="mb-series-figure">{_json_for_script(series)}</script>\n'
        scripts += f'<script type="application/octet-stream" id="mb-plotly-gz">{plotly_payload()}</script>\n'
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="motionbase {html.escape(__version__)}">
<title>{html.escape(content.title)}</title>
<style>
{static_text("report.css")}</style>
</head>
<body>
<header><h1>{html.escape(content.title)}</h1><div class="sub">{html.escape(content.source_dir)}</div></header>
<main>
<div class="cards">{_cards_html(content)}</div>
{motion}
<h2>Results</h2>
<div class="tables">{results}</div>
{figures}
<h2>Configuration</h2>
<div class="tables">{config}</div>
<footer>motionbase {html.escape(__version__)} · self-contained report: opens offline, no network access.</footer>
</main>
{scripts}</body>
</html>
"""
