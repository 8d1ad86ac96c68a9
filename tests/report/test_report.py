"""The HTML run report: self-contained, its 3D frames are the rig's kinematics, and it works in a real browser."""

import json
import re
import shutil
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from browser import Browser, find_chromium
from report_support import artifacts_dir, assert_self_contained, decode, embedded, manoeuvre, plotly_in

from motionbase.cueing import quality as cq
from motionbase.cueing.pipeline import run_cue, write_cue_run
from motionbase.cueing.washout import load_washout
from motionbase.errors import ConfigError, DataError
from motionbase.platform.kinematics import pose_to_transform
from motionbase.report.build import build_report, report_content, run_kind
from motionbase.report.content import Panel, Series
from motionbase.report.plotly_figures import PLOTLY_CONFIG, off_scale, series_figure, use_colour
from motionbase.report.render import render_html
from motionbase.report.scene import build_scene, decode_typed

POSE = [f"platform_{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw")]
LENGTHS = [f"length_{j}" for j in range(1, 7)]


def _write_run(electric, out, scale=1.0, fmt="parquet"):
    run = run_cue(manoeuvre(scale=scale), electric, load_washout("paper-000"))
    write_cue_run(run, out, fmt, figures=False)
    return out


@pytest.fixture(scope="module")
def run_dir(electric, tmp_path_factory):
    return _write_run(electric, tmp_path_factory.mktemp("cue"))


@pytest.fixture(scope="module")
def report(run_dir):
    path = build_report(run_dir)
    return path, path.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def table(run_dir):
    return pd.read_parquet(run_dir / "cue.parquet")


# ----------------------------------------------------------------------------- the file


def test_default_path_and_kind(run_dir, report):
    path, _ = report
    assert path == run_dir / "report.html"
    assert run_kind(run_dir) == "cue"


def test_report_is_self_contained(report):
    assert_self_contained(report[1])


def _scene(text):
    scene = embedded(text, "mb-scene")
    frames = {k: decode_typed(v) for k, v in scene["frames"].items()}
    return scene, frames


def _nearest(t, times):
    return np.abs(np.asarray(t)[None, :] - np.asarray(times)[:, None]).argmin(axis=1)


def test_the_page_draws_the_scene_of_the_run(run_dir, report):
    """The embedded SCENE is build_scene of the run's content, at 50 frames per second of run."""
    _, text = report
    content = report_content(run_dir)
    assert embedded(text, "mb-scene") == json.loads(json.dumps(build_scene(content.motion, content.attitude)))
    assert "MotionbaseScene.create" in text and plotly_in(text)
    # The controls the page promises, and a hint that says what the mouse does.
    for element in ("mb-play", "mb-back", "mb-forward", "mb-loop", "mb-slider", "mb-time", "mb-speed", "mb-magnify"):
        assert f'id="{element}"' in text
    assert re.findall(r'data-camera="(\w+)"', text) == ["iso", "front", "side", "top", "pilot"]
    assert "Drag to turn, wheel to zoom, double-click to reset" in text and "scroll to zoom" not in text
    assert 'title="step back one frame (← key)"' in text and 'title="step forward one frame (→ key)"' in text


def test_plots_cannot_send_the_data_away():
    """The plotly config has no Share / Chart Studio button and no server URL; hover shows the time in s."""
    t = np.linspace(0.0, 2.0, 201)
    fig = series_figure(t, (Panel("a", "m", (Series("one", np.sin(t)),)), Panel("b", "m", (Series("two", t),))))
    assert fig["config"] == PLOTLY_CONFIG
    assert PLOTLY_CONFIG["showSendToCloud"] is False and PLOTLY_CONFIG["plotlyServerURL"] == ""
    assert {"sendChartToCloud", "sendDataToCloud", "editInChartStudio"} <= set(PLOTLY_CONFIG["modeBarButtonsToRemove"])
    assert fig["layout"]["hovermode"] == "x unified"
    for axis in ("xaxis", "xaxis2"):
        assert fig["layout"][axis]["unifiedhovertitle"]["text"] == "t = %{x:.2f} s"
        assert fig["layout"][axis]["hoverformat"] == ".2f"


