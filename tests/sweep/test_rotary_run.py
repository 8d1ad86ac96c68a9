"""Run kind "rotary": the nominal variant is the direct closed-loop run; the motors and gains move it the right way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motionbase.errors import ConfigError
from motionbase.experiments.rotary_rig_outputs import PAPER_TABLE1
from motionbase.rotary import analysis as ra
from motionbase.rotary import manoeuvres as mv
from motionbase.rotary import plant as rp
from motionbase.rotary.pid import PidModel
from motionbase.rotary.rig import load_rotary_rig
from motionbase.sweep import rotary_run
from motionbase.sweep.rotary_run import ROTARY, RotarySettings, evaluate

HOVER = RotarySettings(manoeuvre="hover", duration_s=10.0)
SIDEWAYS = RotarySettings(manoeuvre="sideways", duration_s=16.0)


def test_the_kind_is_registered_and_consistent():
    from motionbase.sweep.kinds import run_kind

    assert run_kind("rotary") is ROTARY
    assert all(p.nominal == 1.0 and not p.categorical for p in ROTARY.parameters.values())
    assert set(evaluate(HOVER, {}, 0)) == set(ROTARY.metrics)


def test_the_default_gains_are_paper_001_table_1():
    for axis, gains in rotary_run.PAPER_GAINS.items():
        assert gains.model_dump() == {k: PAPER_TABLE1[axis][k] for k in ("kp", "ki", "kd", "tau_f")}


def test_nominal_is_the_direct_closed_loop_run():
    plant = rp.plant_from_rig(load_rotary_rig("rotary-3dof"))
    dt = rp.PAPER_SAMPLE_TIME_S
    ref = mv.manoeuvre_reference("hover", dt, plant.angle_min, plant.angle_max, source="synthetic")
    keep = ref.t <= 10.0 + 1e-9
    t, angles = ref.t[keep], ref.angles[keep]
    pids = [PidModel(**{k: PAPER_TABLE1[a][k] for k in ("kp", "ki", "kd", "tau_f")}) for a in rp.AXES]
    run = ra.simulate_closed_loop(plant, pids, angles, dt, initial_angles=angles[0])
    direct = mv.tracking_metrics(t, angles, np.vstack([angles[:1], run.angles[:-1]]), run.saturated, dt)
    got = evaluate(HOVER, {}, 0)
    for axis in rp.AXES:
        assert got[f"rms_error_{axis}"] == math.radians(direct[axis]["rms_error_deg"])
        assert got[f"max_error_{axis}"] == math.radians(direct[axis]["max_error_deg"])
        assert got[f"lag_{axis}_s"] == direct[axis]["lag_s"]
        assert got[f"saturated_fraction_{axis}"] == pytest.approx(run.saturated[:, rp.AXES.index(axis)].mean())
    assert evaluate(HOVER, {}, 7) == got  # deterministic, the seed draws nothing


def test_a_weaker_or_slower_motor_tracks_worse():
    nominal = evaluate(SIDEWAYS, {}, 0)
    for name, value in (
        ("torque_constant_scale", 0.5),
        ("armature_resistance_scale", 2.0),
        ("supply_voltage_scale", 0.7),
    ):
        weaker = evaluate(SIDEWAYS, {name: value}, 0)
        assert weaker["rms_error_roll"] > nominal["rms_error_roll"], name
    low = evaluate(SIDEWAYS, {"supply_voltage_scale": 0.7}, 0)
    assert (
        low["saturated_fraction_roll"] > nominal["saturated_fraction_roll"]
    )  # lower supply: more time at full voltage


def test_the_gain_factors_act_on_their_own_axis():
    nominal = evaluate(HOVER, {}, 0)
    soft = evaluate(HOVER, {"roll_kp_scale": 0.5}, 0)
    assert soft["rms_error_roll"] > 1.2 * nominal["rms_error_roll"]
    # The other loops barely notice (the platform's axes are coupled only through its rigid-body dynamics).
    assert soft["rms_error_pitch"] == pytest.approx(nominal["rms_error_pitch"], rel=0.05)


def test_bad_parameters_are_one_line_errors():
    with pytest.raises(ConfigError, match=r"^torque_konstant_scale: not a parameter of rotary runs") as err:
        evaluate(HOVER, {"torque_konstant_scale": 1.1}, 0)
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match=r"^armature_resistance_scale: must be a positive finite factor, got 0"):
        evaluate(HOVER, {"armature_resistance_scale": 0.0}, 0)
    with pytest.raises(ConfigError, match=r"^roll_kp_scale: must be a non-negative finite factor, got nan"):
        evaluate(HOVER, {"roll_kp_scale": float("nan")}, 0)
    with pytest.raises(ConfigError, match=r"^deadband_scale: the dead-band .* must stay below the supply"):
        evaluate(HOVER, {"deadband_scale": 20.0}, 0)
    with pytest.raises(ConfigError, match=r"^duration_s: must cover at least two control samples"):
        evaluate(RotarySettings(duration_s=0.01), {}, 0)
