"""Strict washout descriptions: types, physical ranges with reasons, unknown keys with the nearest known one.

Every case edits a built-in preset (so only the edit is wrong) and asserts the one-line ConfigError naming the field
as written in the file; the optimal and MPC descriptions get the same treatment for their plain numbers.
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

import pytest

from motionbase.cueing import mpc, optimal
from motionbase.cueing.washout import load_washout, preset_names, washout_from_dict
from motionbase.cueing.washout_spec import InputSpec, WashoutSpec
from motionbase.errors import ConfigError

INTERNAL = ("constrained-float", "function-", "list[", "Spec.", "Input should", "LowPassSpec")


def _preset(folder: str, name: str) -> dict:
    text = (resources.files("motionbase.presets") / folder / f"{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _error(build, data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        build(data, "w.toml")
    text = str(info.value)
    assert "\n" not in text and text.startswith("w.toml: ")
    assert not any(word in text for word in INTERNAL), text
    return text.removeprefix("w.toml: ")


def _with(data: dict, path: str, value: object) -> dict:
    data = copy.deepcopy(data)
    *tables, key = path.split(".")
    d = data
    for t in tables:
        d = d[t]
    d[key] = value
    return data


HEXAPOD = _preset("washout", "hexapod-typical")

# Every numeric field of hexapod-typical (the one preset with input scaling and limits).
NUMERIC = [
    "input.specific_force_gain",
    "input.specific_force_limit",
    "input.angular_velocity_gain",
    "input.angular_velocity_limit_deg_s",
    "translational.x.omega_n",
    "translational.y.zeta",
    "translational.z.omega_b",
    "tilt.roll.omega_n",
    "tilt.pitch.zeta",
    "tilt.roll.rate_limit_deg_s",
    "rotational.roll.omega_n",
    "rotational.yaw.zeta",
]


@pytest.mark.parametrize("field", NUMERIC)
@pytest.mark.parametrize(
    "value, message",
    [
        (1e300, "got 1e+300"),
        (float("nan"), "must be a finite number, got nan"),
        (-1.0, "got -1"),
        ("0.6", "must be"),
        (True, "must be"),
    ],
    ids=["1e300", "nan", "negative", "string", "bool"],
)
def test_every_numeric_field_refuses_bad_values_naming_itself(field: str, value: object, message: str) -> None:
    text = _error(washout_from_dict, _with(HEXAPOD, field, value))
    assert text.startswith(f"{field}: "), text
    assert message in text


def test_review_case_c58_a_gain_of_a_million_is_refused_with_the_reason() -> None:
    text = _error(washout_from_dict, _with(HEXAPOD, "input.specific_force_gain", 1e6))
    assert text == (
        "input.specific_force_gain: must be between 0 and 2 (cueing scales the vehicle's motion down; "
        "no published setting amplifies it 2x), got 1e+06"
    )


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("input.specific_force_gain", [0.5, 0.5, 3.0], "input.specific_force_gain.2: must be between 0 and 2 ("),
        (
            "input.specific_force_limit",
            1e3,
            "input.specific_force_limit: must be greater than 0 and at most 100 m/s² (",
        ),
        (
            "tilt.pitch.rate_limit_deg_s",
            45.0,
            "tilt.pitch.rate_limit_deg_s: must be greater than 0 and at most 30 deg/s",
        ),
        ("translational.x.omega_n", 1e4, "translational.x.omega_n: must be greater than 0 and at most 100 rad/s ("),
        ("rotational.pitch.zeta", 0.0, "rotational.pitch.zeta: must be greater than 0 and at most 10 ("),
        ("gravity", 981.0, "gravity: must be greater than 0 and at most 100 m/s² ("),
    ],
)
def test_out_of_range_says_the_range_and_the_reason(field: str, value: object, expected: str) -> None:
    text = _error(washout_from_dict, _with(HEXAPOD, field, value))
    assert text.startswith(expected), text
    assert "), got " in text


@pytest.mark.parametrize(
    "table, fields",
    [
        ("", WashoutSpec.model_fields),
        ("input", InputSpec.model_fields),
        ("tilt", ("roll", "pitch")),
        ("rotational", ("roll", "pitch", "yaw")),
    ],
)
def test_an_unknown_key_lists_the_known_ones(table: str, fields) -> None:
    path = f"{table}.zzqx" if table else "zzqx"
    text = _error(washout_from_dict, _with(HEXAPOD, path, 1.0))
    assert text == f"{path}: unknown field (expected one of {', '.join(fields)})"


@pytest.mark.parametrize(
    "table, typo, meant",
    [
        ("input", "specific_force_gian", "specific_force_gain"),
        ("translational.x", "omegab", "omega_b"),
        ("tilt.roll", "rate_limit_deg", "rate_limit_deg_s"),
        ("tilt.pitch", "omega_nn", "omega_n"),
        ("rotational.yaw", "zetta", "zeta"),
        ("", "gravty", "gravity"),
    ],
)
def test_a_misspelt_key_suggests_the_nearest_field(table: str, typo: str, meant: str) -> None:
    data = copy.deepcopy(HEXAPOD)
    d = data
    for t in table.split(".") if table else ():
        d = d[t]
    d.pop(meant, None)  # a misspelling replaces the field: the error is the typo, not the missing field
    d[typo] = 1.0
    path = f"{table}.{typo}" if table else typo
    assert _error(washout_from_dict, data) == f"{path}: unknown field (did you mean {meant!r}?)"


@pytest.mark.parametrize("name", preset_names())
def test_every_washout_preset_loads(name: str) -> None:
    assert load_washout(name).name == name


# ----------------------------------------------------------------------------- optimal and MPC


def _optimal(data: dict, where: str) -> object:
    return optimal.optimal_from_dict(data, where)


OPTIMAL = _preset("optimal", "lq-hexapod")
MPC = _preset("mpc", "electric-6dof")


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("longitudinal.rate_error", 1e12, "longitudinal.rate_error: must be between 0 and 1e+08 ("),
        ("heave.acceleration", 0.0, "heave.acceleration: must be greater than 0 and at most 1e+08 ("),
        ("yaw.noise_break_frequency", True, "yaw.noise_break_frequency: must be a number"),
        ("gravity", 981.0, "gravity: must be greater than 0 and at most 100 m/s² ("),
    ],
)
def test_optimal_numbers_have_ranges_with_reasons(field: str, value: object, expected: str) -> None:
    text = _error(_optimal, _with(OPTIMAL, field, value))
    assert text.startswith(expected), text


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("horizon", 1e6, "horizon: must be greater than 0 and at most 60 s ("),
        ("update_rate", 1e9, "update_rate: must be greater than 0 and at most 2000 Hz ("),
        ("constraints.length_margin", 0.5, "constraints.length_margin: must be at least 0 and less than 0.5 ("),
        ("solver.eps", float("nan"), "solver.eps: must be a finite number, got nan"),
        ("horizn", 3.0, "horizn: unknown field (did you mean 'horizon'?)"),
    ],
)
def test_mpc_numbers_have_ranges_with_reasons(field: str, value: object, expected: str) -> None:
    text = _error(mpc.mpc_from_dict, _with(MPC, field, value))
    assert text.startswith(expected), text
