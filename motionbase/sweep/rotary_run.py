"""Run kind ``"rotary"``: paper 001's rig tracking a helicopter manoeuvre under its PIDs, the motors off nominal.

One run is the closed loop of :func:`motionbase.rotary.analysis.simulate_closed_loop`: three PIDs
(:mod:`motionbase.rotary.pid`, as the microcontroller runs them, 8-bit I/O) on the rig's plant
(:func:`motionbase.rotary.plant.plant_from_rig`) along a manoeuvre of :mod:`motionbase.rotary.manoeuvres`
(hover, forward, sideways, turns; the experiment's references, clipped to the travel), from the
reference's first attitude, as ``experiment rotary-rig`` flies them.  The figures are
:func:`~motionbase.rotary.manoeuvres.tracking_metrics` of the *true* platform angle at the
reference's instants (the angle at the end of the previous control sample), in SI units.

The principle of every parameter: **the controller keeps its nominal tuning; the plant is the
machine with the parameter's value.**  Every parameter is a factor (nominal 1): on a DC-motor
constant of all three motor chains (the rig has the same gearmotor on every axis), on the platform,
on the yaw drive, or on one axis's PID gain.  The nominal gains are settings (``[base].roll.kp`` …),
by default paper 001's Table 1.  This answers "how sensitive is the PID to the motor constants".
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from motionbase.errors import ConfigError
from motionbase.presets.schema import NonNegativeFloat, PositiveFloat, Spec
from motionbase.rotary import analysis as ra
from motionbase.rotary import manoeuvres as mv
from motionbase.rotary import plant as rp
from motionbase.rotary.pid import DEFAULT_EMA_ALPHA, PidModel
from motionbase.rotary.rig import load_rotary_rig
from motionbase.sweep.run_kind import Parameter, RunKind, Value

__all__ = [
    "METRICS",
    "PAPER_GAINS",
    "PARAMETERS",
    "ROTARY",
    "AxisGains",
    "RotarySettings",
    "controllers",
    "evaluate",
    "plant_variant",
    "reference",
    "run_variant",
    "tracking",
]

AXES = rp.AXES


class AxisGains(Spec):
    """One axis's PID gains (counts, seconds: :class:`~motionbase.rotary.pid.PidModel`)."""

    kp: NonNegativeFloat
    ki: NonNegativeFloat = 0.0
    kd: NonNegativeFloat = 0.0
    tau_f: NonNegativeFloat = 0.0


#: Paper 001 Table 1's gains (the same numbers as ``experiments.rotary_rig_outputs.PAPER_TABLE1``, which a
#: test checks): the default nominal tuning.
PAPER_GAINS = {
    "roll": AxisGains(kp=5.0, ki=0.2),
    "pitch": AxisGains(kp=6.0, ki=0.2, kd=0.239, tau_f=0.077),
    "yaw": AxisGains(kp=1.83, ki=0.05),
}


class RotarySettings(Spec):
    """The ``[base]`` table of a rotary sweep (besides ``kind``).

    Attributes
    ----------
    rig : a rotary rig preset or TOML file.
    manoeuvre : ``hover``, ``forward``, ``sideways`` or ``turns`` (paper 001 §V).
    source : ``synthetic`` (documented smooth profiles) or ``jsbsim`` (JSBSim's AH-1S flies it: seconds, once
        per worker process).
    duration_s : use only the first this many seconds of the manoeuvre (``None``: all of it).
    sample_time_s : the control sample time, s (paper 001: 0.07).
    roll, pitch, yaw : each axis's nominal PID gains (default paper 001 Table 1).
    ema_alpha : the EMA coefficient on the measurement, in (0, 1].
    """

    rig: str = "rotary-3dof"
    manoeuvre: Literal["hover", "forward", "sideways", "turns"] = "hover"
    source: Literal["synthetic", "jsbsim"] = "synthetic"
    duration_s: PositiveFloat | None = None
    sample_time_s: PositiveFloat = rp.PAPER_SAMPLE_TIME_S
    roll: AxisGains = PAPER_GAINS["roll"]
    pitch: AxisGains = PAPER_GAINS["pitch"]
    yaw: AxisGains = PAPER_GAINS["yaw"]
    ema_alpha: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = DEFAULT_EMA_ALPHA


# ----------------------------------------------------------------------------- parameters

