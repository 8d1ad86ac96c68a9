"""Building blocks of the loaders: limits far beyond the data, summary fields as rows with units."""

import numpy as np
import pytest

from motionbase.report.tables import OFF_SCALE_USE, actuator_panel, field_rows, limit_text

T_ENDS = np.array([0.0, 10.0])


def _panel(peak, lower=-15.0, upper=15.0, off_scale=True):
    values = np.outer(np.sin(np.linspace(0, 6, 200)), peak * np.ones(6)) / np.max(
        np.abs(np.sin(np.linspace(0, 6, 200)))
    )
    return actuator_panel("actuator accelerations", "m/s²", values, T_ENDS, lower, upper, off_scale=off_scale)


def test_a_limit_far_beyond_the_data_is_named_not_drawn():
    """Below 20 % use the limit goes into the title (the plot then scales to the data); from 20 % it is drawn."""
    assert OFF_SCALE_USE == 0.2
    far = _panel(0.19 * 15)
    assert far.title == "actuator accelerations · limit ±15, off scale"
    assert [s.name for s in far.series] == [f"actuator {j}" for j in range(1, 7)]
    near = _panel(0.21 * 15)
    assert near.title == "actuator accelerations"
    limits = [s for s in near.series if s.group == "limit"]
    assert [tuple(s.y) for s in limits] == [(-15.0, -15.0), (15.0, 15.0)] and all(s.dash == "dash" for s in limits)
    # Not asked: always drawn (the lengths' stroke is the story, however little of it is used).
    assert len(_panel(0.01, off_scale=False).series) == 8


def test_the_nearest_limit_of_each_actuator_counts():
    """Per-actuator limits: the use is each actuator's peak over its own nearer limit."""
    upper = np.array([15.0, 15.0, 15.0, 15.0, 15.0, 2.0])  # actuator 6's limit is near its 0.5 m/s² peak
    panel = _panel(0.5, -upper, upper)
    assert panel.title == "actuator accelerations" and len(panel.series) == 6 + 12
    assert _panel(0.5, -upper * 10, upper * 10).title == "actuator accelerations · limit ±20–150, off scale"
    # A limit that is not beyond 0 on both sides is always drawn.
    assert len(_panel(0.01, 0.0, 15.0).series) == 8


def test_limit_text():
    assert limit_text(-0.5, 0.5, "m/s") == "±0.5 m/s"
    assert limit_text(np.full(6, 0.9), np.full(6, 1.5), "m") == "0.9 … 1.5 m"


def test_summary_fields_are_rows_with_units():
    assert field_rows("run_time_s", {"flight model (JSBSim)": 1.73456, "report": 1.2, "total": 49.1}) == [
        ("run time: flight model (JSBSim)", "1.735 s"),
        ("run time: report", "1.2 s"),
        ("run time: total", "49.1 s"),
    ]
    assert field_rows("peak_current_pct", 8.2581) == [("peak current", "8.258 %")]
    assert field_rows("gains", {"paper": {"rate_hz": 250}, "mode": "x"}) == [
        ("gains: paper: rate", "250 Hz"),
        ("gains: mode", "x"),
    ]
    assert field_rows("demo", False) == [("demo", "no")] and field_rows("note", None) == [("note", "–")]
    assert field_rows("offsets_mm", [1.0, 2.5]) == [("offsets", "1, 2.5 mm")]
    assert field_rows("samples", 3) == [("samples", "3")], "a word ending in s is not a time"


@pytest.mark.parametrize("value", [{"a": [1, {"b": 2}]}, {"x": "y" * 300}])
def test_field_rows_never_return_a_dict_as_json(value):
    for label, text in field_rows("extra", value):
        assert not text.startswith("{") and len(text) <= 200
