"""Model-predictive motion cueing on OSQP: perceived-cue tracking under the rig's actuator limits.

The controller predicts the platform and the pilot's vestibular error over a receding horizon and
solves one sparse quadratic programme (OSQP) per *update*, at a lower rate than the sample rate; the
first block's acceleration is held until the next update.  The references of this design are Dagdelen
et al. (2009), "Model-based predictive motion cueing strategy for vehicle driving simulators", Control
Eng. Practice 17, and Fang & Kemeny (2012), "Explicit MPC motion cueing algorithm for real-time driving
simulator"; the formulation below is motionbase's (actuator constraints through the Jacobian instead of
a per-DOF box, the block cost integrated exactly, an LQ terminal cost).

Prediction model (linear, all six DOF)
--------------------------------------
* **Platform**: double integrators ``ṗ = v``, ``v̇ = a`` for the translation and the small-angle
  attitude, driven by the control ``a`` = linear and angular acceleration **in platform axes** (what
  the pilot feels).  The motion actually commanded is not approximated: the attitude (a rotation
  matrix) is integrated from the angular velocity and the translation from ``R a`` sample by sample,
  and at each update the prediction's ``p``, ``v`` are set from that true motion.
* **Simulator cue at the pilot's head** ``r_h`` (the rig's reference point, platform axes):
  ``f_s = a_lin + ε × r_h + [g θ, −g φ, 0]`` (the tilt term in the sign convention of the washout
  and of :mod:`motionbase.cueing.optimal`: a resting pilot pitched nose-up by θ feels ``f_x = g sin θ``)
  and ``ω_s = ω``.  The centripetal term ``ω × (ω × r_h)`` (second order) is taken off the reference
  at its present value.
* **Aircraft cue** ``r = [K_f (f − f_0), K_ω ω]`` with ``f_0 = [0, 0, −g]`` (the input gains of the
  description; 1 in the presets: the optimiser trades size against workspace itself).
* **Perceived error**: the otolith ``O(s)`` and the canal ``C(s)`` of
  :func:`motionbase.cueing.perception.vestibular_model`, driven by the *difference* ``r − [f_s, ω_s]``
  (linear organs), realised one unit-DC-gain lag per pole
  (:func:`~motionbase.cueing.mpc_qp.organ_realisation`: well scaled for ADMM) with poles faster than
  half the update rate residualised.  State ``z = [x_otolith, x_canal, p, v]``,
  ``ż = A z + B a + E r``, perceived error ``e = H z + G a + F r``.
* **Horizon**: ``blocks`` blocks (move blocking), the first as long as one update interval, the others
  growing geometrically to the horizon length (6 s in the presets); on each block ``a`` and ``r`` are
  held and the model is discretised exactly (``expm`` of the augmented system).

Cost and constraints of one update
----------------------------------
``J = Σ_k ∫_block k (eᵀ Q e + pᵀ W_p p + vᵀ W_v v + aᵀ W_a a) dt + V_N(z_N) + ρ Σ_k h_k (s_φ,k + s_θ,k)``:

* the integral over each block is exact (Van Loan 1978,
  :func:`~motionbase.cueing.mpc_qp.integrated_cost`).  With the cost sampled at the block ends only,
  the optimiser hid perceived errors between them (25 % yaw-rate error at zero cost);
* ``V_N(z) = zᵀ P z + 2 zᵀ Π r_N`` is the infinite-horizon cost-to-go of the unconstrained problem
  with the last reference held (:func:`~motionbase.cueing.mpc_qp.terminal_cost`), so the horizon is not myopic;
* **actuator lengths, velocities, accelerations**: ``L(p) ≈ L_0 + M (p − p_0)``, ``L̇ ≈ M v``,
  ``L̈ ≈ M a`` with ``M = J(p_0) · diag(R, R)`` (the Jacobian of
  :func:`motionbase.platform.kinematics.jacobian` at the pose of the update, velocities mapped from
  platform axes to {B}), refreshed at every update, at every block end; the rig's limits shrunk by
  the margins of the description (linearisation error, the velocity-product terms of ``L̈``, the
  motion between block ends);
* **tilt rate**: ``|φ̇ − K_ω p| ≤ λ + s_φ``, ``|θ̇ − K_ω q| ≤ λ + s_θ``, ``s ≥ 0``: the platform's roll
  and pitch rate beyond the aircraft's own (the tilt-coordination rate) is kept below the threshold λ
  (default 3 °/s; the bound used is λ − eps, the solver's tolerance), an exact L1 penalty (ρ = 100) so
  the QP never becomes infeasible because of it.

Reference modes
---------------
``preview`` (offline): :func:`run` gives each block the recorded aircraft cue at the block's midpoint
(the future of the flight is known).  ``causal`` (live): the present cue is held over the horizon;
:func:`step` is always causal, and :func:`run` of a causal model *is* :func:`step` in a loop.

Updates, failure and fallback
-----------------------------
The QP is solved every ``round(1 / (update_rate · dt))`` samples (≥ 1), from the current state, warm
started from the previous solution (kept in the state), with OSQP's adaptive ρ at a fixed interval and
solution polishing (one reduced KKT solve on the active set ADMM found: without it, the 1e-3
tolerance left 60 % heave-tracking error on the unlimited-workspace test).  "Solved inaccurate" is
used and counted (``inaccurate``).  Any other status (infeasible, iteration or time limit, non-finite)
is counted (``failures``) and replaced by a safe command: a critically damped deceleration towards
neutral (``a = −ω_f² p − 2 ω_f v``), scaled so that ``|M a|`` stays within the acceleration limit.
Whatever the QP returns, the kinematic limit check of the pipeline and, live, the safety stage still
stand behind it.

Streaming and batch
-------------------
:func:`run` and :func:`step` call the same per-sample function with the same cached solver.  In causal
mode they agree to OSQP round-off (~1e-10: the one solver's in-place update re-scales from its previous
data and keeps its adapted ρ, so its round-off depends on its history); with ``reproducible = true``
(a fresh solver per update) they are bit-for-bit identical.  Both are tested.

An MPC description names a rig; :func:`for_rig` (called by the pipeline and the live loop through
:func:`motionbase.cueing.algorithm.for_rig`) binds it to the rig actually moved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
import osqp
from pydantic import Field

from motionbase import presets
from motionbase.cueing.filters import DiscretisationCache, uniform_dt
from motionbase.cueing.mpc_qp import MPCProblem, block_lengths
from motionbase.cueing.optimal import ControlWeight, Weight
from motionbase.cueing.perception import vestibular_model
from motionbase.cueing.washout import PlatformSample, VehicleSample, sample_vector
from motionbase.cueing.washout_spec import Gain
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY, PlatformMotion, VehicleMotion
from motionbase.platform.kinematics import inverse_kinematics, jacobian
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig
from motionbase.presets.schema import Spec, ranged, validate
from motionbase.rotations import euler_to_matrix, matrix_to_euler, skew

__all__ = [
    "MODES",
    "MPCCueing",
    "MPCState",
    "MPCWeights",
    "block_lengths",
    "for_rig",
    "initial_state",
    "load_mpc",
    "mpc_from_dict",
    "parameters",
    "preset_names",
    "run",
    "step",
]

PRESET_FOLDER = "mpc"
MODES = ("preview", "causal")

# ----------------------------------------------------------------------------- description


def _vector(value: Any, name: str, count: int, positive: bool = False) -> tuple[float, ...]:
    v = tuple(float(c) for c in value)
    if len(v) != count or not all(math.isfinite(c) and (c > 0.0 if positive else c >= 0.0) for c in v):
        kind = "positive" if positive else "finite, ≥ 0"
        raise ConfigError(f"{name}: must be {count} {kind} numbers, got {value!r}")
    return v


@dataclass(frozen=True)
class MPCWeights:
    """Cost weights (per unit time; SI units of the weighted quantity, see the module docstring).

    ``force_error`` (3: f_x, f_y, f_z) and ``rate_error`` (3: p, q, r) weight the perceived error;
    ``position``, ``velocity`` (6 each, x y z roll pitch yaw) the platform's washout;
    ``acceleration`` (6, > 0) the control.
    """

    force_error: tuple[float, float, float] = (1.0, 1.0, 0.369)
    rate_error: tuple[float, float, float] = (10.54, 7.32, 14.03)
    position: tuple[float, ...] = (1.0,) * 6
    velocity: tuple[float, ...] = (0.1,) * 6
    acceleration: tuple[float, ...] = (0.01,) * 6

    def __post_init__(self) -> None:
        for name, count in (("force_error", 3), ("rate_error", 3), ("position", 6), ("velocity", 6)):
            object.__setattr__(self, name, _vector(getattr(self, name), name, count))
        object.__setattr__(self, "acceleration", _vector(self.acceleration, "acceleration", 6, positive=True))


@dataclass(frozen=True)
class MPCCueing:
    """Model-predictive cueing description (see the module docstring for the formulation).

    Attributes
    ----------
    name, description, source : str
    rig : str
        The rig whose actuator limits constrain the motion: a rig preset name or a TOML path (loaded once).
    vestibular : str
        Vestibular model preset of the perceived error.
    mode : ``"preview"`` or ``"causal"``
        The reference :func:`run` uses (:func:`step` is always causal).
    horizon : float
        Prediction horizon, s (≥ 3 s is the design intent; > 0 accepted).
    blocks : int
        Move-blocking blocks over the horizon.
    update_rate : float
        QP updates per second (the update interval is a whole number of samples, at least one).
    specific_force_gain, angular_velocity_gain : 3 floats
        Scale of the aircraft cue (specific force about 1 g, body rates).
    weights : MPCWeights
    tilt_rate_limit : float
        λ, rad/s: the roll/pitch rate beyond the aircraft's (module docstring).
    tilt_rate_penalty : float
        ρ of the exact L1 penalty on exceeding λ.
    length_margin, velocity_margin, acceleration_margin : float
        Fractions of the stroke (at each end), of the velocity and of the acceleration limit kept free.
    fallback_frequency : float
        ω_f of the fallback deceleration towards neutral, rad/s.
    max_iter, eps, rho, time_limit : OSQP iteration limit, absolute and relative tolerance, step
        size ρ, time limit per update in s (0: none; a time limit makes results depend on the machine).
    reproducible : bool
        A fresh OSQP solver per update (bit-for-bit streaming = batch, slower), instead of updating
        one solver in place (equal to round-off, ~1e-10; see ``MPCProblem.solve``).
    gravity : float
        m/s² (0 switches the tilt term off: a model without gravity).
    """

    name: str
    rig: str = "electric-6dof"
    vestibular: str = "telban-cardullo-2005"
    mode: Literal["preview", "causal"] = "preview"
    horizon: float = 6.0
    blocks: int = 25
    update_rate: float = 50.0
    specific_force_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    angular_velocity_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    weights: MPCWeights = field(default_factory=MPCWeights)
    tilt_rate_limit: float = math.radians(3.0)
    tilt_rate_penalty: float = 100.0
    length_margin: float = 0.1
    velocity_margin: float = 0.1
    acceleration_margin: float = 0.2
    fallback_frequency: float = 1.0
    max_iter: int = 1000
    eps: float = 1e-3
    rho: float = 0.1
    time_limit: float = 0.0
    reproducible: bool = False
    gravity: float = STANDARD_GRAVITY
    description: str = ""
    source: str = ""
    _cache: DiscretisationCache[MPCProblem] = field(
        default_factory=DiscretisationCache, init=False, repr=False, compare=False, hash=False
    )
    _rig: list[StewartRig] = field(default_factory=list, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"mode: must be one of {', '.join(MODES)}, got {self.mode!r}")
        for name in ("specific_force_gain", "angular_velocity_gain"):
            object.__setattr__(self, name, _vector(getattr(self, name), name, 3))
        positive = ("horizon", "update_rate", "tilt_rate_limit", "tilt_rate_penalty", "fallback_frequency", "eps")
        for name in positive + ("rho",):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise ConfigError(f"{name}: must be a positive number, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        for name in ("length_margin", "velocity_margin", "acceleration_margin"):
            v = float(getattr(self, name))
            if not 0.0 <= v < 0.5:
                raise ConfigError(f"{name}: must be in [0, 0.5), got {v!r}")
            object.__setattr__(self, name, v)
        for name in ("gravity", "time_limit"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"{name}: must be a finite number ≥ 0, got {v!r}")
            object.__setattr__(self, name, v)
        if int(self.blocks) < 2 or int(self.max_iter) < 1:
            raise ConfigError("blocks: must be at least 2 (and max_iter at least 1)")

    @property
    def stewart_rig(self) -> StewartRig:
        """The rig named by :attr:`rig` (loaded on first use)."""
        if not self._rig:
            self._rig.append(load_stewart_rig(self.rig))
        return self._rig[0]

    def problem(self, dt: float) -> MPCProblem:
        """The discretised prediction model and the OSQP solver for sample interval ``dt`` (cached)."""
        return self._cache.get(dt, lambda d: MPCProblem(self, d))


class MPCState(NamedTuple):
    """Explicit state.

    ``z``: prediction state ``[x_otolith, x_canal, p, ṗ]`` (``ṗ`` and the command in platform
    axes; set from the true motion at each update); ``accel``: the held command ``a`` (6: linear and
    angular acceleration, platform axes); ``reference``: the aircraft cue of the previous sample (6);
    ``attitude``: the platform's rotation matrix {P}→{B} (3, 3) and ``translation``: its position
    and velocity in {B} (6), the true motion, integrated from the command; ``rho`` (1): OSQP's step
    size after the last update (adaptive); ``ws_x``, ``ws_y``: OSQP warm start; ``counters``:
    ``[samples, updates, failures, inaccurate]``.
    """

    z: np.ndarray
    accel: np.ndarray
    reference: np.ndarray
    attitude: np.ndarray
    translation: np.ndarray
    rho: np.ndarray
    ws_x: np.ndarray
    ws_y: np.ndarray
    counters: np.ndarray

    def copy(self) -> MPCState:
        """A deep copy (the arrays too)."""
        return MPCState(*(a.copy() for a in self))

    @property
    def updates(self) -> int:
        """QP updates so far."""
        return int(self.counters[1])

    @property
    def failures(self) -> int:
        """Updates whose QP failed and were replaced by the fallback command."""
        return int(self.counters[2])

    @property
    def inaccurate(self) -> int:
        """Updates whose QP stopped at OSQP's "solved inaccurate" (10 × the tolerance), used as solved."""
        return int(self.counters[3])


