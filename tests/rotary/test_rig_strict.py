"""Strict rotary-rig descriptions: ranges with reasons for the axes, motors, PID and live mapping; travel and
soft start/park checks; unknown keys with the nearest known one."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

import pytest

from motionbase.errors import ConfigError
from motionbase.live.safety import SafetyModel
from motionbase.platform.loader import MAX_PARK_TIME_S
from motionbase.rotary.rig import load_rotary_rig, rotary_rig_from_dict

INTERNAL = ("constrained-float", "function-", "list[", "Spec.", "Input should")
ROTARY = tomllib.loads(
    (resources.files("motionbase.presets") / "rigs" / "rotary-3dof.toml").read_text(encoding="utf-8")
)


def _with(path: str, value: object) -> dict:
    data = copy.deepcopy(ROTARY)
    *tables, key = path.split(".")
    d = data
    for t in tables:
        d = d[t]
    d[key] = value
    return data


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        rotary_rig_from_dict(data, "r.toml")
    text = str(info.value)
    assert "\n" not in text and text.startswith("r.toml: ")
    assert not any(word in text for word in INTERNAL), text
    return text.removeprefix("r.toml: ")


NUMERIC = [
    "centroid_height",
    "roll.max_rate_deg_s",
    "pitch.max_acceleration_deg_s2",
    "yaw.min_angle_deg",
    "platform.mass",
    "motors.roll.R_a",
    "motors.pitch.k_g",
    "motors.yaw.V_max",
    "motors.yaw.k_s",
    "motors.yaw.bearing_coulomb",
    "pid.sample_time_s",
    "pid.roll.kp",
    "pid.pitch.tau_f",
    "live.yaw_washout_s",
    "live.margin_deg",
]


@pytest.mark.parametrize("field", NUMERIC)
@pytest.mark.parametrize(
    "value, message",
    [(True, "must be a number"), ("1", "must be a number"), (1e300, "got 1e+300"), (float("nan"), "got nan")],
    ids=["bool", "string", "1e300", "nan"],
)
def test_every_numeric_field_refuses_bad_values_naming_itself(field: str, value: object, message: str) -> None:
    text = _error(_with(field, value))
    assert text.startswith(f"{field}: "), text
    assert message in text


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("motors.roll.R_a", -1.0, "motors.roll.R_a: must be greater than 0 and at most 1000 ohm ("),
        ("roll.max_rate_deg_s", 1e-12, "roll.max_rate_deg_s: must be between 0.1 and 3600 deg/s ("),
        ("pid.ema_alpha", 2.0, "pid.ema_alpha: must be greater than 0 and at most 1 ("),
        ("live.knee_fraction", 1.0, "live.knee_fraction: must be at least 0 and less than 1 ("),
        ("motors.pitch.pwm_zero_count", 300.0, "motors.pitch.pwm_zero_count: must be between 0 and 255 counts ("),
    ],
)
def test_out_of_range_says_the_range_and_the_reason(field: str, value: object, expected: str) -> None:
    text = _error(_with(field, value))
    assert text.startswith(expected), text
    assert "), got " in text


def test_a_slow_axis_is_refused_because_its_park_would_take_too_long() -> None:
    text = _error(_with("roll.max_rate_deg_s", 0.5))
    # 90 deg of travel at half of 0.5 deg/s: 1.5 * 90 / 0.25 = 540 s.
    assert text == "roll.max_rate_deg_s: the park move over 90 deg would take 540 s at 0.5 deg/s (at most 60 s allowed)"


def test_the_preset_parks_within_the_limit_as_the_safety_stage_times_it() -> None:
    model = SafetyModel.from_rig(load_rotary_rig("rotary-3dof"), margin=0.0)
    assert 0.5 <= model.park_time <= MAX_PARK_TIME_S


def test_the_travel_must_include_neutral() -> None:
    assert _error(_with("pitch.min_angle_deg", 5.0)) == (
        "pitch.min_angle_deg: the travel [5, 45] deg must include the neutral angle 0"
    )
    assert _error(_with("yaw.min_angle_deg", 50.0)) == "yaw.min_angle_deg must be below yaw.max_angle_deg"


@pytest.mark.parametrize(
    "table, typo, meant",
    [
        ("roll", "max_rate_deg", "max_rate_deg_s"),
        ("motors.roll", "V_mx", "V_max"),
        ("pid.yaw", "kpp", "kp"),
        ("live", "rol_gain", "roll_gain"),
        ("", "centroid_hight", "centroid_height"),
    ],
)
def test_a_misspelt_key_suggests_the_nearest_field(table: str, typo: str, meant: str) -> None:
    data = copy.deepcopy(ROTARY)
    d = data
    for t in table.split(".") if table else ():
        d = d[t]
    d[typo] = d.pop(meant, 1.0)
    path = f"{table}.{typo}" if table else typo
    assert _error(data) == f"{path}: unknown field (did you mean {meant!r}?)"


def test_the_preset_loads() -> None:
    assert load_rotary_rig("rotary-3dof").name == "rotary-3dof"
