"""The streaming cue run (issue 15 item 3): chunk by chunk, the same table as the whole run, bit for bit.

``run_cue_streaming`` carries the cueing's state from chunk to chunk and writes the table as it goes;
the reference is ``cue_frame(run_cue(...))`` of the motion read at once.
"""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from motionbase.cueing.algorithm import load_cueing
from motionbase.cueing.pipeline import cue_frame, cue_summary, run_cue, run_cue_streaming
from motionbase.errors import ConfigError
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.platform.loader import load_stewart_rig
from motionbase.vehicle import load_vehicle_motion, open_vehicle


@pytest.fixture(scope="module")
def electric():
    return load_stewart_rig("electric-6dof")


def flight_log(path, n=1200, dt=0.01, jitter=0.002, seed=5):
    """A manoeuvring log with a jittered clock (resampled on reading), sustained surge and a turn."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt + rng.uniform(-jitter, jitter, n)
    t[0] = 0.0
    frame = pd.DataFrame(
        {
            "t": t,
            "f_x": 2.0 * np.tanh(t - 3.0) + 0.1 * rng.normal(size=n),
            "f_y": 0.8 * np.sin(0.9 * t),
            "f_z": -G + 0.5 * np.sin(1.7 * t),
            "p": 0.15 * np.sin(1.3 * t),
            "q": 0.08 * np.cos(0.6 * t),
            "r": 0.05 * np.sin(0.4 * t),
            "roll": 0.2 * np.sin(0.3 * t),
            "pitch": 0.05 * np.cos(0.2 * t),
            "yaw": 0.02 * t,
        }
    )
    if path.suffix == ".csv":
        frame.to_csv(path, index=False)
    else:
        frame.to_parquet(path, index=False, row_group_size=256)
    return path


def read_table(out, fmt):
    return pd.read_parquet(out / "cue.parquet") if fmt == "parquet" else pd.read_csv(out / "cue.csv")


@pytest.mark.parametrize("cueing", ["classical:paper-000", "optimal:lq-hexapod"])
@pytest.mark.parametrize("chunk_rows", [2, 7, 333, 100_000])
def test_streaming_table_equals_the_whole_run(tmp_path, electric, cueing, chunk_rows):
    log = flight_log(tmp_path / "flight.parquet")
    model = load_cueing(cueing)
    whole = run_cue(load_vehicle_motion(str(log)), electric, model)
    want = cue_frame(whole)
    out = tmp_path / "run"
    summary = run_cue_streaming(
        open_vehicle(str(log)), electric, model, out, "parquet", source=str(log), chunk_rows=chunk_rows, figures=False
    )
    got = read_table(out, "parquet")
    assert list(got.columns) == list(want.columns) and len(got) == len(want)
    for column in want.columns:
        np.testing.assert_array_equal(got[column].to_numpy(), want[column].to_numpy(), err_msg=column)
    reference = cue_summary(whole, str(log))
    assert summary["samples"] == reference["samples"] and summary["source"] == str(log)
    assert summary["violations"] == reference["violations"]
    np.testing.assert_allclose(summary["peak_stroke_use_pct"], reference["peak_stroke_use_pct"], rtol=1e-12)
    assert summary["warnings"] == [] and summary["notes"] == []
    saved = json.loads((out / "summary.json").read_text())
    assert saved["samples"] == len(want) and "columns" in saved


@pytest.mark.parametrize("chunk_rows", [150, 700])
def test_streaming_previewing_mpc_sees_past_each_chunk(tmp_path, electric, chunk_rows):
    """The MPC in preview mode looks 6 s ahead: in chunks it is handed the samples after each chunk
    (shorter and longer chunks than its preview), so the table is still the whole run's, bit for bit."""
    log = flight_log(tmp_path / "flight.parquet")
    model = load_cueing("mpc:electric-6dof")
    assert model.mode == "preview"
    want = cue_frame(run_cue(load_vehicle_motion(str(log)), electric, model))
    out = tmp_path / "run"
    run_cue_streaming(open_vehicle(str(log)), electric, model, out, "parquet", chunk_rows=chunk_rows, figures=False)
    got = read_table(out, "parquet")
    for column in want.columns:
        np.testing.assert_array_equal(got[column].to_numpy(), want[column].to_numpy(), err_msg=column)


def test_a_last_chunk_of_one_sample_is_joined_to_the_one_before(tmp_path, electric):
    log = flight_log(tmp_path / "flight.parquet", n=300, jitter=0.0)
    vi = open_vehicle(str(log))
    assert vi.n_samples == 300  # chunks of 299 leave one sample
    model = load_cueing("classical:paper-000")
    want = cue_frame(run_cue(load_vehicle_motion(str(log)), electric, model))
    run_cue_streaming(vi, electric, model, tmp_path / "o", "csv", chunk_rows=299, figures=False)
    got = read_table(tmp_path / "o", "csv")
    np.testing.assert_array_equal(got.to_numpy(), want.to_numpy())  # CSV writes the shortest exact repr


