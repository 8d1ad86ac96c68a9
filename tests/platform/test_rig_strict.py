"""Strict Stewart-rig descriptions: types, physical ranges with reasons, unknown keys, soft start and park times.

Every case edits a built-in preset (so only the edit is wrong) and asserts the one-line ConfigError: it names the
field as written in the file, and no pydantic-internal name (``constrained-float``, ``function-after``) appears.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
import typing
import warnings
from importlib import resources

import numpy as np
import pytest
from pydantic import BaseModel, PlainValidator

from motionbase.body import BodySpec
from motionbase.errors import ConfigError
from motionbase.live.safety import SafetyModel
from motionbase.platform.loader import MAX_PARK_TIME_S, load_stewart_rig, move_time_refusal, stewart_rig_from_dict
from motionbase.platform.rig import ActuatorSpec, ExplicitGeometrySpec, ParametricGeometrySpec, StewartSpec
from motionbase.platform.workspace import TRANSITION_LIMIT_FRACTION, smooth_move_time
from motionbase.presets.schema import Range
from motionbase.rigs import preset_names

STEWART = ("electric-6dof", "hydraulic-6dof")
INTERNAL = ("constrained-float", "function-", "list[", "Spec.", "Input should")


def _preset(name: str) -> dict:
    return tomllib.loads((resources.files("motionbase.presets") / "rigs" / f"{name}.toml").read_text(encoding="utf-8"))


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        stewart_rig_from_dict(data, "rig.toml")
    text = str(info.value)
    assert "\n" not in text and text.startswith("rig.toml: ")
    assert not any(word in text for word in INTERNAL), text
    return text.removeprefix("rig.toml: ")


def _set(path: str, value: object):
    """An edit putting ``value`` at the dotted ``path`` of the document."""

    def edit(d: dict) -> None:
        *tables, key = path.split(".")
        for t in tables:
            d = d[t]
        d[key] = value

    return edit


def _rename(path: str, new: str):
    """An edit renaming the key at ``path`` to ``new`` (a misspelling)."""

    def edit(d: dict) -> None:
        *tables, key = path.split(".")
        for t in tables:
            d = d[t]
        d[new] = d.pop(key)

    return edit


# The numeric fields of electric-6dof's file, each with a value inside its range.
NUMERIC = [
    "geometry.platform_radius",
    "geometry.base_radius",
    "geometry.platform_joint_angle_deg",
    "geometry.base_joint_angle_deg",
    "geometry.neutral_height",
    "actuators.min_length",
    "actuators.max_length",
    "actuators.max_velocity",
    "actuators.max_acceleration",
    "actuators.max_force",
    "platform.mass",
    "payload.mass",
]

BAD_VALUES = [
    (True, "must be a number"),
    ("0.6", "must be a number"),
    (1e300, "got 1e+300"),
    (float("nan"), "must be a finite number, got nan"),
    (float("inf"), "must be a finite number, got inf"),
    (-1.0, "got -1"),
]


@pytest.mark.parametrize("field", NUMERIC)
@pytest.mark.parametrize("value, message", BAD_VALUES, ids=["bool", "string", "1e300", "nan", "inf", "negative"])
def test_every_numeric_field_refuses_bad_values_naming_itself(field: str, value: object, message: str) -> None:
    data = _preset("electric-6dof")
    _set(field, value)(data)
    text = _error(data)
    assert text.startswith(f"{field}: "), text
    assert message in text


@pytest.mark.parametrize(
    "field, value, expected",
    [
        (
            "actuators.max_velocity",
            1e300,
            "actuators.max_velocity: must be between 0.001 and 1000 m/s (no motion-platform actuator moves slower "
            "than 1 mm/s or faster than 1 km/s), got 1e+300",
        ),
        ("actuators.max_velocity", 1e-12, "actuators.max_velocity: must be between 0.001 and 1000 m/s ("),
        ("actuators.max_acceleration", 1e300, "actuators.max_acceleration: must be between 0.01 and 10000 m/s² ("),
        ("geometry.neutral_height", 1e200, "geometry.neutral_height: must be greater than 0 and at most 100 m ("),
        ("actuators.max_length", 1e201, "actuators.max_length: must be between 0.01 and 100 m ("),
        ("platform.mass", 1e9, "platform.mass: must be between 0 and 100000 kg ("),
        ("actuators.cylinder_mass", -1.0, "actuators.cylinder_mass: must be between 0 and 10000 kg ("),
        ("actuators.piston_com_offset", 1e3, "actuators.piston_com_offset: must be between 0 and 100 m ("),
        ("platform.inertia", [1.0, -2.0, 1.0], "platform.inertia.1: must be between 0 and 1e+07 kg m² ("),
        ("payload.centre_of_mass", [0.0, 0.0, 1e4], "payload.centre_of_mass.2: must be between -100 and 100 m ("),
        ("reference_point", [1e300, 0.0, 0.0], "reference_point.0: must be between -100 and 100 m ("),
        ("geometry.base_joint_angle_deg", 120.0, "geometry.base_joint_angle_deg: must be greater than 0 and less"),
    ],
)
def test_out_of_range_says_the_range_and_the_reason(field: str, value: object, expected: str) -> None:
    data = _preset("electric-6dof")
    _set(field, value)(data)
    text = _error(data)
    assert text.startswith(expected), text
    assert "(" in text and "), got " in text  # the reason, then the value


def test_per_actuator_lists_name_the_actuator_and_their_length() -> None:
    data = _preset("electric-6dof")
    _set("actuators.max_velocity", [0.6] * 5 + [True])(data)
    assert _error(data) == "actuators.max_velocity.5: must be a number"
    _set("actuators.max_velocity", [0.6] * 5)(data)
    assert _error(data) == "actuators.max_velocity: must be 6 numbers (one per actuator) or one for all, got 5"
    _set("actuators.max_velocity", [0.6] * 6)(data)
    assert stewart_rig_from_dict(data).limits.max_velocity.tolist() == [0.6] * 6


def test_explicit_joints_have_ranges_too() -> None:
    data = _preset("hydraulic-6dof")
    data["geometry"]["base_joints"][2][1] = 1e6
    assert _error(data).startswith("geometry.base_joints.2.1: must be between -100 and 100 m (")
    data = _preset("hydraulic-6dof")
    data["geometry"]["platform_joints"][0][0] = False
    assert _error(data) == "geometry.platform_joints.0.0: must be a number"


# ----------------------------------------------------------------------------- unknown keys


TABLES = {
    "": StewartSpec,
    "geometry": ParametricGeometrySpec,
    "actuators": ActuatorSpec,
    "platform": BodySpec,
    "payload": BodySpec,
}


@pytest.mark.parametrize("table", list(TABLES))
def test_an_unknown_key_in_each_table_lists_the_known_ones(table: str) -> None:
    data = _preset("electric-6dof")
    _set(f"{table}.zzqx" if table else "zzqx", 1.0)(data)
    text = _error(data)
    path = f"{table}.zzqx" if table else "zzqx"
    assert text.startswith(f"{path}: unknown field (expected one of "), text
    known = text.split("expected one of ", 1)[1].rstrip(")").split(", ")
    assert known == list(TABLES[table].model_fields)


@pytest.mark.parametrize(
    "path, typo, expected",
    [
        ("geometry.platform_radius", "platform_radus", "geometry.platform_radus: unknown field (did you mean "),
        ("actuators.max_velocity", "max_velocty", "actuators.max_velocty: unknown field (did you mean "),
        ("actuators.max_force", "max_forse", "actuators.max_forse: unknown field (did you mean "),
        ("platform.mass", "masss", "platform.masss: unknown field (did you mean "),
        ("payload.inertia", "inertai", "payload.inertai: unknown field (did you mean "),
        ("reference_point", "reference_pont", "reference_pont: unknown field (did you mean "),
    ],
)
def test_a_misspelt_key_suggests_the_field_not_that_it_is_missing(path: str, typo: str, expected: str) -> None:
    data = _preset("electric-6dof")
    _rename(path, typo)(data)
    text = _error(data)
    assert text == f"{expected}'{path.split('.')[-1]}'?)"


def test_explicit_geometry_typo_suggests_the_explicit_field() -> None:
    data = _preset("hydraulic-6dof")
    _rename("geometry.neutral_height", "neutral_hieght")(data)
    assert _error(data) == "geometry.neutral_hieght: unknown field (did you mean 'neutral_height'?)"
    assert "neutral_height" in ExplicitGeometrySpec.model_fields


# ----------------------------------------------------------------------------- soft start and park


def _park_time(data: dict) -> float:
    a = data["actuators"]
    return smooth_move_time(a["max_length"] - a["min_length"], a["max_velocity"], a["max_acceleration"])


def test_a_rig_whose_park_takes_too_long_is_refused_naming_the_limit() -> None:
    data = _preset("electric-6dof")
    stroke = data["actuators"]["max_length"] - data["actuators"]["min_length"]
    # Speed-limited smoothstep over the stroke at half the limit: 1.5 D / (0.5 v) = MAX_PARK_TIME_S.
    v_edge = 1.5 * stroke / (TRANSITION_LIMIT_FRACTION * MAX_PARK_TIME_S)
    _set("actuators.max_velocity", v_edge * 1.05)(data)
    assert _park_time(data) < MAX_PARK_TIME_S
    stewart_rig_from_dict(data)  # just fast enough
    _set("actuators.max_velocity", v_edge * 0.95)(data)
    text = _error(data)
    assert text.startswith(f"actuators.max_velocity: the park move over {stroke:.4g} m would take ")
    assert text.endswith(f" s at {v_edge * 0.95:g} m/s (at most 60 s allowed)")


def test_the_slowest_actuator_is_the_one_reported() -> None:
    data = _preset("electric-6dof")
    _set("actuators.max_velocity", [0.6, 0.6, 0.6, 0.002, 0.6, 0.6])(data)
    assert (
        _error(data)
        == "actuators.max_velocity: the park move over 0.6 m would take 900 s at 0.002 m/s (at most 60 s allowed)"
    )


def test_an_acceleration_limited_move_names_max_acceleration() -> None:
    # 20 m at 5 m/s (6 s) but at 0.02 m/s²: sqrt(6 D / (0.5 a)) = 109.5 s, shown rounded up.
    text = move_time_refusal(
        {"park": np.full(6, 20.0)},
        np.full(6, 5.0),
        np.full(6, 0.02),
        ("actuators.max_velocity", "actuators.max_acceleration"),
    )
    assert text is not None and text.startswith(
        "actuators.max_acceleration: the park move over 20 m would take 109.6 s"
    )
    assert move_time_refusal({"park": np.full(6, 0.6)}, np.full(6, 0.6), np.full(6, 10.0), ("v", "a")) is None


def test_the_loader_and_the_safety_stage_time_the_park_alike() -> None:
    """One formula: the safety stage's automatic park time is the loader's move time, rounded up to 0.1 s."""
    rig = load_stewart_rig("electric-6dof")
    model = SafetyModel.from_rig(rig, margin=0.0)
    lim = rig.limits
    shortest = smooth_move_time(lim.max_length - lim.min_length, lim.max_velocity, lim.max_acceleration)
    assert model.park_time == pytest.approx(max(0.5, np.ceil(shortest * 10.0 - 1e-9) / 10.0))
    assert model.park_time <= MAX_PARK_TIME_S


def test_existing_cross_checks_still_hold() -> None:
    data = _preset("electric-6dof")
    _set("actuators.min_length", 2.0)(data)
    assert _error(data).startswith("actuators.min_length (2 m) must be below actuators.max_length")
    data = _preset("electric-6dof")
    _set("geometry.neutral_height", 3.0)(data)
    assert "geometry.neutral_height: actuator 1 is" in _error(data)


# ----------------------------------------------------------------------------- no warnings, every field ranged


def test_huge_geometry_is_refused_without_a_numpy_warning() -> None:
    data = _preset("electric-6dof")
    _set("geometry.neutral_height", 1e200)(data)
    _set("actuators.max_length", 1e201)(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        text = _error(data)
    assert text.startswith("geometry.neutral_height: must be greater than 0 and at most 100 m")


def _unranged_floats(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Fields of ``model`` (and the models inside it) holding a float without a :class:`Range`."""
    out = []

    def walk(annotation, path, ranged=False):
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            inner, *meta = typing.get_args(annotation)
            has = any(isinstance(m, PlainValidator) and isinstance(m.func, Range) for m in meta)
            walk(inner, path, ranged or has)
        elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
            out.extend(_unranged_floats(annotation, path + "."))
        elif annotation in (float, int):
            if not ranged:
                out.append(path)
        else:
            for arg in typing.get_args(annotation):
                walk(arg, path, ranged)

    for name, info in model.model_fields.items():
        walk(typing.Annotated[(info.annotation, *info.metadata)] if info.metadata else info.annotation, prefix + name)
    return out


def test_every_number_of_a_stewart_description_has_a_range() -> None:
    assert _unranged_floats(StewartSpec) == []
    assert _unranged_floats(ExplicitGeometrySpec) == []


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_loads(name: str) -> None:
    from motionbase.rigs import load_rig

    assert load_rig(name).name == name


def test_the_drive_of_a_rig_with_a_tiny_velocity_ends_in_one_line_at_load(tmp_path) -> None:
    """Review case D53: max_velocity 1e-12 used to hang ``drive`` in a soft start of 10¹¹ s."""
    text = (resources.files("motionbase.presets") / "rigs" / "electric-6dof.toml").read_text(encoding="utf-8")
    rig = tmp_path / "tiny.toml"
    rig.write_text(text.replace("max_velocity = 0.6 ", "max_velocity = 1e-12 "), encoding="utf-8")
    log = tmp_path / "w.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "motionbase.cli", "drive", "--rig", str(rig), "--source", "replay:nothing.csv"]
        + ["--duration", "1", "--sink", f"file:{log}"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode != 0 and len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"error: {rig}: actuators.max_velocity: must be between 0.001 and 1000 m/s")
    assert not log.exists()