def test_a_limit_far_off_the_data_is_named_not_drawn():
    """A ±15 m/s² limit beside 0.2 m/s² of data would flatten the data: legend-only, and the title says so."""
    t = np.linspace(0.0, 10.0, 1001)
    ends = np.array([0.0, 10.0])

    def panel(amplitude):
        limits = tuple(Series("limit", np.array([v, v]), dash="dash", group="limit", t=ends) for v in (-15.0, 15.0))
        return Panel("actuator accelerations", "m/s²", (Series("actuator 1", amplitude * np.sin(t)), *limits))

    gentle, hard = series_figure(t, (panel(0.2),)), series_figure(t, (panel(9.0),))
    assert [tr.get("visible", True) for tr in gentle["data"]] == [True, "legendonly", "legendonly"]
    assert "limit ±15 m/s² off scale" in gentle["layout"]["annotations"][0]["text"]
    assert [tr.get("visible", True) for tr in hard["data"]] == [True, True, True]
    assert "off scale" not in hard["layout"]["annotations"][0]["text"]
    assert off_scale(panel(0.2).series[1], (-0.2, 0.2)) and not off_scale(panel(0.2).series[1], (-3.0, 3.0))
    assert not off_scale(panel(0.2).series[0], (-0.2, 0.2)), "a series on the run's time base is always drawn"


def test_pages_without_plots_carry_no_plotly(run_dir):
    """The rig alone needs no plotly.js; a page of tables alone no script at all."""
    content = report_content(run_dir)
    rig_only = render_html(replace(content, panels=()))
    assert not plotly_in(rig_only) and 'id="mb-series-figure"' not in rig_only and 'id="mb-scene"' in rig_only
    assert_self_contained(rig_only)
    tables_only = render_html(replace(content, panels=(), motion=None, attitude=None))
    assert "<script" not in tables_only and "<h2>Motion</h2>" not in tables_only
    with pytest.raises(ConfigError, match="frame_rate_hz"):
        build_report(run_dir, run_dir / "x.html", frame_rate_hz=0.0)


