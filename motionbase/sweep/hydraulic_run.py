"""Run kind ``"hydraulic"``: paper 002's closed loop with the machine off its nominal values.

One run is the invariant-error-dynamics controller (:mod:`motionbase.hydraulic.controller`)
driving a plant along paper 002's test trajectory (eq. 53,
:mod:`motionbase.hydraulic.reference_trajectory`) for ``duration_s``, measured by eq. 54.

The principle of every parameter: **the controller models the nominal machine; the plant is the
machine with the parameter's value.**  So a parameter at its nominal value is an error the
controller does not make, and paper 002's Table 1 is the special case of one parameter off at a
time.  The nominal machine is the rig preset carrying a 50 kg payload (paper 002 case K's steel
cylinder, :func:`motionbase.body.cylinder_payload`: a cabin the controller knows of), the
friction of :class:`~motionbase.friction.FrictionParams` and the valve of
:class:`~motionbase.hydraulic.servovalve.ServovalveParams`.

``controller`` chooses which corrections the controller makes, as in Table 1 (:data:`CONTROLLERS`);
``joint_error_mm`` and ``length_noise_um`` are magnitudes, the random offsets and the noise
themselves drawn from the variant's seed (so the same seed gives the same machine and the same noise
under every controller: comparisons are paired).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np

from motionbase.body import RigidBody, cylinder_payload
from motionbase.friction import FrictionParams
from motionbase.hydraulic import plants
from motionbase.hydraulic.closed_loop import DEFAULT_CONTROL_RATE_HZ, HydraulicRun, cartesian_errors, simulate
from motionbase.hydraulic.controller import ENLARGED_NATURAL_FREQUENCY, PAPER_NATURAL_FREQUENCY, controller_model
from motionbase.hydraulic.reference_trajectory import robustness_trajectory
from motionbase.hydraulic.servovalve import ServovalveParams
from motionbase.motion import PlatformMotion
from motionbase.platform.kinematics import ActuatorMotion, actuator_motion
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig, with_joints_moved, with_payload
from motionbase.presets.schema import PositiveFloat, Spec
from motionbase.sweep.run_kind import Parameter, RunKind, Value

#: Mass of the payload the controller knows of, kg (paper 002 case K's cylinder).
NOMINAL_PAYLOAD_KG = 50.0


@dataclass(frozen=True)
class ControllerChoice:
    """Which corrections a controller makes: Table 1's controller of one case.

    Attributes
    ----------
    friction_scale : its friction estimate relative to the nominal friction; ``None``: neglected.
    mass_correction : platform mass corrected by the six piston masses.
    natural_frequency : ω of eq. 51, rad/s.
    description : one line.
    """

    friction_scale: float | None
    mass_correction: bool
    natural_frequency: float
    description: str


#: The controllers of paper 002 Table 1 by case letter (A–D share D's, J–L share F's).
CONTROLLERS: dict[str, ControllerChoice] = {
    "D": ControllerChoice(None, False, PAPER_NATURAL_FREQUENCY, "uncorrected: friction neglected, mass not corrected"),
    "E": ControllerChoice(1.0, False, PAPER_NATURAL_FREQUENCY, "friction compensated, mass not corrected"),
    "F": ControllerChoice(1.0, True, PAPER_NATURAL_FREQUENCY, "friction compensated, platform mass corrected"),
    "G": ControllerChoice(None, True, PAPER_NATURAL_FREQUENCY, "friction neglected, platform mass corrected"),
    "H": ControllerChoice(0.5, True, PAPER_NATURAL_FREQUENCY, "friction underestimated (x0.5), mass corrected"),
    "I": ControllerChoice(1.5, True, PAPER_NATURAL_FREQUENCY, "friction overestimated (x1.5), mass corrected"),
    "M": ControllerChoice(1.0, True, ENLARGED_NATURAL_FREQUENCY, "as F with kp, kv enlarged (256pi^2, 32pi)"),
}


class HydraulicSettings(Spec):
    """The ``[base]`` table of a hydraulic sweep (besides ``kind``)."""

    rig: str = "hydraulic-6dof"
    plant: Literal["analytic", "mujoco"] = "analytic"
    duration_s: PositiveFloat = 6.0
    control_rate_hz: PositiveFloat = DEFAULT_CONTROL_RATE_HZ
    engine: Literal["auto", "python"] = "auto"  # "python": the reference loop (for comparison; slower)


_P = Parameter
PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in (
        _P(
            "controller",
            "F",
            "",
            "the controller of paper 002 Table 1's case (D, E, F, G, H, I, M)",
            tuple(CONTROLLERS),
        ),
        _P("payload_mass_kg", NOMINAL_PAYLOAD_KG, "kg", "the plant's payload mass (the controller assumes 50 kg)"),
        _P("payload_inertia_scale", 1.0, "", "the plant's payload inertia about its centre of mass, x nominal"),
        _P("friction_coulomb_scale", 1.0, "", "the plant's Coulomb friction F_C, x nominal (250 N)"),
        _P("friction_viscous_scale", 1.0, "", "the plant's viscous friction b, x nominal (1500 N s/m)"),
        _P(
            "friction_stiction_scale",
            1.0,
            "",
            "the plant's breakaway excess F_S - F_C, x nominal (100 N), so F_S >= F_C always",
        ),
        _P("valve_flow_gain_scale", 1.0, "", "the plant's servovalve flow gain K1, x nominal"),
        _P("supply_pressure_scale", 1.0, "", "the plant's supply pressure p_S, x nominal (21 MPa)"),
        _P(
            "joint_error_mm",
            0.0,
            "mm",
            "rms of the plant's joint-centre errors (each of the 36 coordinates normal, from the seed)",
        ),
        _P("length_noise_um", 0.0, "µm", "sd of white noise on the lengths the controller measures (from the seed)"),
    )
}

METRICS = (
    "e_p_mm",
    "e_v_mm_s",
    "max_abs_e_mm",
    "cartesian_e_mm",
    "cartesian_e_deg",
    "saturated_fraction",
    "held_fraction",
    "limit_violations",
)


# ----------------------------------------------------------------------------- the machine of one variant


def plant_payload(mass_kg: float, inertia_scale: float) -> RigidBody:
    """The plant's payload: the nominal cylinder's shape with ``mass_kg`` and its inertia scaled."""
    body = cylinder_payload(float(mass_kg))
    return RigidBody(body.mass, body.inertia * float(inertia_scale), body.centre_of_mass)


def plant_friction(values: dict[str, Value]) -> FrictionParams:
    """The plant's friction: the nominal levels scaled (stiction as its excess over Coulomb)."""
    nominal = FrictionParams()
    coulomb = nominal.coulomb_n * float(values["friction_coulomb_scale"])
    excess = (nominal.stiction_n - nominal.coulomb_n) * float(values["friction_stiction_scale"])
    return FrictionParams(
        coulomb_n=coulomb,
        stiction_n=coulomb + excess,
        viscous_n_s_per_m=nominal.viscous_n_s_per_m * float(values["friction_viscous_scale"]),
        stribeck_velocity_m_s=nominal.stribeck_velocity_m_s,
        zero_velocity_m_s=nominal.zero_velocity_m_s,
    )


