"""The HTML run report: self-contained, its 3D frames are the rig's kinematics, and it works in a real browser."""

import json
import re
import shutil

import numpy as np
import pandas as pd
import pytest
from browser import Browser, find_chromium
from report_support import artifacts_dir, assert_self_contained, decode, embedded, leg_traces, manoeuvre, xyz

from motionbase.cueing import quality as cq
from motionbase.cueing.pipeline import run_cue, write_cue_run
from motionbase.cueing.washout import load_washout
from motionbase.errors import DataError
from motionbase.platform.kinematics import pose_to_transform
from motionbase.report.build import build_report, run_kind
from motionbase.report.plotly_figures import use_colour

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


def test_frames_are_the_kinematics_of_the_samples(report, table, electric):
    _, text = report
    fig = embedded(text, "mb-rig-figure")
    frames = fig["frames"]
    samples = fig["meta"]["frame_samples"]
    n = len(table)
    assert len(frames) == min(n, 300) == len(samples)
    assert samples[0] == 0 and samples[-1] == n - 1
    np.testing.assert_allclose(fig["meta"]["frame_times"], table["t"].to_numpy()[samples], atol=1e-6)
    legs = leg_traces(fig)
    pose = table[POSE].to_numpy()
    lengths = table[LENGTHS].to_numpy()
    for k in (0, len(frames) // 3, len(frames) - 1):
        frame = frames[k]
        drawn = {trace: data for trace, data in zip(frame["traces"], frame["data"])}
        r, R = pose_to_transform(electric, pose[samples[k]])
        for j, trace in enumerate(legs):
            ends = xyz(drawn[trace])
            # Leg j runs from base joint d_j to platform joint r + R s_j (paper 002 eq. 6) ...
            np.testing.assert_allclose(ends[0], electric.base_joints[j], atol=1e-6)
            np.testing.assert_allclose(ends[1], r + R @ electric.platform_joints[j], atol=1e-6)
            # ... and is as long as the run's actuator.
            assert np.linalg.norm(ends[1] - ends[0]) == pytest.approx(lengths[samples[k], j], abs=2e-6)
    # The static traces show the same first frame.
    for j, trace in enumerate(legs):
        np.testing.assert_allclose(
            xyz(fig["data"][trace]), xyz({t: d for t, d in zip(frames[0]["traces"], frames[0]["data"])}[trace])
        )


def test_legs_are_coloured_by_stroke_use(report, table, electric):
    _, text = report
    fig = embedded(text, "mb-rig-figure")
    lengths = table[LENGTHS].to_numpy()
    lim = electric.limits
    for k in (0, 100, 250):
        sample = fig["meta"]["frame_samples"][k]
        drawn = dict(zip(fig["frames"][k]["traces"], fig["frames"][k]["data"]))
        use = np.array(cq.stroke_use(lengths[[sample]], lim.min_length, lim.max_length, electric.neutral_lengths)) / 100
        assert [drawn[t]["line"]["color"] for t in leg_traces(fig)] == [use_colour(u) for u in use]
    # The run starts at rest: every leg at neutral, green.
    assert {d["line"]["color"] for d in fig["frames"][0]["data"][-6:]} == {use_colour(0.0)}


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
    assert "translational.x.num" in text


def test_violations_are_listed(electric, tmp_path):
    run_dir = _write_run(electric, tmp_path, scale=3.0)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["violations"], "the hard manoeuvre must exceed a limit"
    text = build_report(run_dir).read_text()
    rows = re.search(r"<h3>Limit violations</h3>(.*?)</section>", text, re.S).group(1)
    assert rows.count("<tr>") == 1 + len(summary["violations"])
    fig = embedded(text, "mb-rig-figure")
    colours = {d["line"]["color"] for f in fig["frames"] for d in f["data"] if "line" in d}
    assert use_colour(1.5) in colours, "a leg beyond its stroke is drawn dark red"


def test_csv_run_gives_the_same_animation(electric, tmp_path, report):
    csv_dir = _write_run(electric, tmp_path, fmt="csv")
    a = embedded(report[1], "mb-rig-figure")["frames"]
    b = embedded(build_report(csv_dir).read_text(), "mb-rig-figure")["frames"]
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
    rig = embedded(text, "mb-rig-figure")
    assert len(rig["frames"]) == 40 and rig["meta"]["frame_samples"][-1] == 600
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


@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="no chromium binary on PATH (apt-get install chromium)")
def test_report_in_headless_chromium(report, tmp_path):
    path, text = report
    fig = embedded(text, "mb-rig-figure")
    leg = leg_traces(fig)[1]
    with Browser.launch() as browser:
        page = browser.open(path.resolve().as_uri())
        page.wait_for("!!(window.motionbaseReport && window.motionbaseReport.ready)")
        page.evaluate("window.motionbaseReport.ready.then(() => true)", timeout=20)
        api = "window.motionbaseReport"
        rig = "document.getElementById('mb-rig')"
        assert page.evaluate(f"{api}.frameCount") == len(fig["frames"])
        assert page.evaluate(f"{rig}._transitionData._frames.length") == len(fig["frames"])

        def drawn_leg():
            return np.array(page.evaluate(f"['x', 'y', 'z'].map(a => Array.from({rig}.data[{leg}][a]))")).T

        def frame_leg(k):
            return xyz(dict(zip(fig["frames"][k]["traces"], fig["frames"][k]["data"]))[leg])

        np.testing.assert_allclose(drawn_leg(), frame_leg(0))
        # Move the slider as a script in the page would: set it and fire its input event.
        k = 2 * len(fig["frames"]) // 3
        page.evaluate(
            f"(() => {{ const s = document.getElementById('mb-slider'); s.value = '{k}';"
            f" s.dispatchEvent(new Event('input')); return {api}.idle(); }})()"
        )
        assert page.evaluate(f"{api}.index()") == k
        assert not np.allclose(drawn_leg(), frame_leg(0)), "the leg must move"
        np.testing.assert_allclose(drawn_leg(), frame_leg(k))
        series = embedded(text, "mb-series-figure")["meta"]
        shapes = page.evaluate("document.getElementById('mb-series').layout.shapes.map(s => s.x0)")
        cursor = shapes[: series["cursor_shapes"]]  # the cursors come first, the false-cue shading after
        assert len(shapes) == series["cursor_shapes"] + series["shaded_shapes"]
        assert cursor == pytest.approx([fig["meta"]["frame_times"][k]] * len(cursor))
        assert page.evaluate("document.getElementById('mb-time').textContent").startswith(
            f"t = {fig['meta']['frame_times'][k]:.2f} s"
        )
        # A real mouse click a quarter of the way along the slider.
        box = page.evaluate(
            "(() => { const r = document.getElementById('mb-slider').getBoundingClientRect();"
            " return [r.left, r.top, r.width, r.height]; })()"
        )
        page.click(box[0] + 0.25 * box[2], box[1] + box[3] / 2)
        page.evaluate(f"{api}.idle()")
        clicked = page.evaluate(f"{api}.index()")
        assert abs(clicked - 0.25 * (len(fig["frames"]) - 1)) < 0.05 * len(fig["frames"])
        np.testing.assert_allclose(drawn_leg(), frame_leg(clicked))
        # A click on a time-series plot at t = 9 s moves the animation there.
        at = page.evaluate(
            "(() => { const gd = document.getElementById('mb-series'), r = gd.getBoundingClientRect();"
            " const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;"
            " return [r.left + xa._offset + xa.l2p(9.0), r.top + ya._offset + ya._length / 2]; })()"
        )
        page.click(*at)
        page.wait_for(f"{api}.index() !== {clicked}")
        page.evaluate(f"{api}.idle()")
        assert page.evaluate(f"{api}.times[{api}.index()]") == pytest.approx(9.0, abs=0.05)
        # Play advances the animation; pause stops it.
        page.evaluate(f"{api}.play()")
        page.wait_for(f"{api}.index() > {clicked}", timeout=10)
        page.evaluate(f"{api}.pause()")
        assert page.evaluate(f"{api}.playing()") is False
        page.evaluate(f"{api}.seek({k})")
        page.evaluate(f"{api}.idle()")

        assert page.console_errors() == []
        urls = page.requested_urls()
        assert urls and all(u.startswith(("file:", "data:", "blob:")) for u in urls), urls

        # The 3D view really rendered (WebGL): the legs' colours are on screen.
        shot = page.screenshot(full_page=True)
        out = artifacts_dir(tmp_path) / "report_screenshot.png"
        out.write_bytes(shot)
        box = page.evaluate(
            "(() => { const r = document.getElementById('mb-rig').getBoundingClientRect();"
            " return [r.left + scrollX, r.top + scrollY, r.width, r.height]; })()"
        )
        colours = {d["line"]["color"] for d in fig["frames"][k]["data"] if "line" in d and d["line"].get("width") == 11}
    from PIL import Image

    image = np.asarray(Image.open(out).convert("RGB"), dtype=int)
    x0, y0, w, h = (int(v) for v in box)
    view = image[y0 : y0 + h, x0 : x0 + w].reshape(-1, 3)
    wanted = np.array([[int(v) for v in re.findall(r"\d+", c)] for c in colours])
    near = np.min(np.abs(view[:, None, :] - wanted[None, :, :]).max(axis=2), axis=1) <= 6
    assert near.sum() > 300, f"only {near.sum()} pixels of leg colour in the 3D view"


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
