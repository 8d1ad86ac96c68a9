"""Reports of the other run kinds: the hydraulic-robustness and rotary-rig experiments and a drive log.

Each run is real (shortened); the report must be self-contained, its tables
must carry the run's numbers, its plots the run's data and its 3D frames the
rig's kinematics of the run.
"""

import base64
import html
import json
import math
import re
import shutil

import numpy as np
import pytest
from browser import Browser, find_chromium
from report_support import artifacts_dir, assert_self_contained, decode, embedded, manoeuvre, plotly_in

from motionbase.cueing import washout as wo
from motionbase.errors import DataError
from motionbase.experiments.hydraulic_robustness import TrajectoryParams, run_hydraulic_robustness
from motionbase.experiments.rotary_rig import run_rotary_rig
from motionbase.live.loop import drive, write_stats
from motionbase.live.sinks import open_sink
from motionbase.live.sources import ReplaySource
from motionbase.live.stewart_stage import StewartStage
from motionbase.report.build import build_report, report_content, run_kind
from motionbase.report.scene import decode_typed

# JSBSim flights, MuJoCo runs, real-time loops or whole experiments: `pytest -m 'not slow'` skips them.
pytestmark = pytest.mark.slow


def table_rows(text: str, title: str) -> list[list[str]]:
    """The rows (header first) of the report table titled ``title``, cells as plain text."""
    m = re.search(rf"<h3>{re.escape(html.escape(title))}</h3>(.*?)</section>", text, re.S)
    assert m, f"no table {title!r}"
    return [
        [html.unescape(re.sub(r"<[^>]+>", "", c)) for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", tr, re.S)]
        for tr in re.findall(r"<tr>(.*?)</tr>", m.group(1), re.S)
    ]


def row(rows: list[list[str]], *first: str) -> list[str]:
    """The row whose first cells are ``first``."""
    found = [r for r in rows if tuple(r[: len(first)]) == first]
    assert len(found) == 1, (first, rows)
    return found[0]


def panel_traces(fig: dict, title: str) -> list[dict]:
    """The traces of the time-series panel whose title starts with ``title``."""
    titles = [a["text"] for a in fig["layout"]["annotations"]]
    i = next(i for i, s in enumerate(titles) if s.startswith(f"<b>{title}"))
    axis = "y" if i == 0 else f"y{i + 1}"
    return [tr for tr in fig["data"] if tr["yaxis"] == axis]


def series_panels(text: str) -> int:
    return embedded(text, "mb-series-figure")["meta"]["cursor_shapes"]


def scene_frames(text: str) -> tuple[dict, dict]:
    """The page's SCENE and its frames' arrays, decoded."""
    scene = embedded(text, "mb-scene")
    return scene, {k: decode_typed(v) for k, v in scene["frames"].items()}


def nearest(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample of ``t`` nearest each of ``times``."""
    return np.abs(np.asarray(t)[None, :] - np.asarray(times)[:, None]).argmin(axis=1)


def pictures(text: str) -> list[bytes]:
    return [base64.b64decode(d) for d in re.findall(r'<img [^>]*src="data:image/png;base64,([^"]+)"', text)]


# ----------------------------------------------------------------------------- hydraulic robustness


@pytest.fixture(scope="module")
def hydraulic_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("hydraulic")
    run_hydraulic_robustness(out, duration_s=0.5, cases=["A", "F"])
    return out, json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def hydraulic_report(hydraulic_run):
    out, _ = hydraulic_run
    return build_report(out).read_text(encoding="utf-8")


def test_the_experiment_writes_its_report(hydraulic_run, hydraulic_report):
    out, summary = hydraulic_run
    assert summary["kind"] == "hydraulic-robustness" and run_kind(out) == "hydraulic-robustness"
    assert (out / "report.html").is_file() and (out / "cases.parquet").is_file()
    assert_self_contained(hydraulic_report)


def test_hydraulic_tables_hold_the_summary(hydraulic_run, hydraulic_report):
    _, summary = hydraulic_run
    text = hydraulic_report
    rows = table_rows(text, "Control errors (paper 002 Table 1)")
    assert rows[0][3:] == ["e_p (mm)", "paper e_p (mm)", "e_v (mm/s)", "paper e_v (mm/s)"]
    assert len(rows) == 1 + len(summary["cases"]) == 3
    for case in summary["cases"]:
        r = row(rows, case["name"])
        assert r[1] == case["controller_text"]
        assert r[3:] == [
            f"{case['e_p_mm']:.3g}",
            f"{case['paper_e_p_mm']:.2f}",
            f"{case['e_v_mm_s']:.3g}",
            f"{case['paper_e_v_mm_s']:.2f}",
        ]
        extra = row(table_rows(text, "Further measures per case"), case["name"])
        assert extra[1:4] == [f"{case[k]:.3g}" for k in ("max_abs_e_mm", "cartesian_e_mm", "cartesian_e_deg")]
    verdicts = {r[0]: r[1] for r in table_rows(text, "Paper 002's conclusions")[1:]}
    assert summary["conclusions"]["A_smallest"] is True
    assert sorted(verdicts.values()) == ["holds"] + ["not checked"] * 6  # only A and F ran
    traj = dict(map(tuple, table_rows(text, "Trajectory (paper 002 eq. 53)")[1:]))
    assert traj["z1"] == f"{summary['trajectory']['z1']:g} m" and traj["tau"] == "6 s"
    diffs = table_rows(text, "Differences from paper 002")[1:]
    assert [r[0] for r in diffs] == list(summary["differences_from_paper"])
    # Every figure of the experiment, byte for byte.
    assert pictures(text) == [(hydraulic_run[0] / f).read_bytes() for f in summary["figures"]]


def test_hydraulic_plots_are_the_case_errors(hydraulic_run, hydraulic_report):
    _, summary = hydraulic_run
    fig = embedded(hydraulic_report, "mb-series-figure")
    for case in summary["cases"]:
        # The plotted errors give back the table's e_p and e_v (paper 002 eq. 54).
        for what, key in (("position", "e_p_mm"), ("velocity", "e_v_mm_s")):
            e = np.stack([decode(tr["y"]) for tr in panel_traces(fig, f"case {case['name']} {what} errors")], axis=1)
            assert e.shape == (500, 6)
            assert math.sqrt(np.mean(np.sum(e.astype(float) ** 2, axis=1))) == pytest.approx(case[key], rel=1e-5)


def test_hydraulic_3d_view_follows_eq_53(hydraulic_run, hydraulic_report, hydraulic):
    """The platform centre drawn is paper 002 eq. 53's r, turned from π0 (z up) into {B} (z down)."""
    _, summary = hydraulic_run
    scene, frames = scene_frames(hydraulic_report)
    p = TrajectoryParams(**summary["trajectory"])
    w = 2 * math.pi * p.f
    times = frames["t"]
    motion_t = report_content(hydraulic_run[0]).motion.t
    for k in (0, len(times) // 2, len(times) - 1):
        t = motion_t[nearest(motion_t, times[k : k + 1])[0]]  # the sample the frame shows
        centre = frames["poses"][k, 0, 9:]  # the platform's origin in {B}
        expected = [p.x * math.sin(w * t), -p.y * math.cos(w * t), -(p.z1 + p.z * math.sin(w * t))]
        np.testing.assert_allclose(centre, expected, atol=2e-6)
    # Legs run from the base joints.
    for j, link in enumerate(scene["links"]):
        np.testing.assert_allclose(link["from"][1], hydraulic.base_joints[j], atol=1e-6)
    assert times[-1] == pytest.approx(0.499) and len(times) == 26  # 0.5 s at 50 frames per s


# ----------------------------------------------------------------------------- rotary rig


@pytest.fixture(scope="module")
def rotary_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rotary")
    summary = run_rotary_rig(out, quick=True)
    return out, summary, (out / "report.html").read_text(encoding="utf-8")


def test_rotary_report(rotary_run):
    out, summary, text = rotary_run
    assert summary["kind"] == "rotary-rig" and run_kind(out) == "rotary-rig" and "report.html" in summary["files"]
    assert_self_contained(text)
    # The rig animated (paper 001's gimbal, issue 14), with its angle plots.
    scene, frames = scene_frames(text)
    motion = report_content(out).motion
    assert scene["kind"] == "rotary" and "<h2>Motion</h2>" in text and plotly_in(text)
    assert [name for _, name in scene["segments"]] == list(summary["manoeuvres"])
    np.testing.assert_allclose(frames["value"], motion.angles[nearest(motion.t, frames["t"])], atol=1e-6)
    assert series_panels(text) >= 3
    fits = table_rows(text, "Identification: validation fit (%)")
    for axis in ("roll", "pitch", "yaw"):
        r = row(fits, axis)
        assert r[-1] == f"{summary['fit_pct'][axis]:.1f}"
        assert r[1] == "{na}, {nb}, {nk}".format(**summary["orders"][axis])
        tuned = row(table_rows(text, "Table 1 analogue: gains and step response"), axis, "tuned (judged on rig)")
        step = summary["step"][axis]
        assert tuned[6:9] == [f"{step[k]:.3f}" for k in ("rise_s", "settling_s", "overshoot_pct")]
        rates = row(table_rows(text, "Table 2 analogue: rate limits from voltage saturation (deg/s)"), axis)
        assert rates[1:3] == [f"{summary['rate_limits_deg_s'][axis][k]:.3f}" for k in ("positive", "negative")]
        for name, m in summary["manoeuvres"].items():
            r = row(table_rows(text, "Flight manoeuvres: tracking"), name, m["source"], axis)
            assert r[3:] == [
                f"{m['metrics'][axis][k]:.3f}" for k in ("rms_error_deg", "max_error_deg", "lag_s", "rate_limited_s")
            ]
    assert html.escape("Tuned: the grid's gains judged on the rig") in text  # table1.md's note
    pngs = [f for f in summary["files"] if f.endswith(".png")]
    assert len(pngs) >= 17 and pictures(text) == [(out / f).read_bytes() for f in pngs]


# ----------------------------------------------------------------------------- drive log


@pytest.fixture(scope="module")
def drive_run(tmp_path_factory, electric):
    """2.5 s of live driving (then parking) from a replayed manoeuvre, logged to drive.csv with its stats."""
    out = tmp_path_factory.mktemp("drive")
    source = ReplaySource(manoeuvre(duration=12.0, scale=1.5), speed=4.0)
    stage = StewartStage(electric, wo.load_washout("paper-000"), rate_hz=250)
    stats = drive(
        stage,
        source,
        open_sink(f"file:{out / 'drive.csv'}", electric),
        rate_hz=250,
        duration_s=2.5,
    )
    data = write_stats(stats, out / "stats.json")
    log = np.loadtxt(out / "drive.csv", delimiter=",", skiprows=2)  # the header line, the CSV header
    return out, data, log


@pytest.fixture(scope="module")
def drive_report(drive_run):
    return build_report(drive_run[0]).read_text(encoding="utf-8")


def test_drive_report_tables(drive_run, drive_report, electric):
    out, stats, log = drive_run
    assert stats["kind"] == "drive" and run_kind(out) == "drive"
    assert not (out / "summary.json").exists()
    text = drive_report
    assert_self_contained(text)
    modes = {r[0]: r[1:] for r in table_rows(text, "Safety modes")[1:]}
    assert {k: int(v[0]) for k, v in modes.items()} == stats["modes"]
    assert sum(int(v[0]) for v in modes.values()) == stats["ticks"] == len(log)
    timing = row(table_rows(text, "Loop timing"), "loop jitter (|period − nominal|)")
    assert timing[2] == f"{stats['loop_jitter_us']['p99']:.0f} µs"
    end = dict(map(tuple, table_rows(text, "End of run")[1:]))
    assert end["exit reason"] == "duration reached" and end["parked"] == "yes"
    # Peak stroke use: extension over max − neutral, retraction over neutral − min, by hand.
    lim, mid = electric.limits, electric.neutral_lengths
    L = log[:, 1:]
    use = 100 * np.maximum((L - mid) / (lim.max_length - mid), (mid - L) / (mid - lim.min_length)).max(axis=0)
    velocity = 100 * np.abs(np.diff(L, axis=0) * 250).max(axis=0) / lim.max_velocity
    rows = table_rows(text, "Actuator use")
    for j in range(6):
        assert row(rows, str(j + 1))[1:3] == [f"{use[j]:.1f}", f"{velocity[j]:.1f}"]
    assert "electric-6dof (assumed" in text


def test_drive_plots_and_3d_view_are_the_log(drive_run, drive_report, electric):
    _, _, log = drive_run
    t, L = log[:, 0], log[:, 1:]
    series = embedded(drive_report, "mb-series-figure")
    lengths = panel_traces(series, "actuator lengths")
    for j in range(6):
        np.testing.assert_allclose(decode(lengths[j]["y"]), L[:, j], rtol=1e-6)
    np.testing.assert_allclose(decode(lengths[0]["x"]), t)
    velocity = panel_traces(series, "actuator velocities")
    np.testing.assert_allclose(decode(velocity[2]["y"])[1:], np.diff(L[:, 2]) * 250, rtol=1e-5, atol=1e-6)
    # The frames: forward kinematics of the logged lengths, leg by leg, at 50 frames per s of the log.
    scene, frames = scene_frames(drive_report)
    motion = report_content(drive_run[0]).motion
    times = frames["t"]
    assert len(times) == round((t[-1] - t[0]) * 50) + 1 and times[-1] == pytest.approx(t[-1])
    samples = nearest(t, motion.t[nearest(motion.t, times)])  # the log's sample behind each frame
    moved = False
    for k in range(0, len(times), 7):
        R, p = frames["poses"][k, 0, :9].reshape(3, 3), frames["poses"][k, 0, 9:]
        for j, link in enumerate(scene["links"]):
            np.testing.assert_allclose(link["from"][1], electric.base_joints[j], atol=1e-6)
            end = R @ np.asarray(link["to"][1]) + p
            assert np.linalg.norm(end - np.asarray(link["from"][1])) == pytest.approx(L[samples[k], j], abs=5e-6)
        moved |= not np.allclose(L[samples[k]], L[0])
    assert moved


def test_drive_files_are_found_and_checked(drive_run, tmp_path, hydraulic):
    out, stats, _ = drive_run
    # Any name, as long as the header is the sink's; the stats are found by their kind.
    shutil.copy(out / "drive.csv", tmp_path / "flight-3.csv")
    (tmp_path / "loop.json").write_text(json.dumps({**stats, "rig": "hydraulic-6dof"}))
    (tmp_path / "notes.csv").write_text("a,b\n1,2\n")
    assert run_kind(tmp_path) == "drive"
    # The rig the statistics name is used: an electric-6dof log does not fit hydraulic-6dof's stroke.
    with pytest.raises(DataError, match=r"length_\d = .* outside rig 'hydraulic-6dof'.*`rig`"):
        build_report(tmp_path)
    with pytest.raises(DataError, match="outside rig 'hydraulic-6dof'"):
        build_report(out, tmp_path / "x.html", rig=hydraulic)
    # Given explicitly, the right rig wins over the statistics.
    assert "electric-6dof (given)" in build_report(tmp_path, rig="electric-6dof").read_text()
    shutil.copy(out / "drive.csv", tmp_path / "flight-4.csv")
    with pytest.raises(DataError, match="several drive logs"):
        run_kind(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DataError, match=r"no summary.json .* and no drive log \(drive.csv"):
        build_report(empty)


# ----------------------------------------------------------------------------- a real browser


@pytest.mark.skipif(find_chromium() is None, reason="no chromium binary on PATH (apt-get install chromium)")
def test_reports_in_headless_chromium(drive_run, drive_report, rotary_run, tmp_path):
    _, frames = scene_frames(drive_report)
    shots = artifacts_dir(tmp_path)
    api = "window.motionbaseReport"
    with Browser.launch() as browser:
        page = browser.open((drive_run[0] / "report.html").resolve().as_uri())
        page.evaluate(f"{api}.ready", timeout=30)
        assert page.evaluate(f"{api}.frameCount") == len(frames["t"])
        k = 2 * len(frames["t"]) // 3
        page.evaluate(f"{api}.seek({k})")
        assert page.evaluate(f"[{api}.index(), {api}.view.frame]") == [k, k]
        assert page.evaluate("document.getElementById('mb-series').layout.shapes[0].x0") == pytest.approx(
            frames["t"][k]
        )
        # The cursor lines moved in place are where plotly.js itself draws them from the layout.
        cursors = (
            "Array.from(document.getElementById('mb-series').querySelectorAll('.shapelayer path[data-index]'))"
            ".map(p => p.getAttribute('d'))"
        )
        moved = page.evaluate(cursors)
        page.evaluate("Plotly.redraw(document.getElementById('mb-series')).then(() => true)", timeout=20)
        redrawn = page.evaluate(cursors)
        assert len(moved) == len(redrawn) == series_panels(drive_report)
        for a, b in zip(moved, redrawn):
            np.testing.assert_allclose(
                [float(v) for v in re.findall(r"[-\d.]+", a)], [float(v) for v in re.findall(r"[-\d.]+", b)], atol=0.01
            )
        # ... and still move after that redraw.
        page.evaluate(f"{api}.seek(3)")
        assert page.evaluate(cursors) != redrawn
        assert page.console_errors() == []
        (shots / "report_drive.png").write_bytes(page.screenshot(full_page=True))

        path = (rotary_run[0] / "report.html").resolve()
        page = browser.open(path.as_uri())
        page.evaluate(f"{api}.ready", timeout=30)
        images = page.evaluate("Array.from(document.images).map(i => i.complete && i.naturalWidth > 0)")
        assert len(images) >= 17 and all(images)
        _, rotary = scene_frames(rotary_run[2])
        assert page.evaluate(f"{api}.frameCount") == len(rotary["t"])
        page.evaluate(f"{api}.seek({len(rotary['t']) // 2})")
        assert page.evaluate(f"{api}.view.frame") == len(rotary["t"]) // 2
        assert page.evaluate("document.getElementById('mb-segment').textContent") in rotary_run[1]["manoeuvres"]
        assert page.console_errors() == []
        (shots / "report_rotary.png").write_bytes(page.screenshot(full_page=True))
        urls = page.requested_urls()
        assert urls and all(u == path.as_uri() or u.startswith("data:image/") for u in urls), urls