#: Motor-chain fields each motor factor scales (all three axes), and whether 0 is allowed.
_MOTOR = {
    "armature_resistance_scale": (("R_a",), False, "armature resistance R_a"),
    "armature_inductance_scale": (("L_a",), False, "armature inductance L_a"),
    "torque_constant_scale": (("k_t",), False, "torque constant k_t"),
    "back_emf_constant_scale": (("k_b",), False, "back-emf constant k_b"),
    "rotor_inertia_scale": (("J_m",), False, "rotor and gearbox-input inertia J_m"),
    "motor_damping_scale": (("c_m",), True, "motor viscous damping c_m"),
    "deadband_scale": (("deadband_pos", "deadband_neg"), True, "H-bridge dead-band (both directions)"),
    "supply_voltage_scale": (("V_max",), False, "H-bridge supply V_max"),
}
#: Plant-wide factors: (allowed 0, description).
_PLANT = {
    "platform_inertia_scale": (False, "the platform's inertia about the pivot"),
    "platform_mass_scale": (False, "the platform's mass in its gravity torque m g z_bar (not its inertia)"),
    "yaw_bearing_friction_scale": (True, "the yaw bearing's Coulomb and viscous friction"),
    "yaw_spring_scale": (False, "the yaw drive's spring k_s (and its damping c_s alike)"),
}
_GAINS = ("kp", "ki", "kd")


def _parameters() -> dict[str, Parameter]:
    out = [Parameter(n, 1.0, "", f"the plant's {d} (all three motors), x nominal") for n, (_, _, d) in _MOTOR.items()]
    out += [Parameter(n, 1.0, "", f"{d}, x nominal") for n, (_, d) in _PLANT.items()]
    out += [
        Parameter(f"{axis}_{g}_scale", 1.0, "", f"the {axis} PID's {g}, x its nominal (the [base] gains)")
        for axis in AXES
        for g in _GAINS
    ]
    return {p.name: p for p in out}


#: The variable parameters by name (every one a factor, nominal 1).
PARAMETERS = _parameters()
_ZERO_ALLOWED = (
    {n for n, (_, zero, _) in _MOTOR.items() if zero}
    | {n for n, (zero, _) in _PLANT.items() if zero}
    | {f"{a}_{g}_scale" for a in AXES for g in _GAINS}
)

#: Per axis: rms and largest tracking error (rad), the lag of the response (s), and the share of the
#: control samples the PID commanded the full supply voltage.
METRICS = (
    *(f"rms_error_{axis}" for axis in AXES),
    *(f"max_error_{axis}" for axis in AXES),
    *(f"lag_{axis}_s" for axis in AXES),
    *(f"saturated_fraction_{axis}" for axis in AXES),
)


def _factors(values: dict[str, Value]) -> dict[str, float]:
    out = {name: 1.0 for name in PARAMETERS}
    for name, value in values.items():
        if name not in PARAMETERS:
            raise ConfigError(f"{name}: not a parameter of rotary runs (they have {', '.join(PARAMETERS)})")
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        low_ok = ok and (value >= 0.0 if name in _ZERO_ALLOWED else value > 0.0)
        if not low_ok:
            bound = "non-negative" if name in _ZERO_ALLOWED else "positive"
            raise ConfigError(f"{name}: must be a {bound} finite factor, got {value!r}")
        out[name] = float(value)
    return out


# ----------------------------------------------------------------------------- the machine of one variant


@functools.lru_cache(maxsize=4)
def _nominal_plant(rig: str) -> rp.RotaryPlant:
    return rp.plant_from_rig(load_rotary_rig(rig))


def plant_variant(nominal: rp.RotaryPlant, values: dict[str, Value]) -> rp.RotaryPlant:
    """The plant with the factors of ``values`` applied (``nominal`` itself when every plant factor is 1).

    Raises
    ------
    ConfigError
        A bad factor, or a dead-band that the supply no longer exceeds.
    """
    f = _factors(values)
    if all(f[n] == 1.0 for n in (*_MOTOR, *_PLANT)):
        return nominal
    motors = []
    for m in nominal.motors:
        fields = {field: getattr(m, field) * f[n] for n, (names, _, _) in _MOTOR.items() for field in names}
        if max(fields["deadband_pos"], fields["deadband_neg"]) >= fields["V_max"]:
            raise ConfigError(
                f"deadband_scale: the dead-band ({max(fields['deadband_pos'], fields['deadband_neg']):g} V) "
                f"must stay below the supply ({fields['V_max']:g} V)"
            )
        motors.append(replace(m, **fields))
    y = nominal.yaw
    friction, spring = f["yaw_bearing_friction_scale"], f["yaw_spring_scale"]
    yaw = replace(
        y,
        k_s=None if y.k_s is None else y.k_s * spring,
        c_s=y.c_s * spring,
        bearing_coulomb=y.bearing_coulomb * friction,
        bearing_viscous=y.bearing_viscous * friction,
    )
    inertia = np.array(nominal.inertia) * f["platform_inertia_scale"]
    inertia.setflags(write=False)
    return replace(
        nominal,
        inertia=inertia,
        mass=nominal.mass * f["platform_mass_scale"],
        motors=tuple(motors),
        yaw=yaw,
    )


