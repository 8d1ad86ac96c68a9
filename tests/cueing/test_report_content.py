"""The cue run's report content: its tables from the summary, the perceived cues and their false cues shaded."""

import json

import numpy as np
import pandas as pd
import pytest
from report_support import manoeuvre

from motionbase.cueing import quality as cq
from motionbase.cueing.filters import ContinuousFilter
from motionbase.cueing.perception import DEFAULT_MODEL, perceive, rest_output, vestibular_model
from motionbase.cueing.pipeline import run_cue, write_cue_run
from motionbase.cueing.report_content import FALSE_CUE_COLOUR, _quality_table, cue_content, delay_text
from motionbase.cueing.washout import load_washout
from motionbase.cueing.washout_table import filter_terms
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion
from motionbase.report.plotly_figures import series_figure


def test_delays_at_the_search_limit_are_bounds():
    """A delay whose correlation peak lay on the ±2 s search edge is at least that long, in its direction."""
    assert delay_text(0.123) == "0.12"
    assert delay_text(2.0, True) == "≥ 2.00"
    assert delay_text(-2.0, True) == "≤ −2.00"  # a lead of at least 2 s: at most −2 (a true minus sign)
    assert delay_text(-0.25) == "−0.25"
    assert delay_text(None, True) == "–"
    quality = {
        "fx": {
            "raw": {"rms_error": 0.5, "correlation": 0.9, "delay_s": -2.0, "delay_at_search_limit": True},
            "perceived": {"rms_error": 0.4, "correlation": -0.8, "delay_s": 0.1, "delay_at_search_limit": False},
        }
    }
    (row,) = _quality_table(quality).rows
    assert row == ("fx", "m/s²", "0.5", "0.90", "≤ −2.00", "0.4", "−0.80", "0.10")


# ----------------------------------------------------------------------------- perceived cues and false cues

AXES = ("fx", "fy", "fz", "p", "q", "r")
COLUMNS = ("f_x", "f_y", "f_z", "p", "q", "r")
PERCEIVED_TITLES = [
    "perceived specific force f_x − rest",
    "perceived angular rate p",
    "perceived specific force f_y − rest",
    "perceived angular rate q",
    "perceived specific force f_z − rest",
    "perceived angular rate r",
]
#: Title of the perceived panel of each axis, in AXES order.
TITLE_OF = dict(zip(AXES, [PERCEIVED_TITLES[i] for i in (0, 2, 4, 1, 3, 5)], strict=True))


@pytest.fixture(scope="module")
def cue_run(electric, tmp_path_factory):
    """The classical washout on a surge, sway and heave pulse with rate pulses: false cues on five axes."""
    run = run_cue(manoeuvre(), electric, load_washout("paper-000"))
    out = tmp_path_factory.mktemp("cue")
    write_cue_run(run, out, figures=False)
    return run, out, cue_content(out)


def panels_by_title(content):
    return {p.title: p for p in content.panels}


def intervals(events: dict) -> list[tuple[float, float]]:
    return [(e["start_s"], e["end_s"]) for e in events["events"]]


def test_perceived_panels_are_both_cues_through_the_vestibular_model(cue_run):
    """Six panels after the raw cues: the aircraft's motion and the pilot's cue, each through perception.perceive."""
    run, _, content = cue_run
    titles = [p.title for p in content.panels]
    assert titles[6:8] == ["vehicle attitude", "vehicle heading (yaw, unwrapped)"], "after the raw cues"
    assert titles[8:14] == PERCEIVED_TITLES, "then the perceived cues, forces left and rates right"
    model = vestibular_model(DEFAULT_MODEL)
    rest = rest_output(model)
    seen = {}
    for side, motion in (("vehicle", run.vehicle), ("simulator", run.cue)):
        p = perceive(model, motion)
        seen[side] = np.column_stack([p.specific_force, p.angular_velocity]) - rest
    by_title = panels_by_title(content)
    for j, axis in enumerate(AXES):
        panel = by_title[TITLE_OF[axis]]
        assert panel.unit == ("m/s²" if j < 3 else "deg/s")
        scale = 1.0 if j < 3 else np.degrees(1.0)
        assert [s.name for s in panel.series] == ["vehicle", "simulator"]
        for s in panel.series:
            assert s.t is None, "on the run's time base, under the same cursor as the other plots"
            np.testing.assert_allclose(s.y, scale * seen[s.name][:, j], rtol=1e-12, atol=1e-12)
    # Not the raw cue: the otolith senses 0.4 of a sustained force and the canals adapt.
    fx = by_title[TITLE_OF["fx"]].series[0].y
    assert np.max(np.abs(fx - run.vehicle.specific_force[:, 0])) > 0.5
    # Heave is shown as the deviation from the 1-g rest response, the series false cues are counted on.
    fz = by_title[TITLE_OF["fz"]].series[1].y
    assert abs(fz[0]) < 1e-6 and rest[2] == pytest.approx(-0.4 * STANDARD_GRAVITY, rel=1e-6)