def plant_servovalve(values: dict[str, Value]) -> ServovalveParams:
    """The plant's servovalve: the nominal one with its flow gain and supply pressure scaled."""
    v = ServovalveParams()
    return ServovalveParams(
        k0=v.k0,
        k1=v.k1 * float(values["valve_flow_gain_scale"]),
        p_s=v.p_s * float(values["supply_pressure_scale"]),
        p_t=v.p_t,
        a1=v.a1,
        a2=v.a2,
        i_max=v.i_max,
    )


def variant_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the joint errors and the sensor noise of a variant's ``seed``."""
    geometry, noise = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(geometry), np.random.default_rng(noise)


def plant_rig(nominal: StewartRig, values: dict[str, Value], rng: np.random.Generator) -> StewartRig:
    """The plant's rig: joints moved by normal errors of rms ``joint_error_mm``, its payload carried."""
    sigma = float(values["joint_error_mm"]) * 1e-3
    offsets = sigma * rng.standard_normal((2, 6, 3))
    rig = with_joints_moved(nominal, offsets[0], offsets[1]) if sigma > 0 else nominal
    return with_payload(rig, plant_payload(float(values["payload_mass_kg"]), float(values["payload_inertia_scale"])))


@functools.lru_cache(maxsize=8)
def _reference(
    rig: str, duration_s: float, control_rate_hz: float
) -> tuple[StewartRig, PlatformMotion, ActuatorMotion]:
    """The nominal rig, the desired platform motion and its actuator motion (once per worker process)."""
    nominal = with_payload(load_stewart_rig(rig), cylinder_payload(NOMINAL_PAYLOAD_KG))
    motion = robustness_trajectory(nominal, dt=1.0 / control_rate_hz, duration_s=duration_s)
    return nominal, motion, actuator_motion(nominal, motion)