def test_frames_are_the_kinematics_of_the_samples(report, table, electric):
    _, text = report
    scene, frames = _scene(text)
    t = table["t"].to_numpy()
    times = frames["t"]
    assert len(times) == round((t[-1] - t[0]) * 50) + 1 == 601  # 12 s at 50 frames per s, both ends
    np.testing.assert_allclose(np.diff(times), 0.02, atol=1e-9)
    samples = _nearest(t, times)
    pose = table[POSE].to_numpy()
    lengths = table[LENGTHS].to_numpy()
    assert [link["from"][0] for link in scene["links"]] == [0] * 6 and [link["to"][0] for link in scene["links"]] == [
        1
    ] * 6
    for k in (0, len(times) // 3, len(times) - 1):
        R, p = frames["poses"][k, 0, :9].reshape(3, 3), frames["poses"][k, 0, 9:]
        r_ref, R_ref = pose_to_transform(electric, pose[samples[k]])
        np.testing.assert_allclose(R, R_ref, atol=2e-6)
        np.testing.assert_allclose(p, r_ref, atol=2e-6)
        for j, link in enumerate(scene["links"]):
            # Leg j runs from base joint d_j to platform joint r + R s_j (paper 002 eq. 6) ...
            a = np.asarray(link["from"][1])
            b = R @ np.asarray(link["to"][1]) + p
            np.testing.assert_allclose(a, electric.base_joints[j], atol=1e-6)
            np.testing.assert_allclose(link["to"][1], electric.platform_joints[j], atol=1e-6)
            # ... and is as long as the run's actuator.
            assert np.linalg.norm(b - a) == pytest.approx(lengths[samples[k], j], abs=5e-6)
        np.testing.assert_allclose(frames["value"][k], lengths[samples[k]], atol=2e-6)


def test_legs_are_coloured_by_stroke_use(report, table, electric):
    """The frames' stroke use is the summary's definition (cueing.quality.stroke_use) at each shown sample."""
    _, text = report
    _, frames = _scene(text)
    samples = _nearest(table["t"].to_numpy(), frames["t"])
    lengths = table[LENGTHS].to_numpy()
    lim = electric.limits
    for k in (0, 100, 250, 600):
        use = np.array(cq.stroke_use(lengths[[samples[k]]], lim.min_length, lim.max_length, electric.neutral_lengths))
        np.testing.assert_allclose(frames["use"][k], use / 100, atol=1e-5)
    # The run starts at rest: every leg at neutral.
    np.testing.assert_allclose(frames["use"][0], 0.0, atol=1e-3)
    assert frames["use"].max() > 0.2


def test_colour_scale():
    def rgb(u):
        return tuple(int(v) for v in re.findall(r"\d+", use_colour(u)))

    assert rgb(0.0) == (26, 152, 80)
    assert rgb(1.0) == (215, 48, 39)
    assert rgb(1.01) == (127, 0, 0)
    reds = [rgb(u)[0] - rgb(u)[1] for u in np.linspace(0, 1, 21)]
    assert all(b >= a for a, b in zip(reds, reds[1:])), "redder as the use grows"


def test_time_series_are_the_run(report, table, electric):
    _, text = report
    fig = embedded(text, "mb-series-figure")
    by_axis = {}
    for trace in fig["data"]:
        by_axis.setdefault(trace["yaxis"], []).append(trace)
    titles = [a["text"] for a in fig["layout"]["annotations"]]
    assert len(titles) == len(by_axis) == fig["meta"]["cursor_shapes"]

    def panel(title):
        i = next(i for i, s in enumerate(titles) if s.startswith(f"<b>{title}</b>"))
        return by_axis["y" if i == 0 else f"y{i + 1}"]

    t = table["t"].to_numpy()
    sim = next(tr for tr in panel("specific force f_x") if tr["name"] == "simulator")
    np.testing.assert_allclose(decode(sim["y"]), table["sim_f_x"], rtol=1e-6, atol=1e-6)
    assert sim["x0"] == pytest.approx(t[0]) and sim["dx"] == pytest.approx(t[1] - t[0])
    veh = next(tr for tr in panel("angular rate q") if tr["name"] == "vehicle")
    np.testing.assert_allclose(decode(veh["y"]), np.degrees(table["vehicle_q"]), rtol=1e-6, atol=1e-6)
    traces = panel("actuator lengths")
    for j in range(6):
        np.testing.assert_allclose(decode(traces[j]["y"]), table[f"length_{j + 1}"], rtol=1e-6)
    limits = sorted(tr["y"][0] for tr in traces if tr["name"] == "limit")
    assert limits == pytest.approx([electric.limits.min_length[0], electric.limits.max_length[0]])
    assert "tracking errors" not in " ".join(titles)  # a cue run has none


def test_tables(report, run_dir):
    _, text = report
    summary = json.loads((run_dir / "summary.json").read_text())
    use = re.search(r"<h3>Actuator use</h3>(.*?)</section>", text, re.S).group(1)
    for v in summary["peak_stroke_use_pct"]:
        assert f">{v:.1f}</td>" in use
    assert "None: every actuator stayed within" in text
    quality = re.search(r"<h3>Cue quality</h3>(.*?)</section>", text, re.S).group(1)
    assert len(re.findall(r"<tr>", quality)) == 7  # header + fx fy fz p q r
    fx = summary["cue_quality"]["fx"]
    assert f"<td>{fx['raw']['correlation']:.2f}</td>" in quality
    assert f"<td>{fx['perceived']['correlation']:.2f}</td>" in quality
    # Configuration: the rig and the washout with their parameters.
    assert "<td>electric-6dof</td>" in text and "<td>paper-000</td>" in text
    assert "<h3>Washout filters (paper-000)</h3>" in text or "translational.x.num" in text


def test_violations_are_listed(electric, tmp_path):
    run_dir = _write_run(electric, tmp_path, scale=3.0)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["violations"], "the hard manoeuvre must exceed a limit"
    text = build_report(run_dir).read_text()
    rows = re.search(r"<h3>Limit violations</h3>(.*?)</section>", text, re.S).group(1)
    assert rows.count("<tr>") == 1 + len(summary["violations"])
    _, frames = _scene(text)
    assert frames["use"].max() > 1.0, "a leg beyond its stroke is in the frames (drawn dark red)"


def test_csv_run_gives_the_same_animation(electric, tmp_path, report):
    csv_dir = _write_run(electric, tmp_path, fmt="csv")
    a = embedded(report[1], "mb-scene")["frames"]
    b = embedded(build_report(csv_dir).read_text(), "mb-scene")["frames"]
    assert a == b


def test_tracking_errors_shown_when_present(run_dir, tmp_path):
    frame = pd.read_parquet(run_dir / "cue.parquet")
    for j in range(1, 7):
        frame[f"error_{j}"] = 1e-3 * j * np.sin(frame["t"])
    out = tmp_path / "with-errors"
    out.mkdir()
    frame.to_parquet(out / "cue.parquet")
    shutil.copy(run_dir / "summary.json", out)
    fig = embedded(build_report(out).read_text(), "mb-series-figure")
    titles = [a["text"] for a in fig["layout"]["annotations"]]
    i = next(i for i, s in enumerate(titles) if "tracking errors" in s)
    errors = [tr for tr in fig["data"] if tr["yaxis"] == f"y{i + 1}"]
    np.testing.assert_allclose(decode(errors[2]["y"]), 3.0 * np.sin(frame["t"]), rtol=1e-5, atol=1e-6)  # mm


def test_downsampling(run_dir, tmp_path):
    text = build_report(run_dir, tmp_path / "small.html", max_frames=40, max_points=100).read_text()
    _, frames = _scene(text)
    assert len(frames["t"]) == 40 and frames["t"][0] == 0.0 and frames["t"][-1] == pytest.approx(12.0)
    _, frames = _scene(build_report(run_dir, tmp_path / "slow.html", frame_rate_hz=10.0).read_text())
    assert len(frames["t"]) == 121
    series = embedded(text, "mb-series-figure")
    sim = next(tr for tr in series["data"] if tr["name"] == "simulator")
    assert len(decode(sim["y"])) <= 100
    assert sim["dx"] == pytest.approx(series["meta"]["stride"] / 50.0)


def test_a_rig_that_did_not_make_the_run_is_refused(run_dir, hydraulic, tmp_path):
    with pytest.raises(DataError, match="does not match the run"):
        build_report(run_dir, tmp_path / "x.html", rig=hydraulic)


def test_bad_run_directories(run_dir, tmp_path):
    with pytest.raises(DataError, match="no summary.json"):
        build_report(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"kind": "drive-log"}))
    with pytest.raises(DataError, match="no report for run kind 'drive-log'"):
        build_report(tmp_path)
    frame = pd.read_parquet(run_dir / "cue.parquet").drop(columns=["length_4"])
    frame.to_parquet(tmp_path / "cue.parquet")
    shutil.copy(run_dir / "summary.json", tmp_path)
    with pytest.raises(DataError, match="missing column 'length_4'"):
        build_report(tmp_path)