def test_false_cue_intervals_are_quality_false_cues(cue_run):
    """Each perceived panel shades exactly the perceived false-cue events of quality.false_cues (and the summary)."""
    run, out, content = cue_run
    summary = json.loads((out / "summary.json").read_text())
    expected = cq.false_cues(run.vehicle, run.cue)
    by_title = panels_by_title(content)
    shaded_axes = 0
    for axis in AXES:
        (shading,) = by_title[TITLE_OF[axis]].shaded
        want = intervals(expected[axis]["perceived"])
        assert list(shading.intervals) == want == intervals(summary["false_cues"][axis]["perceived"])
        assert shading.color == FALSE_CUE_COLOUR
        assert shading.name == ("false cue" if want else "no false cue")
        shaded_axes += bool(want)
    assert shaded_axes >= 4, "the washout's return and tilt give false cues on most axes of this manoeuvre"
    np.testing.assert_allclose(by_title[TITLE_OF["fy"]].shaded[0].intervals, [(4.24, 6.06), (7.28, 9.84)], atol=1e-9)
    # Only the perceived panels are shaded.
    assert all(not p.shaded for p in content.panels if p.title not in PERCEIVED_TITLES)
    # The note of the false-cue table says what the shading is.
    (table,) = [t for t in content.tables if t.title == "False cues"]
    assert "shaded red on the perceived-cue plots" in table.note and DEFAULT_MODEL in table.note


def test_the_shading_is_drawn_as_rectangles_after_the_cursors(cue_run):
    """In the plotly figure: one translucent-red rect per interval over the panel's height, the cursors first."""
    _, _, content = cue_run
    fig = series_figure(content.t, content.panels)
    n = fig["meta"]["cursor_shapes"]
    assert n == len(content.panels)
    shapes = fig["layout"]["shapes"]
    assert all(s["type"] == "line" for s in shapes[:n])
    rects = shapes[n:]
    n_shaded = sum(len(sh.intervals) for p in content.panels for sh in p.shaded)
    assert len(rects) == fig["meta"]["shaded_shapes"] == n_shaded > 0
    for i, panel in enumerate(content.panels):
        suffix = "" if i == 0 else str(i + 1)
        mine = [s for s in rects if s["xref"] == f"x{suffix}"]
        want = [iv for sh in panel.shaded for iv in sh.intervals]
        assert [(s["x0"], s["x1"]) for s in mine] == want
        for k, s in enumerate(mine):
            assert s["yref"] == f"y{suffix} domain" and (s["y0"], s["y1"]) == (0, 1)
            assert s["fillcolor"] == FALSE_CUE_COLOUR and s["layer"] == "below"
            assert s["showlegend"] == (k == 0) and s["name"] == "false cue"  # one legend entry per panel
            assert s["legend"] == ("legend" if i == 0 else f"legend{i + 1}")
    # A panel without false cues says so in its legend (a legend-only entry, no data).
    fz = PERCEIVED_TITLES.index(TITLE_OF["fz"]) + 8
    entry = [d for d in fig["data"] if d["yaxis"] == f"y{fz + 1}" and d["name"] == "no false cue"]
    assert len(entry) == 1 and entry[0]["x"] == [None] and entry[0]["showlegend"]


@pytest.fixture(scope="module")
def at_rest(electric, tmp_path_factory):
    """A run of an aircraft at rest: the platform stays at neutral and the simulator gives no cue."""
    t = np.arange(0.0, 10.0 + 1e-9, 0.02)
    f = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    zeros = np.zeros((t.size, 3))
    run = run_cue(VehicleMotion(t, f, zeros, zeros, zeros), electric, load_washout("paper-000"))
    out = tmp_path_factory.mktemp("rest")
    write_cue_run(run, out, figures=False)
    return out


def _with(run_dir, tmp_path, change):
    """A copy of a run directory whose cue table ``change(frame)`` edits."""
    frame = pd.read_parquet(run_dir / "cue.parquet")
    change(frame)
    out = tmp_path / "edited"
    out.mkdir()
    frame.to_parquet(out / "cue.parquet", index=False)
    (out / "summary.json").write_text((run_dir / "summary.json").read_text())
    return out, frame


