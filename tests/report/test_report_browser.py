"""The report page in headless Chromium as a user meets it: on a laptop screen, offline, playing smoothly.

A demo-like cue run (a take-off-like manoeuvre through the classical washout
onto the hydraulic rig, with the vehicle's attitude) and a rotary-rig page
built from a :class:`~motionbase.report.content.RotaryMotion` by hand.  The
measured figures (poses drawn per second, first paint, plotly ready) are
printed, never asserted as times: run with ``-s`` to see them.  Screenshots go
to ``$MOTIONBASE_ARTIFACTS`` when set.
"""

import json
import os
import re
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from browser import Browser, find_chromium
from report_support import artifacts_dir, manoeuvre

from motionbase.cueing.pipeline import run_cue, write_cue_run
from motionbase.cueing.washout import load_washout
from motionbase.report.build import build_report
from motionbase.report.content import Panel, ReportContent, RotaryMotion, Series, Table, VehicleAttitude
from motionbase.report.render import render_html

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(find_chromium() is None, reason="no chromium binary on PATH (apt-get install chromium)"),
]

API = "window.motionbaseReport"
#: The controls that must be on the first screen.
CONTROLS = ("mb-rig", "mb-play", "mb-back", "mb-forward", "mb-loop", "mb-slider", "mb-time", "mb-speed", "mb-magnify")
CAMERAS = ("iso", "front", "side", "top", "pilot")


@pytest.fixture(scope="module")
def cue_report(hydraulic, tmp_path_factory):
    """A 30 s cue run on the hydraulic rig (the demo's), with its report.

    ``$MOTIONBASE_DEMO_REPORT`` names another report to use instead (the real demo's, to measure it).
    """
    given = os.environ.get("MOTIONBASE_DEMO_REPORT")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("cue-browser")
    run = run_cue(manoeuvre(duration=30.0, rate=100.0), hydraulic, load_washout("paper-000"))
    write_cue_run(run, out, "parquet", figures=False)
    return build_report(out)


@pytest.fixture(scope="module")
def browser():
    with Browser.launch(width=1366, height=768) as b:
        yield b


def _open(browser, path, width=1366, height=768, init_script=None):
    page = browser.open(path.resolve().as_uri(), width=width, height=height, init_script=init_script)
    page.evaluate(f"{API}.ready", timeout=60)
    return page


def _box(page, selector):
    """[left, top, right, bottom] of the first element matching a CSS selector (viewport px)."""
    return page.evaluate(
        f"(() => {{ const r = document.querySelector({json.dumps(selector)}).getBoundingClientRect();"
        " return [r.left, r.top, r.right, r.bottom]; })()"
    )


def _centre(box):
    return (box[0] + box[2]) / 2, (box[1] + box[3]) / 2


def _plot_point(page, t, axis=""):
    """Page coordinates of time ``t`` half-way up the subplot of x axis ``axis`` ("", "2", ...)."""
    return page.evaluate(
        "(() => { const gd = document.getElementById('mb-series'), r = gd.getBoundingClientRect();"
        f" const xa = gd._fullLayout.xaxis{axis}, ya = gd._fullLayout.yaxis{axis};"
        f" return [r.left + xa._offset + xa.l2p({t}), r.top + ya._offset + ya._length / 2]; }})()"
    )


# ----------------------------------------------------------------------------- (a) nothing leaves the machine


