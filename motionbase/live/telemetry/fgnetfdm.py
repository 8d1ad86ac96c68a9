"""FlightGear native net-FDM packets (``FGNetFDM``), decoded and encoded.

FlightGear's ``--native-fdm`` protocol and JSBSim's ``<output type="FLIGHTGEAR">``
send one ``FGNetFDM`` struct per UDP datagram, every field in network byte
order (big-endian; IEEE-754 floats and doubles, 32-bit integers).  Version 24 is
408 bytes and is what every current sender writes: FlightGear's ``net_fdm.hxx``
(``FG_NET_FDM_VERSION = 24``) and JSBSim ≥ 1.2.2.  Version 25 inserts a 144-byte
tank block after ``fuel_quantity`` (552 bytes); it was never part of a FlightGear
release (FlightGear reverted it to 24, JSBSim PR #1234, 2025) and only JSBSim
1.2.0–1.2.1 sent it, with ``version="25"``.  Both are decoded; the encoder writes
version 24.

Byte layout, version 24 (offset: C type name[count] — unit)::

      0  uint32 version                  (24)
      4  uint32 padding
      8  double longitude, latitude       rad (geodetic)
     24  double altitude                  m above sea level
     32  float  agl                       m
     36  float  phi, theta, psi           rad   roll, pitch, yaw (true heading)
     48  float  alpha, beta               rad
     56  float  phidot, thetadot, psidot  rad/s Euler-angle rates (not body rates)
     68  float  vcas                      kt
     72  float  climb_rate                ft/s
     76  float  v_north, v_east, v_down   ft/s
     88  float  v_wind_body_north, _east, _down   ft/s (JSBSim: body-axis u, v, w)
    100  float  A_X_pilot, A_Y_pilot, A_Z_pilot   ft/s² body axes, at the pilot
    112  float  stall_warning, slip_deg
    120  uint32 num_engines
    124  uint32 eng_state[4]
    140  float  rpm[4], fuel_flow[4], fuel_px[4], egt[4], cht[4], mp_osi[4],
                tit[4], oil_temp[4], oil_px[4]
    284  uint32 num_tanks
    288  float  fuel_quantity[4]
         (version 25 only, 144 bytes: uint32 tank_selected[4]; double capacity_m3[4],
          unusable_m3[4], density_kgpm3[4], level_m3[4])
    304  uint32 num_wheels
    308  uint32 wow[3]
    320  float  gear_pos[3], gear_steer[3], gear_compression[3]
    356  uint32 cur_time                  JSBSim: sim time / resolution with
                                          <time type="simulation" resolution=...>,
                                          else the constant 1234567890
    360  int32  warp
    364  float  visibility                m
    368  float  elevator, elevator_trim_tab, left_flap, right_flap,
                left_aileron, right_aileron, rudder, nose_wheel, speedbrake, spoilers
    408  (end)

Fields motionbase uses, converted to SI in :func:`to_sample`:

- ``A_X_pilot, A_Y_pilot, A_Z_pilot`` (ft/s²): the specific force at the pilot's
  eye in body axes — JSBSim's ``FGAuxiliary::GetPilotAccel``, its non-gravitational
  acceleration at the eye point (a parked aircraft reads ``A_Z ≈ −32.17``);
  times 0.3048 m/ft.
- ``phi, theta, psi`` (rad): attitude, intrinsic Z-Y-X.
- ``phidot, thetadot, psidot`` (rad/s): Euler-angle rates, turned into body
  rates ``ω = E(φ, θ) · [φ̇, θ̇, ψ̇]`` (the body-frame angular-velocity matrix of
  :func:`motionbase.rotations.angular_velocity_matrix`; paper 000's ``T_s`` is its
  inverse): ``p = φ̇ − ψ̇ sin θ``, ``q = θ̇ cos φ + ψ̇ sin φ cos θ``,
  ``r = −θ̇ sin φ + ψ̇ cos φ cos θ``, from the packet's own φ and θ (only their
  sines and cosines matter, never an unwrapped angle).
- ``cur_time`` (ticks): the sample time when the decoder is told the tick length.

The packet carries no pause flag and no angular acceleration.

A packet whose values are implausible
(:mod:`~motionbase.live.telemetry.plausibility`: attitude beyond ±4π / pitch
beyond ±90°, body rates, specific force) is answered with
:data:`~motionbase.live.telemetry.sample.IMPLAUSIBLE` before the decoder's
unwrapping state changes, so no single packet can poison later samples.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, DataError
from motionbase.live.telemetry.plausibility import raw_ok
from motionbase.live.telemetry.sample import IMPLAUSIBLE, TelemetrySample, unwrap_angle
from motionbase.rotations import angular_velocity_matrix, euler_rate_matrix

FT = 0.3048  #: m per foot (exact)
VERSION_24 = 24
VERSION_25 = 25
MAX_ENGINES, MAX_WHEELS, MAX_TANKS = 4, 3, 4
#: Value JSBSim puts in ``cur_time`` unless told to send simulation time.
JSBSIM_DUMMY_TIME = 1234567890

# (name, struct code, count), in wire order.
_PART1 = (
    ("version", "I", 1),
    ("padding", "I", 1),
    ("longitude", "d", 1),
    ("latitude", "d", 1),
    ("altitude", "d", 1),
    ("agl", "f", 1),
    ("phi", "f", 1),
    ("theta", "f", 1),
    ("psi", "f", 1),
    ("alpha", "f", 1),
    ("beta", "f", 1),
    ("phidot", "f", 1),
    ("thetadot", "f", 1),
    ("psidot", "f", 1),
    ("vcas", "f", 1),
    ("climb_rate", "f", 1),
    ("v_north", "f", 1),
    ("v_east", "f", 1),
    ("v_down", "f", 1),
    ("v_wind_body_north", "f", 1),
    ("v_wind_body_east", "f", 1),
    ("v_wind_body_down", "f", 1),
    ("A_X_pilot", "f", 1),
    ("A_Y_pilot", "f", 1),
    ("A_Z_pilot", "f", 1),
    ("stall_warning", "f", 1),
    ("slip_deg", "f", 1),
    ("num_engines", "I", 1),
    ("eng_state", "I", MAX_ENGINES),
    ("rpm", "f", MAX_ENGINES),
    ("fuel_flow", "f", MAX_ENGINES),
    ("fuel_px", "f", MAX_ENGINES),
    ("egt", "f", MAX_ENGINES),
    ("cht", "f", MAX_ENGINES),
    ("mp_osi", "f", MAX_ENGINES),
    ("tit", "f", MAX_ENGINES),
    ("oil_temp", "f", MAX_ENGINES),
    ("oil_px", "f", MAX_ENGINES),
    ("num_tanks", "I", 1),
    ("fuel_quantity", "f", MAX_TANKS),
)
_PART2_V25 = (
    ("tank_selected", "I", MAX_TANKS),
    ("capacity_m3", "d", MAX_TANKS),
    ("unusable_m3", "d", MAX_TANKS),
    ("density_kgpm3", "d", MAX_TANKS),
    ("level_m3", "d", MAX_TANKS),
)
_PART3 = (
    ("num_wheels", "I", 1),
    ("wow", "I", MAX_WHEELS),
    ("gear_pos", "f", MAX_WHEELS),
    ("gear_steer", "f", MAX_WHEELS),
    ("gear_compression", "f", MAX_WHEELS),
    ("cur_time", "I", 1),
    ("warp", "i", 1),
    ("visibility", "f", 1),
    ("elevator", "f", 1),
    ("elevator_trim_tab", "f", 1),
    ("left_flap", "f", 1),
    ("right_flap", "f", 1),
    ("left_aileron", "f", 1),
    ("right_aileron", "f", 1),
    ("rudder", "f", 1),
    ("nose_wheel", "f", 1),
    ("speedbrake", "f", 1),
    ("spoilers", "f", 1),
)
_LAYOUT = {VERSION_24: _PART1 + _PART3, VERSION_25: _PART1 + _PART2_V25 + _PART3}
_STRUCT = {v: struct.Struct(">" + "".join(f"{n}{c}" for _, c, n in layout)) for v, layout in _LAYOUT.items()}
#: Packet size in bytes per protocol version (408 and 552).
PACKET_SIZE = {v: s.size for v, s in _STRUCT.items()}


def _offsets(layout) -> dict[str, int]:
    """Byte offset of every field (the struct has no implicit padding: '>' packs tight)."""
    out, pos = {}, 0
    for name, code, count in layout:
        out[name] = pos
        pos += struct.calcsize(">" + code) * count
    return out


_OFFSET = {v: _offsets(layout) for v, layout in _LAYOUT.items()}


def _zeros(n: int, code: str) -> tuple:
    return (0,) * n if code in "Ii" else (0.0,) * n


@dataclass(frozen=True)
class FGNetFDM:
    """All fields of one packet, in the protocol's own units (see the module docstring).

    Array fields are tuples (engines: 4, tanks: 4, wheels: 3).  The version-25
    tank block is kept in ``tank_block`` (empty for version 24).
    """

    version: int = VERSION_24
    padding: int = 0
    longitude: float = 0.0
    latitude: float = 0.0
    altitude: float = 0.0
    agl: float = 0.0
    phi: float = 0.0
    theta: float = 0.0
    psi: float = 0.0
    alpha: float = 0.0
    beta: float = 0.0
    phidot: float = 0.0
    thetadot: float = 0.0
    psidot: float = 0.0
    vcas: float = 0.0
    climb_rate: float = 0.0
    v_north: float = 0.0
    v_east: float = 0.0
    v_down: float = 0.0
    v_wind_body_north: float = 0.0
    v_wind_body_east: float = 0.0
    v_wind_body_down: float = 0.0
    A_X_pilot: float = 0.0
    A_Y_pilot: float = 0.0
    A_Z_pilot: float = 0.0
    stall_warning: float = 0.0
    slip_deg: float = 0.0
    num_engines: int = 0
    eng_state: tuple = _zeros(MAX_ENGINES, "I")
    rpm: tuple = _zeros(MAX_ENGINES, "f")
    fuel_flow: tuple = _zeros(MAX_ENGINES, "f")
    fuel_px: tuple = _zeros(MAX_ENGINES, "f")
    egt: tuple = _zeros(MAX_ENGINES, "f")
    cht: tuple = _zeros(MAX_ENGINES, "f")
    mp_osi: tuple = _zeros(MAX_ENGINES, "f")
    tit: tuple = _zeros(MAX_ENGINES, "f")
    oil_temp: tuple = _zeros(MAX_ENGINES, "f")
    oil_px: tuple = _zeros(MAX_ENGINES, "f")
    num_tanks: int = 0
    fuel_quantity: tuple = _zeros(MAX_TANKS, "f")
    num_wheels: int = 0
    wow: tuple = _zeros(MAX_WHEELS, "I")
    gear_pos: tuple = _zeros(MAX_WHEELS, "f")
    gear_steer: tuple = _zeros(MAX_WHEELS, "f")
    gear_compression: tuple = _zeros(MAX_WHEELS, "f")
    cur_time: int = 0
    warp: int = 0
    visibility: float = 0.0
    elevator: float = 0.0
    elevator_trim_tab: float = 0.0
    left_flap: float = 0.0
    right_flap: float = 0.0
    left_aileron: float = 0.0
    right_aileron: float = 0.0
    rudder: float = 0.0
    nose_wheel: float = 0.0
    speedbrake: float = 0.0
    spoilers: float = 0.0
    tank_block: Mapping[str, tuple] = field(default_factory=dict)


_RECORD_FIELDS = {f.name for f in fields(FGNetFDM)}
assert {name for name, _, _ in _PART1 + _PART3} <= _RECORD_FIELDS


def encode(record: FGNetFDM) -> bytes:
    """The version-24 packet for ``record`` (its ``version`` field is written as 24).

    Raises
    ------
    DataError
        A value that does not fit its field (e.g. a negative unsigned integer,
        an array of the wrong length).
    """
    values: list = []
    for name, _code, count in _LAYOUT[VERSION_24]:
        value = VERSION_24 if name == "version" else getattr(record, name)
        if count == 1:
            values.append(value)
        else:
            if len(value) != count:
                raise DataError(f"FGNetFDM field {name} needs {count} values, got {len(value)}")
            values.extend(value)
    try:
        return _STRUCT[VERSION_24].pack(*values)
    except (struct.error, OverflowError) as err:
        raise DataError(f"FGNetFDM: a value does not fit its field: {err}") from None


def packet_version(packet: bytes) -> int | None:
    """Protocol version of a packet whose length matches it, else None."""
    if len(packet) < 4:
        return None
    version = int.from_bytes(packet[:4], "big")
    return version if PACKET_SIZE.get(version) == len(packet) else None


def decode(packet: bytes) -> FGNetFDM | None:
    """Every field of a version-24 or -25 packet; None for anything else (never raises)."""
    version = packet_version(packet)
    if version is None:
        return None
    flat = _STRUCT[version].unpack(packet)
    values, tank_block, i = {}, {}, 0
    for name, _, count in _LAYOUT[version]:
        value = flat[i] if count == 1 else tuple(flat[i : i + count])
        i += count
        (values if name in _RECORD_FIELDS else tank_block)[name] = value
    return FGNetFDM(**values, tank_block=tank_block)


# Fields the motion decoder needs, at the same offsets in versions 24 and 25.
_ATT_RATES = struct.Struct(">8f")  # phi, theta, psi, alpha, beta, phidot, thetadot, psidot
_ACCEL = struct.Struct(">3f")  # A_X_pilot, A_Y_pilot, A_Z_pilot
_UINT = struct.Struct(">I")
_OFF_PHI = _OFFSET[VERSION_24]["phi"]
_OFF_ACCEL = _OFFSET[VERSION_24]["A_X_pilot"]
assert _OFFSET[VERSION_25]["phi"] == _OFF_PHI and _OFFSET[VERSION_25]["A_X_pilot"] == _OFF_ACCEL
_HEADER = {PACKET_SIZE[v]: (v.to_bytes(4, "big"), _OFFSET[v]["cur_time"]) for v in (VERSION_24, VERSION_25)}


def body_rates(phi: float, theta: float, phidot: float, thetadot: float, psidot: float) -> tuple[float, float, float]:
    """Body rates p, q, r (rad/s) from Euler angles and Euler-angle rates (rad, rad/s)."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return (phidot - psidot * st, thetadot * cp + psidot * sp * ct, -thetadot * sp + psidot * cp * ct)