# ----------------------------------------------------------------------------- a real browser


#: Pixels of the rig canvas within 6 of each given CSS colour (counted in the page).
CANVAS_COLOURS = """((colours) => {
  const c = document.getElementById('mb-rig'), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  const want = colours.map((s) => s.match(/\\d+/g).map(Number));
  const n = want.map(() => 0);
  for (let i = 0; i < d.length; i += 4) {
    for (let j = 0; j < want.length; j++) {
      const w = want[j];
      if (Math.abs(d[i] - w[0]) <= 6 && Math.abs(d[i + 1] - w[1]) <= 6 && Math.abs(d[i + 2] - w[2]) <= 6) n[j]++;
    }
  }
  return n;
})"""


@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="no chromium binary on PATH (apt-get install chromium)")
def test_report_in_headless_chromium(report, tmp_path):
    """The slider, a click on the slider and on a plot, play and pause move the rig, the time and the cursors."""
    path, text = report
    _, frames = _scene(text)
    times = frames["t"]
    api = "window.motionbaseReport"
    with Browser.launch() as browser:
        page = browser.open(path.resolve().as_uri())
        page.evaluate(f"{api}.ready", timeout=30)
        assert page.evaluate(f"{api}.frameCount") == len(times)
        assert page.evaluate(f"{api}.view.frame") == 0
        # Move the slider as a script in the page would: set it and fire its input event.
        k = 2 * len(times) // 3
        page.evaluate(
            f"(() => {{ const s = document.getElementById('mb-slider'); s.value = '{k}';"
            f" s.dispatchEvent(new Event('input')); return {api}.idle(); }})()"
        )
        assert page.evaluate(f"[{api}.index(), {api}.view.frame]") == [k, k]
        series = embedded(text, "mb-series-figure")["meta"]
        shapes = page.evaluate("document.getElementById('mb-series').layout.shapes.map(s => s.x0)")
        cursor = shapes[: series["cursor_shapes"]]  # the cursors come first, the false-cue shading after
        assert len(shapes) == series["cursor_shapes"] + series["shaded_shapes"]
        assert cursor == pytest.approx([times[k]] * len(cursor))
        assert page.evaluate("document.getElementById('mb-time').textContent") == f"t = {times[k]:.2f} s / 12.0 s"
        # The legs are drawn in their stroke-use colours.
        colours = page.evaluate(f"Array.from({list(map(float, frames['use'][k]))}, MotionbaseScene.useColour)")
        counts = page.evaluate(f"{CANVAS_COLOURS}({json.dumps(sorted(set(colours)))})")
        assert sum(counts) > 300, f"only {counts} pixels of leg colour on the canvas"
        # A real mouse click a quarter of the way along the slider.
        box = page.evaluate(
            "(() => { const r = document.getElementById('mb-slider').getBoundingClientRect();"
            " return [r.left, r.top, r.width, r.height]; })()"
        )
        page.click(box[0] + 0.25 * box[2], box[1] + box[3] / 2)
        clicked = page.evaluate(f"{api}.index()")
        assert abs(clicked - 0.25 * (len(times) - 1)) < 0.05 * len(times)
        assert page.evaluate(f"{api}.view.frame") == clicked
        # A click on a time-series plot at t = 9 s moves the animation there.
        at = page.evaluate(
            "(() => { const gd = document.getElementById('mb-series'), r = gd.getBoundingClientRect();"
            " const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;"
            " return [r.left + xa._offset + xa.l2p(9.0), r.top + ya._offset + ya._length / 2]; })()"
        )
        page.click(*at)
        page.wait_for(f"{api}.index() !== {clicked}")
        assert page.evaluate(f"{api}.times[{api}.index()]") == pytest.approx(9.0, abs=0.05)
        # Play advances the animation; pause stops it.
        at9 = page.evaluate(f"{api}.index()")
        page.evaluate(f"{api}.play()")
        page.wait_for(f"{api}.index() > {at9}", timeout=10)
        page.evaluate(f"{api}.pause()")
        assert page.evaluate(f"{api}.playing()") is False
        assert page.console_errors() == []
        urls = page.requested_urls()
        assert urls == [path.resolve().as_uri()], urls
        (artifacts_dir(tmp_path) / "report_screenshot.png").write_bytes(page.screenshot(full_page=True))


