"""The drive log's report content: no vehicle attitude (the log has none), limits far beyond the data named."""

import numpy as np
import pytest

from motionbase.live.drive_report import DRIVE_HEADER, drive_content


def _log(out, electric, amplitude_m, frequency_hz, rate_hz=250.0, duration_s=2.0):
    """A drive log of every actuator swinging about neutral by ``amplitude_m`` at ``frequency_hz``."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    lengths = electric.neutral_lengths + amplitude_m * np.sin(2 * np.pi * frequency_hz * t)[:, None]
    rows = np.column_stack([t, lengths])
    np.savetxt(out / "drive.csv", rows, delimiter=",", header=DRIVE_HEADER, comments="", fmt="%.9f")
    return t, lengths


def test_a_drive_log_has_no_attitude_and_names_far_limits(electric, tmp_path):
    _log(tmp_path, electric, 0.001, 0.5)  # 3 mm/s: far inside every velocity and acceleration limit
    content = drive_content(tmp_path)
    assert content.attitude is None
    lim = electric.limits
    by_name = {p.title.split(" · ")[0]: p for p in content.panels}
    assert (
        by_name["actuator velocities"].title
        == f"actuator velocities · limit ±{np.min(lim.max_velocity):.3g}, off scale"
    )
    assert by_name["actuator accelerations"].title.endswith(", off scale")
    assert all(not s.name.startswith("limit") for s in by_name["actuator accelerations"].series)
    assert [s.name for s in by_name["actuator lengths"].series][6:] == ["limit", "limit"]


def test_a_drive_log_near_its_limits_draws_them(electric, tmp_path):
    lim = electric.limits
    frequency = 0.5
    amplitude = 0.5 * np.min(lim.max_velocity) / (2 * np.pi * frequency)  # half the velocity limit
    assert amplitude < 0.9 * np.min(electric.neutral_lengths - lim.min_length)
    _, lengths = _log(tmp_path, electric, amplitude, frequency)
    velocity = next(p for p in drive_content(tmp_path).panels if p.title.startswith("actuator velocities"))
    assert velocity.title == "actuator velocities"
    assert [s.name for s in velocity.series][6:] == ["limit", "limit"]
    assert np.max(np.abs(velocity.series[0].y)) == pytest.approx(0.5 * np.min(lim.max_velocity), rel=0.01)
