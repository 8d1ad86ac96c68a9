"""Logs read in chunks (issue 15 item 3): the same motion, bit for bit, as the whole file read at once.

The reference is the in-memory path: ``resample_uniform(load_vehicle_motion(...))`` — ``read_motion``
(pandas reads the whole file, ``numpy.gradient`` differentiates it, ``np.interp`` resamples it).
"""

import numpy as np
import pandas as pd
import pytest

from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.motion import differentiate, resample_uniform
from motionbase.vehicle import load_vehicle_motion, logfile, open_vehicle, time_window
from motionbase.vehicle.log_checks import LogChecks

FIELDS = ("t", "specific_force", "angular_velocity", "angular_acceleration", "attitude")


def flight_frame(n=400, dt=0.01, jitter=0.0, p_dot=False, seed=3, t0=2.0):
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n) * dt
    if jitter:
        t = t + rng.uniform(-jitter, jitter, n)
    frame = pd.DataFrame(
        {
            "t": t,
            "f_x": 1.5 * np.sin(0.7 * t) + 0.05 * rng.normal(size=n),
            "f_y": 0.4 * np.cos(1.1 * t),
            "f_z": -G + 0.3 * np.sin(2.0 * t),
            "p": 0.2 * np.sin(1.9 * t) + 0.01 * rng.normal(size=n),
            "q": 0.1 * np.cos(0.8 * t),
            "r": 0.05 * np.sin(0.3 * t),
            "roll_deg": 10.0 * np.sin(0.2 * t),  # an alias converted on reading
            "pitch": 0.05 * np.sin(0.4 * t),
            "yaw": 0.01 * t,
            "airspeed_kt": 140.0,  # ignored
        }
    )
    if p_dot:
        for name in ("p_dot", "q_dot", "r_dot"):
            frame[name] = 0.1 * rng.normal(size=n)
    return frame


def write(frame, tmp_path, suffix, name="flight", row_group=97):
    path = tmp_path / f"{name}{suffix}"
    if suffix == ".csv":
        frame.to_csv(path, index=False)
    else:
        frame.to_parquet(path, index=False, row_group_size=row_group)  # several row groups
    return path


def chunked(path, rows, read_rows=None, **window):
    vi = open_vehicle(str(path), **window)
    chunks = list(vi.chunks(rows, read_rows=read_rows))
    assert all(len(c) == rows for c in chunks[:-1]) and 1 <= len(chunks[-1]) <= rows
    return vi, logfile.concat_motion(chunks)


def assert_identical(got, want):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
@pytest.mark.parametrize("p_dot", [False, True], ids=["derived", "given"])
@pytest.mark.parametrize("jitter", [0.0, 0.003], ids=["uniform", "jittered"])
@pytest.mark.parametrize("rows", [1, 7, 1000])
def test_chunks_equal_the_whole_file_read_at_once(tmp_path, suffix, p_dot, jitter, rows):
    path = write(flight_frame(jitter=jitter, p_dot=p_dot), tmp_path, suffix)
    want = resample_uniform(load_vehicle_motion(str(path)))
    vi, got = chunked(path, rows)
    assert_identical(got, want)
    assert vi.n_samples == len(want) and vi.dt == want.dt


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
@pytest.mark.parametrize("p_dot", [False, True], ids=["derived", "given"])
@pytest.mark.parametrize(
    "window",
    [
        {"duration_s": 1.0},
        {"start_s": 0.5, "duration_s": 1.234},
        {"start_s": 3.0},  # to the end: the one-sided differences of the file's last rows
        {"start_s": 3.965},  # the last few samples
        {"start_s": 0.0, "duration_s": 0.015},  # the first rows: one-sided differences at the start
    ],
)
@pytest.mark.parametrize("rows", [1, 7, 1000])
def test_time_windows_equal_the_window_of_the_whole_file(tmp_path, suffix, p_dot, window, rows):
    path = write(flight_frame(jitter=0.002, p_dot=p_dot), tmp_path, suffix)
    want = resample_uniform(load_vehicle_motion(str(path), **window))
    vi, got = chunked(path, rows, **window)
    assert_identical(got, want)
    assert vi.n_samples == len(want) and vi.dt == want.dt


@pytest.mark.parametrize("read_rows", [1, 2, 3, 5, 64])
def test_read_blocks_and_chunks_of_other_sizes(tmp_path, read_rows):
    """The file's rows are read in blocks of one size and served in chunks of another."""
    path = write(flight_frame(n=300, jitter=0.004), tmp_path, ".parquet")
    want = resample_uniform(load_vehicle_motion(str(path), start_s=0.3))
    for rows in (1, 13, 500):
        _, got = chunked(path, rows, read_rows=read_rows, start_s=0.3)
        assert_identical(got, want)