class FGNetFDMDecoder:
    """Packets → :class:`TelemetrySample`; malformed or non-finite packets → None.

    Parameters
    ----------
    time_resolution_s : float, optional
        Length of one ``cur_time`` tick, s (JSBSim's ``<time type="simulation"
        resolution="0.001"/>`` gives ms).  Without it the sample time is the
        receive time, since ``cur_time`` is then a dummy or whole seconds.

    The decoder counts the packets it decoded (``sequence``) and keeps roll and
    yaw continuous across ±π (:func:`~motionbase.live.telemetry.sample.unwrap_angle`).
    Implausible packets give :data:`IMPLAUSIBLE` and change nothing.
    """

    checks_plausibility = True

    def __init__(self, time_resolution_s: float | None = None) -> None:
        if time_resolution_s is not None and not (math.isfinite(time_resolution_s) and time_resolution_s > 0):
            raise ConfigError(f"time_resolution_s must be a positive number of seconds, got {time_resolution_s!r}")
        self.time_resolution_s = time_resolution_s
        self.sequence = 0
        self._roll: float | None = None
        self._yaw: float | None = None

    @property
    def carries_clock(self) -> bool:
        """Whether sample times come from the simulator (``time_resolution_s`` given)."""
        return self.time_resolution_s is not None

    def __call__(self, packet: bytes, received_at: float):
        header = _HEADER.get(len(packet))
        if header is None or packet[:4] != header[0]:
            return None
        phi, theta, psi, _alpha, _beta, phidot, thetadot, psidot = _ATT_RATES.unpack_from(packet, _OFF_PHI)
        ax, ay, az = _ACCEL.unpack_from(packet, _OFF_ACCEL)
        if not all(map(math.isfinite, (phi, theta, psi, phidot, thetadot, psidot, ax, ay, az))):
            return None
        if self.time_resolution_s is None:
            t = float(received_at)
        else:
            t = _UINT.unpack_from(packet, header[1])[0] * self.time_resolution_s
        f = (ax * FT, ay * FT, az * FT)
        w = body_rates(phi, theta, phidot, thetadot, psidot)
        if not raw_ok(f, w, (phi, theta, psi), None, t):
            return IMPLAUSIBLE
        self.sequence += 1
        self._roll = roll = unwrap_angle(phi, self._roll)
        self._yaw = yaw = unwrap_angle(psi, self._yaw)
        return TelemetrySample(
            t=float(t),
            received_at=float(received_at),
            sequence=self.sequence,
            specific_force=np.array(f),
            angular_velocity=np.array(w),
            attitude=np.array((roll, theta, yaw)),
        )