def test_a_known_false_cue_is_shaded_exactly_there(at_rest, tmp_path):
    """A 1 m/s² sway cue from 2 s to 4 s that the resting aircraft never had: one false cue, on sway only, 2…4 s."""

    def sway_pulse(frame):
        frame["sim_f_y"] = np.where((frame["t"] >= 2.0) & (frame["t"] < 4.0), 1.0, 0.0)

    run_dir, frame = _with(at_rest, tmp_path, sway_pulse)
    by_title = panels_by_title(cue_content(run_dir))
    for axis in AXES:
        (shading,) = by_title[TITLE_OF[axis]].shaded
        if axis != "fy":
            assert shading.intervals == () and shading.name == "no false cue", axis
    (fy,) = by_title[TITLE_OF["fy"]].shaded[0].intervals
    # The otolith passes the onset at once (gain 2K over its lead-lag) and, 0.4 of it sustained, stays above
    # the 0.17 m/s² threshold until the cue ends.
    assert fy[0] == pytest.approx(2.0, abs=0.025) and fy[1] == pytest.approx(4.0, abs=0.05)
    # Exactly quality.false_cue_events of the perceived sway, computed here from the table.
    model = vestibular_model(DEFAULT_MODEL)
    t = frame["t"].to_numpy()
    zeros = np.zeros((t.size, 3))

    def motion(prefix):
        cue = frame[[f"{prefix}_{c}" for c in COLUMNS]].to_numpy()
        return VehicleMotion(t, cue[:, :3], cue[:, 3:], zeros, zeros)

    rest = rest_output(model)[1]
    v, s = (perceive(model, motion(p)).specific_force[:, 1] - rest for p in ("vehicle", "sim"))
    events = cq.false_cue_events(v, s, t, model.specific_force_threshold[1])
    assert events["count"] == 1 and intervals(events) == [fy]


def test_runs_without_the_cue_columns_or_a_uniform_time_still_build(at_rest, tmp_path):
    """Old or hand-made tables: no perceived panels where a cue column is missing; a note where time is jittered."""

    def drop_a_cue_column(frame):
        del frame["sim_q"]

    run_dir, _ = _with(at_rest, tmp_path, drop_a_cue_column)
    titles = [p.title for p in cue_content(run_dir).panels]
    assert not any(t.startswith("perceived") for t in titles) and "actuator lengths" in titles

    def jitter(frame):
        frame.loc[5, "t"] += 0.005

    (tmp_path / "second").mkdir()
    run_dir, _ = _with(at_rest, tmp_path / "second", jitter)
    content = cue_content(run_dir)
    assert not any(p.title.startswith("perceived") for p in content.panels)
    (note,) = [t for t in content.tables if t.title == "Perceived cues"]
    assert note.note.startswith("Not shown:") and "uniform sample interval" in note.note


# ----------------------------------------------------------------------------- the vehicle's attitude


def test_the_vehicle_attitude_is_the_tables_columns(at_rest, tmp_path):
    """content.attitude holds the vehicle_roll/pitch/yaw columns (rad); the panels show them in deg, yaw unwrapped."""

    def turning(frame):
        t = frame["t"].to_numpy()
        frame["vehicle_roll"] = np.radians(25.0) * np.sin(0.5 * t)
        frame["vehicle_pitch"] = np.radians(3.0)
        frame["vehicle_yaw"] = np.angle(np.exp(1j * (3.0 + 0.8 * t)))  # wraps through ±π twice in 10 s

    run_dir, frame = _with(at_rest, tmp_path, turning)
    content = cue_content(run_dir)
    att = content.attitude
    for name in ("roll", "pitch", "yaw"):
        np.testing.assert_array_equal(getattr(att, name), frame[f"vehicle_{name}"].to_numpy())
    np.testing.assert_array_equal(att.t, frame["t"].to_numpy())
    by_title = panels_by_title(content)
    roll, pitch = by_title["vehicle attitude"].series
    assert by_title["vehicle attitude"].unit == "deg" and (roll.name, pitch.name) == ("roll (bank)", "pitch")
    np.testing.assert_allclose(roll.y, np.degrees(frame["vehicle_roll"]), rtol=1e-12)
    (yaw,) = by_title["vehicle heading (yaw, unwrapped)"].series
    t = frame["t"].to_numpy()
    np.testing.assert_allclose(yaw.y, np.degrees(3.0 + 0.8 * t), atol=1e-9)  # one line through ±180°
    assert np.max(np.abs(np.diff(yaw.y))) < 1.0


