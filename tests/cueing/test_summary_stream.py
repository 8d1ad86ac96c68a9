"""The summary of a cue run accumulated chunk by chunk equals the whole run's (issue 15 item 3), and the
report reads a long table bounded."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from motionbase.cueing import quality as cq
from motionbase.cueing import report_content
from motionbase.cueing.algorithm import load_cueing
from motionbase.cueing.pipeline import CueRun, cue_frame, cue_summary, run_cue, write_cue_run
from motionbase.cueing.report_content import cue_content, read_cue_table
from motionbase.cueing.summary_stream import FIGURE_SAMPLES, CueSummaryAccumulator, decimation_step
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.motion import VehicleMotion
from motionbase.platform.kinematics import ActuatorMotion
from motionbase.platform.workspace import check_limits
from motionbase.vehicle import load_vehicle_motion

DT = 0.01


def flight(duration: float = 60.0, gain: float = 1.0, seed: int = 0) -> VehicleMotion:
    """Flight-like motion: surge pulses and drift, a sway weave, a heave bump on 1 g, rolls, pitch, a turn."""
    t = np.arange(0.0, duration, DT)
    rng = np.random.default_rng(seed)

    def bump(centre, width):
        return np.exp(-(((t - centre) / width) ** 2))

    f, w = np.zeros((t.size, 3)), np.zeros((t.size, 3))
    f[:, 0] = gain * (3.0 * bump(10, 3) - 2.0 * bump(35, 4)) + 0.2 * np.sqrt(DT) * rng.standard_normal(t.size).cumsum()
    f[:, 1] = gain * 1.5 * np.sin(2 * np.pi * 0.3 * t) * bump(25, 6)
    f[:, 2] = -G - gain * 3.0 * bump(45, 1.5) + 0.3 * np.sin(2 * np.pi * 1.1 * t)
    w[:, 0] = gain * 0.2 * (bump(20, 2) - bump(28, 2))
    w[:, 1] = gain * 0.1 * np.sin(2 * np.pi * 0.2 * t)
    w[:, 2] = gain * 0.08 * bump(30, 5)
    return VehicleMotion(t, f, w, np.gradient(w, DT, axis=0), np.cumsum(w, axis=0) * DT)


def piece(run: CueRun, part: slice) -> CueRun:
    """The CueRun of samples ``part`` of a run, as a streaming pipeline makes it (limits checked on the chunk)."""
    a = run.actuators
    actuators = ActuatorMotion(a.t[part], a.lengths[part], a.velocities[part], a.accelerations[part])
    platform = type(run.platform)(*(getattr(run.platform, f.name)[part] for f in dataclasses.fields(run.platform)))
    vehicle = run.vehicle.slice(part)
    violations = check_limits(run.rig, actuators.lengths, actuators.velocities, actuators.accelerations, vehicle.t)
    return CueRun(vehicle, platform, actuators, run.cue.slice(part), violations, run.rig, run.cueing)


def accumulate(run: CueRun, bounds: list[int], source: str | None = None) -> CueSummaryAccumulator:
    """The accumulator fed the chunks between consecutive ``bounds`` (sample indices)."""
    acc = CueSummaryAccumulator(
        run.rig, run.cueing, source=source, dt=run.vehicle.dt, expected_samples=len(run.vehicle)
    )
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        acc.add(piece(run, slice(a, b)))
    return acc


def every(n: int, size: int) -> list[int]:
    return [*range(0, n, size), n]


def assert_same(got, want, where="summary"):
    """Same keys and structure; ints, bools, None, strings and list lengths exactly; floats to 1e-9 relative."""
    assert type(got) is type(want) or {type(got), type(want)} <= {int, float}, (where, got, want)
    if isinstance(want, dict):
        assert list(got) == list(want), (where, set(got) ^ set(want))
        for k in want:
            assert_same(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), (where, len(got), len(want))
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_same(g, w, f"{where}[{i}]")
    elif isinstance(want, float):
        # 1e-12 absolute for a value that is 0 up to rounding (an RMS error or a peak of an idle axis).
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12), (where, got, want)
    else:
        assert got == want, (where, got, want)


@pytest.fixture(scope="module")
def electric_classical(electric):
    return electric, load_cueing("classical")


@pytest.fixture(scope="module")
def rough_run(electric_classical):
    """A flight the electric rig cannot follow: limit violations of 1-3 s, false cues of every length."""
    rig, cueing = electric_classical
    return run_cue(flight(gain=3.0), rig, cueing)


@pytest.fixture(scope="module")
def mild_run(electric_classical):
    rig, cueing = electric_classical
    return run_cue(flight(gain=1.0, seed=1), rig, cueing)


@pytest.mark.parametrize("size", [37, 500, None])
def test_chunked_summary_equals_the_whole_runs(rough_run, mild_run, size):
    for run in (rough_run, mild_run):
        n = len(run.vehicle)
        got = accumulate(run, every(n, size or n), "synthetic").summary()
        assert_same(got, cue_summary(run, "synthetic"))


def test_one_sample_chunks_of_a_short_run(electric_classical):
    rig, cueing = electric_classical
    run = run_cue(flight(duration=4.0, gain=2.0), rig, cueing)
    n = len(run.vehicle)
    assert_same(accumulate(run, every(n, 1)).summary(), cue_summary(run))


def test_violations_and_false_cues_split_in_the_middle(rough_run):
    """Chunk boundaries inside every violation and every listed false-cue event: each stays one, as in the whole."""
    whole = cue_summary(rough_run)
    t = rough_run.vehicle.t
    middles = [(v["t_start"] + v["t_end"]) / 2 for v in whole["violations"]]
    events = [e for axis in whole["false_cues"].values() for kind in axis.values() for e in kind["events"]]
    middles += [(e["start_s"] + e["end_s"]) / 2 for e in events if e["duration_s"] > 2 * DT]
    assert len(whole["violations"]) >= 5 and len(events) >= 50  # the test has something to split
    bounds = sorted({0, len(t), *np.searchsorted(t, middles).tolist()})
    got = accumulate(rough_run, bounds).summary()
    assert_same(got, whole)
    # The episodes are whole: each ends after the boundary that cut it.
    assert any(v["t_end"] - v["t_start"] > 1.0 for v in got["violations"])


def test_many_events_are_counted_beyond_the_listed_ones(mild_run):
    """More false cues than MAX_EVENTS on an axis: all counted, the first listed, equal to the whole run's."""
    t = mild_run.vehicle.t
    f = mild_run.vehicle.specific_force.copy()
    f[:, 1] = 0.5 * np.sin(2 * np.pi * 2.0 * t)  # 240 lobes above the threshold in 60 s
    vehicle = dataclasses.replace(mild_run.vehicle, specific_force=f)
    # A cue of the wrong sign in every lobe, a little late: against the plain negative the cross-correlation
    # (−autocorrelation) is symmetric, its two equal peaks a tie that rounding decides.
    reversed_sway = np.roll(f, 3, axis=0) * [1.0, -1.0, 1.0]
    run = dataclasses.replace(mild_run, vehicle=vehicle, cue=dataclasses.replace(vehicle, specific_force=reversed_sway))
    whole = cue_summary(run)
    assert whole["false_cues"]["fy"]["raw"]["count"] > cq.MAX_EVENTS
    assert whole["false_cues"]["fy"]["perceived"]["count"] > cq.MAX_EVENTS
    assert_same(accumulate(run, every(len(t), 37)).summary(), whole)