def test_no_share_button_and_no_request_but_the_file(browser, cue_report, tmp_path):
    """No Share / Chart Studio button; load, play, seek, hover, zoom, every button and camera fetch nothing."""
    page = _open(browser, cue_report)
    titles = page.evaluate(
        "Array.from(document.querySelectorAll('.modebar-btn')).map(b => b.getAttribute('data-title'))"
    )
    assert titles, "the plots have a modebar"
    assert not [t for t in titles if any(w in (t or "") for w in ("Share", "Cloud", "Chart Studio", "Edit in"))], titles
    assert (
        page.evaluate(
            'document.querySelectorAll(\'[data-attr="sendChartToCloud"], [data-attr="sendDataToCloud"]\').length'
        )
        == 0
    )
    # Play and pause, seek, and every button of the pane, clicked with the mouse.
    for element in ("mb-play", "mb-play", "mb-back", "mb-forward", "mb-loop", "mb-loop"):
        page.click(*_centre(_box(page, f"#{element}")))
    page.evaluate(f"{API}.seekTime(12.0)")
    for name in CAMERAS:
        page.click(*_centre(_box(page, f'[data-camera="{name}"]')))
        assert page.evaluate(f"{API}.view.camera") == name
    for select, value in (("mb-speed", "8"), ("mb-magnify", "5"), ("mb-magnify", "1"), ("mb-speed", "1")):
        page.evaluate(
            f"(() => {{ const s = document.getElementById('{select}'); s.value = '{value}';"
            " s.dispatchEvent(new Event('change')); })()"
        )
    assert page.evaluate(f"{API}.view.magnify") == 1
    # The rig's mouse: drag, wheel, double-click.
    rig = _box(page, "#mb-rig")
    x, y = _centre(rig)
    page.drag(x, y, x + 80, y + 30)
    page.wheel(x, y, -240)
    page.double_click(x, y)
    # Hover over a plot, then zoom in time by dragging across it.
    page.hover(*_plot_point(page, 5.0))
    page.wait_for("document.querySelectorAll('.hoverlayer text').length > 0")
    x0, y0 = _plot_point(page, 5.0)
    x1, _ = _plot_point(page, 15.0)
    whole = page.evaluate("document.getElementById('mb-series')._fullLayout.yaxis.range.slice()")
    page.drag(x0, y0, x1, y0, steps=10)
    page.wait_for(
        "(() => { const r = document.getElementById('mb-series')._fullLayout.xaxis.range;"
        " return r[0] > 3 && r[1] < 17; })()"
    )
    # The y axes fit the data inside the time window (f_x between 5 and 15 s), not the whole run's.
    fitted = page.wait_for(
        f"(() => {{ const r = document.getElementById('mb-series')._fullLayout.yaxis.range;"
        f" return (r[0] !== {whole[0]} || r[1] !== {whole[1]}) && r.slice(); }})()"
    )
    assert whole[0] <= fitted[0] < fitted[1] <= whole[1] + 1e-9, (whole, fitted)
    # The modebar's own buttons (not the PNG download): zoom, pan, zoom in and out, autoscale, reset.
    clickable = page.evaluate(
        "Array.from(document.querySelectorAll('.modebar-btn')).map(b => b.getAttribute('data-title'))"
        ".filter(t => t && !/download|png|snapshot/i.test(t))"
    )
    for title in clickable:
        page.evaluate(
            f"document.querySelector('.modebar-btn[data-title={json.dumps(title)}]').dispatchEvent("
            "new MouseEvent('click', {bubbles: true}))"
        )
    page.evaluate(f"{API}.play()")
    time.sleep(0.5)
    page.evaluate(f"{API}.pause()")
    assert page.console_errors() == []
    urls = page.requested_urls()
    assert urls == [cue_report.resolve().as_uri()], urls


# ----------------------------------------------------------------------------- (b) a laptop's first screen


@pytest.mark.parametrize("height", [768, 657])
def test_controls_fit_the_first_screen(browser, cue_report, tmp_path, height):
    """At 1366×768 (and the ≈657 px a browser leaves of it) the rig and every control show without scrolling."""
    page = _open(browser, cue_report, 1366, height)
    inner = page.evaluate("[innerWidth, innerHeight, scrollY, document.documentElement.scrollWidth]")
    assert inner == [1366, height, 0, 1366], "no scroll, no horizontal overflow"
    selectors = [f"#{c}" for c in CONTROLS] + [f'[data-camera="{c}"]' for c in CAMERAS] + ["#mb-attitude"]
    for selector in selectors:
        left, top, right, bottom = _box(page, selector)
        assert 0 <= left and right <= 1366 and 0 <= top and bottom <= height, (selector, [left, top, right, bottom])
        assert right - left > 4 and bottom - top > 4, selector
    rig = _box(page, "#mb-rig")
    assert rig[3] - rig[1] >= 220 and rig[2] - rig[0] >= 300, f"a usable rig view, got {rig}"
    assert "aircraft attitude" in page.evaluate("document.querySelector('figure.attitude').textContent")
    assert page.console_errors() == []
    (artifacts_dir(tmp_path) / f"report_1366x{height}_initial.png").write_bytes(page.screenshot(full_page=False))


# ----------------------------------------------------------------------------- (c) the axes are labelled