def test_window_rows_only_are_read(tmp_path):
    """A bad cell outside the window is never read (the whole file is not validated); inside it is."""
    frame = flight_frame(n=400).astype({"q": object})
    frame.loc[350, "q"] = "garbage"
    path = write(frame, tmp_path, ".csv")
    vi, got = chunked(path, 50, duration_s=1.0)  # rows 0..100
    assert got.t[-1] <= 3.0 + 1e-9
    with pytest.raises(DataError, match=r"column 'q', row 350 \(line 352\): 'garbage' is not a number"):
        list(open_vehicle(str(path)).chunks(50))


def test_the_whole_series_gradient_is_reproduced_exactly():
    """numpy.gradient's two formulas (equal or uneven steps), written out for a block."""
    rng = np.random.default_rng(0)
    f = rng.normal(size=(50, 3))
    uneven = np.cumsum(rng.uniform(0.5, 1.5, 50))
    np.testing.assert_array_equal(logfile._gradient(f, uneven, None), differentiate(f, uneven))
    even = np.arange(50) * 0.25  # every step exactly 0.25: numpy takes the scalar formula
    np.testing.assert_array_equal(logfile._gradient(f, even, 0.25), differentiate(f, even))


def test_an_evenly_spaced_block_inside_an_uneven_file(tmp_path):
    """numpy would pick its equal-step formula for the block alone; the file's derivative uses the other."""
    frame = flight_frame(n=60, dt=0.25)  # every step exactly 0.25 s (binary fraction) ...
    frame.loc[59, "t"] += 0.1  # ... but the last: the whole file is uneven
    path = write(frame, tmp_path, ".csv")
    want = logfile.read_motion(path)
    log = logfile.open_log(path)
    t = logfile.read_log_time(log)
    timing = logfile.LogTiming.of(t)
    assert timing.equal_step is None and timing.rows == 60
    blocks = [b for _, b in logfile.iter_motion_rows(log, timing, 0, len(t), 5, LogChecks())]
    assert_identical(logfile.concat_motion(blocks), want)


@pytest.mark.parametrize("n", [2, 3])
def test_tiny_logs(tmp_path, n):
    path = write(flight_frame(n=n), tmp_path, ".csv")
    want = resample_uniform(load_vehicle_motion(str(path)))
    _, got = chunked(path, 1)
    assert_identical(got, want)


def test_fewer_than_two_samples_name_the_file_or_the_window(tmp_path):
    """The cueing needs one sample interval: say which file, or which option, left fewer samples."""
    with pytest.raises(DataError, match=r"one\.csv: a single sample; the cueing needs at least two"):
        open_vehicle(str(write(flight_frame(n=1), tmp_path, ".csv", name="one")))
    path = write(flight_frame(n=50), tmp_path, ".csv")
    with pytest.raises(ConfigError, match=r"^duration_s: .*flight\.csv has 1 sample in the window"):
        open_vehicle(str(path), duration_s=1e-9)
    with pytest.raises(ConfigError, match=r"^start_s: .*1 sample in the window"):
        open_vehicle(str(path), start_s=0.49)


@pytest.mark.parametrize("suffix, line", [(".csv", r" \(line 1236\)"), (".parquet", "")])
def test_errors_of_a_later_chunk_name_the_row_of_the_whole_file(tmp_path, monkeypatch, suffix, line):
    monkeypatch.setattr("motionbase.vehicle.UNITS_CHECK_ROWS", 100)  # opening reads only the first 100 rows
    frame = flight_frame(n=2000)
    frame.loc[1234, "p"] = np.nan
    path = write(frame, tmp_path, suffix, row_group=100)
    vi = open_vehicle(str(path))  # the first rows are fine: opening works
    with pytest.raises(DataError, match=rf"column 'p', row 1234{line}: missing"):
        for _ in vi.chunks(100):
            pass


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_log_checks_see_every_chunk_with_global_rows(tmp_path, monkeypatch, suffix):
    monkeypatch.setattr("motionbase.vehicle.UNITS_CHECK_ROWS", 100)
    frame = flight_frame(n=1500)
    frame.loc[1100, "f_x"] = 1e6  # beyond 30 g
    path = write(frame, tmp_path, suffix, row_group=128)
    line = r" \(line 1102\)" if suffix == ".csv" else ""
    with pytest.raises(DataError, match=rf"column 'f_x', row 1100{line}: .*allow.implausible"):
        list(open_vehicle(str(path)).chunks(64))
    allowed = open_vehicle(str(path), checks=LogChecks(allow_implausible=True))
    assert sum(len(c) for c in allowed.chunks(64)) == allowed.n_samples


