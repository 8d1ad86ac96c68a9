"""The sweep spec: the schema, one-line errors naming the field, the round trip to summary.json."""

import pytest

from motionbase.errors import ConfigError
from motionbase.sweep.spec import SweepSpec, load_sweep_spec

BASE = {"kind": "hydraulic", "duration_s": 0.5}


def spec(**parts):
    doc = {"seed": 7, "base": dict(BASE), **parts}
    return SweepSpec.from_dict(doc, "spec.toml")


def error(doc_parts: dict, base: dict | None = None, seed=7) -> str:
    doc = {"seed": seed, "base": dict(BASE if base is None else base), **doc_parts}
    with pytest.raises(ConfigError) as err:
        SweepSpec.from_dict(doc, "spec.toml")
    text = str(err.value)
    assert "\n" not in text
    return text


NORMAL = {"distribution": "normal", "mean": 50.0, "sd": 10.0, "min": 20.0, "max": 80.0}


def test_a_full_spec_counts_its_variants_and_keeps_file_order():
    s = spec(
        grid={"controller": ["F", "D"], "supply_pressure_scale": [0.9, 1, 1.1]},
        montecarlo={"samples": 5, "parameters": {"payload_mass_kg": NORMAL}},
    )
    assert (s.grid_points, s.samples, s.n_variants) == (6, 5, 30)
    assert s.varied == ("controller", "supply_pressure_scale", "payload_mass_kg")
    assert s.grid["supply_pressure_scale"] == (0.9, 1.0, 1.1)
    assert isinstance(s.grid["supply_pressure_scale"][1], float)
    assert s.settings.duration_s == 0.5
    assert s.settings.rig == "hydraulic-6dof"  # the kind's default
    assert "30 variants" in s.describe() and "seed 7" in s.describe()


def test_to_dict_reads_back_to_the_same_spec():
    s = spec(grid={"controller": ["F", "D"]}, montecarlo={"samples": 3, "parameters": {"payload_mass_kg": NORMAL}})
    again = SweepSpec.from_dict(s.to_dict(), "again")
    assert again.to_dict() == s.to_dict()
    assert s.to_dict()["base"]["kind"] == "hydraulic"
    assert s.to_dict()["montecarlo"]["parameters"]["payload_mass_kg"] == NORMAL


def test_no_variation_is_the_base_run_alone():
    s = spec()
    assert s.n_variants == 1 and s.varied == ()


@pytest.mark.parametrize(
    "parts, base, expected",
    [
        ({}, {"duration_s": 1.0}, "spec.toml: base.kind: missing required field"),
        ({}, {"kind": "nope"}, "spec.toml: base.kind: must be one of"),
        ({}, {"kind": "hydraulic", "duration_s": -1.0}, "spec.toml: base.duration_s:"),
        ({}, {"kind": "hydraulic", "speed": 2.0}, "spec.toml: base.speed: unknown field"),
        ({"grid": {"nope": [1.0]}}, None, "spec.toml: grid.nope: not a parameter of hydraulic runs"),
        ({"grid": {"controller": ["F", "Z"]}}, None, "spec.toml: grid.controller.1: must be one of D, E, F"),
        ({"grid": {"payload_mass_kg": ["heavy"]}}, None, "spec.toml: grid.payload_mass_kg.0: must be a finite number"),
        ({"grid": {"payload_mass_kg": [True]}}, None, "spec.toml: grid.payload_mass_kg.0: must be a finite number"),
        ({"grid": {"payload_mass_kg": []}}, None, "spec.toml: grid.payload_mass_kg: must list at least one value"),
        ({"grid": {"payload_mass_kg": [1.0, 1]}}, None, "spec.toml: grid.payload_mass_kg: a value is listed twice"),
        ({"grid": {"controller": "F"}}, None, "spec.toml: grid.controller: must be a list"),
        ({"montecarlo": {"samples": 0}}, None, "spec.toml: montecarlo.samples:"),
        ({"montecarlo": {"samples": 2.5}}, None, "spec.toml: montecarlo.samples: must be a whole number"),
        ({"montecarlo": {"parameters": {}}}, None, "spec.toml: montecarlo.samples: missing required field"),
        ({"colour": "red"}, None, "spec.toml: colour: unknown field"),
    ],
)
def test_errors_are_one_line_naming_the_field(parts, base, expected):
    assert error(parts, base).startswith(expected)


def test_the_seed_is_required_and_a_non_negative_whole_number():
    with pytest.raises(ConfigError, match=r"^spec.toml: seed: missing required field$"):
        SweepSpec.from_dict({"base": BASE}, "spec.toml")
    assert error({}, seed=-1).startswith("spec.toml: seed:")
    assert error({}, seed=True).startswith("spec.toml: seed: must be a whole number")
    assert error({}, seed=1.5).startswith("spec.toml: seed: must be a whole number")