def controllers(settings: RotarySettings, values: dict[str, Value]) -> list[PidModel]:
    """The three PIDs (roll, pitch, yaw): the settings' gains times the gain factors of ``values``."""
    f = _factors(values)
    out = []
    for axis in AXES:
        g: AxisGains = getattr(settings, axis)
        out.append(
            PidModel(
                kp=g.kp * f[f"{axis}_kp_scale"],
                ki=g.ki * f[f"{axis}_ki_scale"],
                kd=g.kd * f[f"{axis}_kd_scale"],
                tau_f=g.tau_f,
                ema_alpha=settings.ema_alpha,
            )
        )
    return out


@functools.lru_cache(maxsize=16)
def _reference(
    rig: str, manoeuvre: str, source: str, sample_time_s: float, duration_s: float | None
) -> mv.ManoeuvreReference:
    plant = _nominal_plant(rig)
    ref = mv.manoeuvre_reference(manoeuvre, sample_time_s, plant.angle_min, plant.angle_max, source=source)
    if duration_s is not None:
        keep = ref.t <= duration_s + 1e-9
        if keep.sum() < 2:
            raise ConfigError(f"duration_s: must cover at least two control samples, got {duration_s:g}")
        ref = mv.ManoeuvreReference(ref.name, ref.t[keep], ref.angles[keep], ref.source)
    return ref


def reference(settings: RotarySettings) -> mv.ManoeuvreReference:
    """The manoeuvre's platform reference (rad), clipped to the nominal rig's travel (cached per process)."""
    return _reference(settings.rig, settings.manoeuvre, settings.source, settings.sample_time_s, settings.duration_s)


def run_variant(settings: RotarySettings, values: dict[str, Value]) -> ra.ClosedLoopRun:
    """The closed-loop run of one variant, from the reference's first attitude."""
    nominal = _nominal_plant(settings.rig)
    plant = plant_variant(nominal, values)
    ctl = controllers(settings, values)
    ref = reference(settings)  # clipped to the travel, which no parameter changes
    return ra.simulate_closed_loop(plant, ctl, ref.angles, settings.sample_time_s, initial_angles=ref.angles[0])


def tracking(settings: RotarySettings, run: ra.ClosedLoopRun) -> dict:
    """:func:`~motionbase.rotary.manoeuvres.tracking_metrics` of a run: the true angle at the reference's instants."""
    ref = reference(settings)
    response = np.vstack([ref.angles[:1], run.angles[:-1]])  # the run starts at the reference's first attitude
    return mv.tracking_metrics(ref.t, ref.angles, response, run.saturated, settings.sample_time_s)


def evaluate(settings: RotarySettings, values: dict[str, Value], seed: int) -> dict[str, float]:
    """The metrics of one variant (:data:`METRICS`, SI); ``seed`` is unused (the rig model draws nothing)."""
    run = run_variant(settings, values)
    m = tracking(settings, run)
    duration = run.saturated.shape[0] * settings.sample_time_s
    out: dict[str, float] = {}
    for axis in AXES:
        out[f"rms_error_{axis}"] = math.radians(m[axis]["rms_error_deg"])
        out[f"max_error_{axis}"] = math.radians(m[axis]["max_error_deg"])
        out[f"lag_{axis}_s"] = m[axis]["lag_s"]
        out[f"saturated_fraction_{axis}"] = m[axis]["rate_limited_s"] / duration
    return {k: float(out[k]) for k in METRICS}


ROTARY = RunKind(
    name="rotary",
    description="paper 001's rotary rig tracking a manoeuvre under its nominal PIDs, motors and gains scaled",
    settings=RotarySettings,
    parameters=PARAMETERS,
    metrics=METRICS,
    evaluate=evaluate,
)
