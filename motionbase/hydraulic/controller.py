"""Invariant error dynamics controller of an electrohydraulic Stewart platform (paper 002 §5).

The control law (Davliakos and Papadopoulos, paper 002 ref. [4]) makes the
actuator-length error ``e = L_D − L`` obey

    ë + K_v ė + K_p e = 0,        K_p = k_p I,  K_v = k_v I            (eq. 51)

by commanding, at every control instant, the actuator accelerations

    L̈ = L̈_D + k_v (L̇_D − L̇) + k_p (L_D − L)                           (eq. 52)

and producing them through the controller's own model of the machine:

1. forward kinematics of the *measured* lengths ``L`` (Newton–Raphson, paper 002
   eqs. 24–32, warm-started from the previous control step's pose — the one
   piece of controller state) gives the platform pose;
2. the twist from ``J [v; ω] = L̇`` (eq. 33) and the twist rate from the
   commanded ``L̈`` (eq. 34), then Newton–Euler inverse dynamics with massless
   legs (eqs. 35–38, :mod:`motionbase.platform.dynamics`) give the extension forces ``P``
   the legs must deliver;
3. the friction the controller expects (below) is added: ``P^H_D = P + P̂^F``
   (paper 002 §3.3, ``P = P^H − P^F``);
4. six current inversions of the servovalve force map ``P^H(i, l̇) = P^H_D`` at
   the measured velocity (eqs. 45–50, :func:`motionbase.hydraulic.servovalve.current_for_force_kernel`,
   saturating at ``±i_max`` when eq. 50 fails).

The model the controller uses is its own (:class:`ControllerModel`): its rig
geometry, moving mass (optionally paper 002's mass correction, platform + six
piston masses), payload and friction estimate may all differ from the plant's,
which is what paper 002's Table 1 studies.

Gains
-----
Eq. 51 is critically damped when ``k_v² = 4 k_p``: with natural frequency ω,
``k_p = ω²`` and ``k_v = 2ω`` (:func:`critical_gains`).  Paper 002's
``k_p = 64π², k_v = 16π`` are ω = 8π rad/s (4 Hz); its enlarged gains of case M,
``256π², 32π``, are ω = 16π (8 Hz).

Friction compensation
---------------------
Paper 002 says only that friction is "taken into account" in the inverse
dynamics.  Eq. 39 needs, when an actuator is stuck, the external force
``P^ext`` — unknown to a controller, which has no force sensors.  Two ways are
offered (``friction_mode``):

``"measured"`` (default)
    Eq. 39 (:func:`motionbase.friction.friction_kernel`) at the *measured*
    velocity.  Sliding (``|l̇| > v_0``): ``F_C sgn(l̇) + b l̇``, exactly the
    friction a plant with the same parameters applies.  Stuck
    (``|l̇| <= v_0``): the controller is about to push the piston in the
    direction of the commanded acceleration ``L̈`` of eq. 52 and must break it
    free, so ``P^ext`` is taken at the breakaway level in that direction,
    ``P^ext = F_S sgn(L̈)``, and eq. 39's stuck branch returns the breakaway
    force ``F_S sgn(L̈)`` (0 when ``L̈ = 0``).  This is the choice that lets
    the stiction parameters — "the crucial ones" of paper 002's conclusions —
    enter the compensation.
``"desired"``
    The smooth Stribeck curve (:func:`motionbase.friction.smooth_friction_kernel`)
    at the *desired* velocity ``L̇_D``: a feedforward that needs no velocity
    measurement near zero; it reaches ``≈ F_S`` just after each desired
    velocity reversal.  Offered for comparison (and for rigs whose velocity
    signal is too noisy to take a sign of).

With ``friction=None`` the controller neglects friction (paper 002 cases A–D, G).

Speed
-----
One control step is one compiled kernel (:func:`control_step_kernel`);
``benchmarks/control_step.py`` measures it (paper 002 §7 estimates 5–15 ms for the same work).
:func:`step` and :func:`control_series` are the NumPy-facing wrappers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, NoReturn

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, MotionbaseError, SingularityError
from motionbase.friction import FS, FrictionParams, friction_kernel, smooth_friction_kernel
from motionbase.hydraulic.servovalve import ServovalveParams, current_for_force_kernel
from motionbase.platform.dynamics import DynamicsModel, actuator_inverse_dynamics_kernel, dynamics_model
from motionbase.platform.kinematics import FK_OK, SINGULAR_PIVOT_RATIO, fk_solve, forward_kinematics
from motionbase.platform.rig import StewartRig

#: Paper 002's natural frequency of the error dynamics, rad/s (k_p = 64π², k_v = 16π).
PAPER_NATURAL_FREQUENCY = 8.0 * math.pi
#: The enlarged one of case M, rad/s (k_p = 256π², k_v = 32π).
ENLARGED_NATURAL_FREQUENCY = 16.0 * math.pi

FRICTION_MODES = ("measured", "desired")
_MODE_NONE, _MODE_MEASURED, _MODE_DESIRED = 0, 1, 2

# Rows of the (5, 6) input array of one control step.
DESIRED_LENGTHS, DESIRED_VELOCITIES, DESIRED_ACCELERATIONS, LENGTHS, VELOCITIES = range(5)
# Rows of the (7, 6) output array of one control step.
CURRENTS, HYDRAULIC_FORCE, FORCE, FRICTION, ACCELERATION, POSE, TWIST = range(7)

_STATUS_SINGULAR = -1


def critical_gains(natural_frequency: float) -> tuple[float, float]:
    """``(k_p, k_v) = (ω², 2ω)``: eq. 51 critically damped (``k_v² = 4 k_p``) at ω, rad/s."""
    w = float(natural_frequency)
    if not (math.isfinite(w) and w > 0):
        raise ConfigError(f"natural_frequency must be finite and > 0 rad/s, got {natural_frequency!r}")
    return w * w, 2.0 * w


@dataclass(frozen=True, eq=False)
class ControllerModel:
    """Immutable description of the controller: its own machine model and gains.

    Build with :func:`controller_model`.

    Attributes
    ----------
    dynamics : the controller's inverse-dynamics model (its rig geometry, moving
        body and leg model; paper 002's has massless legs).
    servovalve : the servovalve and cylinder it inverts (eqs. 40–50).
    friction : its friction estimate, or ``None`` (friction neglected).
    kp, kv : gains of eq. 51, 1/s² and 1/s.
    friction_mode : ``"measured"`` or ``"desired"`` (module docstring).
    fk_tol : forward-kinematics length tolerance, m.
    fk_max_iter : forward-kinematics iteration limit.
    """

    dynamics: DynamicsModel
    servovalve: ServovalveParams
    friction: FrictionParams | None
    kp: float
    kv: float
    friction_mode: str = "measured"
    fk_tol: float = 1e-10
    fk_max_iter: int = 50
    kernel_args: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("kp", "kv"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"controller.{name} must be finite and > 0, got {v!r}")
        if self.friction_mode not in FRICTION_MODES:
            raise ConfigError(
                f"controller.friction_mode must be one of {', '.join(FRICTION_MODES)}, got {self.friction_mode!r}"
            )
        if not self.fk_tol > 0:
            raise ConfigError(f"controller.fk_tol must be > 0, got {self.fk_tol!r}")
        rig = self.dynamics.rig
        if self.friction is None:
            mode, fp = _MODE_NONE, np.zeros(5)
        else:
            mode = _MODE_MEASURED if self.friction_mode == "measured" else _MODE_DESIRED
            fp = np.array(self.friction.packed)
        lo = np.ascontiguousarray(rig.limits.min_length, dtype=float)
        hi = np.ascontiguousarray(rig.limits.max_length, dtype=float)
        args = self.dynamics.kernel_args + (
            lo,
            hi,
            fp,
            mode,
            np.array(self.servovalve.packed),
            float(self.kp),
            float(self.kv),
            float(self.fk_tol),
            int(self.fk_max_iter),
        )
        object.__setattr__(self, "kernel_args", args)

    @property
    def rig(self) -> StewartRig:
        """The controller's rig (its geometry may differ from the plant's)."""
        return self.dynamics.rig

    @property
    def natural_frequency(self) -> float:
        """``√k_p``, rad/s."""
        return math.sqrt(self.kp)

    @property
    def damping_ratio(self) -> float:
        """``k_v / (2 √k_p)`` of eq. 51 (1 = critically damped)."""
        return self.kv / (2.0 * math.sqrt(self.kp))


def controller_model(
    rig: StewartRig,
    *,
    mass_correction: bool = False,
    payload: bool = True,
    friction: FrictionParams | None = None,
    servovalve: ServovalveParams | None = None,
    natural_frequency: float = PAPER_NATURAL_FREQUENCY,
    kp: float | None = None,
    kv: float | None = None,
    friction_mode: str = "measured",
) -> ControllerModel:
    """The controller of paper 002 §5 with its own model of ``rig``.

    Parameters
    ----------
    rig : the geometry and masses the controller believes in.
    mass_correction : paper 002 cases F–M: platform mass + six piston masses.
    payload : include ``rig.payload`` in the moving body.
    friction : friction estimate; ``None`` neglects friction.
    servovalve : the valve model it inverts; default :class:`ServovalveParams`.
    natural_frequency : ω of eq. 51, rad/s; gives ``k_p = ω²``, ``k_v = 2ω``
        (default 8π: paper 002's 64π², 16π).
    kp, kv : explicit gains, overriding ``natural_frequency``; ``kv`` defaults to
        ``2 √k_p`` (critical damping).
    friction_mode : ``"measured"`` or ``"desired"`` (module docstring).
    """
    kp0, kv0 = critical_gains(natural_frequency)
    if kp is not None:
        kp0 = float(kp)
        kv0 = 2.0 * math.sqrt(max(kp0, 0.0))
    if kv is not None:
        kv0 = float(kv)
    dyn = dynamics_model(rig, payload=payload, mass_correction=mass_correction, leg_masses=False)
    return ControllerModel(
        dyn, servovalve if servovalve is not None else ServovalveParams(), friction, kp0, kv0, friction_mode
    )


class ControlOutput(NamedTuple):
    """What one control step computes, (6,) each."""

    currents: np.ndarray  # servovalve currents, A
    hydraulic_force: np.ndarray  # P^H_D the currents should produce, N
    force: np.ndarray  # P delivered to the platform (inverse dynamics), N
    friction: np.ndarray  # the controller's friction estimate P̂^F, N
    acceleration: np.ndarray  # commanded L̈ of eq. 52, m/s²
    pose: np.ndarray  # forward kinematics of the measured lengths
    twist: np.ndarray  # [v; ω] from eq. 33


# ----------------------------------------------------------------------------- kernels


@njit(cache=True)
def control_step_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    fp: np.ndarray,
    mode: int,
    hp: np.ndarray,
    kp: float,
    kv: float,
    fk_tol: float,
    fk_max_iter: int,
    guess: np.ndarray,
    inputs: np.ndarray,
    out: np.ndarray,
) -> tuple[int, int]:
    """One control step of paper 002 §5, compiled (see the module docstring).

    Parameters
    ----------
    code … fk_max_iter : :attr:`ControllerModel.kernel_args`.
    guess : (6,) pose to warm-start forward kinematics from; overwritten with the solution.
    inputs : (5, 6) rows ``L_D, L̇_D, L̈_D, L, L̇`` (desired and measured).
    out : (7, 6) receives rows currents, P^H_D, P, P̂^F, L̈, pose, twist.

    Returns
    -------
    status : int
        0 on success; a forward-kinematics status (> 0) or −1 (singular Jacobian).
    iterations : int
        Newton iterations of the forward kinematics.
    """
    L_D, Ld_D, Ldd_D = inputs[0], inputs[1], inputs[2]
    L, Ld = inputs[3], inputs[4]
    acc = out[4]
    for j in range(6):  # eq. 52
        acc[j] = Ldd_D[j] + kv * (Ld_D[j] - Ld[j]) + kp * (L_D[j] - L[j])
    q, iters, status, residual, ratio, bad = fk_solve(
        code, base, plat, neutral, lo, hi, L, guess, fk_tol, fk_max_iter, False
    )
    if status != FK_OK:
        return status, iters
    for k in range(6):
        guess[k] = q[k]
        out[5, k] = q[k]
    accel = np.empty(6)
    ratio = actuator_inverse_dynamics_kernel(
        code, base, plat, neutral, body, legs, gravity, q, Ld, acc, out[6], accel, out[2]
    )
    if not ratio > SINGULAR_PIVOT_RATIO:
        return _STATUS_SINGULAR, iters
    for j in range(6):
        if mode == 1:
            p_ext = math.copysign(fp[FS], acc[j]) if acc[j] != 0.0 else 0.0
            pf = friction_kernel(fp, Ld[j], p_ext)
        elif mode == 2:
            pf = smooth_friction_kernel(fp, Ld_D[j])
        else:
            pf = 0.0
        out[3, j] = pf
        out[1, j] = out[2, j] + pf
        out[0, j] = current_for_force_kernel(hp, out[1, j], Ld[j])
    return 0, iters


@njit(cache=True)
def _control_series_kernel(
    code,
    base,
    plat,
    neutral,
    body,
    legs,
    gravity,
    lo,
    hi,
    fp,
    mode,
    hp,
    kp,
    kv,
    fk_tol,
    fk_max_iter,
    guess,
    inputs,
    out,
):
    for n in range(inputs.shape[0]):
        status, _ = control_step_kernel(
            code,
            base,
            plat,
            neutral,
            body,
            legs,
            gravity,
            lo,
            hi,
            fp,
            mode,
            hp,
            kp,
            kv,
            fk_tol,
            fk_max_iter,
            guess,
            inputs[n],
            out[n],
        )
        if status != 0:
            return n, status
    return -1, 0


# ----------------------------------------------------------------------------- NumPy API


def initial_state(model: ControllerModel, lengths: np.ndarray | None = None) -> np.ndarray:
    """Controller state (6,): the pose forward kinematics starts from next step.

    ``lengths`` given: their forward kinematics (from neutral); else neutral.
    """
    if lengths is None:
        return np.zeros(6)
    return forward_kinematics(
        model.rig, lengths, check_limits=False, tol=model.fk_tol, max_iter=model.fk_max_iter
    ).pose.copy()


def raise_for_status(
    model: ControllerModel, status: int, lengths: np.ndarray, guess: np.ndarray, where: str
) -> NoReturn:
    """Raise the error a failed :func:`control_step_kernel` status stands for (``where`` prefixes it)."""
    if status == _STATUS_SINGULAR:
        raise SingularityError(f"{where}: the controller's Jacobian is singular at the measured lengths")
    # Re-run the public solver for its error message (it raises the matching error), prefixed with `where`.
    try:
        forward_kinematics(model.rig, lengths, guess, check_limits=False, tol=model.fk_tol, max_iter=model.fk_max_iter)
    except MotionbaseError as err:
        raise type(err)(f"{where}: {err}") from None
    raise SingularityError(f"{where}: forward kinematics failed (status {status})")  # pragma: no cover


def pack_inputs(
    desired_lengths: ArrayLike,
    desired_velocities: ArrayLike,
    desired_accelerations: ArrayLike,
    lengths: ArrayLike,
    velocities: ArrayLike,
) -> np.ndarray:
    """The (5, 6) input array (or (N, 5, 6) for series) of :func:`step` and :func:`control_series`."""
    return np.ascontiguousarray(
        np.stack(
            np.broadcast_arrays(
                *(
                    np.asarray(a, dtype=float)
                    for a in (desired_lengths, desired_velocities, desired_accelerations, lengths, velocities)
                )
            ),
            axis=-2,
        )
    )


def step(model: ControllerModel, state: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, ControlOutput]:
    """One control step, paper 002 eqs. 51–52 (see the module docstring).

    Parameters
    ----------
    state : (6,) warm-start pose (:func:`initial_state`, then the previous step's).
    inputs : (5, 6) rows ``L_D, L̇_D, L̈_D`` (desired, from inverse kinematics of the
        trajectory) and ``L, L̇`` (measured); see :func:`pack_inputs`.

    Returns
    -------
    state : (6,) the new warm-start pose.
    output : :class:`ControlOutput`.

    Raises
    ------
    UnreachableError, ConvergenceError, SingularityError
        Forward kinematics of the measured lengths fails, or the Jacobian is singular.
    """
    guess = np.array(state, dtype=float).reshape(6)
    inp = np.ascontiguousarray(inputs, dtype=float).reshape(5, 6)
    out = np.empty((7, 6))
    status, _ = control_step_kernel(*model.kernel_args, guess, inp, out)
    if status != 0:
        raise_for_status(model, status, inp[LENGTHS], np.asarray(state, float), "control step")
    return guess, ControlOutput(*out)


def control_series(model: ControllerModel, state: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`step` over N samples of inputs (N, 5, 6), state carried from one to the next.

    Returns the final state (6,) and the outputs (N, 7, 6) (rows as :class:`ControlOutput`);
    equal to stepping sample by sample.
    """
    guess = np.array(state, dtype=float).reshape(6)
    inp = np.ascontiguousarray(inputs, dtype=float).reshape(-1, 5, 6)
    out = np.empty((inp.shape[0], 7, 6))
    n, status = _control_series_kernel(*model.kernel_args, guess, inp, out)
    if n >= 0:
        raise_for_status(model, status, inp[n, LENGTHS], guess, f"sample {n}")
    return guess, out


__all__ = [
    "ControlOutput",
    "ControllerModel",
    "ENLARGED_NATURAL_FREQUENCY",
    "FRICTION_MODES",
    "PAPER_NATURAL_FREQUENCY",
    "control_series",
    "control_step_kernel",
    "controller_model",
    "critical_gains",
    "initial_state",
    "pack_inputs",
    "raise_for_status",
    "step",
]