# ----------------------------------------------------------------------------- one sample


def _cue(model: MPCCueing, v: np.ndarray) -> np.ndarray:
    """Aircraft cue ``r = [K_f (f − f_0), K_ω ω]`` of one sample or of N samples."""
    K = np.array(model.specific_force_gain + model.angular_velocity_gain)
    return K * (v - np.array([0.0, 0.0, -model.gravity, 0.0, 0.0, 0.0]))


def _actuator_map(rig: StewartRig, pose: np.ndarray, attitude: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Actuator lengths ``L_0`` and ``M = J diag(R, R)`` at ``pose``: ``L̇ ≈ M [v_P; ω_P]``.

    :func:`~motionbase.platform.kinematics.jacobian` takes velocities resolved in {B}; the
    prediction's are in platform axes, ``v_B = R v_P``, ``ω_B = R ω_P``.
    """
    ik = inverse_kinematics(rig, pose)
    M = jacobian(ik)[0].copy()
    M[:, :3] = M[:, :3] @ attitude
    M[:, 3:] = M[:, 3:] @ attitude
    return ik.lengths[0], M


def _fallback(model: MPCCueing, z: np.ndarray, M: np.ndarray, pr: MPCProblem) -> np.ndarray:
    """Critically damped deceleration towards neutral, scaled into the acceleration limit."""
    w = model.fallback_frequency
    p, v = z[pr.ip : pr.ip + 6], z[pr.iv : pr.iv + 6]
    a = -(w * w) * p - 2.0 * w * v
    amax = (1.0 - model.acceleration_margin) * model.stewart_rig.limits.max_acceleration
    peak = float(np.max(np.abs(M @ a) / amax))
    return a / peak if peak > 1.0 else a


def _update(model: MPCCueing, pr: MPCProblem, s: MPCState, refs: np.ndarray) -> None:
    """Solve the QP from ``s.z`` with block references ``refs`` (N, 6); set ``s.accel``, warm start, counters."""
    rig = model.stewart_rig
    lim = rig.limits
    z0 = s.z
    p0 = z0[pr.ip : pr.ip + 6]
    L0, M = _actuator_map(rig, _pose(pr, s), s.attitude)
    N, nz = pr.N, pr.nz
    vals = pr.vals.copy()
    vals[pr.mslots] = M  # broadcast: every block, lengths/velocities/accelerations
    stroke = lim.max_length - lim.min_length
    lmin = lim.min_length + model.length_margin * stroke - L0 + M @ p0
    lmax = lim.max_length - model.length_margin * stroke - L0 + M @ p0
    vmax = (1.0 - model.velocity_margin) * lim.max_velocity
    amax = (1.0 - model.acceleration_margin) * lim.max_acceleration
    lo, hi = np.full(pr.m, -np.inf), np.full(pr.m, np.inf)
    dyn = np.einsum("kij,kj->ki", pr.Ed, refs).ravel()
    dyn[:nz] += pr.A0 @ z0
    lo[: pr.rl] = hi[: pr.rl] = dyn
    lo[pr.rl : pr.rv], hi[pr.rl : pr.rv] = np.tile(lmin, N), np.tile(lmax, N)
    lo[pr.rv : pr.ra], hi[pr.rv : pr.ra] = np.tile(-vmax, N), np.tile(vmax, N)
    lo[pr.ra : pr.rt], hi[pr.ra : pr.rt] = np.tile(-amax, N), np.tile(amax, N)
    lam = max(model.tilt_rate_limit - model.eps, 0.5 * model.tilt_rate_limit)  # the solver's tolerance kept free
    for a in range(2):
        hi[pr.rt + 2 * a : pr.rs : 4] = refs[:, 3 + a] + lam
        lo[pr.rt + 2 * a + 1 : pr.rs : 4] = refs[:, 3 + a] - lam
    lo[pr.rs :] = 0.0
    q = pr.q.copy()
    q[: (N - 1) * nz] = 2.0 * np.einsum("kij,kj->ki", pr.cost_zr[1:], refs[1:]).ravel()
    q[pr.nu0 : pr.ns0] = 2.0 * np.einsum("kij,kj->ki", pr.cost_ar, refs).ravel()
    q[pr.nu0 : pr.nu0 + 6] += 2.0 * (pr.cost_z0a.T @ z0)
    if pr.terminal is not None:
        q[(N - 1) * nz : N * nz] = 2.0 * (pr.terminal[1] @ refs[-1])
    res, s.rho[0] = pr.solve(q, lo, hi, vals, s.ws_x, s.ws_y, float(s.rho[0]))
    s.counters[1] += 1
    x = res.x
    status = res.info.status_val
    usable = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
    ok = status in usable and x is not None and np.all(np.isfinite(x))
    if ok:
        s.accel[:] = x[pr.nu0 : pr.nu0 + 6]
        s.ws_x[:], s.ws_y[:] = x, res.y
        s.counters[3] += status == osqp.SolverStatus.OSQP_SOLVED_INACCURATE
    else:
        s.counters[2] += 1
        s.accel[:] = _fallback(model, z0, M, pr)


def _rotation_step(omega: np.ndarray, dt: float) -> np.ndarray:
    """``exp([ω dt]×)`` (Rodrigues): the rotation over one sample at the constant rate ``ω``."""
    v = omega * dt
    angle = float(np.linalg.norm(v))
    K = skew(v)
    if angle < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + (math.sin(angle) / angle) * K + ((1.0 - math.cos(angle)) / angle**2) * (K @ K)


def _pose(pr: MPCProblem, s: MPCState) -> np.ndarray:
    """The platform pose ``[x, y, z, roll, pitch, yaw]`` of the true motion."""
    return np.concatenate([s.translation[:3], matrix_to_euler(s.attitude)])


def _advance(model: MPCCueing, pr: MPCProblem, s: MPCState, r: np.ndarray, refs: np.ndarray | None) -> np.ndarray:
    """One sample, in place: move the state to this sample, update if due; returns the outputs (18,).

    The prediction model is linear; the motion it commands is not approximated.  The command is
    in platform axes (what the pilot feels); the true attitude is integrated from the angular
    velocity (linear over a sample: its mean rotates the frame, to second order in ``dt``) and the
    true translation from ``R a``.  At each update the prediction's ``p``, ``ṗ`` are set from the
    true motion (small-angle attitude = the Euler angles, velocity in platform axes).
    Outputs ``[pose (6), v (3), ω (3), a (3), ε (3)]``, velocities and accelerations in {B}.
    """
    Ad, Bd, Ed = pr.sample
    w = slice(pr.iv + 3, pr.iv + 6)
    dt = pr.dt
    if s.counters[0] > 0:
        omega_before = s.z[w].copy()
        s.z[:] = Ad @ s.z + Bd @ s.accel + Ed @ s.reference
        turn = _rotation_step(0.5 * (omega_before + s.z[w]), dt)
        a_base = s.attitude @ (_rotation_step(0.25 * (omega_before + s.z[w]), dt) @ s.accel[:3])  # R at mid-sample
        s.translation[:3] += s.translation[3:] * dt + 0.5 * dt * dt * a_base
        s.translation[3:] += a_base * dt
        s.attitude[:] = s.attitude @ turn
    # The centripetal term ω × (ω × r) of the cue at the head, second order in ω, is not in the linear
    # model: take the present one off the reference (the platform need not make what rotation gives).
    r = r.copy()
    centripetal = skew(s.z[w]) @ (skew(s.z[w]) @ pr.head)
    r[:3] -= centripetal
    if s.counters[0] % pr.every == 0:
        s.z[pr.ip : pr.ip + 3] = s.translation[:3]
        s.z[pr.ip + 3 : pr.ip + 6] = matrix_to_euler(s.attitude)
        s.z[pr.iv : pr.iv + 3] = s.attitude.T @ s.translation[3:]
        if refs is None:
            refs = np.tile(r, (pr.N, 1))
        else:
            refs = refs.copy()
            refs[:, :3] -= centripetal
        _update(model, pr, s, refs)
    s.reference[:] = r
    s.counters[0] += 1
    R = s.attitude
    return np.concatenate([_pose(pr, s), s.translation[3:], R @ s.z[w], R @ s.accel[:3], R @ s.accel[3:]])


#: Column ranges of :func:`_advance`'s output: pose, velocity, angular velocity, acceleration, angular acceleration.
OUTPUT_SLICES = ((0, 6), (6, 9), (9, 12), (12, 15), (15, 18))


def _sample(out: np.ndarray) -> PlatformSample:
    return PlatformSample(*(out[a:b].copy() for a, b in OUTPUT_SLICES))


# ----------------------------------------------------------------------------- public API


def initial_state(model: MPCCueing, dt: float, trim: VehicleSample | None = None) -> MPCState:
    """Initial state: at neutral and at rest, or tilted to hold a sustained ``trim`` cue.

    Parameters
    ----------
    model : MPCCueing
    dt : float
        Sample interval, s.
    trim : array_like (6,) or object with ``specific_force`` and ``angular_velocity``, optional
        ``None``: at rest.  Otherwise the platform starts tilted so that gravity carries the sample's
        (scaled) f_x and f_y (small angles; nothing else of the trim sample is held).

    Returns
    -------
    MPCState

    Raises
    ------
    DataError
        ``trim`` is not 6 finite numbers.
    """
    pr = model.problem(dt)
    z = np.zeros(pr.nz)
    reference = np.zeros(6)
    if trim is not None:
        v = sample_vector(trim)
        if v.shape != (6,) or not np.all(np.isfinite(v)):
            raise DataError("trim: must be 6 finite numbers [f_x, f_y, f_z, p, q, r]")
        reference = _cue(model, v)
        if model.gravity > 0.0:
            z[pr.ip + 4] = reference[0] / model.gravity
            z[pr.ip + 3] = -reference[1] / model.gravity
    attitude = euler_to_matrix(z[pr.ip + 3 : pr.ip + 6])
    return MPCState(
        z,
        np.zeros(6),
        reference,
        attitude,
        np.zeros(6),
        np.array([model.rho]),
        np.zeros(pr.nvar),
        np.zeros(pr.m),
        np.zeros(4, dtype=np.int64),
    )


def step(
    model: MPCCueing, state: MPCState, vehicle_sample: VehicleSample, dt: float
) -> tuple[MPCState, PlatformSample]:
    """Advance by one sample (causal reference: the present cue held over the horizon).

    Parameters
    ----------
    model : MPCCueing
    state : MPCState
        From :func:`initial_state` or the previous :func:`step`; not modified.
    vehicle_sample : array_like (6,) or object with ``specific_force`` and ``angular_velocity``
        ``[f_x, f_y, f_z, p, q, r]`` (m/s² body axes, z down; rad/s).
    dt : float
        Sample interval, s.

    Returns
    -------
    (MPCState, PlatformSample)

    Raises
    ------
    DataError
        ``vehicle_sample`` is not 6 numbers.
    """
    v = sample_vector(vehicle_sample)
    if v.shape != (6,):
        raise DataError(f"vehicle_sample: must be 6 numbers [f_x, f_y, f_z, p, q, r], got shape {v.shape}")
    pr = model.problem(dt)
    new = state.copy()
    return new, _sample(_advance(model, pr, new, _cue(model, v), None))


def run(
    model: MPCCueing,
    motion: VehicleMotion,
    state: MPCState | None = None,
    *,
    trim: bool = False,
    return_state: bool = False,
    lookahead: VehicleMotion | None = None,
) -> PlatformMotion | tuple[PlatformMotion, MPCState]:
    """MPC cueing of a whole series, with the model's reference mode.

    ``causal``: identical, bit for bit, to :func:`step` in a loop.  ``preview``: each update sees the
    recorded cue at its blocks' midpoints (held at the last sample beyond the end).  A series cued in
    chunks passes the samples after the chunk as ``lookahead`` (at least :func:`preview_s` of them, or
    all that are left): the preview then sees what a run over the whole series would, so the chunks
    together give that run's output bit for bit.

    Parameters
    ----------
    model : MPCCueing
    motion : VehicleMotion
        Uniformly sampled.
    state : MPCState, optional
        Start state; default :func:`initial_state` (trimmed on the first sample if ``trim``).
    trim : bool
        Start tilted for the first sample (ignored if ``state`` is given).
    return_state : bool
        Also return the final state (its ``failures`` counts the fallback updates).
    lookahead : VehicleMotion, optional
        The samples that follow ``motion`` on the same grid, seen only by the preview.

    Returns
    -------
    PlatformMotion, or (PlatformMotion, MPCState) with ``return_state``.

    Raises
    ------
    DataError
        ``motion.t`` is not uniformly sampled.
    """
    dt = uniform_dt(motion.t)
    inputs = np.concatenate([motion.specific_force, motion.angular_velocity], axis=1)
    if state is None:
        state = initial_state(model, dt, inputs[0] if trim else None)
    pr = model.problem(dt)
    s = state.copy()
    cues = _cue(model, inputs)
    t = motion.t
    n = len(t)
    seen_t, seen = t, cues  # what the preview sees: the series and the samples after it
    if lookahead is not None and len(lookahead):
        ahead = np.concatenate([lookahead.specific_force, lookahead.angular_velocity], axis=1)
        seen_t, seen = np.concatenate([t, lookahead.t]), np.concatenate([cues, _cue(model, ahead)])
    out = np.empty((n, 18))
    for k in range(n):
        refs = None
        if model.mode == "preview" and s.counters[0] % pr.every == 0:
            tq = np.minimum(t[k] + pr.mid, seen_t[-1])
            refs = np.column_stack([np.interp(tq, seen_t, seen[:, j]) for j in range(6)])
        out[k] = _advance(model, pr, s, cues[k], refs)
    pose, vel, omega, acc, eps = (out[:, a:b].copy() for a, b in OUTPUT_SLICES)
    platform = PlatformMotion(
        t=t, pose=pose, velocity=vel, angular_velocity=omega, acceleration=acc, angular_acceleration=eps
    )
    return (platform, s) if return_state else platform


def preview_s(model: MPCCueing, dt: float) -> float:
    """How far past a sample :func:`run` looks, s: the last block's midpoint in ``preview`` mode, else 0."""
    return float(np.max(model.problem(dt).mid)) if model.mode == "preview" else 0.0


def for_rig(model: MPCCueing, rig: StewartRig) -> MPCCueing:
    """``model`` constraining ``rig``'s actuators (a copy, unless it already does).

    An MPC description names a rig (:attr:`MPCCueing.rig`); the pipeline and the live loop bind it to
    the rig they actually move, so its limits are the ones the QP respects.
    """
    if model._rig and model._rig[0] is rig:
        return model
    bound = replace(model, rig=rig.name)
    bound._rig.append(rig)
    return bound


def parameters(model: MPCCueing) -> dict[str, Any]:
    """JSON-ready description of the model (every field, tilt rate limit in rad/s)."""
    w = model.weights
    return {
        "kind": "mpc",
        "name": model.name,
        "description": model.description,
        "source": model.source,
        "rig": model.rig,
        "vestibular": model.vestibular,
        "mode": model.mode,
        "horizon": model.horizon,
        "blocks": int(model.blocks),
        "update_rate": model.update_rate,
        "specific_force_gain": list(model.specific_force_gain),
        "angular_velocity_gain": list(model.angular_velocity_gain),
        "weights": {k: list(getattr(w, k)) for k in w.__dataclass_fields__},
        "tilt_rate_limit": model.tilt_rate_limit,
        "tilt_rate_penalty": model.tilt_rate_penalty,
        "length_margin": model.length_margin,
        "velocity_margin": model.velocity_margin,
        "acceleration_margin": model.acceleration_margin,
        "fallback_frequency": model.fallback_frequency,
        "solver": {
            "max_iter": int(model.max_iter),
            "eps": model.eps,
            "rho": model.rho,
            "time_limit": model.time_limit,
            "reproducible": model.reproducible,
        },
        "gravity": model.gravity,
    }


# ----------------------------------------------------------------------------- TOML schema and loading

# Ranges of the numbers (the reason is shown in the error a value outside gets). Weights and gains are the
# optimal cueing's and the washout's (imported above): one definition each.
# A margin is the fraction of a limit kept in reserve: half or more leaves the rig no working range.
Margin = Annotated[
    float, ranged(0.0, 0.5, "", "a margin of half the limit or more leaves no working range", hi_open=True)
]


class _InputSpec(Spec):
    specific_force_gain: Annotated[list[Gain], Field(min_length=3, max_length=3)] = [1.0, 1.0, 1.0]
    angular_velocity_gain: Annotated[list[Gain], Field(min_length=3, max_length=3)] = [1.0, 1.0, 1.0]


class _WeightsSpec(Spec):
    force_error: Annotated[list[Weight], Field(min_length=3, max_length=3)]
    rate_error: Annotated[list[Weight], Field(min_length=3, max_length=3)]
    position: Annotated[list[Weight], Field(min_length=6, max_length=6)]
    velocity: Annotated[list[Weight], Field(min_length=6, max_length=6)]
    acceleration: Annotated[list[ControlWeight], Field(min_length=6, max_length=6)]


class _ConstraintsSpec(Spec):
    tilt_rate_limit_deg_s: Annotated[
        float, ranged(0.0, 90.0, "deg/s", "the tilt is meant to stay below ~3 °/s", lo_open=True)
    ] = 3.0
    tilt_rate_penalty: Annotated[float, ranged(0.0, 1e9, "", "above 1e9 the QP is ill-conditioned", lo_open=True)] = (
        100.0
    )
    length_margin: Margin = 0.1
    velocity_margin: Margin = 0.1
    acceleration_margin: Margin = 0.2
    fallback_frequency: Annotated[
        float, ranged(0.0, 100.0, "rad/s", "100 rad/s (16 Hz) is beyond any motion platform's bandwidth", lo_open=True)
    ] = 1.0


class _SolverSpec(Spec):
    max_iter: Annotated[int, Field(ge=1, le=1_000_000)] = 1000
    eps: Annotated[float, ranged(0.0, 1.0, "", "a relative tolerance above 1 accepts any answer", lo_open=True)] = 1e-3
    rho: Annotated[float, ranged(0.0, 1e6, "", "OSQP's step size; above 1e6 it stalls", lo_open=True)] = 0.1
    time_limit: Annotated[float, ranged(0.0, 10.0, "s", "0 is none; an update allowed 10 s cannot run live")] = 0.0
    reproducible: bool = False


class MPCSpec(Spec):
    """An MPC-cueing description (``presets/mpc/*.toml``)."""

    kind: str = "mpc"
    name: str
    description: str = ""
    source: str = ""
    rig: str = "electric-6dof"
    vestibular: str = "telban-cardullo-2005"
    mode: Literal["preview", "causal"] = "preview"
    horizon: Annotated[
        float, ranged(0.0, 60.0, "s", "≥ 3 s is the design; beyond a minute the QP is huge", lo_open=True)
    ] = 6.0
    blocks: Annotated[int, Field(ge=2, le=200)] = 25
    update_rate: Annotated[
        float, ranged(0.0, 2000.0, "Hz", "no solver updates a QP faster than 2 kHz", lo_open=True)
    ] = 50.0
    gravity: Annotated[float, ranged(0.0, 100.0, "m/s²", "Jupiter's is 24.8; 100 or more is a unit slip (cm/s²)")] = (
        STANDARD_GRAVITY
    )
    input: _InputSpec = _InputSpec()
    weights: _WeightsSpec
    constraints: _ConstraintsSpec = _ConstraintsSpec()
    solver: _SolverSpec = _SolverSpec()

    def model_arguments(self) -> dict[str, Any]:
        """Keyword arguments of :class:`MPCCueing`."""
        c, s, w = self.constraints, self.solver, self.weights
        return dict(
            name=self.name,
            description=self.description,
            source=self.source,
            rig=self.rig,
            vestibular=self.vestibular,
            mode=self.mode,
            horizon=float(self.horizon),
            blocks=int(self.blocks),
            update_rate=float(self.update_rate),
            gravity=float(self.gravity),
            specific_force_gain=tuple(self.input.specific_force_gain),
            angular_velocity_gain=tuple(self.input.angular_velocity_gain),
            weights=MPCWeights(**{k: tuple(v) for k, v in w.model_dump().items()}),
            tilt_rate_limit=math.radians(c.tilt_rate_limit_deg_s),
            tilt_rate_penalty=float(c.tilt_rate_penalty),
            length_margin=float(c.length_margin),
            velocity_margin=float(c.velocity_margin),
            acceleration_margin=float(c.acceleration_margin),
            fallback_frequency=float(c.fallback_frequency),
            max_iter=int(s.max_iter),
            eps=float(s.eps),
            rho=float(s.rho),
            time_limit=float(s.time_limit),
            reproducible=bool(s.reproducible),
        )


def mpc_from_dict(data: dict, where: str = "mpc cueing") -> MPCCueing:
    """Validate a parsed TOML document against :class:`MPCSpec` and build the model.

    Raises
    ------
    ConfigError
        ``where: field.path: what is wrong`` (one line), including an unknown rig or vestibular model.
    """
    spec = validate(MPCSpec, data, where)
    if spec.kind != "mpc":
        raise ConfigError(f"{where}: kind: must be 'mpc', got {spec.kind!r}")
    for name, check in (("vestibular", vestibular_model), ("rig", load_stewart_rig)):
        try:
            check(getattr(spec, name))
        except ConfigError as err:
            raise ConfigError(f"{where}: {name}: {err}") from None
    try:
        return MPCCueing(**spec.model_arguments())
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None


def preset_names() -> list[str]:
    """Names of the built-in MPC-cueing presets."""
    return presets.preset_names(PRESET_FOLDER)


def load_mpc(name_or_path: str | Path) -> MPCCueing:
    """Load a built-in MPC preset by name (``electric-6dof``) or a TOML file by path.

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, invalid TOML or an invalid description (naming the field).

    Examples
    --------
    >>> model = load_mpc("electric-6dof")
    >>> model.rig, model.mode, model.horizon
    ('electric-6dof', 'preview', 6.0)
    """
    data, where = presets.load_toml(PRESET_FOLDER, name_or_path, "mpc cueing")
    return mpc_from_dict(data, where)