@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="no chromium binary on PATH (apt-get install chromium)")
def test_perceived_cues_and_false_cue_shading_in_headless_chromium(report, tmp_path):
    """The perceived-cue plots draw, their false-cue intervals are translucent red rectangles that stay put
    when the cursor moves, and the legend says what they are."""
    path, text = report
    series = embedded(text, "mb-series-figure")
    n_cursors, n_shaded = series["meta"]["cursor_shapes"], series["meta"]["shaded_shapes"]
    assert n_shaded > 0, "the test run must have false cues"
    titles = [a["text"] for a in series["layout"]["annotations"]]
    fx, fz = (
        next(i for i, s in enumerate(titles) if s.startswith(f"<b>perceived specific force {axis}"))
        for axis in ("f_x", "f_z")
    )
    with Browser.launch() as browser:
        page = browser.open(path.resolve().as_uri())
        page.wait_for("!!(window.motionbaseReport && window.motionbaseReport.ready)")
        page.evaluate("window.motionbaseReport.ready.then(() => true)", timeout=20)
        gd = "document.getElementById('mb-series')"
        # The perceived f_x plot: its title and both lines are drawn in its subplot.
        assert page.evaluate(
            f"Array.from({gd}.querySelectorAll('.annotation-text')).some(e => e.textContent.startsWith("
            "'perceived specific force f_x'))"
        )
        names = page.evaluate(f"{gd}._fullData.filter(d => d.yaxis === 'y{fx + 1}').map(d => d.name)")
        assert names == ["vehicle", "simulator"]
        drawn = page.evaluate(
            f"Array.from({gd}.querySelectorAll('g.subplot.x{fx + 1}y{fx + 1} .scatterlayer .trace path.js-line'))"
            ".map(p => (p.getAttribute('d') || '').length)"
        )
        assert len(drawn) == 2 and min(drawn) > 100, f"both lines drawn in the subplot, got paths {drawn}"

        def rects():
            return page.evaluate(
                f"Array.from({gd}.querySelectorAll('.shapelayer path[data-index]'))"
                f".filter(p => Number(p.getAttribute('data-index')) >= {n_cursors})"
                ".map(p => { const r = p.getBoundingClientRect(), s = getComputedStyle(p);"
                " return [Number(p.getAttribute('data-index')), r.left, r.width, r.height, s.fill, s.fillOpacity]; })"
            )

        before = sorted(rects())
        assert len(before) == n_shaded, "one drawn rectangle per false-cue interval"
        heights = page.evaluate(
            f"(() => {{ const fl = {gd}._fullLayout; return fl.shapes.slice({n_cursors}).map(s =>"
            " fl[s.yref.split(' ')[0].replace('y', 'yaxis')]._length); })()"
        )
        for (_, _, width, height, fill, opacity), subplot in zip(before, heights, strict=True):
            assert width > 0 and height == pytest.approx(subplot, abs=1.0), "spans the subplot's height"
            assert fill == "rgb(214, 39, 40)" and float(opacity) == pytest.approx(0.18)

        def legend(i):
            return page.evaluate(f"Array.from({gd}.querySelectorAll('g.legend{i + 1} text')).map(e => e.textContent)")

        assert legend(fx) == ["vehicle", "simulator", "false cue"]
        assert legend(fz) == ["vehicle", "simulator", "no false cue"]
        # Moving the cursor moves the cursors only.
        page.evaluate("window.motionbaseReport.seekTime(6.0)")
        page.evaluate("window.motionbaseReport.idle()")
        assert sorted(rects()) == before
        assert page.console_errors() == []
        shot = page.screenshot(full_page=True)
        (artifacts_dir(tmp_path) / "report_perceived_cues.png").write_bytes(shot)
        box = page.evaluate(
            f"(() => {{ const p = Array.from({gd}.querySelectorAll('.shapelayer path[data-index]'))"
            f".find(p => Number(p.getAttribute('data-index')) === {n_cursors}); const r = p.getBoundingClientRect();"
            " return [r.left + scrollX, r.top + scrollY, r.width, r.height]; })()"
        )
    from PIL import Image

    # The first rectangle is on screen: translucent red over white, (246, 221, 221), where no line crosses it.
    image = np.asarray(Image.open(artifacts_dir(tmp_path) / "report_perceived_cues.png").convert("RGB"), dtype=int)
    x0, y0, w, h = (int(round(v)) for v in box)
    inside = image[y0 + 2 : y0 + h - 2, x0 + 1 : x0 + w - 1].reshape(-1, 3)
    pink = np.abs(inside - np.array([246, 221, 221])).max(axis=1) <= 6
    assert pink.mean() > 0.5, f"only {pink.mean():.0%} of the first false-cue rectangle is shaded"


def test_run_text_cannot_break_out_of_the_embedded_json():
    """A run's text inside the page's JSON (a title, a series name) can neither close its <script> nor open
    the HTML comment (``<!--<script>``) that would swallow the scripts after it."""
    from motionbase.report.render import _json_for_script

    nasty = "<!--<script></script> & -->"
    text = _json_for_script({"name": nasty})
    assert not set("<>&") & set(text)
    assert json.loads(text) == {"name": nasty}