def to_sample(
    attitude_rad: ArrayLike,
    euler_rates_rad_s: ArrayLike,
    accel_fps2: ArrayLike,
    t: float,
    received_at: float,
    sequence: int,
) -> TelemetrySample:
    """SI sample from the packet's attitude (rad), Euler rates (rad/s) and pilot acceleration (ft/s²)."""
    attitude = np.array(attitude_rad, dtype=float)
    rates = angular_velocity_matrix(attitude, frame="body") @ np.array(euler_rates_rad_s, dtype=float)
    return TelemetrySample(
        t=float(t),
        received_at=float(received_at),
        sequence=int(sequence),
        specific_force=np.array(accel_fps2, dtype=float) * FT,
        angular_velocity=rates,
        attitude=attitude,
    )


def record_from_motion(
    specific_force: ArrayLike,
    angular_velocity: ArrayLike,
    attitude: ArrayLike,
    cur_time: int = 0,
    base: FGNetFDM | None = None,
) -> FGNetFDM:
    """A record carrying a vehicle-motion sample (SI in, protocol units out).

    The inverse of :func:`to_sample`, for streaming our own flights (and tests):
    specific force m/s² → ``A_*_pilot`` ft/s², body rates → Euler-angle rates
    (paper 000's ``T_s``, :func:`motionbase.rotations.euler_rate_matrix`), attitude
    rad as is.  Other fields come from ``base`` (default all zero).

    Raises
    ------
    DataError
        Non-finite input, or pitch at ±90° where Euler rates do not exist.
    """
    f = np.asarray(specific_force, dtype=float).reshape(3)
    w = np.asarray(angular_velocity, dtype=float).reshape(3)
    att = np.asarray(attitude, dtype=float).reshape(3)
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(w)) and np.all(np.isfinite(att))):
        raise DataError("record_from_motion: specific_force, angular_velocity and attitude must be finite")
    if abs(math.cos(att[1])) < 1e-9:
        raise DataError(f"record_from_motion: pitch {att[1]:.6g} rad is at ±90°, where Euler rates are undefined")
    euler_rates = euler_rate_matrix(att) @ w
    accel_fps2 = f / FT
    return replace(
        base or FGNetFDM(),
        phi=float(att[0]),
        theta=float(att[1]),
        psi=float(att[2]),
        phidot=float(euler_rates[0]),
        thetadot=float(euler_rates[1]),
        psidot=float(euler_rates[2]),
        A_X_pilot=float(accel_fps2[0]),
        A_Y_pilot=float(accel_fps2[1]),
        A_Z_pilot=float(accel_fps2[2]),
        cur_time=int(cur_time),
    )