def test_a_table_without_the_attitude_columns_has_no_attitude(at_rest, tmp_path):
    def drop(frame):
        del frame["vehicle_yaw"]

    run_dir, _ = _with(at_rest, tmp_path, drop)
    content = cue_content(run_dir)
    assert content.attitude is None
    assert not any(p.title.startswith("vehicle ") for p in content.panels)


# ----------------------------------------------------------------------------- limits far beyond the data


def test_limits_far_beyond_the_data_are_named_not_drawn(at_rest, cue_run, electric):
    """At rest the accelerations are ~0 against ±limit: the limit goes into the title and its lines are left out."""
    lim = electric.limits
    by_title = {p.title.split(" · ")[0]: p for p in cue_content(at_rest).panels}
    for name, limit, unit in (
        ("actuator velocities", lim.max_velocity, "m/s"),
        ("actuator accelerations", lim.max_acceleration, "m/s²"),
    ):
        panel = by_title[name]
        assert panel.title == f"{name} · limit ±{np.min(limit):.3g}, off scale" and panel.unit == unit
        assert [s.name for s in panel.series] == [f"actuator {j}" for j in range(1, 7)]
    # The lengths keep their limits (the stroke is the story there).
    assert [s.name for s in by_title["actuator lengths"].series][6:] == ["limit", "limit"]
    # A run that uses 20 % or more of a limit draws it.
    run, _, content = cue_run
    use = np.max(np.abs(run.actuators.velocities)) / np.min(lim.max_velocity)
    velocity = next(p for p in content.panels if p.title.startswith("actuator velocities"))
    assert use >= 0.2 and velocity.title == "actuator velocities"
    assert [s.name for s in velocity.series][6:] == ["limit", "limit"]


# ----------------------------------------------------------------------------- the demo's closed-loop columns


def _with_summary(run_dir, tmp_path, change_frame, change_summary):
    out, frame = _with(run_dir, tmp_path, change_frame)
    summary = json.loads((out / "summary.json").read_text())
    change_summary(summary)
    (out / "summary.json").write_text(json.dumps(summary))
    return out, frame


def test_valve_currents_and_measured_lengths_are_plotted(at_rest, tmp_path):
    """current_j (A) in mA against ±i_max (from the summary's peak share), measured lengths beside the desired."""
    t = None

    def closed_loop(frame):
        nonlocal t
        t = frame["t"].to_numpy()
        for j in range(1, 7):
            frame[f"current_{j}"] = 0.004 * np.sin(t + j)  # peak 4 mA
            frame[f"measured_length_{j}"] = frame[f"length_{j}"] - 1e-4 * j
            frame[f"error_{j}"] = 1e-4 * j

    def tracking(summary):
        summary["tracking"] = {"plant": "analytic", "peak_current_pct": 40.0, "e_p_mm": 0.25}

    run_dir, frame = _with_summary(at_rest, tmp_path, closed_loop, tracking)
    by_title = panels_by_title(cue_content(run_dir))
    currents = by_title["servovalve currents"]  # 40 % of i_max: drawn
    assert currents.unit == "mA"
    for j in range(6):
        np.testing.assert_allclose(currents.series[j].y, 1000 * frame[f"current_{j + 1}"], rtol=1e-12)
    # i_max = peak / 40 % = 10 mA (the demo's rated current), drawn as the limit.
    limits = [s.y for s in currents.series[6:]]
    peak = 1000 * np.max(np.abs(frame[[f"current_{j}" for j in range(1, 7)]].to_numpy()))
    np.testing.assert_allclose(limits, [[-peak / 0.4] * 2, [peak / 0.4] * 2])
    lengths = by_title["measured (solid) and desired (dotted) actuator lengths"]
    assert [s.name for s in lengths.series] == [f"actuator {j} measured" for j in range(1, 7)] + [
        f"actuator {j} desired" for j in range(1, 7)
    ]
    np.testing.assert_allclose(lengths.series[2].y, frame["measured_length_3"])
    np.testing.assert_allclose(lengths.series[8].y, frame["length_3"])
    assert all(s.dash == "dot" for s in lengths.series[6:])
    np.testing.assert_allclose(by_title["tracking errors (L_D − L)"].series[5].y, 0.6, rtol=1e-9)
    # Without the columns, none of these panels.
    titles = [p.title for p in cue_content(at_rest).panels]
    assert not any("servovalve" in s or "measured" in s or "tracking" in s for s in titles)


# ----------------------------------------------------------------------------- summary tables