def test_csv_table_is_the_batch_csv_text(tmp_path, electric):
    log = flight_log(tmp_path / "flight.csv", n=500)
    model = load_cueing("classical:paper-000")
    want = tmp_path / "want.csv"
    cue_frame(run_cue(load_vehicle_motion(str(log)), electric, model)).to_csv(want, index=False)
    run_cue_streaming(open_vehicle(str(log)), electric, model, tmp_path / "o", "csv", chunk_rows=64, figures=False)
    assert (tmp_path / "o" / "cue.csv").read_bytes() == want.read_bytes()


def test_streaming_writes_figures_and_removes_a_stale_table(tmp_path, electric):
    log = flight_log(tmp_path / "flight.parquet", n=400)
    out = tmp_path / "o"
    out.mkdir()
    (out / "cue.csv").write_text("stale")
    run_cue_streaming(open_vehicle(str(log)), electric, load_cueing("classical"), out, "parquet", chunk_rows=100)
    assert (out / "cue.parquet").is_file() and not (out / "cue.csv").exists()
    assert (out / "cue_comparison.png").is_file()


def test_progress_and_bad_arguments(tmp_path, electric):
    log = flight_log(tmp_path / "flight.parquet", n=400)
    seen = []
    model = load_cueing("classical")
    run_cue_streaming(open_vehicle(str(log)), electric, model, tmp_path / "o", chunk_rows=100, figures=False,
                      progress=seen.append)  # fmt: skip
    assert seen == sorted(seen) and seen[-1] == pytest.approx(1.0) and len(seen) >= 3
    with pytest.raises(ConfigError, match="^fmt:"):
        run_cue_streaming(open_vehicle(str(log)), electric, model, tmp_path / "p", "xlsx")
    with pytest.raises(ConfigError, match="^chunk_rows:"):
        run_cue_streaming(open_vehicle(str(log)), electric, model, tmp_path / "p", chunk_rows=1)


# ----------------------------------------------------------------------------- the CLI


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "motionbase.cli", "cue", *args], capture_output=True, text=True, timeout=600, cwd=cwd
    )


@pytest.mark.slow
def test_cli_cue_on_a_log_end_to_end(tmp_path, electric):
    log = flight_log(tmp_path / "flight.parquet", n=1500)
    out = tmp_path / "run"
    proc = _cli("--vehicle", str(log), "--out", str(out), "--no-report", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    want = cue_frame(run_cue(load_vehicle_motion(str(log)), electric, load_cueing("classical:paper-000")))
    got = read_table(out, "parquet")
    for column in want.columns:
        np.testing.assert_array_equal(got[column].to_numpy(), want[column].to_numpy(), err_msg=column)
    assert summary["samples"] == len(want) and summary["warnings"] == [] and summary["notes"] == []
    assert (out / "run.json").is_file()  # written through the atomic run directory

    # an existing run is replaced only with --force, and is left untouched otherwise
    before = (out / "summary.json").read_bytes()
    proc = _cli("--vehicle", str(log), "--out", str(out), "--no-report", "--duration", "2")
    assert proc.returncode == 2 and proc.stderr.count("error: ") == 1 and "--force" in proc.stderr
    assert (out / "summary.json").read_bytes() == before
    proc = _cli("--vehicle", str(log), "--out", str(out), "--no-report", "--duration", "2", "--force", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["duration_s"] <= 2.0 + 1e-9


@pytest.mark.slow
def test_cli_cue_start_and_duration(tmp_path, electric):
    log = flight_log(tmp_path / "flight.csv", n=1200)
    out = tmp_path / "w"
    proc = _cli("--vehicle", str(log), "--out", str(out), "--no-report", "--start", "3", "--duration", "4", "--json")
    assert proc.returncode == 0, proc.stderr
    motion = load_vehicle_motion(str(log), start_s=3.0, duration_s=4.0)
    want = cue_frame(run_cue(motion, electric, load_cueing("classical:paper-000")))
    got = read_table(out, "parquet")
    np.testing.assert_array_equal(got.to_numpy(), want.to_numpy())
    assert got["t"].iloc[0] >= 3.0 and got["t"].iloc[-1] <= 7.0 + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, message",
    [
        (("--start", "-1"), "--start: must be zero or a positive"),
        (("--start", "100"), "--start: must be less than the length"),
        (("--max-gap", "0"), "--max-gap:"),
        (("--vehicle", "DIR"), "--vehicle: DIR is a directory, not a log file"),
    ],
)
def test_cli_cue_bad_window_and_checks(tmp_path, args, message):
    log = flight_log(tmp_path / "flight.csv", n=300)
    (tmp_path / "DIR").mkdir()
    args = args if "--vehicle" in args else ("--vehicle", str(log), *args)
    proc = _cli(*args, "--out", str(tmp_path / "o"), "--no-report", cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert not (tmp_path / "o").exists()  # a failed run leaves nothing


@pytest.mark.slow
def test_cli_cue_warns_in_one_line_and_records_the_warning(tmp_path):
    path = tmp_path / "in_g.parquet"
    flight_log(path, n=600)
    frame = pd.read_parquet(path)
    frame[["f_x", "f_y", "f_z"]] /= G  # specific force in g
    frame.to_parquet(path, index=False)
    proc = _cli("--vehicle", str(path), "--out", str(tmp_path / "o"), "--no-report", "--json")
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("warning: ")]
    assert warnings and json.loads(proc.stdout)["warnings"] == [w.removeprefix("warning: ") for w in warnings]