def test_axes_and_actuators_are_labelled_inside_the_canvas(browser, cue_report, tmp_path):
    page = _open(browser, cue_report)
    size = page.evaluate(
        "(() => { const r = document.getElementById('mb-rig').getBoundingClientRect(); return [r.width, r.height]; })()"
    )
    shots = artifacts_dir(tmp_path)
    for name in CAMERAS:
        page.evaluate(f"{API}.camera('{name}')")
        labels = {label["text"]: label for label in page.evaluate(f"{API}.drawnLabels()")}
        # The axis triad always; every actuator number from the orbit cameras (the pilot sees only some legs).
        for text in ("x forward", "y right", "z down", *("123456" if name != "pilot" else "")):
            assert text in labels, (name, sorted(labels))
            label = labels[text]
            assert 0 <= label["x"] <= size[0] and 0 <= label["y"] <= size[1], (name, label, size)
        (shots / f"report_camera_{name}.png").write_bytes(page.screenshot(full_page=False))
    assert page.console_errors() == []


# ----------------------------------------------------------------------------- (d) smooth playback


def test_playback_draws_many_poses_in_step_with_the_clock(browser, cue_report, tmp_path):
    page = _open(browser, cue_report)
    frames, duration = page.evaluate(f"[{API}.frameCount, {API}.times[{API}.frameCount - 1] - {API}.times[0]]")
    assert frames == round(duration * 50) + 1, "50 frames per second of run"
    page.evaluate(f"{API}.seek(0)")
    start = page.evaluate(f"[{API}.drawnPoses(), performance.now()]")
    page.evaluate(f"{API}.play()")
    time.sleep(1.5)
    (artifacts_dir(tmp_path) / "report_1366x768_playing.png").write_bytes(page.screenshot(full_page=False))
    time.sleep(1.5)
    end = page.evaluate(
        f"(() => {{ {API}.pause(); return [{API}.drawnPoses(), performance.now(), {API}.times[{API}.index()]]; }})()"
    )
    poses, elapsed = end[0] - start[0], (end[1] - start[1]) / 1000
    print(
        f"\nplayback: {poses / elapsed:.1f} poses/s at 1× ({poses} poses in {elapsed:.2f} s, run time {end[2]:.2f} s)"
    )
    assert poses >= 1
    assert 0.5 <= end[2] / elapsed <= 1.5, "the run's clock keeps to the wall clock"
    # What one step costs: the rig drawn and the fourteen cursors moved (no plotly redraw).
    cost = page.evaluate(
        f"(() => {{ const t0 = performance.now(); for (let k = 0; k < 200; k++) {API}.seek(k);"
        " return (performance.now() - t0) / 200; })()"
    )
    rig = page.evaluate(f"{API}.view.lastDrawMs")
    print(f"playback: one step {cost:.2f} ms (rig drawn in {rig:.2f} ms, the rest the cursors, slider and labels)")
    assert page.console_errors() == []


# ----------------------------------------------------------------------------- (e) something useful at once

#: Installed before the page's scripts: when plotly.js defines window.Plotly, note whether the loading
#: indicator was up and the rig already drawn.
WATCH_PLOTLY = """
Object.defineProperty(window, "Plotly", { configurable: true, get() { return undefined; }, set(v) {
  window.__mbAtPlotly = { loading: !!document.getElementById("mb-plots-loading"),
                          rigDrawn: !!(window.motionbaseReport && window.motionbaseReport.firstPaintMs),
                          ms: performance.now() };
  Object.defineProperty(window, "Plotly", { value: v, writable: true, configurable: true });
} });
"""


def test_the_rig_paints_first_and_a_loading_state_covers_the_plots(browser, cue_report):
    page = _open(browser, cue_report, init_script=WATCH_PLOTLY)
    first, ready = page.evaluate(f"[{API}.firstPaintMs, {API}.plotlyReadyMs]")
    print(
        f"\nfirst paint (rig drawn): {first:.0f} ms; plotly ready: {ready:.0f} ms; file {cue_report.stat().st_size:,} B"
    )
    at = page.evaluate("window.__mbAtPlotly")
    assert at and at["loading"] and at["rigDrawn"], at
    assert first < at["ms"] <= ready
    assert page.evaluate("document.getElementById('mb-plots-loading')") is None
    assert page.evaluate("document.querySelectorAll('#mb-series .main-svg').length") > 0
    assert page.console_errors() == []


# ----------------------------------------------------------------------------- (g) hover says the time with its unit