def test_summary_fields_are_rows_with_units_not_json(at_rest, tmp_path):
    def summary_fields(summary):
        summary["run_time_s"] = {"flight model (JSBSim)": 1.2345, "report": 0.5, "total": 4.0}
        summary["demo"] = True
        summary["extra"] = {"rate_hz": 250, "nested": {"gap_s": 0.01}}
        summary["tracking"] = {"plant": "mujoco", "e_p_mm": 0.381234, "control_rate_hz": 1000}

    run_dir, _ = _with_summary(at_rest, tmp_path, lambda frame: None, summary_fields)
    tables = {t.title: t for t in cue_content(run_dir).tables}
    assert tables["Run time"].rows == (("flight model (JSBSim)", "1.23 s"), ("report", "0.5 s"), ("total", "4 s"))
    other = tables["Other summary fields"]
    assert other.header == ("", "")
    assert dict(other.rows) == {"demo": "yes", "extra: rate": "250 Hz", "extra: nested: gap": "0.01 s"}
    assert not any("{" in str(cell) for row in other.rows for cell in row)
    tracking = tables["Tracking (closed loop on the plant)"]
    assert tracking.header == ("", ""), "a key-value list, not a two-column grid"
    assert dict(tracking.rows) == {
        "plant": "mujoco",
        "e_p, paper 002 eq. 54 (mm)": "0.3812",
        "control rate (Hz)": "1000",
    }


# ----------------------------------------------------------------------------- the washout in engineering form


def test_washout_filters_in_engineering_form():
    """ω_n and ζ of the spec's own filters come back from the roots of their denominators."""
    for omega_n, zeta, omega_b in ((2.5, 1.0, 0.5), (0.79, 0.84, 0.075), (4.62, 1.82, 0.456), (1.02, 1.0, None)):
        tf = ContinuousFilter.high_pass(omega_n, zeta, omega_b)
        terms = filter_terms(list(tf.num), list(tf.den))
        assert terms["kind"] == "high-pass" and terms["order"] == (2 if omega_b is None else 3)
        ((w, z),) = terms["pairs"]
        assert w == pytest.approx(omega_n, rel=1e-6) and z == pytest.approx(zeta, rel=1e-6)
        assert terms["breaks"] == ([] if omega_b is None else [pytest.approx(omega_b, rel=1e-9)])
    low = ContinuousFilter.low_pass(2.0, 0.7)
    assert filter_terms(list(low.num), list(low.den)) == {
        "kind": "low-pass, DC gain 1",
        "order": 2,
        "pairs": [(pytest.approx(2.0), pytest.approx(0.7))],
        "breaks": [],
    }
    # Two complex pairs, given multiplied out: both, slowest first.
    den = np.polymul([1.0, 2.0, 4.0], [1.0, 3.0, 25.0])  # (ω 2, ζ 0.5), (ω 5, ζ 0.3)
    pairs = filter_terms([1.0, 0, 0, 0, 0], list(den))["pairs"]
    np.testing.assert_allclose(pairs, [(2.0, 0.5), (5.0, 0.3)], rtol=1e-9)
    assert filter_terms([0.0], [1.0, 1.0])["kind"] == "off"


def test_the_cue_report_shows_the_washout_as_frequencies(cue_run):
    """paper-000 as its preset describes it: translational ω_n 3.1 rad/s, ζ 1.4, break 0.2 rad/s; tilt ω_n 1.02, ζ 1."""
    _, _, content = cue_run
    config = {t.title: t for t in content.config}
    filters = config["Washout filters (paper-000)"]
    rows = {r[0]: r[1:] for r in filters.rows}
    assert rows["translational x (high-pass of f_x)"] == ("high-pass", "3", "3.1", "1.4", "0.2")
    assert rows["tilt pitch (low-pass of f_x)"] == ("low-pass, DC gain 1", "2", "1.02", "1", "–")
    assert rows["rotational yaw (high-pass of its rate)"] == ("high-pass", "2", "1.02", "1", "–")
    scaling = dict(config["Washout scaling and limits (paper-000)"].rows)
    assert scaling["specific-force gain (x, y, z)"] == "0.7, 0.7, 0.7"
    assert scaling["tilt-rate limit (roll, pitch)"] == "3, 3 deg/s"
    assert scaling["specific-force limit (x, y, z)"] == "none"
    coefficients = config["Washout filter coefficients (paper-000)"]
    assert coefficients.collapsed and len(coefficients.rows) == 8
    assert coefficients.rows[0] == ("translational x (high-pass of f_x)", "1, 0, 0, 0", "1, 8.88, 11.346, 1.922")