@pytest.mark.slow
@pytest.mark.parametrize("size", [37, 500, None])
def test_jsbsim_flight(electric_classical, size):
    rig, cueing = electric_classical
    run = run_cue(load_vehicle_motion("jsbsim:b737-turns"), rig, cueing)
    n = len(run.vehicle)
    assert_same(
        accumulate(run, every(n, size or n), "jsbsim:b737-turns").summary(), cue_summary(run, "jsbsim:b737-turns")
    )


def shifted_cue(run: CueRun, lag: int, offset: float) -> CueRun:
    """The run with a simulator cue that is the vehicle's, ``lag`` samples later, plus ``offset`` on f_x and f_z."""
    f = np.roll(run.vehicle.specific_force, lag, axis=0) + [offset, 0.0, offset]
    w = np.roll(run.vehicle.angular_velocity, lag, axis=0)
    return dataclasses.replace(run, cue=dataclasses.replace(run.vehicle, specific_force=f, angular_velocity=w))


def tiled(run: CueRun, repeats: int) -> CueRun:
    """The run's samples ``repeats`` times over, on one continuing time base (a long run, cheaply)."""
    n = len(run.vehicle)
    t = run.vehicle.t[0] + np.arange(n * repeats) * run.vehicle.dt

    def tile(record):
        arrays = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
        return type(record)(**{k: t if k == "t" else np.tile(v, (repeats, 1)) for k, v in arrays.items()})

    return dataclasses.replace(
        run, vehicle=tile(run.vehicle), platform=tile(run.platform), actuators=tile(run.actuators), cue=tile(run.cue)
    )


