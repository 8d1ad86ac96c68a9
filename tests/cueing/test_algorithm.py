"""The one cueing interface: spec parsing, the registry, dispatchers equal to the washout's own functions."""

import dataclasses
import json
import math
import shutil
from importlib import resources

import numpy as np
import pytest

from motionbase.cueing import algorithm as ca
from motionbase.cueing import washout as wo
from motionbase.cueing.pipeline import cue_summary, run_cue
from motionbase.errors import ConfigError
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.motion import VehicleMotion

DT = 0.01
PRESETS = resources.files("motionbase.presets") / "washout"


def flight(n=600, seed=3):
    """Manoeuvring-like motion: a surge step, sway and heave sines, body rates, noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    f = np.stack([2.0 * (t > 1.0), 0.8 * np.sin(0.9 * t), -G + 0.5 * np.sin(1.7 * t)], axis=1)
    f += 0.05 * rng.normal(size=f.shape)
    w = np.stack([0.1 * np.sin(0.5 * t), 0.05 * np.sin(0.8 * t + 2), 0.04 * np.sin(0.2 * t)], axis=1)
    return VehicleMotion(t, f, w, np.gradient(w, DT, axis=0), np.zeros((n, 3)))


def preset_file(tmp_path, name="hexapod-typical", algorithm=None):
    path = tmp_path / f"{name}-copy.toml"
    shutil.copy(PRESETS / f"{name}.toml", path)
    if algorithm is not None:
        path.write_text(f"algorithm = {json.dumps(algorithm)}\n" + path.read_text())
    return path


# ----------------------------------------------------------------------------- the registry


def test_classical_is_registered():
    classical = ca.ALGORITHMS["classical"]
    assert ca.algorithm_names()[0] == "classical"
    assert classical.model_type is wo.ClassicalWashout
    assert classical.preset_names() == wo.preset_names() and "paper-000" in classical.preset_names()
    assert classical.default_preset in classical.preset_names()
    assert ca.algorithm_of(wo.load_washout("paper-000")) is classical


def test_algorithm_of_something_else_names_the_parameter():
    with pytest.raises(ConfigError, match=r"^cueing: a str is not a cueing model \(known: ClassicalWashout"):
        ca.algorithm_of("paper-000")


def test_register_refuses_a_taken_or_malformed_name():
    classical = ca.ALGORITHMS["classical"]
    with pytest.raises(ValueError, match="already registered"):
        ca.register_algorithm(classical)
    with pytest.raises(ValueError, match="lowercase"):
        ca.register_algorithm(dataclasses.replace(classical, name="Classical:x"))
    assert ca.register_algorithm(classical, replace=True) is classical
    assert ca.algorithm_names() == ["classical", "optimal", "mpc"]


def test_a_registered_algorithm_is_loadable_by_name(monkeypatch):
    """What the coming `optimal` module does: one register_algorithm call, then `optimal[:PRESET]` works."""

    @dataclasses.dataclass(frozen=True)
    class Other:
        name: str

    other = dataclasses.replace(
        ca.ALGORITHMS["classical"],
        name="other",
        model_type=Other,
        load=lambda name: Other(str(name)),
        from_dict=lambda data, where: Other(data["name"]),
        preset_names=lambda: ["a", "b"],
        default_preset="a",
        parameters=lambda model: {"name": model.name},
        from_parameters=None,
    )
    monkeypatch.setattr(ca, "ALGORITHMS", dict(ca.ALGORITHMS))
    ca.register_algorithm(other)
    assert ca.load_cueing("other") == Other("a") and ca.load_cueing("other:b") == Other("b")
    assert ca.describe(Other("b")) == {"algorithm": "other", "name": "b", "parameters": {"name": "b"}}
    with pytest.raises(ConfigError, match=r"cueing: unknown algorithm 'lq' \(known: classical, optimal, mpc, other\)"):
        ca.load_cueing("lq")
    with pytest.raises(ConfigError, match="cannot be rebuilt"):
        ca.from_parameters("other", {"name": "b"})


# ----------------------------------------------------------------------------- parsing a spec


@pytest.mark.parametrize(
    "spec,name",
    [
        ("classical", "paper-000"),
        ("classical:paper-000", "paper-000"),
        ("classical:hexapod-typical", "hexapod-typical"),
        (" classical:hexapod-typical ", "hexapod-typical"),
    ],
)
def test_algorithm_and_preset(spec, name):
    model = ca.load_cueing(spec)
    assert model == wo.load_washout(name) and model.name == name


def test_file_without_algorithm_is_classical(tmp_path):
    path = preset_file(tmp_path)
    assert ca.load_cueing(str(path)) == wo.load_washout("hexapod-typical")
    assert ca.load_cueing(path) == wo.load_washout("hexapod-typical")  # a Path too
    assert ca.load_cueing(f"classical:{path}") == wo.load_washout("hexapod-typical")


def test_file_with_algorithm(tmp_path):
    path = preset_file(tmp_path, algorithm="classical")
    assert ca.load_cueing(str(path)) == wo.load_washout("hexapod-typical")
    # The washout's own loader accepts the key too, so one file serves both.
    assert wo.load_washout(path) == wo.load_washout("hexapod-typical")


def test_file_naming_an_unknown_algorithm(tmp_path):
    path = preset_file(tmp_path, algorithm="lq")
    with pytest.raises(
        ConfigError, match=r"-copy.toml: algorithm: unknown algorithm 'lq' \(known: classical, optimal, mpc\)$"
    ):
        ca.load_cueing(str(path))
    with pytest.raises(ConfigError, match="algorithm"):
        wo.load_washout(path)  # not a classical washout
    bad = preset_file(tmp_path, "paper-000", algorithm=3)
    with pytest.raises(ConfigError, match="algorithm: must be a string, got 3"):
        ca.load_cueing(str(bad))


def test_invalid_file_names_the_field(tmp_path):
    path = preset_file(tmp_path)
    path.write_text(path.read_text().replace("omega_n = 2.5", 'omega_n = "fast"', 1))
    with pytest.raises(ConfigError, match=r"-copy.toml: translational.x.omega_n"):
        ca.load_cueing(str(path))


@pytest.mark.parametrize(
    "spec,message",
    [
        ("lq", "cueing: unknown algorithm 'lq' (known: classical, optimal, mpc)"),
        ("mpc:no-such", "cueing: unknown mpc preset 'no-such' (presets: electric-6dof, hydraulic-6dof)"),
        ("optimal:paper-000", "cueing: unknown optimal preset 'paper-000' (presets: lq-hexapod)"),
        ("paper-000", "cueing: unknown algorithm 'paper-000' (known: classical, optimal, mpc)"),
        (
            "classical:no-such",
            "cueing: unknown classical preset 'no-such' "
            "(presets: hexapod-typical, paper-000, tuned-electric-6dof, tuned-hydraulic-6dof)",
        ),
        (
            "classical:",
            "cueing: 'classical:' names no preset "
            "(presets: hexapod-typical, paper-000, tuned-electric-6dof, tuned-hydraulic-6dof)",
        ),
        ("no-such-file.toml", "cueing: no such file 'no-such-file.toml'"),
    ],
)
def test_unknown_specs_are_one_line_errors_naming_the_parameter(spec, message):
    with pytest.raises(ConfigError) as err:
        ca.load_cueing(spec)
    assert str(err.value) == message


# ----------------------------------------------------------------------------- the dispatchers


@pytest.mark.parametrize("preset", ["paper-000", "hexapod-typical"])
def test_dispatchers_equal_the_washouts_own_functions(preset):
    model = ca.load_cueing(f"classical:{preset}")
    motion = flight()
    inputs = np.concatenate([motion.specific_force, motion.angular_velocity], axis=1)
    for trim in (False, True):
        generic, generic_state = ca.run(model, motion, trim=trim, return_state=True)
        own, own_state = wo.run(model, motion, trim=trim, return_state=True)
        for field in ("pose", "velocity", "angular_velocity", "acceleration", "angular_acceleration"):
            np.testing.assert_array_equal(getattr(generic, field), getattr(own, field))
        for a, b in zip(generic_state, own_state):
            np.testing.assert_array_equal(a, b)
    # Streaming through the generic interface equals batch, bit for bit.
    state = ca.initial_state(model, DT, trim=inputs[0])
    for a, b in zip(state, wo.initial_state(model, DT, trim=inputs[0])):
        np.testing.assert_array_equal(a, b)
    batch = ca.run(model, motion, trim=True)
    for k in range(len(motion)):
        state, sample = ca.step(model, state, inputs[k], DT)
        np.testing.assert_array_equal(sample.pose, batch.pose[k])
        np.testing.assert_array_equal(sample.velocity, batch.velocity[k])
        np.testing.assert_array_equal(sample.acceleration, batch.acceleration[k])
        np.testing.assert_array_equal(sample.angular_velocity, batch.angular_velocity[k])
        np.testing.assert_array_equal(sample.angular_acceleration, batch.angular_acceleration[k])
    # A run continued from a streamed state equals the streamed continuation.
    hold = [motion.specific_force, motion.angular_velocity, motion.angular_acceleration, motion.attitude]
    rest = VehicleMotion(motion.t[:50] + motion.t[-1] + DT, *(np.tile(a[-1], (50, 1)) for a in hold))
    cont = ca.run(model, rest, state)
    for k in range(50):
        state, sample = ca.step(model, state, np.concatenate([rest.specific_force[k], rest.angular_velocity[k]]), DT)
        np.testing.assert_array_equal(sample.pose, cont.pose[k])


@pytest.mark.parametrize("preset", ["paper-000", "hexapod-typical"])
def test_parameters_are_json_and_round_trip(preset):
    model = ca.load_cueing(f"classical:{preset}")
    params = ca.parameters(model)
    text = json.dumps(params, allow_nan=False)  # strict JSON: no inf, no NaN
    back = ca.from_parameters("classical", json.loads(text))
    assert back == model
    np.testing.assert_array_equal(ca.run(back, flight(200)).pose, ca.run(model, flight(200)).pose)
    # Every field of the description is recorded.
    fields = {f.name for f in dataclasses.fields(wo.ClassicalWashout) if f.init}
    assert set(params) == fields
    assert params["tilt_rate_limit"] == pytest.approx([math.radians(3.0)] * 2)
    block = ca.describe(model)
    assert block == {"algorithm": "classical", "name": preset, "parameters": params}


def test_from_parameters_errors():
    with pytest.raises(ConfigError, match=r"^algorithm: unknown algorithm 'lq' \(known: classical, optimal, mpc\)$"):
        ca.from_parameters("lq", {})
    with pytest.raises(ConfigError, match="cannot be rebuilt"):
        ca.from_parameters("mpc", {})
    params = ca.parameters(ca.load_cueing("classical"))
    del params["tilt"]["roll"]
    with pytest.raises(ConfigError, match="parameters: tilt: missing or malformed filter"):
        ca.from_parameters("classical", params)


def test_cue_summary_records_the_cueing(electric):
    model = ca.load_cueing("classical:hexapod-typical")
    summary = cue_summary(run_cue(flight(300), electric, model))
    assert summary["washout"] == "hexapod-typical"  # the key older readers use
    assert summary["cueing"] == ca.describe(model)
    json.dumps(summary["cueing"], allow_nan=False)


# ----------------------------------------------------------------------------- the optimal algorithm


def test_optimal_through_the_interface():
    """`optimal[:PRESET]` loads the linear-quadratic algorithm; the generic functions are its own, bit for bit."""
    from motionbase.cueing import optimal as oc

    model = ca.load_cueing("optimal")
    assert isinstance(model, oc.OptimalCueing) and model.name == "lq-hexapod"
    assert ca.load_cueing("optimal:lq-hexapod").name == model.name
    motion = flight()
    inputs = np.concatenate([motion.specific_force, motion.angular_velocity], axis=1)
    generic = ca.run(model, motion, trim=True)
    own = oc.run(model, motion, trim=True)
    np.testing.assert_array_equal(generic.pose, own.pose)
    state = ca.initial_state(model, DT, trim=inputs[0])
    for k in range(len(motion)):
        state, sample = ca.step(model, state, inputs[k], DT)
        np.testing.assert_array_equal(sample.pose, generic.pose[k])
        np.testing.assert_array_equal(sample.acceleration, generic.acceleration[k])
    block = ca.describe(model)
    assert block["algorithm"] == "optimal" and block["name"] == model.name
    json.dumps(block, allow_nan=False)
    with pytest.raises(ConfigError, match="cannot be rebuilt"):
        ca.from_parameters("optimal", block["parameters"])