def test_a_gap_between_chunks_is_found(tmp_path, monkeypatch):
    monkeypatch.setattr("motionbase.vehicle.UNITS_CHECK_ROWS", 100)
    frame = flight_frame(n=300)
    frame.loc[200:, "t"] += 10.0  # a 10 s hole between rows 199 and 200
    path = write(frame, tmp_path, ".parquet", row_group=50)
    with pytest.raises(DataError, match=r"column 't', row 200: a gap of"):
        list(open_vehicle(str(path)).chunks(100, read_rows=100))  # the gap is at a block boundary
    vi = open_vehicle(str(path), start_s=11.0)  # starting after the gap (row 200 is at 14 s)
    assert sum(len(c) for c in vi.chunks(100)) == vi.n_samples


def test_unit_warnings_come_from_the_first_rows(tmp_path):
    frame = flight_frame(n=500)
    frame[["f_x", "f_y", "f_z"]] /= G  # in g
    path = write(frame, tmp_path, ".parquet")
    vi = open_vehicle(str(path))
    assert vi.warnings and all("\n" not in w for w in vi.warnings)
    assert open_vehicle(str(write(flight_frame(n=500), tmp_path, ".csv"))).warnings == []


def test_a_directory_is_not_a_log(tmp_path):
    (tmp_path / "adir.csv").mkdir()
    for call in (open_vehicle, load_vehicle_motion):
        with pytest.raises(ConfigError, match=r"^vehicle: .*adir.csv is a directory, not a log file$"):
            call(str(tmp_path / "adir.csv"))
    with pytest.raises(DataError, match="is a directory, not a log file"):
        logfile.read_motion(tmp_path / "adir.csv")


def test_time_window():
    t = np.arange(10) * 0.5
    assert time_window(t) == (0, 10)
    assert time_window(t, duration_s=1.0) == (0, 3)
    assert time_window(t, start_s=1.0, duration_s=1.0) == (2, 5)
    assert time_window(t, start_s=0.75) == (2, 10)
    with pytest.raises(ConfigError, match="^start_s: must be less than"):
        time_window(t, start_s=5.0)
    with pytest.raises(ConfigError, match="^start_s:"):
        open_vehicle("jsbsim:b737-takeoff", start_s=-1.0)
    with pytest.raises(ConfigError, match="^duration_s:"):
        open_vehicle("x.csv", duration_s=0.0)


@pytest.mark.parametrize(
    "text, match",
    [
        ("t,f_x,f_y,f_z,p,q,r,roll,pitch\n0,0,0,-9.8,0,0,0,0,0\n", r"missing column 'yaw'"),
        ("t,f_x,f_y,f_z,p,q,r,roll,pitch,yaw\n", r"no data rows"),
        ("", r"is empty"),
        (
            "t,f_x,f_y,f_z,p,q,r,roll,pitch,yaw\n0,0,0,-9.8,0,0,0,0,0,0\n0.1,0,0,-9.8,0,0,0,0,0,0,7,8\n",
            r"cannot read .*line 3",
        ),
        (
            "t,f_x,f_y,f_z,p,q,r,roll,pitch,yaw\n0.1,0,0,-9.8,0,0,0,0,0,0\n0.1,0,0,-9.8,0,0,0,0,0,0\n",
            r"row 1 \(line 3\)",
        ),
    ],
)
def test_bad_files_fail_as_the_in_memory_reader_does(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=match) as whole:
        logfile.read_motion(path)
    with pytest.raises(DataError, match=match) as chunks:
        list(open_vehicle(str(path)).chunks(1))
    assert str(chunks.value) == str(whole.value)


@pytest.mark.slow
def test_jsbsim_chunks_equal_the_flight(tmp_path):
    want = resample_uniform(load_vehicle_motion("jsbsim:b737-turns", 50.0, 4.0, start_s=1.0))
    vi = open_vehicle("jsbsim:b737-turns", sample_rate_hz=50.0, start_s=1.0, duration_s=4.0)
    assert_identical(logfile.concat_motion(list(vi.chunks(33))), want)
    assert vi.dt == want.dt and isinstance(vi.notes, list)