def run_variant(settings: HydraulicSettings, values: dict[str, Value], seed: int) -> HydraulicRun:
    """The closed-loop run of one variant (every parameter in ``values``)."""
    nominal, _, desired = _reference(settings.rig, settings.duration_s, settings.control_rate_hz)
    geometry_rng, noise_rng = variant_streams(seed)
    choice = CONTROLLERS[str(values["controller"])]
    friction = FrictionParams()
    controller = controller_model(
        nominal,
        mass_correction=choice.mass_correction,
        friction=None if choice.friction_scale is None else friction.scaled(choice.friction_scale),
        natural_frequency=choice.natural_frequency,
    )
    plant = plants.make_plant(plant_rig(nominal, values, geometry_rng), settings.plant)
    sigma = float(values["length_noise_um"]) * 1e-6
    noise = sigma * noise_rng.standard_normal((desired.t.shape[0], 6)) if sigma > 0 else None
    return simulate(
        controller,
        plant,
        desired,
        plant_friction=plant_friction(values),
        servovalve=plant_servovalve(values),
        length_noise=noise,
        engine=settings.engine,
    )


def evaluate(settings: HydraulicSettings, values: dict[str, Value], seed: int) -> dict[str, float]:
    """The metrics of one variant: eq. 54's e_p, e_v and the run's extremes (:data:`METRICS`)."""
    run = run_variant(settings, values, seed)
    _, motion, _ = _reference(settings.rig, settings.duration_s, settings.control_rate_hz)
    return {
        "e_p_mm": run.e_p_mm,
        "e_v_mm_s": run.e_v_mm_s,
        "max_abs_e_mm": float(np.abs(run.position_error).max() * 1e3),
        **cartesian_errors(motion, run),
        "saturated_fraction": run.saturated_fraction,
        "held_fraction": float(run.held.mean()),
        "limit_violations": float(run.limit_violations),
    }


HYDRAULIC = RunKind(
    name="hydraulic",
    description="paper 002's closed loop along eq. 53 with the plant off the controller's nominal machine",
    settings=HydraulicSettings,
    parameters=PARAMETERS,
    metrics=METRICS,
    evaluate=evaluate,
)

__all__ = [
    "CONTROLLERS",
    "HYDRAULIC",
    "METRICS",
    "NOMINAL_PAYLOAD_KG",
    "PARAMETERS",
    "ControllerChoice",
    "HydraulicSettings",
    "evaluate",
    "plant_friction",
    "plant_payload",
    "plant_rig",
    "plant_servovalve",
    "run_variant",
    "variant_streams",
]
