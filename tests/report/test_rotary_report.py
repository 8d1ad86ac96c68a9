"""The rotary-rig run's time series (manoeuvres.parquet) and its report content: the animation and the plots."""

import math
import shutil
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from motionbase.experiments.rotary_rig import run_rotary_rig
from motionbase.experiments.rotary_rig_outputs import MANOEUVRE_COLUMNS, manoeuvre_series
from motionbase.experiments.rotary_rig_report import human_header, rotary_rig_content
from motionbase.report.content import RotaryMotion
from motionbase.report.scene import build_scene, decode_typed
from motionbase.rigs import load_rig

AXES = ("roll", "pitch", "yaw")


def test_human_headers():
    assert human_header("rise_s (rig)") == "rise (s, rig)"
    assert human_header("overshoot_pct") == "overshoot (%)"
    assert human_header("final_error_deg") == "final error (°)"
    assert human_header("lag_s") == "lag (s)"
    assert human_header("rms_error_deg") == "rms error (°)"
    assert human_header("tau_f") == "tau_f" and human_header("positive (deg/s)") == "positive (deg/s)"


def test_manoeuvres_follow_one_another_on_one_time_line():
    dt = 0.07

    def fake(n, t0, offset):
        t = t0 + dt * np.arange(n)
        ref = SimpleNamespace(t=t, angles=offset + np.outer(t, [1.0, 2.0, 3.0]))
        return {"reference": ref, "measured": ref.angles - 0.01, "run": SimpleNamespace(pwm=np.full((n, 3), 130.0))}

    frame = manoeuvre_series({"a": fake(5, 0.0, 0.0), "b": fake(3, 2.0, 1.0)}, dt)
    assert list(frame.columns) == list(MANOEUVRE_COLUMNS)
    np.testing.assert_allclose(frame["t"], dt * np.arange(8))
    assert frame["manoeuvre"].tolist() == ["a"] * 5 + ["b"] * 3
    np.testing.assert_allclose(frame["ref_yaw"].iloc[5:], 1.0 + 3.0 * (2.0 + dt * np.arange(3)))
    np.testing.assert_allclose(frame["yaw"] - frame["ref_yaw"], -0.01)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rotary")
    return out, run_rotary_rig(out, quick=True, report=False)


@pytest.mark.slow
def test_manoeuvres_parquet_is_the_tracking_the_tables_report(run):
    out, summary = run
    assert "manoeuvres.parquet" in summary["files"]
    frame = pd.read_parquet(out / "manoeuvres.parquet")
    assert list(frame.columns) == list(MANOEUVRE_COLUMNS)
    t = frame["t"].to_numpy()
    dt = summary["sample_time_s"]
    np.testing.assert_allclose(np.diff(t), dt, rtol=1e-6)  # one continuous time line
    names = list(dict.fromkeys(frame["manoeuvre"]))
    assert names == list(summary["manoeuvres"])
    for name in names:
        part = frame[frame["manoeuvre"] == name]
        for a in AXES:
            err = part[f"ref_{a}"].to_numpy() - part[a].to_numpy()
            metrics = summary["manoeuvres"][name]["metrics"][a]
            # The run's own tracking figures, recomputed from the written series.
            assert math.degrees(np.sqrt(np.mean(err**2))) == pytest.approx(metrics["rms_error_deg"], rel=1e-9)
            assert math.degrees(np.abs(err).max()) == pytest.approx(metrics["max_error_deg"], rel=1e-9)
    pwm = frame[[f"pwm_{j}" for j in (1, 2, 3)]].to_numpy()
    assert pwm.min() >= 0 and pwm.max() <= 255 and np.ptp(pwm, axis=0).min() > 0
    np.testing.assert_array_equal(pwm, np.round(pwm))  # 8-bit counts


@pytest.mark.slow
def test_report_content_animates_the_manoeuvres(run):
    out, summary = run
    frame = pd.read_parquet(out / "manoeuvres.parquet")
    content = rotary_rig_content(out)
    motion = content.motion
    assert isinstance(motion, RotaryMotion)
    np.testing.assert_array_equal(motion.t, frame["t"].to_numpy())
    np.testing.assert_array_equal(motion.angles, frame[list(AXES)].to_numpy())
    np.testing.assert_array_equal(motion.reference, frame[[f"ref_{a}" for a in AXES]].to_numpy())
    rig = load_rig(summary["rig"])
    np.testing.assert_allclose(motion.angle_min, [ax.min_angle for ax in rig.axes])
    np.testing.assert_allclose(motion.angle_max, [ax.max_angle for ax in rig.axes])
    starts = frame.groupby("manoeuvre", sort=False)["t"].min()
    assert motion.segments == tuple((float(t0), name) for name, t0 in starts.items())
    assert [p.unit for p in content.panels] == ["deg", "deg", "deg", "counts"]
    roll = content.panels[0]
    np.testing.assert_allclose(roll.series[1].y, np.degrees(frame["roll"]))
    np.testing.assert_allclose(content.panels[3].series[2].y, frame["pwm_3"])
    np.testing.assert_array_equal(content.t, motion.t)
    table1 = next(t for t in content.tables if t.title.startswith("Table 1"))
    assert "rise (s, rig)" in table1.header and "overshoot (%, rig)" in table1.header
    assert "final error (°, rig)" in table1.header
    tracking = next(t for t in content.tables if t.title == "Flight manoeuvres: tracking")
    assert "lag (s)" in tracking.header and "rms error (°)" in tracking.header
    # The scene of the run: yaw of the body equals the measured yaw at the frame.
    scene = build_scene(motion, frame_rate_hz=5.0)
    f = {k: decode_typed(v) for k, v in scene["frames"].items()}
    k = np.abs(motion.t[None, :] - f["t"][:, None]).argmin(axis=1)
    body = f["poses"][:, 2, :9].astype(float).reshape(-1, 3, 3)
    np.testing.assert_allclose(np.arctan2(body[:, 1, 0], body[:, 0, 0]), motion.angles[k, 2], atol=1e-5)
    assert scene["segments"] == [[t0, name] for t0, name in motion.segments]


@pytest.mark.slow
def test_a_run_without_the_series_still_loads(run, tmp_path):
    out, _ = run
    old = tmp_path / "old"
    shutil.copytree(out, old)
    (old / "manoeuvres.parquet").unlink()
    content = rotary_rig_content(old)
    assert content.motion is None and content.panels == () and len(content.t) == 0
    assert any(t.title.startswith("Table 1") for t in content.tables)