def test_hover_label_shows_the_time_in_seconds(browser, cue_report):
    page = _open(browser, cue_report)
    page.hover(*_plot_point(page, 7.5, "2"))
    text = page.wait_for(
        "(() => { const t = Array.from(document.querySelectorAll('.hoverlayer text')).map(e => e.textContent);"
        " return t.length ? t.join(' | ') : null; })()"
    )
    found = re.match(r"t = (\d+\.\d\d) s \| ", text)
    assert found and float(found.group(1)) == pytest.approx(7.5, abs=0.3), text
    assert re.search(r"vehicle: -?[\d.e+-]+ deg/s", text), text
    assert page.console_errors() == []


# ----------------------------------------------------------------------------- (h) the rotary rig


def _rotary_content(panels=()):
    t = np.linspace(0.0, 20.0, 2001)
    angles = np.stack([0.3 * np.sin(0.6 * t), 0.2 * np.sin(0.4 * t + 1.0), 0.8 * np.sin(0.2 * t)], axis=1)
    motion = RotaryMotion(
        t,
        angles,
        np.radians([-45.0, -30.0, -170.0]),
        np.radians([45.0, 30.0, 170.0]),
        reference=0.9 * angles,
        segments=((0.0, "roll sweep"), (10.0, "coordinated turn")),
    )
    attitude = VehicleAttitude(t, *angles.T)
    table = Table("Fit", ("axis", "fit (%)"), (("roll", 96.9),))
    return ReportContent("rotary-rig", "rotary rig (hand-made)", t, motion, panels, (table,), (), attitude=attitude)


def test_rotary_rig_animates_without_plotly(browser, tmp_path):
    path = tmp_path / "rotary.html"
    path.write_text(render_html(_rotary_content()), encoding="utf-8")
    page = _open(browser, path)
    assert page.evaluate("[!!document.getElementById('mb-plotly-gz'), typeof window.Plotly]") == [False, "undefined"]
    assert page.evaluate(f"{API}.view.frame") == 0
    before = page.evaluate(f"[{API}.drawnPoses(), Number(document.getElementById('mb-slider').value)]")
    page.evaluate(f"{API}.play()")
    time.sleep(1.0)
    page.evaluate(f"{API}.pause()")
    after = page.evaluate(f"[{API}.drawnPoses(), Number(document.getElementById('mb-slider').value)]")
    assert after[0] > before[0] + 5 and after[1] > before[1], (before, after)
    page.evaluate(f"{API}.seekTime(12.0)")
    assert page.evaluate("document.getElementById('mb-time').textContent") == "t = 12.00 s / 20.0 s"
    assert page.evaluate("document.getElementById('mb-segment').textContent") == "coordinated turn"
    for name in CAMERAS:
        page.click(*_centre(_box(page, f'[data-camera="{name}"]')))
    # Loop: from near the end, playback wraps to the start instead of stopping.
    page.click(*_centre(_box(page, "#mb-loop")))
    assert page.evaluate(f"{API}.loop()") is True
    frames = page.evaluate(f"{API}.frameCount")
    page.evaluate(f"{API}.seek({frames - 10})")
    page.evaluate(f"{API}.play()")
    page.wait_for(f"{API}.index() < {frames - 10}", timeout=10)
    assert page.evaluate(f"{API}.playing()") is True
    page.evaluate(f"{API}.pause()")
    labels = {label["text"] for label in page.evaluate(f"{API}.drawnLabels()")}
    assert {"x forward", "y right", "z down"} <= labels
    assert page.console_errors() == []
    assert page.requested_urls() == [path.resolve().as_uri()]
    (artifacts_dir(tmp_path) / "report_rotary_1366x768.png").write_bytes(page.screenshot(full_page=False))


def test_rotary_rig_with_panels_loads_plotly(browser, tmp_path):
    content = _rotary_content()
    panel = Panel("roll", "deg", (Series("rig", np.degrees(content.motion.angles[:, 0])),))
    path = tmp_path / "rotary-panels.html"
    path.write_text(render_html(replace(content, panels=(panel,))), encoding="utf-8")
    page = _open(browser, path)
    assert page.evaluate("typeof window.Plotly") == "object"
    page.evaluate(f"{API}.seekTime(5.0)")
    assert page.evaluate("document.getElementById('mb-series').layout.shapes[0].x0") == pytest.approx(5.0, abs=0.02)
    assert page.console_errors() == []
