"""One compiled tick for the classical washout: washout step, inverse kinematics and safety stage in one call.

The live loop's per-tick work for a Stewart rig driven by the classical washout is

::

    vehicle input ─→ washout step ─→ actuator lengths ─→ safety step ─→ safe lengths
    [f, ω] (6,)      (paper 000)     (paper 002 eqs. 6-7)  (limits, modes)

:class:`ClassicalTick` runs all three in ONE ``numba.njit(cache=True)`` kernel
(:func:`tick_kernel`), calling the very kernels the offline blocks use:
:func:`motionbase.cueing.washout.washout_kernel` (the kernel behind
:func:`~motionbase.cueing.washout.step` and :func:`~motionbase.cueing.washout.run`),
:func:`motionbase.rotations.rotation_into` and
:func:`motionbase.platform.kinematics.pose_legs_kernel` (behind
:func:`~motionbase.platform.kinematics.actuator_lengths`), and
:func:`motionbase.live.safety.step_kernel` (behind :func:`~motionbase.live.safety.step`).
No equation is written twice, so the fused tick equals the unfused chain
``algorithm.step → kinematics.actuator_lengths → safety.step`` (the washout
stepped by the same interval, below) to rounding: the tests hold it to 1e-12 m,
and in practice the results are bit-identical.  What the
fusion saves is the Python between the blocks: three dispatches, the argument
checks and the arrays each block allocates.

State and allocation
--------------------
Everything a tick reads or writes lives in two preallocated float64 arrays: the
constants (every filter bank, the rig's joints, the safety limits; read-only)
and the state (washout filter states, safety state, the last pose, the
commanded and the safe lengths).  A tick allocates nothing on the Python side;
:meth:`ClassicalTick.step` returns views into the state that the next tick
overwrites (copy them to keep them).

Which interval the washout is stepped by
----------------------------------------
The washout is discretised for fixed intervals (exactly, for a first-order-hold
input, :mod:`motionbase.cueing.filters`); its filter state is the continuous
state at the sample instants, so a step may use any interval it has a
discretisation for.  The tick keeps banks for 1, 2, …, ``catch_up`` nominal
periods ``dt``, all discretised once when the tick is built, and steps the
washout by ``m·dt`` with ``m`` the real elapsed time ``h`` rounded to whole
periods (:func:`washout_periods`): a tick within half a period of the nominal
one (ordinary jitter) uses ``dt`` itself, exactly as an offline run at ``dt``;
a tick that comes after a missed one advances the washout by the time that
really passed, so the cue neither slows down nor lags when the loop drops a
tick.  Longer stalls advance it by ``catch_up·dt`` at most (the rest of the
gap is not cued; the safety stage, which always gets the real ``h``, fades and
limits as usual).  ``catch_up=1`` always steps by ``dt``.  Rediscretising for
the exact ``h`` of every tick would cost a matrix exponential per filter and
tick (tens of milliseconds in all, far beyond a tick); the jitter it would
follow (a few per cent of ``dt``) changes the cue by as little.

A non-finite pose (impossible with finite input, but never allowed to persist)
resets the washout to its initial state inside the kernel, as the live loop
does; the tick reports it with :data:`CUEING_RESET` in the flags and counts it
(:attr:`ClassicalTick.cueing_resets`).  The non-finite lengths of that tick
reach the safety stage, which ignores them and holds the last good command.

Examples
--------
>>> from motionbase.cueing.washout import load_washout
>>> from motionbase.live.safety import MODE_NAMES, SafetyModel
>>> from motionbase.platform.loader import load_stewart_rig
>>> rig = load_stewart_rig("electric-6dof")
>>> tick = ClassicalTick(rig, load_washout("paper-000"), SafetyModel.from_rig(rig), dt=0.002)
>>> tick.warm_up()
>>> rest = np.array([0.0, 0.0, -9.80665, 0.0, 0.0, 0.0])  # at rest in 1 g
>>> safe, mode, flags = tick.step(rest, 0.002)
>>> MODE_NAMES[mode]  # the first tick begins the soft start from park
'starting'
>>> for _ in range(5000):  # 10 s
...     safe, mode, flags = tick.step(rest, 0.002)
>>> MODE_NAMES[mode], bool(np.allclose(safe, rig.neutral_lengths, atol=1e-9))
('running', True)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from motionbase.cueing import washout
from motionbase.cueing.washout import ClassicalWashout, WashoutState, washout_kernel
from motionbase.errors import ConfigError, DataError
from motionbase.live import safety as sf
from motionbase.live.safety import SafetyModel, step_kernel
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform.kinematics import pose_legs_kernel
from motionbase.platform.rig import StewartRig
from motionbase.rotations import ROLL_PITCH_YAW, rotation_into, sequence_code

__all__ = [
    "CUEING_RESET",
    "DEFAULT_CATCH_UP",
    "MAX_CATCH_UP",
    "ClassicalTick",
    "tick_kernel",
    "washout_periods",
]

#: Flag (in the ``flags`` a tick returns, beside the safety stage's) set when the washout produced a
#: non-finite pose and was reset to its initial state.
CUEING_RESET = 1 << 12
#: Longest interval one tick advances the washout by, in nominal periods, unless given.
DEFAULT_CATCH_UP = 4
#: Largest ``catch_up`` accepted (one filter bank is kept per period).
MAX_CATCH_UP = 16

#: Vehicle input for :meth:`ClassicalTick.warm_up`: at rest in 1 g.
_REST = np.array([0.0, 0.0, -STANDARD_GRAVITY, 0.0, 0.0, 0.0])

# Slots of the constants' header: sizes, then the offsets of the blocks in the constants and in the state.
(
    _H_CATCH_UP,  # banks kept: 1 … catch_up periods
    _H_FILTERS,  # filters per bank
    _H_ORDER,  # (padded) state count per filter
    _H_NPAR,  # washout kernel parameters
    _H_NACT,  # actuators
    _H_NSAFETY,  # safety state size
    _H_DT,  # nominal period, s
    _H_SEQUENCE,  # Euler sequence code of the pose
    # constants: each washout block stacked over the catch_up banks
    _H_PHI,
    _H_GAMMA_PREV,
    _H_GAMMA_NOW,
    _H_C,
    _H_DU,
    _H_DV,
    _H_PAR,
    _H_BASE,  # rig base joints (6, 3)
    _H_PLAT,  # rig platform joints (6, 3)
    _H_NEUTRAL,  # neutral position of the {P} origin (3,)
    _H_TABLE,  # safety table (6, n)
    _H_PARAMS,  # safety parameters
    _H_X0,  # initial washout state (x, u, tilt, attitude)
    _H_U0,
    _H_TILT0,
    _H_ATT0,
    # state
    _H_X,
    _H_U,
    _H_TILT,
    _H_ATT,
    _H_SAFETY,  # safety state
    _H_SCRATCH,  # the safety kernel's new state, copied back
    _H_VIN,  # the vehicle input as the washout kernel's (1, 6) series
    _H_POSE,  # (1, 6) and the washout's other outputs (1, 3) each
    _H_VEL,
    _H_OMEGA,
    _H_ACC,
    _H_EPS,
    _H_R,  # (3, 3) rotation of the pose
    _H_CMD,  # commanded lengths (n,)
    _H_SAFE,  # safe lengths (n,)
    _H_RESETS,  # washout resets so far
    _H_PERIODS,  # periods the last tick advanced the washout by
    _N_HEADER,
) = range(42)


@njit(cache=True)
def washout_periods(h: float, dt: float, catch_up: int) -> int:
    """Nominal periods a tick advances the washout by: ``h/dt`` rounded, within ``[1, catch_up]``.

    A non-finite or non-positive ``h`` counts as one period.

    Examples
    --------
    >>> [washout_periods(h, 0.001, 4) for h in (0.0012, 0.0016, 0.0021, 0.5, 0.0, float("nan"))]
    [1, 2, 2, 4, 1, 1]
    """
    if not (h > 0.0 and h < math.inf):
        return 1
    r = h / dt
    if r >= catch_up:
        return catch_up
    return max(1, int(r + 0.5))


@njit(cache=True)
def tick_kernel(
    consts: np.ndarray,
    state: np.ndarray,
    vehicle_input: np.ndarray,
    h: float,
    telemetry_ok: bool,
    paused: bool,
    request_park: bool,
    estop: bool,
    reset: bool,
) -> int:
    """One tick: washout step, inverse kinematics, safety step; returns ``mode | flags << 8``.

    ``consts`` and ``state`` are the packed arrays of :class:`ClassicalTick` (layout in the header
    slots ``_H_*`` of ``consts``); ``vehicle_input`` is ``[f_x, f_y, f_z, p, q, r]``; ``h`` the
    real time since the previous tick, s.  Allocates nothing but the washout kernel's scratch.
    """
    catch_up, nf, n = int(consts[_H_CATCH_UP]), int(consts[_H_FILTERS]), int(consts[_H_ORDER])
    npar, na, ns = int(consts[_H_NPAR]), int(consts[_H_NACT]), int(consts[_H_NSAFETY])
    dt = consts[_H_DT]
    if vehicle_input.shape[0] != 6:
        raise DataError("vehicle_input: must be 6 numbers [f_x, f_y, f_z, p, q, r]")

    # 1. The washout, stepped by the bank of `periods` nominal periods.
    periods = washout_periods(h, dt, catch_up)
    k = periods - 1
    o = int(consts[_H_PHI]) + k * nf * n * n
    phi = _c_view(consts, o, (nf, n, n))
    o = int(consts[_H_GAMMA_PREV]) + k * nf * n
    gamma_prev = _c_view(consts, o, (nf, n))
    o = int(consts[_H_GAMMA_NOW]) + k * nf * n
    gamma_now = _c_view(consts, o, (nf, n))
    o = int(consts[_H_C]) + k * nf * 3 * n
    c = _c_view(consts, o, (nf, 3, n))
    o = int(consts[_H_DU]) + k * nf * 3
    du = _c_view(consts, o, (nf, 3))
    o = int(consts[_H_DV]) + k * nf * 3
    dv = _c_view(consts, o, (nf, 3))
    o = int(consts[_H_PAR]) + k * npar
    par = consts[o : o + npar]

    o = int(consts[_H_X])
    x = _c_view(state, o, (nf, n))
    o = int(consts[_H_U])
    u = state[o : o + nf]
    o = int(consts[_H_TILT])
    tilt = state[o : o + 2]
    o = int(consts[_H_ATT])
    att = state[o : o + 3]
    o = int(consts[_H_VIN])
    inputs = _c_view(state, o, (1, 6))
    for j in range(6):
        inputs[0, j] = vehicle_input[j]
    o = int(consts[_H_POSE])
    pose = _c_view(state, o, (1, 6))
    o = int(consts[_H_VEL])
    vel = _c_view(state, o, (1, 3))
    o = int(consts[_H_OMEGA])
    omega = _c_view(state, o, (1, 3))
    o = int(consts[_H_ACC])
    acc = _c_view(state, o, (1, 3))
    o = int(consts[_H_EPS])
    eps = _c_view(state, o, (1, 3))
    washout_kernel(phi, gamma_prev, gamma_now, c, du, dv, par, x, u, tilt, att, inputs, pose, vel, omega, acc, eps)
    state[int(consts[_H_PERIODS])] = periods

    extra = 0
    finite = True
    for j in range(6):
        if not math.isfinite(pose[0, j]):
            finite = False
    if not finite:  # never let a poisoned filter state persist: back to the initial state
        _copy(consts, int(consts[_H_X0]), state, int(consts[_H_X]), nf * n)
        _copy(consts, int(consts[_H_U0]), state, int(consts[_H_U]), nf)
        _copy(consts, int(consts[_H_TILT0]), state, int(consts[_H_TILT]), 2)
        _copy(consts, int(consts[_H_ATT0]), state, int(consts[_H_ATT]), 3)
        state[int(consts[_H_RESETS])] += 1.0
        extra = CUEING_RESET

    # 2. Inverse kinematics of the pose (lengths only).
    o = int(consts[_H_R])
    R = _c_view(state, o, (3, 3))
    rotation_into(int(consts[_H_SEQUENCE]), pose[0, 3:6], R)
    o = int(consts[_H_BASE])
    base = _c_view(consts, o, (6, 3))
    o = int(consts[_H_PLAT])
    plat = _c_view(consts, o, (6, 3))
    o = int(consts[_H_NEUTRAL])
    px, py, pz = consts[o] + pose[0, 0], consts[o + 1] + pose[0, 1], consts[o + 2] + pose[0, 2]
    o = int(consts[_H_CMD])
    cmd = state[o : o + na]
    pose_legs_kernel(px, py, pz, R, base, plat, R, R, cmd, R, False)  # R: unused 2-D dummies when not full

    # 3. The safety stage on the real elapsed time.
    o = int(consts[_H_TABLE])
    table = _c_view(consts, o, (6, na))
    o = int(consts[_H_PARAMS])
    params = consts[o : o + 7]
    o = int(consts[_H_SAFETY])
    sstate = state[o : o + ns]
    o = int(consts[_H_SCRATCH])
    scratch = state[o : o + ns]
    o = int(consts[_H_SAFE])
    safe = state[o : o + na]
    code = step_kernel(table, params, sstate, cmd, h, telemetry_ok, paused, request_park, estop, reset, scratch, safe)
    for i in range(ns):
        sstate[i] = scratch[i]
    return code | (extra << 8)


@intrinsic
def _c_view(typingctx, buf, offset, shape):
    """``buf[offset:]`` seen as a C-ordered array of ``shape`` sharing ``buf``'s memory, at no cost.

    Numba's ``buf[a:b].reshape(shape)`` does the same through a C helper, about 40 ns a call (the
    tick takes 17 views); ``as_strided`` is free but types its result as any-layout, which slows the
    washout kernel by a quarter.  Like ``as_strided`` this checks no bounds: the offsets and shapes
    come from :class:`ClassicalTick`'s layout, which fits them in the arrays by construction.
    """
    if not (
        isinstance(buf, types.Array)
        and buf.ndim == 1
        and buf.layout == "C"
        and isinstance(offset, types.Integer)
        and isinstance(shape, types.UniTuple)
        and isinstance(shape.dtype, types.Integer)
    ):
        return None
    view = types.Array(buf.dtype, shape.count, "C", readonly=not buf.mutable)

    def codegen(context, builder, sig, args):
        ary = make_array(sig.args[0])(context, builder, args[0])
        start = context.cast(builder, args[1], sig.args[1], types.intp)
        dims = [context.cast(builder, d, shape.dtype, types.intp) for d in cgutils.unpack_tuple(builder, args[2])]
        strides = [ary.itemsize] * len(dims)
        for k in range(len(dims) - 2, -1, -1):
            strides[k] = builder.mul(strides[k + 1], dims[k + 1])
        out = make_array(view)(context, builder)
        populate_array(
            out,
            data=builder.gep(ary.data, [start], inbounds=True),
            shape=dims,
            strides=strides,
            itemsize=ary.itemsize,
            meminfo=ary.meminfo,
            parent=ary.parent,
        )
        return impl_ret_borrowed(context, builder, view, out._getvalue())

    return view(buf, offset, shape), codegen


@njit(cache=True)
def _copy(src, src_offset, dst, dst_offset, count):
    for i in range(count):
        dst[dst_offset + i] = src[src_offset + i]


class _Packer:
    """Blocks appended to one flat float64 array, each at a recorded offset."""

    def __init__(self) -> None:
        self.parts: list[np.ndarray] = []
        self.size = 0

    def add(self, value) -> int:
        block = np.array(value, dtype=np.float64).ravel()
        self.parts.append(block)
        self.size += block.size
        return self.size - block.size

    def array(self) -> np.ndarray:
        return np.concatenate(self.parts) if self.parts else np.zeros(0)


class ClassicalTick:
    """The classical washout, inverse kinematics and safety stage of one live tick, compiled as one.

    Parameters
    ----------
    rig : StewartRig
        The rig moved (its joints and neutral position).
    washout_model : ClassicalWashout
        Bound to nothing: the classical washout is rig-free.
    safety_model : SafetyModel
        The rig's limits (6 actuator lengths), e.g. :meth:`SafetyModel.from_rig`.
    dt : float
        Nominal loop period, s: the washout is discretised for 1 … ``catch_up`` of it.
    catch_up : int
        Longest interval one tick advances the washout by, in periods (module docstring); 1 always uses ``dt``.

    Raises
    ------
    ConfigError
        A model of the wrong kind, a safety model not of 6 actuators, ``dt`` not a positive number,
        ``catch_up`` not an integer in 1 … :data:`MAX_CATCH_UP`.

    Attributes
    ----------
    pose : (6,) ndarray
        The washout's pose of the last tick ``[x, y, z, roll, pitch, yaw]`` (m, rad), a view into the state.
    commanded : (6,) ndarray
        Its actuator lengths (inverse kinematics), m, before the safety stage; a view.
    safe : (6,) ndarray
        The safe lengths of the last tick, m; the view :meth:`step` returns.

    Notes
    -----
    The washout starts at rest (:func:`motionbase.cueing.washout.initial_state` without trim), the safety
    stage parked (:func:`motionbase.live.safety.initial_state`): the first ticks soft-start to neutral.
    """

    __slots__ = (
        "rig",
        "washout_model",
        "safety_model",
        "dt",
        "catch_up",
        "n",
        "_consts",
        "_state",
        "_initial",
        "_offsets",
        "pose",
        "commanded",
        "safe",
    )

    def __init__(
        self,
        rig: StewartRig,
        washout_model: ClassicalWashout,
        safety_model: SafetyModel,
        dt: float,
        *,
        catch_up: int = DEFAULT_CATCH_UP,
    ) -> None:
        if not isinstance(washout_model, ClassicalWashout):
            raise ConfigError(
                f"washout_model: the compiled tick runs the classical washout, got a {type(washout_model).__name__}"
            )
        if not isinstance(safety_model, SafetyModel) or safety_model.n_actuators != 6:
            raise ConfigError("safety_model: must be a SafetyModel of the rig's 6 actuator lengths")
        if getattr(rig, "kind", None) != "stewart":
            raise ConfigError(f"rig: the compiled tick drives a Stewart rig, got {rig!r}")
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt: must be a positive number of seconds, got {dt!r}")
        if isinstance(catch_up, bool) or not isinstance(catch_up, int) or not 1 <= catch_up <= MAX_CATCH_UP:
            raise ConfigError(f"catch_up: must be a whole number of periods from 1 to {MAX_CATCH_UP}, got {catch_up!r}")
        self.rig, self.washout_model, self.safety_model = rig, washout_model, safety_model
        self.dt, self.catch_up, self.n = float(dt), catch_up, 6

        banks = [washout_model.discrete(m * self.dt).kernel_args for m in range(1, catch_up + 1)]
        phi = banks[0][0]
        nf, order = phi.shape[0], phi.shape[1]
        initial = washout.initial_state(washout_model, self.dt)
        sstate = sf.initial_state(safety_model)

        header = np.zeros(_N_HEADER)
        c = _Packer()
        c.add(header)  # replaced below, once every offset is known
        for slot, index in (
            (_H_PHI, 0),
            (_H_GAMMA_PREV, 1),
            (_H_GAMMA_NOW, 2),
            (_H_C, 3),
            (_H_DU, 4),
            (_H_DV, 5),
            (_H_PAR, 6),
        ):
            header[slot] = c.add(np.stack([b[index] for b in banks]))
        header[_H_BASE] = c.add(rig.base_joints)
        header[_H_PLAT] = c.add(rig.platform_joints)
        header[_H_NEUTRAL] = c.add(rig.neutral_position)
        header[_H_TABLE] = c.add(safety_model.table)
        header[_H_PARAMS] = c.add(safety_model.params)
        header[_H_X0] = c.add(initial.x)
        header[_H_U0] = c.add(initial.u)
        header[_H_TILT0] = c.add(initial.tilt)
        header[_H_ATT0] = c.add(initial.attitude)

        s = _Packer()
        header[_H_X] = s.add(initial.x)
        header[_H_U] = s.add(initial.u)
        header[_H_TILT] = s.add(initial.tilt)
        header[_H_ATT] = s.add(initial.attitude)
        header[_H_SAFETY] = s.add(sstate)
        header[_H_SCRATCH] = s.add(sstate)
        for slot, size in (
            (_H_VIN, 6),
            (_H_POSE, 6),
            (_H_VEL, 3),
            (_H_OMEGA, 3),
            (_H_ACC, 3),
            (_H_EPS, 3),
            (_H_R, 9),
            (_H_CMD, 6),
            (_H_SAFE, 6),
            (_H_RESETS, 1),
            (_H_PERIODS, 1),
        ):
            header[slot] = s.add(np.zeros(size))
        header[_H_CATCH_UP], header[_H_FILTERS], header[_H_ORDER] = catch_up, nf, order
        header[_H_NPAR], header[_H_NACT], header[_H_NSAFETY] = banks[0][6].shape[0], 6, sstate.shape[0]
        header[_H_DT] = self.dt
        header[_H_SEQUENCE] = sequence_code(ROLL_PITCH_YAW)
        c.parts[0] = header
        consts = c.array()
        consts.setflags(write=False)
        self._consts = consts
        self._state = s.array()
        self._initial = self._state.copy()
        self._offsets = header.astype(np.int64)
        self.pose = self._view(_H_POSE, 6)
        self.commanded = self._view(_H_CMD, 6)
        self.safe = self._view(_H_SAFE, 6)

    def _view(self, slot: int, size: int) -> np.ndarray:
        o = int(self._offsets[slot])
        return self._state[o : o + size]

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) the tick before the first deadline; the state is unchanged."""
        saved = self._state.copy()
        self.step(_REST.copy(), self.dt)
        self._state[:] = saved

    def step(
        self,
        vehicle_input: np.ndarray,
        h: float,
        telemetry_ok: bool = True,
        paused: bool = False,
        request_park: bool = False,
        estop: bool = False,
        reset: bool = False,
    ) -> tuple[np.ndarray, int, int]:
        """One tick.

        Parameters
        ----------
        vehicle_input : (6,) float64 ndarray
            ``[f_x, f_y, f_z, p, q, r]``: specific force (m/s², body axes, z down) and body rates (rad/s),
            as :func:`motionbase.cueing.washout.step` takes them (any values; a float64 array keeps the
            one compiled signature).
        h : float
            Real time since the previous tick, s: the safety stage limits on it, the washout rounds it to
            whole periods (module docstring).
        telemetry_ok, paused, request_park, estop, reset : bool
            As for :func:`motionbase.live.safety.step`.

        Returns
        -------
        safe_lengths : (6,) ndarray, m
            What the actuators may be sent: :attr:`safe`, a view the next tick overwrites.
        mode : int
            The safety mode (:data:`motionbase.live.safety.MODE_NAMES`).
        flags : int
            The safety stage's flags, and :data:`CUEING_RESET` if the washout was reset this tick.
        """
        code = tick_kernel(
            self._consts, self._state, vehicle_input, float(h), telemetry_ok, paused, request_park, estop, reset
        )
        return self.safe, code & 0xFF, code >> 8

    def reset_cueing(self) -> None:
        """Put the washout back in its initial state (at rest); the safety stage is untouched."""
        start, stop = int(self._offsets[_H_X]), int(self._offsets[_H_ATT]) + 3  # x, u, tilt, attitude: one block
        self._state[start:stop] = self._initial[start:stop]

    # ------------------------------------------------------------------------- read-outs

    @property
    def washout_state(self) -> WashoutState:
        """A copy of the washout state, as :func:`motionbase.cueing.washout.step` takes it."""
        nf, n = int(self._offsets[_H_FILTERS]), int(self._offsets[_H_ORDER])
        return WashoutState(
            self._view(_H_X, nf * n).reshape(nf, n).copy(),
            self._view(_H_U, nf).copy(),
            self._view(_H_TILT, 2).copy(),
            self._view(_H_ATT, 3).copy(),
        )

    @property
    def safety_state(self) -> np.ndarray:
        """A copy of the safety stage's state, as :func:`motionbase.live.safety.step` takes it."""
        return self._view(_H_SAFETY, int(self._offsets[_H_NSAFETY])).copy()

    @property
    def cueing_resets(self) -> int:
        """How often the washout was reset for a non-finite pose."""
        return int(self._view(_H_RESETS, 1)[0])

    @property
    def washout_dt(self) -> float:
        """The interval the last tick advanced the washout by, s (0 before the first tick)."""
        return float(self._view(_H_PERIODS, 1)[0]) * self.dt

    def __repr__(self) -> str:
        return (
            f"ClassicalTick(rig={self.rig.name!r}, washout={self.washout_model.name!r}, dt={self.dt:g}, "
            f"catch_up={self.catch_up})"
        )