@pytest.mark.parametrize("samples", [2 * 10**5, pytest.param(10**6, marks=pytest.mark.slow)])
def test_delay_and_correlation_of_a_long_offset_series(mild_run, samples):
    """10⁶ samples, the cue 0.23 s late with a 9.8 m/s² offset: delay and correlation as the whole-series functions."""
    run = shifted_cue(tiled(mild_run, samples // len(mild_run.vehicle) + 1), 23, 9.8)
    assert len(run.vehicle) > samples
    got = accumulate(run, every(len(run.vehicle), 65_536)).summary()["cue_quality"]
    v, s = run.vehicle.specific_force[:, 0], run.cue.specific_force[:, 0]
    assert got["fx"]["raw"]["delay_s"] == pytest.approx(cq.delay(v, s, DT, 2.0), rel=1e-9)
    assert got["fx"]["raw"]["delay_s"] == pytest.approx(0.23, abs=DT / 10)
    assert got["fx"]["raw"]["correlation"] == pytest.approx(cq.correlation(v, s), rel=1e-9)
    assert got["fx"]["raw"]["rms_error"] == pytest.approx(cq.rms_error(v, s), rel=1e-9)


@pytest.mark.parametrize("lag", [-150, -37, 0, 5, 80, 199])
def test_delay_equals_the_whole_series_delay(mild_run, lag):
    run = shifted_cue(mild_run, lag, 0.0)
    got = accumulate(run, every(len(run.vehicle), 37)).summary()["cue_quality"]
    for j, axis in enumerate(("fx", "fy", "fz")):
        v, s = run.vehicle.specific_force[:, j], run.cue.specific_force[:, j]
        dev = [0.0, 0.0, G][j]  # the quality compares the deviation from 1 g
        assert got[axis]["raw"]["delay_s"] == pytest.approx(cq.delay(v + dev, s + dev, DT, 2.0), rel=1e-9, abs=1e-12)


def test_figure_run_is_decimated(rough_run):
    n = len(rough_run.vehicle)
    acc = CueSummaryAccumulator(
        rough_run.rig, rough_run.cueing, source=None, dt=DT, expected_samples=n * FIGURE_SAMPLES // 1000
    )
    for a, b in zip(every(n, 37)[:-1], every(n, 37)[1:], strict=True):
        acc.add(piece(rough_run, slice(a, b)))
    step = decimation_step(n * FIGURE_SAMPLES // 1000, FIGURE_SAMPLES)
    assert step == math.ceil(n / 1000)
    fig = acc.figure_run()
    np.testing.assert_array_equal(fig.vehicle.t, rough_run.vehicle.t[::step])
    np.testing.assert_array_equal(fig.actuators.lengths, rough_run.actuators.lengths[::step])
    np.testing.assert_array_equal(fig.platform.pose, rough_run.platform.pose[::step])
    np.testing.assert_array_equal(fig.cue.specific_force, rough_run.cue.specific_force[::step])
    assert [v.to_dict() for v in fig.violations] == [v.to_dict() for v in rough_run.violations]
    short = accumulate(rough_run, every(n, 500))  # expected_samples = n: below the limit, every sample
    np.testing.assert_array_equal(short.figure_run().vehicle.t, rough_run.vehicle.t)


def test_an_empty_accumulator_says_so(rough_run):
    acc = CueSummaryAccumulator(rough_run.rig, rough_run.cueing, source=None, dt=DT, expected_samples=10)
    with pytest.raises(ValueError, match="no samples"):
        acc.summary()
    with pytest.raises(ValueError, match="no samples"):
        acc.figure_run()


@pytest.mark.parametrize("dt", [0.0, -0.01, float("nan"), True])
def test_a_bad_interval_is_refused(rough_run, dt):
    with pytest.raises(ConfigError, match="^dt: must be a positive number"):
        CueSummaryAccumulator(rough_run.rig, rough_run.cueing, source=None, dt=dt, expected_samples=10)


def test_chunks_out_of_order_are_refused(rough_run):
    acc = accumulate(rough_run, [0, 100])
    with pytest.raises(ValueError, match="not after the last chunk's end"):
        acc.add(piece(rough_run, slice(50, 150)))


# ----------------------------------------------------------------------------- the report's bounded read


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_report_reads_a_short_table_whole(tmp_path, mild_run, fmt):
    path = tmp_path / f"cue.{fmt}"
    frame = cue_frame(mild_run)
    frame.to_parquet(path, index=False) if fmt == "parquet" else frame.to_csv(path, index=False)
    table = read_cue_table(path)
    assert (table.rows, table.step) == (len(frame), 1)
    pd.testing.assert_frame_equal(table.frame, pd.read_parquet(path) if fmt == "parquet" else pd.read_csv(path))


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
@pytest.mark.parametrize("max_rows", [1000, 2999])
def test_report_decimates_a_long_table(tmp_path, mild_run, fmt, max_rows):
    path = tmp_path / f"cue.{fmt}"
    frame = cue_frame(mild_run).assign(unrelated=1.0)
    if fmt == "parquet":
        frame.to_parquet(path, index=False, row_group_size=777)  # batches that do not divide the step
    else:
        frame.to_csv(path, index=False)
    full = pd.read_parquet(path) if fmt == "parquet" else pd.read_csv(path)
    table = read_cue_table(path, max_rows=max_rows)
    step = math.ceil(len(frame) / max_rows)
    assert (table.rows, table.step) == (len(frame), step)
    assert len(table.frame) <= max_rows
    expected = full.drop(columns="unrelated").iloc[::step].reset_index(drop=True)
    pd.testing.assert_frame_equal(table.frame, expected)


def test_report_bounded_read_checks_every_time(tmp_path, mild_run):
    frame = cue_frame(mild_run)
    frame.loc[1001, "t"] = frame.loc[999, "t"]  # a row the decimation skips
    path = tmp_path / "cue.parquet"
    frame.to_parquet(path, index=False)
    with pytest.raises(DataError, match=r"column 't': must increase, fails at row 1001"):
        read_cue_table(path, max_rows=100)


def test_report_of_a_long_run_says_it_plots_every_kth_sample(tmp_path, mild_run, monkeypatch):
    write_cue_run(mild_run, tmp_path, figures=False)
    whole = cue_content(tmp_path)
    headline = dict((k, v) for k, v, _ in whole.headline)
    assert headline["samples"] == "6000 at 100 Hz"
    monkeypatch.setattr(report_content, "REPORT_ROWS", 1000)
    long = cue_content(tmp_path)
    assert dict((k, v) for k, v, _ in long.headline)["samples"] == "6000 at 100 Hz (plotted: every 6th, 1000)"
    np.testing.assert_array_equal(long.t, whole.t[::6])
    assert [p.title for p in long.panels] == [p.title for p in whole.panels]
    assert long.tables == whole.tables  # from summary.json: the whole run's
