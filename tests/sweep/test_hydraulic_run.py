"""The hydraulic run kind: its nominal run is the hand-built closed loop, each parameter moves the plant."""

import numpy as np
import pytest

from motionbase.body import cylinder_payload
from motionbase.errors import ConfigError
from motionbase.experiments.hydraulic_robustness import CASES
from motionbase.friction import FrictionParams
from motionbase.hydraulic import plants
from motionbase.hydraulic.closed_loop import simulate
from motionbase.hydraulic.controller import controller_model
from motionbase.hydraulic.reference_trajectory import robustness_trajectory
from motionbase.platform.kinematics import actuator_motion
from motionbase.platform.rig import with_payload
from motionbase.sweep import hydraulic_run as hyd

SETTINGS = hyd.HydraulicSettings(duration_s=1.0)


def _metrics(seed=0, **varied):
    return hyd.evaluate(SETTINGS, hyd.HYDRAULIC.values(varied), seed)


def test_nominal_variant_is_the_hand_built_case_F_loop(hydraulic):
    """Controller and plant both the nominal machine (50 kg cabin), case F's controller."""
    rig = with_payload(hydraulic, cylinder_payload(50.0))
    desired = actuator_motion(rig, robustness_trajectory(rig, duration_s=1.0))
    fp = FrictionParams()
    run = simulate(
        controller_model(rig, mass_correction=True, friction=fp),
        plants.make_plant(rig, "analytic"),
        desired,
        plant_friction=fp,
    )
    m = _metrics()
    assert m["e_p_mm"] == run.e_p_mm and m["e_v_mm_s"] == run.e_v_mm_s
    assert set(m) == set(hyd.METRICS)


def test_controllers_are_table_1s():
    """Each choice is the controller part of the Table 1 case of the same letter."""
    by_name = {c.name: c for c in CASES}
    for name, choice in hyd.CONTROLLERS.items():
        case = by_name[name]
        assert choice.friction_scale == case.controller_friction
        assert choice.mass_correction == case.mass_correction
        assert choice.natural_frequency == case.natural_frequency


def test_each_error_source_moves_the_tracking_error_the_right_way():
    nominal = _metrics()
    assert _metrics(payload_mass_kg=70.0)["e_p_mm"] > 2 * nominal["e_p_mm"]  # unmodelled 20 kg
    assert _metrics(friction_coulomb_scale=1.5)["e_v_mm_s"] > 2 * nominal["e_v_mm_s"]  # under-compensated
    assert _metrics(valve_flow_gain_scale=0.95)["e_p_mm"] > 2 * nominal["e_p_mm"]  # valve weaker than modelled
    # the uncorrected controller is far worse, and a frictionless plant takes most of its error away
    uncorrected = _metrics(controller="D")
    assert uncorrected["e_p_mm"] > 10 * nominal["e_p_mm"]
    frictionless = _metrics(controller="D", friction_coulomb_scale=0.0, friction_stiction_scale=0.0,
                            friction_viscous_scale=0.0)  # fmt: skip
    assert frictionless["e_p_mm"] < 0.5 * uncorrected["e_p_mm"]
    # joint errors barely move the length errors but do move the platform (paper 002 on case J)
    moved = _metrics(joint_error_mm=2.0)
    assert moved["cartesian_e_mm"] > 3 * nominal["cartesian_e_mm"]


def test_random_parts_come_from_the_seed():
    """Joint errors and sensor noise: same seed, same numbers; another seed, others."""
    a = _metrics(seed=5, joint_error_mm=1.0, length_noise_um=20.0)
    assert a == _metrics(seed=5, joint_error_mm=1.0, length_noise_um=20.0)
    assert a != _metrics(seed=6, joint_error_mm=1.0, length_noise_um=20.0)
    assert _metrics(seed=5) == _metrics(seed=6)  # nothing random at zero magnitudes


def test_joint_errors_have_the_rms_asked_for(hydraulic):
    values = hyd.HYDRAULIC.values({"joint_error_mm": 2.0})
    rigs = [hyd.plant_rig(hydraulic, values, hyd.variant_streams(seed)[0]) for seed in range(40)]
    offsets = np.concatenate(
        [
            np.concatenate([r.base_joints - hydraulic.base_joints, r.platform_joints - hydraulic.platform_joints])
            for r in rigs
        ]
    )
    assert np.sqrt(np.mean(offsets**2)) == pytest.approx(2e-3, rel=0.05)
    assert rigs[0].payload.mass == 50.0


def test_stiction_scales_its_excess_so_breakaway_never_falls_below_coulomb():
    fr = hyd.plant_friction(hyd.HYDRAULIC.values({"friction_coulomb_scale": 2.0, "friction_stiction_scale": 0.0}))
    assert fr.coulomb_n == 500.0 and fr.stiction_n == 500.0
    fr = hyd.plant_friction(hyd.HYDRAULIC.values({"friction_stiction_scale": 2.0}))
    assert fr.stiction_n == 250.0 + 200.0


def test_bad_values_are_one_line_errors():
    with pytest.raises(ConfigError, match="not a parameter of hydraulic runs"):
        hyd.HYDRAULIC.values({"payload_kg": 3.0})
    with pytest.raises(ConfigError, match="controller: must be one of"):
        hyd.HYDRAULIC.values({"controller": "Z"})
    with pytest.raises(ConfigError, match="viscous"):
        _metrics(friction_viscous_scale=-1.0)


@pytest.mark.slow
def test_a_drawn_machine_gives_the_same_errors_on_both_plants():
    """Joint errors, a heavier payload, a weaker valve, more friction: the analytic plant (compiled loop)
    and the MuJoCo multibody plant (Python loop), two independent models, agree on e_p and e_v."""
    varied = {
        "joint_error_mm": 1.5,
        "payload_mass_kg": 62.0,
        "payload_inertia_scale": 1.3,
        "valve_flow_gain_scale": 0.99,
        "friction_coulomb_scale": 1.2,
        "length_noise_um": 5.0,
    }
    values = hyd.HYDRAULIC.values(varied)
    analytic = hyd.evaluate(hyd.HydraulicSettings(duration_s=0.5), values, 11)
    mujoco = hyd.evaluate(hyd.HydraulicSettings(duration_s=0.5, plant="mujoco"), values, 11)
    assert mujoco["e_p_mm"] == pytest.approx(analytic["e_p_mm"], rel=1e-4)
    assert mujoco["e_v_mm_s"] == pytest.approx(analytic["e_v_mm_s"], rel=1e-4)
    nominal = hyd.evaluate(hyd.HydraulicSettings(duration_s=0.5), hyd.HYDRAULIC.values({}), 11)
    assert analytic["e_p_mm"] > 3 * nominal["e_p_mm"]  # the drawn machine really is off nominal