def mc(name: str, table: dict) -> str:
    return error({"montecarlo": {"samples": 3, "parameters": {name: table}}})


@pytest.mark.parametrize(
    "table, expected",
    [
        ({**NORMAL, "sd": 0.0}, "montecarlo.parameters.payload_mass_kg.sd: must be > 0"),
        ({**NORMAL, "sd": -3.0}, "montecarlo.parameters.payload_mass_kg.sd: must be > 0"),
        ({**NORMAL, "mean": "50"}, "montecarlo.parameters.payload_mass_kg.mean: must be a number"),
        ({**NORMAL, "min": 80.0, "max": 20.0}, "montecarlo.parameters.payload_mass_kg.max: must be greater than min"),
        ({**NORMAL, "min": 20.0, "max": 20.0}, "montecarlo.parameters.payload_mass_kg.max: must be greater than min"),
        ({**NORMAL, "spread": 1.0}, "montecarlo.parameters.payload_mass_kg.spread: unknown field"),
        ({"distribution": "normal", "mean": 1.0}, "montecarlo.parameters.payload_mass_kg.sd: missing required field"),
        ({"distribution": "gamma"}, "montecarlo.parameters.payload_mass_kg.distribution: must be one of lognormal"),
        ({"mean": 1.0, "sd": 1.0}, "montecarlo.parameters.payload_mass_kg.distribution: must be one of"),
        (
            {"distribution": "uniform", "low": 2.0, "high": 1.0},
            "montecarlo.parameters.payload_mass_kg.high: must be greater than low",
        ),
        (
            {"distribution": "uniform", "low": 0.0, "high": 1.0, "min": 2.0},
            "montecarlo.parameters.payload_mass_kg.min: the bounds leave no part of [0, 1]",
        ),
        (
            {"distribution": "lognormal", "median": 0.0, "sigma": 0.3},
            "montecarlo.parameters.payload_mass_kg.median: must be > 0",
        ),
        (
            {"distribution": "lognormal", "median": 1.0, "sigma": 0.3, "min": -2.0, "max": -1.0},
            "montecarlo.parameters.payload_mass_kg.max: must be > 0 for a lognormal",
        ),
    ],
)
def test_distribution_errors_name_the_field(table, expected):
    assert mc("payload_mass_kg", table).startswith(f"spec.toml: {expected}")


def test_a_categorical_parameter_only_in_the_grid_and_a_name_varied_one_way():
    text = mc("controller", {"distribution": "uniform", "low": 0.0, "high": 1.0})
    assert text.startswith("spec.toml: montecarlo.parameters.controller: controller is categorical")
    both = error(
        {"grid": {"payload_mass_kg": [40.0]}, "montecarlo": {"samples": 2, "parameters": {"payload_mass_kg": NORMAL}}}
    )
    assert both.startswith("spec.toml: montecarlo.parameters.payload_mass_kg: payload_mass_kg is in [grid] too")
    assert mc("nope", NORMAL).startswith("spec.toml: montecarlo.parameters.nope: not a parameter of hydraulic runs")


def test_the_nominal_value_need_not_lie_inside_the_bounds():
    s = spec(montecarlo={"samples": 2, "parameters": {"payload_mass_kg": {**NORMAL, "min": 60.0, "max": 90.0}}})
    d = s.montecarlo.parameters["payload_mass_kg"]
    assert (d.min, d.max) == (60.0, 90.0)


def test_load_sweep_spec_reads_toml_and_names_the_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'seed = 3\n[base]\nkind = "hydraulic"\nduration_s = 0.5\n[grid]\ncontroller = ["F", "D"]\n'
        "[montecarlo]\nsamples = 4\n[montecarlo.parameters.payload_mass_kg]\n"
        'distribution = "normal"\nmean = 50.0\nsd = -1.0\n'
    )
    with pytest.raises(ConfigError, match=r"s.toml: montecarlo.parameters.payload_mass_kg.sd: must be > 0$"):
        load_sweep_spec(path)
    path.write_text(path.read_text().replace("sd = -1.0", "sd = 5.0"))
    assert load_sweep_spec(path).n_variants == 8
    path.write_text("seed = [")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_sweep_spec(path)
    with pytest.raises(ConfigError, match="^spec: no such file"):
        load_sweep_spec(tmp_path / "missing.toml")


def test_the_preset_example_is_valid():
    from importlib import resources

    root = resources.files("motionbase.presets") / "sweeps"
    files = [p for p in root.iterdir() if p.name.endswith(".toml")]
    assert files
    for p in files:
        s = load_sweep_spec(str(p))
        assert s.n_variants >= 1
