"""Closed-loop simulation of the electrohydraulic Stewart platform (paper 002 §6, Fig. 1).

At a fixed control rate (default 1 kHz, the sample interval of the desired
trajectory) one loop iteration is:

1. **measure** the plant's actuator lengths ``L`` and extension rates ``L̇``;
2. **control**: the invariant error dynamics controller
   (:mod:`motionbase.hydraulic.controller`, eqs. 51–52) turns ``L_D, L̇_D, L̈_D``
   and ``L, L̇`` into six servovalve currents; its forward kinematics starts from its last
   pose moved on by one period along its measured twist (:func:`warm_start_kernel`);
3. **valve**: the plant's servovalves give the piston forces ``P^H(i, l̇)``
   (eqs. 40–45, :func:`motionbase.hydraulic.servovalve.piston_force_array`) at the plant's
   actuator velocities;
4. **friction**: the plant's actuator friction ``P^F`` (eq. 39 with stiction,
   method below) is subtracted, ``P = P^H − P^F``;
5. **step** the plant (analytic or MuJoCo, :class:`motionbase.hydraulic.plants.Plant`) one
   control period with currents and forces held (zero-order hold).

The log holds desired and measured lengths and velocities, currents, forces
and which actuators friction held, so that the error measures of eq. 54 follow:
``e_p = √(1/τ ∫ eᵀe dt)`` and ``e_v = √(1/τ ∫ ėᵀė dt)`` with ``e = L_D − L``,
the integral by the rectangle rule over the control instants, in mm and mm/s.

What the zero-order hold means for the valve
--------------------------------------------
The valve model is static (incompressible oil, paper 002 §4), so ``P^H`` is a
function of the current and the *instantaneous* velocity.  It is evaluated
once per control period, at the velocity the controller measured, and held.
The controller inverts the same map at the same velocity, so (with equal valve
parameters) the plant receives exactly the force the controller asked for,
unless eq. 50 saturates the current.  That is also what paper 002's
co-simulation does, where controller and valve see the same continuous
velocity.  The valve's own velocity feedback *within* a period (its
flow-pressure coefficient makes it a ~2·10⁶ N·s/m damper at null current, ~650 N·s/m
at full current) is not
simulated: it would need sub-millisecond oil dynamics that the paper's model
does not have.

Stick–slip friction of the plant (eq. 39)
-----------------------------------------
Eq. 39 needs ``P^ext``, the force friction must cancel to hold a stationary
piston.  With six actuators coupled through the platform it is found from the
plant's response map ``L̈ = A P + b`` (:meth:`Plant.actuator_response`) at the
start of the period, as in time-stepping stick-slip schemes:

* an actuator *sliding* (``|l̇| > v_0``, eq. 39's Karnopp window) gets
  ``F_C sgn(l̇) + b l̇``, held over the period;
* an actuator that is *stuck* (``|l̇| <= v_0``), or whose velocity would
  pass through zero within the period under sliding friction (so that a
  reversal is not jumped over), is a stick candidate.  For the candidates
  together, ``P^ext`` is the friction that brings their velocities to zero at
  the end of the period: ``l̇_j + Δt (A (P^H − P^F) + b)_j = 0``;
* eq. 39 (:func:`motionbase.friction.friction_kernel` with ``l̇ = 0``) then
  holds an actuator whose ``|P^ext| < F_S`` (``P^F = P^ext``) and releases the
  one with the largest ``|P^ext| / F_S ≥ 1`` at the breakaway force
  ``F_S sgn(P^ext)``; the others' holding forces are solved again, until every
  remaining candidate can be held.

``A, b`` is asked for only when some actuator is within reach of zero velocity
(``|l̇| <= v_0 + 2 Δt |l̈|``, with ``l̈`` from the last period's velocity
change), since it costs seven MuJoCo evaluations.

Two engines, one loop
---------------------
With the analytic plant the whole tick runs in one compiled kernel
(:func:`closed_loop_kernel`): the controller's :func:`~motionbase.hydraulic.controller.control_step_kernel`,
the valve's :func:`~motionbase.hydraulic.servovalve.piston_force_array`, the friction above and the
plant's :func:`~motionbase.hydraulic.plants.analytic.step_kernel` and
:func:`~motionbase.hydraulic.plants.analytic.measure_kernel`, the same kernels the Python loop calls one
by one through the :class:`~motionbase.hydraulic.plants.Plant` protocol.  The Python loop
(``engine="python"``) is the reference: it drives any plant (MuJoCo too), and a test checks that
both engines give the same trajectory.  ``benchmarks/closed_loop.py`` measures the two.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, DataError, SingularityError
from motionbase.friction import FS, V0, FrictionParams, friction_array, friction_kernel
from motionbase.hydraulic.controller import ControllerModel, control_step_kernel, raise_for_status
from motionbase.hydraulic.controller import initial_state as controller_initial_state
from motionbase.hydraulic.plants import Plant
from motionbase.hydraulic.plants.analytic import (
    AnalyticPlant,
    euler_rates_work,
    measure_kernel,
    response_kernel,
    step_kernel,
    substep_count,
)
from motionbase.hydraulic.servovalve import ServovalveParams, piston_force_array
from motionbase.motion import PlatformMotion
from motionbase.platform.kinematics import (
    ActuatorMotion,
    forward_kinematics,
    forward_velocity,
    inverse_kinematics,
    solve6,
)
from motionbase.platform.rig import StewartRig
from motionbase.platform.workspace import check_limits
from motionbase.rotations import euler_to_matrix

#: Default control rate, Hz.
DEFAULT_CONTROL_RATE_HZ = 1000.0

_NO_FORCE = np.zeros(6)


# ----------------------------------------------------------------------------- plant friction


@njit(cache=True)
def stick_slip_friction_kernel(
    fp: np.ndarray,
    hydraulic_force: np.ndarray,
    velocities: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    dt: float,
    out: np.ndarray,
    held: np.ndarray,
) -> None:
    """Plant friction of the six actuators for one period: eq. 39 with ``P^ext`` from ``L̈ = A P + b``.

    See the module docstring for the method.

    Parameters
    ----------
    fp : (5,) :attr:`FrictionParams.packed`.
    hydraulic_force : (6,) piston forces ``P^H`` held over the period, N.
    velocities : (6,) extension rates at the start of the period, m/s.
    A, b : response map at the start of the period (:meth:`Plant.actuator_response`).
    dt : period, s.
    out : (6,) receives ``P^F``, N (resistance along +l̇).
    held : (6,) int, receives 1 where friction holds the actuator.
    """
    cand = np.zeros(6, dtype=np.bool_)
    for j in range(6):
        held[j] = 0
        if abs(velocities[j]) > fp[V0]:
            out[j] = friction_kernel(fp, velocities[j], 0.0)
        else:
            out[j] = 0.0
            cand[j] = True
    # Sliding actuators whose velocity would reverse within the period are candidates too.
    for j in range(6):
        if not cand[j]:
            acc = b[j]
            for k in range(6):
                acc += A[j, k] * (hydraulic_force[k] - out[k])
            if (velocities[j] + dt * acc) * velocities[j] <= 0.0:
                cand[j] = True
    M = np.empty((6, 6))
    rhs = np.empty(6)
    f = np.empty(6)
    for _ in range(6):
        if not cand.any():
            break
        # Σ_k A_jk P^F_k = l̇_j/Δt + b_j + (A P^H)_j for candidates j; fixed P^F elsewhere.
        for j in range(6):
            if cand[j]:
                r = velocities[j] / dt + b[j]
                for k in range(6):
                    r += A[j, k] * hydraulic_force[k]
                    if cand[k]:
                        M[j, k] = A[j, k]
                    else:
                        M[j, k] = 0.0
                        r -= A[j, k] * out[k]
                rhs[j] = r
            else:
                for k in range(6):
                    M[j, k] = 0.0
                M[j, j] = 1.0
                rhs[j] = out[j]
        solve6(M, rhs, f)
        worst, which = 1.0, -1
        for j in range(6):
            if cand[j]:
                ratio = abs(f[j]) / fp[FS] if fp[FS] > 0.0 else (math.inf if f[j] != 0.0 else 0.0)
                if ratio >= worst:
                    worst, which = ratio, j
        if which < 0:
            for j in range(6):
                if cand[j]:
                    out[j] = friction_kernel(fp, 0.0, f[j])  # |P^ext| < F_S: P^F = P^ext
                    held[j] = 1
            break
        out[which] = friction_kernel(fp, 0.0, f[which])  # breakaway: F_S sgn(P^ext)
        cand[which] = False


def stick_slip_friction(
    params: FrictionParams, hydraulic_force: ArrayLike, velocities: ArrayLike, A: ArrayLike, b: ArrayLike, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """NumPy wrapper of :func:`stick_slip_friction_kernel`: ``(P^F (6,), held (6,) bool)``."""
    out, held = np.empty(6), np.empty(6, dtype=np.int64)
    stick_slip_friction_kernel(
        params.packed,
        np.asarray(hydraulic_force, float),
        np.asarray(velocities, float),
        np.ascontiguousarray(A, dtype=float),
        np.asarray(b, float),
        float(dt),
        out,
        held,
    )
    return out, held.astype(bool)


# ----------------------------------------------------------------------------- run log


@dataclass(frozen=True, eq=False)
class HydraulicRun:
    """Log of one closed-loop run, sampled at the control instants (N samples).

    Attributes
    ----------
    t : (N,) s.
    desired_lengths, desired_velocities : (N, 6) ``L_D``, ``L̇_D``, m and m/s.
    lengths, velocities : (N, 6) measured ``L``, ``L̇``.
    poses : (N, 6) the plant's platform pose (offset from neutral, m and rad).
    currents : (N, 6) servovalve currents, A.
    commanded_force : (N, 6) ``P^H_D`` the controller asked for, N.
    hydraulic_force : (N, 6) ``P^H`` the plant's valves produced, N.
    friction : (N, 6) plant friction ``P^F``, N.
    held : (N, 6) bool, friction held the actuator (eq. 39 stuck branch).
    fk_iterations : (N,) Newton iterations of the controller's forward kinematics.
    current_limit : the controller valves' ``i_max``, A.
    limit_violations : number of actuator-limit violations of the measured lengths
        and velocities (:func:`motionbase.platform.workspace.check_limits`).
    """

    t: np.ndarray
    desired_lengths: np.ndarray
    desired_velocities: np.ndarray
    lengths: np.ndarray
    velocities: np.ndarray
    poses: np.ndarray
    currents: np.ndarray
    commanded_force: np.ndarray
    hydraulic_force: np.ndarray
    friction: np.ndarray
    held: np.ndarray
    fk_iterations: np.ndarray
    current_limit: float
    limit_violations: int = 0

    @property
    def position_error(self) -> np.ndarray:
        """``e = L_D − L`` (N, 6), m."""
        return self.desired_lengths - self.lengths

    @property
    def velocity_error(self) -> np.ndarray:
        """``ė = L̇_D − L̇`` (N, 6), m/s."""
        return self.desired_velocities - self.velocities

    @property
    def e_p_mm(self) -> float:
        """Mean position error of paper 002 eq. 54, mm."""
        return mean_error(self.position_error) * 1e3

    @property
    def e_v_mm_s(self) -> float:
        """Mean velocity error of paper 002 eq. 54, mm/s."""
        return mean_error(self.velocity_error) * 1e3

    @property
    def saturated_fraction(self) -> float:
        """Fraction of current samples at the eq. 50 limit ``±i_max``."""
        return float(np.mean(np.abs(self.currents) >= self.current_limit * (1.0 - 1e-12)))


def mean_error(error: np.ndarray) -> float:
    """``√(1/τ ∫ eᵀe dt)`` of paper 002 eq. 54 over uniformly sampled (N, 6) errors (rectangle rule)."""
    e = np.asarray(error, dtype=float)
    return float(np.sqrt(np.mean(np.sum(e * e, axis=-1))))


def cartesian_errors(motion: PlatformMotion, run: HydraulicRun) -> dict:
    """RMS platform errors against the desired motion: position (mm) and rotation angle (deg).

    Paper 002 notes that in case J these, not the actuator errors, are the significant ones.
    """
    dp = run.poses[:, :3] - motion.pose[:, :3]
    Rd = euler_to_matrix(motion.pose[:, 3:])
    R = euler_to_matrix(run.poses[:, 3:])
    cos = (np.einsum("nij,nij->n", Rd, R) - 1.0) / 2.0  # trace(Rdᵀ R) = Σ Rd ∘ R
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    return {
        "cartesian_e_mm": float(np.sqrt(np.mean(np.sum(dp * dp, axis=1))) * 1e3),
        "cartesian_e_deg": float(np.degrees(np.sqrt(np.mean(angle * angle)))),
    }


# ----------------------------------------------------------------------------- the controller's warm start


@njit(cache=True)
def warm_start_kernel(code: int, guess: np.ndarray, twist: np.ndarray, dt: float, work: np.ndarray) -> None:
    """Move the controller's forward-kinematics start ``guess`` (its last solution) on by one control
    period along the twist it measured (eq. 33): ``q += Δt [v; E(φ)⁻¹ ω]``.

    The next solve then starts ``O(Δt²)`` from its solution instead of ``O(Δt)`` and converges in one
    Newton step less.  ``work`` is (4, 3, 3) scratch.
    """
    rates = np.empty(3)
    euler_rates_work(code, guess[3:], twist[3:], rates, work)
    for i in range(3):
        guess[i] += dt * twist[i]
        guess[3 + i] += dt * rates[i]


# ----------------------------------------------------------------------------- the compiled tick

#: What :func:`closed_loop_kernel` stopped on.
LOOP_DONE, LOOP_CONTROLLER_FAILED, LOOP_PLANT_SINGULAR = 0, 1, 2

#: Mass-matrix pivot ratio below which the analytic plant is singular (as the plant's own check).
_PLANT_SINGULAR = 1e-12


@njit(cache=True)
def closed_loop_kernel(
    ctrl: tuple,
    dyn: tuple,
    valve: np.ndarray,
    fp: np.ndarray,
    with_friction: bool,
    desired: np.ndarray,
    noise: np.ndarray,
    dt: float,
    substeps: int,
    k_start: int,
    k_end: int,
    state: np.ndarray,
    guess: np.ndarray,
    v_prev: np.ndarray,
    log: np.ndarray,
    held: np.ndarray,
    iters: np.ndarray,
) -> tuple[int, int, int]:
    """Ticks ``k_start … k_end − 1`` of the closed loop on the analytic plant, compiled.

    The same steps as :func:`simulate`'s Python loop (module docstring), the same kernels.

    Parameters
    ----------
    ctrl : :attr:`ControllerModel.kernel_args`.
    dyn : the plant's ``AnalyticModel.dynamics.kernel_args``.
    valve : (7,) the plant's :attr:`ServovalveParams.packed`.
    fp : (5,) the plant's :attr:`FrictionParams.packed` (ignored unless ``with_friction``).
    desired : (N, 3, 6) rows ``L_D, L̇_D, L̈_D`` per tick.
    noise : (N, 6) added to the lengths the controller measures, m.
    dt, substeps : control period, s, and RK4 steps per period.
    state : (12,) plant state ``[pose, twist]``, advanced in place.
    guess : (6,) the controller's forward-kinematics warm start, updated in place.
    v_prev : (6,) the last tick's measured velocities (read from ``k_start > 0``), updated in place.
    log : (N, 7, 6) receives per tick the rows lengths, velocities, pose, currents, ``P^H_D``,
        ``P^H``, ``P^F`` (see :class:`HydraulicRun`).
    held : (N, 6) int, receives 1 where friction held the actuator.
    iters : (N,) receives the controller's Newton iterations.

    Returns
    -------
    (stop, tick, status)
        ``stop`` :data:`LOOP_DONE`, :data:`LOOP_CONTROLLER_FAILED` (``status`` the controller's) or
        :data:`LOOP_PLANT_SINGULAR`; ``tick`` the tick it stopped at.
    """
    code, base, plat, neutral = dyn[0], dyn[1], dyn[2], dyn[3]
    L = np.empty(6)
    v = np.empty(6)
    inputs = np.empty((5, 6))
    out = np.empty((7, 6))
    force = np.empty(6)
    pf = np.zeros(6)
    net = np.empty(6)
    hold = np.zeros(6, dtype=np.int64)
    A = np.empty((6, 6))
    b = np.empty(6)
    zero = np.zeros(6)
    nxt = np.empty(12)
    euler = np.empty((4, 3, 3))
    measure_kernel(code, base, plat, neutral, state, L, v)
    for k in range(k_start, k_end):
        for j in range(6):
            inputs[0, j] = desired[k, 0, j]
            inputs[1, j] = desired[k, 1, j]
            inputs[2, j] = desired[k, 2, j]
            inputs[3, j] = L[j] + noise[k, j]
            inputs[4, j] = v[j]
        status, iters[k] = control_step_kernel(*ctrl, guess, inputs, out)
        if status != 0:
            return LOOP_CONTROLLER_FAILED, k, status
        warm_start_kernel(ctrl[0], guess, out[6], dt, euler)
        piston_force_array(valve, out[0], v, force)
        if with_friction:
            near_zero = False
            for j in range(6):
                accel = desired[k, 2, j] if k == 0 else (v[j] - v_prev[j]) / dt
                if abs(v[j]) <= fp[V0] + 2.0 * dt * abs(accel):
                    near_zero = True
            if near_zero:
                if not response_kernel(*dyn, state, A, b) > _PLANT_SINGULAR:
                    return LOOP_PLANT_SINGULAR, k, 0
                stick_slip_friction_kernel(fp, force, v, A, b, dt, pf, hold)
                for j in range(6):
                    held[k, j] = hold[j]
            else:  # every actuator slides: eq. 39's first branch
                friction_array(fp, v, zero, pf)
        for j in range(6):
            log[k, 0, j] = L[j]
            log[k, 1, j] = v[j]
            log[k, 2, j] = state[j]
            log[k, 3, j] = out[0, j]
            log[k, 4, j] = out[1, j]
            log[k, 5, j] = force[j]
            log[k, 6, j] = pf[j]
            net[j] = force[j] - pf[j] if with_friction else force[j]
            v_prev[j] = v[j]
        if not step_kernel(*dyn, state, net, dt, substeps, nxt) > _PLANT_SINGULAR:
            return LOOP_PLANT_SINGULAR, k, 0
        for i in range(12):
            state[i] = nxt[i]
        measure_kernel(code, base, plat, neutral, state, L, v)
    return LOOP_DONE, k_end, 0


# ----------------------------------------------------------------------------- the loop


def _control_period(t: np.ndarray) -> float:
    if t.shape[0] < 2:
        raise DataError("desired trajectory needs at least two samples to define the control period")
    dt = float(t[1] - t[0])
    if not np.allclose(np.diff(t), dt, rtol=1e-9, atol=1e-12):
        raise DataError("desired trajectory t must be uniformly sampled at the control rate")
    return dt


def _length_noise(noise: np.ndarray | None, n: int) -> np.ndarray:
    if noise is None:
        return np.zeros((n, 6))
    a = np.ascontiguousarray(noise, dtype=float)
    if a.shape != (n, 6) or not np.all(np.isfinite(a)):
        raise DataError(f"length_noise: must be ({n}, 6) finite values in m, got shape {a.shape}")
    return a


def consistent_initial_state(
    rig: StewartRig, lengths: np.ndarray, velocities: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pose and twist of ``rig`` with actuator ``lengths`` and ``velocities`` (eqs. 27, 33)."""
    pose = forward_kinematics(rig, lengths, check_limits=False).pose
    twist = forward_velocity(inverse_kinematics(rig, pose), velocities)[0]
    return pose, twist


#: The loop's engines (:func:`simulate`).
ENGINES = ("auto", "compiled", "python")


def _python_ticks(controller, plant, desired, valve, fp, noise, guess, dt, t, progress):
    """The reference loop: one tick at a time through the :class:`Plant` protocol."""
    n = t.shape[0]
    LD, LdD, LddD = desired
    args = controller.kernel_args
    lengths, velocities, poses = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    currents, commanded, hydraulic = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    friction, held = np.zeros((n, 6)), np.zeros((n, 6), dtype=bool)
    iters = np.empty(n, dtype=np.int64)
    inputs, out = np.empty((5, 6)), np.empty((7, 6))
    force, pf, hold = np.empty(6), np.zeros(6), np.zeros(6, dtype=np.int64)
    euler = np.empty((4, 3, 3))
    v_prev = None
    every = max(1, n // 100)
    for k in range(n):
        L, v = plant.lengths(), plant.velocities()
        inputs[0], inputs[1], inputs[2], inputs[3], inputs[4] = LD[k], LdD[k], LddD[k], L + noise[k], v
        status, iters[k] = control_step_kernel(*args, guess, inputs, out)
        if status != 0:
            raise_for_status(controller, status, inputs[3], guess, f"t = {t[k]:.4f} s")
        warm_start_kernel(args[0], guess, out[6], dt, euler)
        piston_force_array(valve, out[0], v, force)
        if fp is not None:
            accel = LddD[k] if v_prev is None else (v - v_prev) / dt
            if np.any(np.abs(v) <= fp[V0] + 2.0 * dt * np.abs(accel)):
                A, b = plant.actuator_response()
                stick_slip_friction_kernel(fp, force, v, A, b, dt, pf, hold)
                held[k] = hold.astype(bool)
            else:  # every actuator slides: eq. 39's first branch
                friction_array(fp, v, _NO_FORCE, pf)
            friction[k] = pf
        lengths[k], velocities[k], poses[k] = L, v, plant.pose()
        currents[k], commanded[k], hydraulic[k] = out[0], out[1], force
        plant.step(force, dt, friction=None if fp is None else pf)
        v_prev = v
        if progress is not None and k % every == 0:
            progress(k / n)
    if progress is not None:
        progress(1.0)
    return lengths, velocities, poses, currents, commanded, hydraulic, friction, held, iters


def _compiled_ticks(controller, plant, desired, valve, fp, noise, guess, dt, t, progress):
    """The loop in :func:`closed_loop_kernel`, in ~1 % chunks when ``progress`` is given."""
    LD, LdD, LddD = desired
    n = LD.shape[0]
    stacked = np.ascontiguousarray(np.stack([LD, LdD, LddD], axis=1))
    log, held, iters = np.zeros((n, 7, 6)), np.zeros((n, 6), dtype=np.int64), np.zeros(n, dtype=np.int64)
    state, v_prev = plant.state, np.zeros(6)
    dyn = plant.model.dynamics.kernel_args
    substeps = substep_count(plant.model, dt)
    with_friction = fp is not None
    fp_arr = np.array(fp if with_friction else np.zeros(5), dtype=float)
    chunk = n if progress is None else max(1, n // 100)
    for k0 in range(0, n, chunk):
        stop, k, status = closed_loop_kernel(
            controller.kernel_args, dyn, valve, fp_arr, with_friction, stacked, noise, dt, substeps,
            k0, min(n, k0 + chunk), state, guess, v_prev, log, held, iters,
        )  # fmt: skip
        if stop == LOOP_CONTROLLER_FAILED:
            raise_for_status(controller, status, _measured(plant, state) + noise[k], guess, f"t = {t[k]:.4f} s")
        if stop == LOOP_PLANT_SINGULAR:
            raise SingularityError("analytic plant: the mass matrix became singular (pivot ratio below 1e-12)")
        if progress is not None:
            progress(min(n, k0 + chunk) / n)
    plant.load_state(state, t[-1] - t[0] + dt)
    return log, held.astype(bool), iters


def _measured(plant: AnalyticPlant, state: np.ndarray) -> np.ndarray:
    """The plant's actuator lengths at ``state``."""
    plant.load_state(state, plant.time)
    return plant.lengths()


def simulate(
    controller: ControllerModel,
    plant: Plant,
    desired: ActuatorMotion,
    *,
    plant_friction: FrictionParams | None = None,
    servovalve: ServovalveParams | None = None,
    initial_pose: np.ndarray | None = None,
    initial_twist: np.ndarray | None = None,
    length_noise: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
    engine: str = "auto",
) -> HydraulicRun:
    """Run the closed loop of paper 002 Fig. 1 along a desired actuator trajectory.

    Parameters
    ----------
    controller : the controller and its own model of the machine.
    plant : an analytic or MuJoCo plant (reset here).
    desired : ``L_D, L̇_D, L̈_D`` sampled uniformly at the control rate
        (:func:`motionbase.platform.kinematics.actuator_motion` of the platform trajectory).
    plant_friction : the plant's actuator friction (eq. 39 with stiction); ``None``: none.
    servovalve : the plant's valves; default the controller's.
    initial_pose, initial_twist : plant start; default the state of the plant's rig
        with the first desired lengths and velocities (zero initial error).
    length_noise : (N, 6) sensor noise added to the lengths the controller measures, m; ``None``:
        none.  The log keeps the true lengths (the errors of eq. 54 are the machine's, not the sensor's).
    progress : optional callable(fraction) called every ~1 % of the run.
    engine : ``"compiled"`` (:func:`closed_loop_kernel`, analytic plant only), ``"python"`` (the
        reference loop, any plant) or ``"auto"`` (compiled where it can be).

    Returns
    -------
    HydraulicRun
    """
    t = np.asarray(desired.t, dtype=float)
    dt = _control_period(t)
    n = t.shape[0]
    LD = np.ascontiguousarray(desired.lengths, dtype=float)
    LdD = np.ascontiguousarray(desired.velocities, dtype=float)
    LddD = np.ascontiguousarray(desired.accelerations, dtype=float)
    if initial_pose is None:
        p0, w0 = consistent_initial_state(plant.rig, LD[0], LdD[0])
        initial_pose = p0
        initial_twist = w0 if initial_twist is None else initial_twist
    plant.reset(initial_pose, initial_twist)
    valve = (servovalve if servovalve is not None else controller.servovalve).packed
    fp = None if plant_friction is None else plant_friction.packed
    noise = _length_noise(length_noise, n)
    guess = controller_initial_state(controller, plant.lengths() + noise[0])

    if engine not in ENGINES:
        raise ConfigError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
    compiled = isinstance(plant, AnalyticPlant) and engine != "python"
    if engine == "compiled" and not compiled:
        raise ConfigError("engine: the compiled loop needs the analytic plant")
    if compiled:
        log, held, iters = _compiled_ticks(controller, plant, (LD, LdD, LddD), valve, fp, noise, guess, dt, t, progress)
        lengths, velocities, poses = log[:, 0], log[:, 1], log[:, 2]
        currents, commanded, hydraulic, friction = log[:, 3], log[:, 4], log[:, 5], log[:, 6]
    else:
        lengths, velocities, poses, currents, commanded, hydraulic, friction, held, iters = _python_ticks(
            controller, plant, (LD, LdD, LddD), valve, fp, noise, guess, dt, t, progress
        )
    violations = check_limits(plant.rig, lengths, velocities, t=t)
    return HydraulicRun(
        t,
        LD.copy(),
        LdD.copy(),
        lengths,
        velocities,
        poses,
        currents,
        commanded,
        hydraulic,
        friction,
        held,
        iters,
        controller.servovalve.i_max,
        len(violations),
    )


__all__ = [
    "DEFAULT_CONTROL_RATE_HZ",
    "ENGINES",
    "LOOP_CONTROLLER_FAILED",
    "LOOP_DONE",
    "LOOP_PLANT_SINGULAR",
    "HydraulicRun",
    "cartesian_errors",
    "closed_loop_kernel",
    "consistent_initial_state",
    "mean_error",
    "simulate",
    "stick_slip_friction",
    "stick_slip_friction_kernel",
    "warm_start_kernel",
]
