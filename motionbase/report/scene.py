"""The SCENE: one plain-JSON description of what the rig views draw, for every renderer.

The report page (``scene3d.js``), the video export (matplotlib) and the live
dashboard all draw the same thing from the same dict, so that Python computes
the kinematics once and the renderers only apply rigid transforms
(``p_world = R · p_local + p``).  The format is fixed by the issue-14 contract:

``kind``
    ``"stewart"`` or ``"rotary"``.
``bodies``
    Index = body id.  Body 0 is the ground and never moves; its coordinates are
    {B} (x forward, y right, z down, m).  A moving body's coordinates are in
    its own frame; frame ``k`` gives its pose.  Each body has ``lines``
    (``closed`` true: the renderer joins the last point to the first), planar
    convex ``fills``, point ``markers`` and text ``labels``.
``links``
    Stewart actuators from a point of one body to a point of another, with the
    stroke ``[min_length, max_length]`` measured from the ``from`` end (the
    renderers mark where the stroke starts and ends); rotary: none.
``neutral``
    Ghost outlines in body-0 coordinates (the platform at neutral).
``bounds``, ``target``, ``cameras``
    What is drawn over all frames, the point the orbit cameras look at, and
    the camera presets (``direction`` from target towards the eye, in {B});
    ``pilot`` is given in a body's own frame.
``channels``
    One readout per link (leg length, m) or per axis (angle, rad), with limits.
``frames``
    Typed arrays (:func:`typed`; :func:`decode_typed` inverts): ``t`` (F,),
    ``poses`` (F, M, 12) — for each moving body, row-major R (9) then p (3),
    body frame → {B} —, ``use`` (F, L) fraction of the travel on that side of
    neutral (1 = limit), ``value`` (F, L), optional ``attitude`` (F, 3) and
    ``ghost`` (F, M, 12).

Frames are taken at evenly spaced times (``frame_rate_hz``, first and last
sample time included, at most ``max_frames``); each frame shows the sample
nearest its time, with no interpolation, so every pose drawn is one the run
computed.

This module is in the platform layer: it imports NumPy, the rig description
and kinematics, the rotations and the report's content model only.
"""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

from motionbase.platform.kinematics import inverse_kinematics
from motionbase.platform.rig import StewartRig
from motionbase.report.content import RigMotion, RotaryMotion, VehicleAttitude
from motionbase.rotations import euler_to_matrix

__all__ = [
    "BEYOND_LIMIT_COLOUR",
    "CAMERAS",
    "FRAME",
    "USE_COLOURS",
    "build_scene",
    "decode_typed",
    "frame_indices",
    "frame_times",
    "rotary_frame",
    "rotary_scene_geometry",
    "stewart_frame",
    "stewart_scene_geometry",
    "stroke_use_fraction",
    "typed",
]

FRAME = "B (x forward, y right, z down)"

#: Stroke use (fraction) → colour, green at neutral through yellow to red at the limit; dark red beyond.
#: The scene carries the scale (``use_scale``) so that every renderer colours links alike.
USE_COLOURS = ((0.0, (26, 152, 80)), (0.5, (254, 224, 139)), (0.8, (252, 141, 89)), (1.0, (215, 48, 39)))
BEYOND_LIMIT_COLOUR = (127, 0, 0)

#: Orbit camera presets, {B}: ``direction`` from the target towards the eye; z is down, so "up" is −z.
CAMERAS: dict[str, dict[str, list[float]]] = {
    "iso": {"direction": [1.3, -1.1, -0.85], "up": [0.0, 0.0, -1.0]},
    "front": {"direction": [1.0, 0.0, 0.0], "up": [0.0, 0.0, -1.0]},  # from ahead, looking aft
    "side": {"direction": [0.0, 1.0, 0.0], "up": [0.0, 0.0, -1.0]},  # from the right
    "top": {"direction": [0.0, 0.0, -1.0], "up": [1.0, 0.0, 0.0]},  # from above, forward up the screen
}

BASE_LINE = "#5b6470"
BASE_FILL = "rgba(184,190,198,0.55)"
PLATFORM_LINE = "#1d4f85"
PLATFORM_FILL = "rgba(74,127,181,0.6)"
FORWARD_BAR = "#111111"
HEAD = "#e377c2"
NEUTRAL = "#8a94a0"
LABEL_PUSH = 1.12  # actuator numbers sit this far out from the base centre, relative to their joint

# ----------------------------------------------------------------------------- typed arrays


def typed(array: Any, dtype: str = "f4") -> dict:
    """A typed-array spec ``{"dtype", "shape", "bdata"}``: base64 of the little-endian values, row-major.

    Parameters
    ----------
    array : array_like
    dtype : ``"f4"`` or ``"f8"`` (any NumPy type code without byte order works).

    Examples
    --------
    >>> spec = typed([[1.0, 2.0], [3.0, 4.0]], "f8")
    >>> spec["dtype"], spec["shape"]
    ('f8', [2, 2])
    >>> decode_typed(spec).tolist()
    [[1.0, 2.0], [3.0, 4.0]]
    """
    a = np.ascontiguousarray(np.asarray(array, dtype="<" + dtype))
    return {"dtype": dtype, "shape": list(a.shape), "bdata": base64.b64encode(a.tobytes()).decode("ascii")}


def decode_typed(spec: dict) -> np.ndarray:
    """The array a :func:`typed` spec holds (a read-only view of the decoded bytes)."""
    flat = np.frombuffer(base64.b64decode(spec["bdata"]), dtype="<" + spec["dtype"])
    return flat.reshape(tuple(spec.get("shape", (flat.size,))))


# ----------------------------------------------------------------------------- stroke use


def stroke_use_fraction(lengths: Any, min_length: Any, max_length: Any, neutral_lengths: Any) -> np.ndarray:
    """Per-sample stroke use: the fraction of the travel available on that side of neutral.

    Extension is measured against ``max − neutral`` and retraction against
    ``neutral − min``; the use is the larger, never below 0 (1 = a limit
    reached, above 1 = beyond it).  This is the definition of
    :func:`motionbase.cueing.quality.stroke_use_report` (which reports its peak
    in percent) at every sample; a rotary axis is the same with angles and
    neutral 0 (the angle over the limit on its side).

    Parameters
    ----------
    lengths : (..., L) lengths (or angles).
    min_length, max_length, neutral_lengths : (L,) or scalars, ``min < neutral < max``.

    Returns
    -------
    ndarray, shape (..., L)

    Examples
    --------
    >>> stroke_use_fraction([[1.0, 0.5, 0.25]], 0.0, 2.0, 0.5).tolist()
    [[0.3333333333333333, 0.0, 0.5]]
    """
    x = np.asarray(lengths, dtype=float)
    lo, hi, mid = (np.asarray(v, dtype=float) for v in (min_length, max_length, neutral_lengths))
    if not (np.all(lo < mid) and np.all(mid < hi)):
        raise ValueError("stroke_use_fraction: neutral must lie strictly between the minimum and the maximum")
    extension = (x - mid) / (hi - mid)
    retraction = (mid - x) / (mid - lo)
    return np.maximum(np.maximum(extension, retraction), 0.0)


# ----------------------------------------------------------------------------- frames


def frame_times(
    t: np.ndarray, frame_rate_hz: float = 50.0, max_frames: int = 5000, *, repeat_samples: bool = False
) -> np.ndarray:
    """Evenly spaced frame times from ``t[0]`` to ``t[-1]`` (both included), ~``frame_rate_hz``, ≤ ``max_frames``.

    The spacing is the run's duration over a whole number of intervals, the
    nearest to ``1 / frame_rate_hz`` (or wider when ``max_frames`` caps it, or
    the run has fewer samples than that: never more frames than samples, so the
    frames of an evenly sampled run never repeat a sample).  ``repeat_samples``
    lifts that cap, for a video whose frames must keep time (slow motion shows
    a sample in several frames).

    Examples
    --------
    >>> frame_times(np.linspace(0.0, 1.0, 11), frame_rate_hz=4.0).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"frame_times: t must be a non-empty 1-D series, got shape {t.shape}")
    if frame_rate_hz <= 0 or max_frames < 1:
        raise ValueError("frame_times: frame_rate_hz must be positive and max_frames at least 1")
    duration = float(t[-1] - t[0])
    if duration <= 0 or max_frames == 1:
        return t[:1].copy()
    cap = max_frames if repeat_samples else min(max_frames, t.size)
    n = int(np.clip(round(duration * frame_rate_hz) + 1, 2, cap))
    return np.linspace(t[0], t[-1], n)


def frame_indices(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample of ``t`` (increasing) nearest each of ``times`` (ties to the earlier)."""
    t = np.asarray(t, dtype=float)
    right = np.clip(np.searchsorted(t, times), 1, max(len(t) - 1, 1))
    left = right - 1
    if len(t) == 1:
        return np.zeros(len(times), dtype=int)
    return np.where(np.abs(times - t[left]) <= np.abs(t[right] - times), left, right)


def _transform_rows(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """(…, 12): row-major R (9) then p (3)."""
    rotation = np.asarray(rotation, dtype=float)
    return np.concatenate([rotation.reshape(rotation.shape[:-2] + (9,)), np.asarray(position, dtype=float)], axis=-1)


def _attitude_at(attitude: VehicleAttitude, times: np.ndarray) -> np.ndarray:
    """The vehicle's roll, pitch, yaw (F, 3) at the sample nearest each frame time."""
    k = frame_indices(attitude.t, times)
    return np.stack([np.asarray(a, dtype=float)[k] for a in (attitude.roll, attitude.pitch, attitude.yaw)], axis=1)


def _bounds(points: np.ndarray) -> tuple[list, list]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    return [lo.tolist(), hi.tolist()], ((lo + hi) / 2).tolist()


def _use_scale() -> dict:
    return {
        "stops": [[u, "#{:02x}{:02x}{:02x}".format(*c)] for u, c in USE_COLOURS],
        "beyond": "#{:02x}{:02x}{:02x}".format(*BEYOND_LIMIT_COLOUR),
    }


def _r(a: Any) -> Any:
    """Coordinates as plain lists, rounded to a micrometre (JSON stays short)."""
    return np.round(np.asarray(a, dtype=float), 6).tolist()


# ----------------------------------------------------------------------------- Stewart


def _ring(joints: np.ndarray) -> np.ndarray:
    """Joint indices in order of azimuth about their centre, in their own frame's x-y plane."""
    d = joints[:, :2] - joints[:, :2].mean(axis=0)
    return np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")


def _platform_radius(rig: StewartRig) -> float:
    return float(np.max(np.linalg.norm(rig.platform_joints[:, :2], axis=1)))


def stewart_scene_geometry(rig: StewartRig) -> dict:
    """The static part of a Stewart rig's scene (everything but ``frames``): bodies, links, cameras, channels.

    Body 0 is the base (in {B}), body 1 the platform (in {P}).  ``bounds`` and
    ``target`` cover the rig at neutral; :func:`build_scene` widens them to
    every frame.
    """
    base = np.asarray(rig.base_joints, dtype=float)
    plat = np.asarray(rig.platform_joints, dtype=float)
    head = np.asarray(rig.reference_point, dtype=float)
    base_ring, plat_ring = base[_ring(base)], plat[_ring(plat)]
    radius = _platform_radius(rig)
    centre = base.mean(axis=0)
    # Numbers outside the base joints, radially from the base centre, so a leg never covers its own number.
    label_at = centre + LABEL_PUSH * (base - centre)
    lim = rig.limits
    base_body = {
        "name": "base",
        "moving": False,
        "lines": [{"points": _r(base_ring), "color": BASE_LINE, "width": 3, "closed": True, "dash": False}],
        "fills": [{"points": _r(base_ring), "color": BASE_FILL}],
        "markers": [
            {"point": _r(p), "color": BASE_LINE, "size": 4, "name": f"base joint {j + 1}"} for j, p in enumerate(base)
        ],
        "labels": [{"point": _r(p), "text": str(j + 1)} for j, p in enumerate(label_at)],
    }
    platform_body = {
        "name": "platform",
        "moving": True,
        "lines": [
            {"points": _r(plat_ring), "color": PLATFORM_LINE, "width": 4, "closed": True, "dash": False},
            # The forward bar says which way the pilot faces (platform +x).
            {
                "points": [[0.0, 0.0, 0.0], [0.6 * radius, 0.0, 0.0]],
                "color": FORWARD_BAR,
                "width": 5,
                "closed": False,
                "dash": False,
            },
            # A thin stalk from the platform centre to the head, so that the head marker does not float.
            {"points": [[0.0, 0.0, 0.0], _r(head)], "color": HEAD, "width": 1, "closed": False, "dash": False},
        ],
        "fills": [{"points": _r(plat_ring), "color": PLATFORM_FILL}],
        "markers": [
            *(
                {"point": _r(p), "color": PLATFORM_LINE, "size": 4, "name": f"platform joint {j + 1}"}
                for j, p in enumerate(plat)
            ),
            {"point": _r(head), "color": HEAD, "size": 6, "name": "pilot's head"},
        ],
        "labels": [],
    }
    links = [
        {
            "name": f"actuator {j + 1}",
            "from": [0, _r(base[j])],
            "to": [1, _r(plat[j])],
            "width": 7,
            "stroke": [float(lim.min_length[j]), float(lim.max_length[j])],
            "label": str(j + 1),
        }
        for j in range(6)
    ]
    neutral_ring = rig.neutral_position + plat_ring
    bounds, target = _bounds(np.vstack([base, label_at, rig.neutral_position + plat, rig.neutral_position + head]))
    return {
        "kind": "stewart",
        "units": "m",
        "frame": FRAME,
        "bodies": [base_body, platform_body],
        "links": links,
        "neutral": [{"points": _r(neutral_ring), "color": NEUTRAL, "dash": True, "closed": True, "width": 2}],
        "bounds": bounds,
        "target": target,
        "cameras": {
            **CAMERAS,
            "pilot": {"body": 1, "eye": _r(head), "forward": [1.0, 0.0, 0.0], "up": [0.0, 0.0, -1.0]},
        },
        "channels": [
            {"name": f"actuator {j + 1}", "unit": "m", "limits": [float(lim.min_length[j]), float(lim.max_length[j])]}
            for j in range(6)
        ],
        "use_scale": _use_scale(),
    }


def _stewart_arrays(rig: StewartRig, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, Any]:
    """Poses (N, 1, 12), use (N, 6), lengths (N, 6) and the inverse kinematics of poses (N, 6)."""
    ik = inverse_kinematics(rig, np.atleast_2d(np.asarray(pose, dtype=float)))
    lim = rig.limits
    use = stroke_use_fraction(ik.lengths, lim.min_length, lim.max_length, rig.neutral_lengths)
    return _transform_rows(ik.rotation, ik.position)[:, None, :], use, ik.lengths, ik


def stewart_frame(rig: StewartRig, pose: np.ndarray) -> dict:
    """One frame of a Stewart scene (the live dashboard's state): float32 arrays.

    Parameters
    ----------
    rig : StewartRig
    pose : (6,) x, y, z (m), roll, pitch, yaw (rad), offset from neutral in {B}.

    Returns
    -------
    dict
        ``poses`` (12,) (one moving body: row-major R then p), ``use`` (6,)
        fraction of stroke, ``value`` (6,) leg lengths (m) — the same numbers
        as the row of :func:`build_scene`'s frames for that pose.
    """
    poses, use, lengths, _ = _stewart_arrays(rig, pose)
    return {
        "poses": poses[0].astype("<f4").ravel(),
        "use": use[0].astype("<f4"),
        "value": lengths[0].astype("<f4"),
    }


def _stewart_scene(motion: RigMotion, times: np.ndarray, idx: np.ndarray) -> dict:
    rig = motion.rig
    scene = stewart_scene_geometry(rig)
    poses, use, lengths, ik = _stewart_arrays(rig, np.asarray(motion.pose, dtype=float)[idx])
    joints = ik.position[:, None, :] + ik.arms  # (F, 6, 3) platform joints in {B}
    head = ik.position + ik.rotation @ np.asarray(rig.reference_point, dtype=float)
    lo, hi = np.asarray(scene["bounds"][0]), np.asarray(scene["bounds"][1])
    scene["bounds"], scene["target"] = _bounds(np.vstack([lo, hi, joints.reshape(-1, 3), head, ik.position]))
    scene["frames"] = {
        "t": typed(times, "f8"),
        "poses": typed(poses, "f4"),
        "use": typed(use, "f4"),
        "value": typed(lengths, "f4"),
    }
    return scene


# ----------------------------------------------------------------------------- the scene


def build_scene(
    motion: RigMotion | RotaryMotion,
    attitude: VehicleAttitude | None = None,
    *,
    frame_rate_hz: float = 50.0,
    max_frames: int = 5000,
    repeat_samples: bool = False,
) -> dict:
    """The SCENE of a run's motion: geometry, cameras, channels and frames (module docstring).

    Parameters
    ----------
    motion : a Stewart rig's poses or the rotary rig's angles over time.
    attitude : the vehicle's attitude, added as ``frames["attitude"]`` at the frame times.
    frame_rate_hz, max_frames, repeat_samples : frame spacing and cap (:func:`frame_times`).

    Returns
    -------
    dict
        Plain JSON (strings, numbers, lists, dicts); arrays as :func:`typed` specs.
    """
    t = np.asarray(motion.t, dtype=float)
    times = frame_times(t, frame_rate_hz, max_frames, repeat_samples=repeat_samples)
    idx = frame_indices(t, times)
    if isinstance(motion, RigMotion):
        scene = _stewart_scene(motion, times, idx)
    elif isinstance(motion, RotaryMotion):
        scene = _rotary_scene(motion, times, idx)
    else:
        raise TypeError(f"build_scene: expected RigMotion or RotaryMotion, got {type(motion).__name__}")
    if attitude is not None:
        scene["frames"]["attitude"] = typed(_attitude_at(attitude, times), "f4")
    return scene


# ----------------------------------------------------------------------------- rotary

#: The rotary rig's drawing, m, about its pivot at the {B} origin (z down); sizes of a seat-and-frame rig.
ROTARY_FLOOR = 1.0  # floor below the pivot
ROTARY_YAW_BEARING = 0.55  # top of the stand's post (the yaw bearing), below the pivot
ROTARY_FORK = 0.62  # half-width of the yaw fork: the pitch trunnions sit at y = ±ROTARY_FORK
ROTARY_RING = 0.78  # half-length of the pitch frame: the roll bearings sit at x = ±ROTARY_RING
ROTARY_HEAD = (0.15, 0.0, -0.35)  # the pilot's head in the body frame
ROTARY_AXES = ("roll", "pitch", "yaw")
FRAME_LINE = "#6b5b95"
BODY_LINE = "#1d4f85"
BODY_FILL = "rgba(74,127,181,0.45)"
ROTOR = "#2f3b4a"
ROTOR_FILL = "rgba(47,59,74,0.12)"


def _circle(centre: tuple[float, float, float], radius: float, plane: str, n: int = 24) -> list:
    """``n`` points of a circle in the x-y (``"xy"``) or x-z (``"xz"``) plane through ``centre``."""
    a = 2 * np.pi * np.arange(n) / n
    c, s = radius * np.cos(a), radius * np.sin(a)
    zero = np.zeros(n)
    offsets = np.stack([c, s, zero], axis=1) if plane == "xy" else np.stack([c, zero, s], axis=1)
    return _r(np.asarray(centre, dtype=float) + offsets)


def _line(points: Any, color: str, width: float, closed: bool = False, dash: bool = False) -> dict:
    return {"points": _r(points), "color": color, "width": width, "closed": closed, "dash": dash}


def _rotary_bodies() -> list[dict]:
    """Ground stand, yaw fork, pitch frame and the helicopter body, each in its own frame (pivot at the origin)."""
    floor, post, fork, ring = ROTARY_FLOOR, ROTARY_YAW_BEARING, ROTARY_FORK, ROTARY_RING
    plate = [[0.7, -0.7, floor], [0.7, 0.7, floor], [-0.7, 0.7, floor], [-0.7, -0.7, floor]]
    stand = {
        "name": "stand",
        "moving": False,
        "lines": [_line(plate, BASE_LINE, 3, closed=True), _line([[0, 0, floor], [0, 0, post]], BASE_LINE, 6)],
        "fills": [{"points": _r(plate), "color": BASE_FILL}],
        "markers": [{"point": [0.0, 0.0, post], "color": BASE_LINE, "size": 5, "name": "yaw bearing"}],
        "labels": [],
    }
    # The fork turns with yaw on the post and carries the pitch trunnions (pitch axis: y).
    yaw_frame = {
        "name": "yaw frame",
        "moving": True,
        "lines": [
            _line([[0, 0, post], [0, -fork, post], [0, -fork, 0], [0, -fork + 0.05, 0]], FRAME_LINE, 5),
            _line([[0, 0, post], [0, fork, post], [0, fork, 0], [0, fork - 0.05, 0]], FRAME_LINE, 5),
        ],
        "fills": [],
        "markers": [
            {"point": [0.0, -fork, 0.0], "color": FRAME_LINE, "size": 5, "name": "pitch trunnion"},
            {"point": [0.0, fork, 0.0], "color": FRAME_LINE, "size": 5, "name": "pitch trunnion"},
        ],
        "labels": [],
    }
    # The pitch frame: a ring round the body, hung on the trunnions, carrying the roll bearings (roll axis: x).
    pitch_ring = [[ring, -fork + 0.06, 0], [ring, fork - 0.06, 0], [-ring, fork - 0.06, 0], [-ring, -fork + 0.06, 0]]
    pitch_frame = {
        "name": "pitch frame",
        "moving": True,
        "lines": [
            _line(pitch_ring, FRAME_LINE, 4, closed=True),
            _line([[ring, 0, 0], [ring, -fork + 0.06, 0]], FRAME_LINE, 3),
            _line([[ring, 0, 0], [ring, fork - 0.06, 0]], FRAME_LINE, 3),
            _line([[-ring, 0, 0], [-ring, -fork + 0.06, 0]], FRAME_LINE, 3),
            _line([[-ring, 0, 0], [-ring, fork - 0.06, 0]], FRAME_LINE, 3),
        ],
        "fills": [],
        "markers": [
            {"point": [ring, 0.0, 0.0], "color": FRAME_LINE, "size": 5, "name": "roll bearing"},
            {"point": [-ring, 0.0, 0.0], "color": FRAME_LINE, "size": 5, "name": "roll bearing"},
        ],
        "labels": [],
    }
    # The helicopter: side profile and cabin floor, tail boom and fin, main and tail rotor discs, the nose.
    profile = [[0.6, 0, 0.05], [0.5, 0, -0.28], [0.15, 0, -0.45], [-0.35, 0, -0.4], [-0.5, 0, -0.12],
               [-0.4, 0, 0.18], [0.35, 0, 0.2]]  # fmt: skip
    cabin = [[0.45, -0.3, 0.2], [0.45, 0.3, 0.2], [-0.4, 0.3, 0.2], [-0.4, -0.3, 0.2]]
    tail = (-1.35, 0.0, -0.28)
    rotor_hub = (0.0, 0.0, -0.6)
    body = {
        "name": "helicopter",
        "moving": True,
        "lines": [
            _line(profile, BODY_LINE, 4, closed=True),
            _line(cabin, BODY_LINE, 2, closed=True),
            _line([[-0.45, 0, -0.2], list(tail)], BODY_LINE, 4),
            _line([list(tail), [tail[0] - 0.12, 0, tail[2] - 0.22]], BODY_LINE, 3),
            _line([[0, 0, -0.45], list(rotor_hub)], ROTOR, 4),
            _line(_circle(rotor_hub, 0.95, "xy"), ROTOR, 1.5, closed=True),
            _line(_circle((tail[0], 0.06, tail[2]), 0.2, "xz"), ROTOR, 1.5, closed=True),
            _line([[0, 0, 0], list(ROTARY_HEAD)], HEAD, 1),
        ],
        "fills": [
            {"points": _r(profile), "color": BODY_FILL},
            {"points": _r(cabin), "color": BODY_FILL},
            {"points": _circle(rotor_hub, 0.95, "xy"), "color": ROTOR_FILL},
            {"points": _circle((tail[0], 0.06, tail[2]), 0.2, "xz"), "color": ROTOR_FILL},
        ],
        "markers": [
            {"point": [0.6, 0.0, 0.05], "color": "#d62728", "size": 6, "name": "nose"},
            {"point": list(ROTARY_HEAD), "color": HEAD, "size": 6, "name": "pilot's head"},
        ],
        "labels": [],
    }
    return [stand, yaw_frame, pitch_frame, body]


def _rotary_neutral(angle_min: np.ndarray, angle_max: np.ndarray) -> np.ndarray:
    """Each axis' neutral for stroke use: 0 when it lies inside the travel (the rig level), else mid-travel."""
    inside = (angle_min < 0.0) & (angle_max > 0.0)
    return np.where(inside, 0.0, (angle_min + angle_max) / 2)


def _rotary_limits(angle_min: Any, angle_max: Any) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.asarray(angle_min, dtype=float).reshape(3), np.asarray(angle_max, dtype=float).reshape(3)
    if not np.all(lo < hi):
        raise ValueError(f"rotary limits: angle_min {lo.tolist()} must be below angle_max {hi.tolist()} (rad)")
    return lo, hi


def rotary_scene_geometry(angle_min: Any, angle_max: Any) -> dict:
    """The static part of the rotary rig's scene (everything but ``frames``).

    Body 0 is the ground stand, body 1 the yaw frame (turned by ``Rz(yaw)``),
    body 2 the pitch frame (``Rz(yaw) Ry(pitch)``), body 3 the helicopter
    (``Rz(yaw) Ry(pitch) Rx(roll)``, the roll-pitch-yaw sequence of
    :mod:`motionbase.rotations`); all turn about the pivot at the {B} origin.
    ``angle_min``/``angle_max`` (3,) roll, pitch, yaw travel (rad) are the
    channels' limits.  ``bounds`` cover every body at any attitude (a cube
    round the sphere the bodies sweep about the pivot), so that a live view
    fitted to them never clips; :func:`build_scene` narrows them to the frames.
    """
    lo, hi = _rotary_limits(angle_min, angle_max)
    bodies = _rotary_bodies()
    moving_pts = np.array([p for b in bodies[1:] for ln in b["lines"] for p in ln["points"]])
    reach = float(np.max(np.linalg.norm(moving_pts, axis=1)))
    ground = np.array([p for ln in bodies[0]["lines"] for p in ln["points"]])
    bounds, target = _bounds(np.vstack([ground, [[-reach] * 3, [reach] * 3]]))
    return {
        "kind": "rotary",
        "units": "m",
        "frame": FRAME,
        "bodies": bodies,
        "links": [],
        "neutral": [],
        "bounds": bounds,
        "target": target,
        "cameras": {
            **CAMERAS,
            "pilot": {"body": 3, "eye": list(ROTARY_HEAD), "forward": [1.0, 0.0, 0.0], "up": [0.0, 0.0, -1.0]},
        },
        "channels": [
            {"name": name, "unit": "rad", "limits": [float(lo[i]), float(hi[i])]} for i, name in enumerate(ROTARY_AXES)
        ],
        "use_scale": _use_scale(),
    }


def _rotary_poses(angles: np.ndarray) -> np.ndarray:
    """(N, 3, 12) poses of the yaw frame, pitch frame and body for roll, pitch, yaw (N, 3), rad."""
    a = np.asarray(angles, dtype=float).reshape(-1, 3)
    zero = np.zeros(len(a))
    yaw_only = np.stack([zero, zero, a[:, 2]], axis=1)
    pitch_yaw = np.stack([zero, a[:, 1], a[:, 2]], axis=1)
    R = np.stack([euler_to_matrix(x) for x in (yaw_only, pitch_yaw, a)], axis=1)  # (N, 3, 3, 3)
    return _transform_rows(R, np.zeros((len(a), 3, 3)))


def _angle_use(angles: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return stroke_use_fraction(angles, lo, hi, _rotary_neutral(lo, hi))


def rotary_frame(angles: Any, angle_min: Any = None, angle_max: Any = None) -> dict:
    """One frame of the rotary scene (the live dashboard's state): float32 arrays.

    Parameters
    ----------
    angles : (3,) roll, pitch, yaw, rad.
    angle_min, angle_max : (3,) travel limits, rad; with them the frame carries ``use``.

    Returns
    -------
    dict
        ``poses`` (36,) (three moving bodies, row-major R then p each),
        ``value`` (3,) the angles and, with the limits, ``use`` (3,) the angle
        over the limit on its side — as a row of :func:`build_scene`'s frames.
    """
    a = np.asarray(angles, dtype=float).reshape(3)
    out = {"poses": _rotary_poses(a)[0].astype("<f4").ravel(), "value": a.astype("<f4")}
    if angle_min is not None and angle_max is not None:
        lo, hi = _rotary_limits(angle_min, angle_max)
        out["use"] = _angle_use(a, lo, hi).astype("<f4")
    return out


def _rotary_extent(bodies: list[dict], poses: np.ndarray) -> np.ndarray:
    """Corners (2, 3) of the box round every point drawn: the ground's, each moving body's at every pose (F, M, 12)."""
    ground = np.array([p for ln in bodies[0]["lines"] for p in ln["points"]])
    lo, hi = ground.min(axis=0), ground.max(axis=0)
    for m, body in enumerate(bodies[1:]):
        local = np.array([p for ln in body["lines"] for p in ln["points"]] + [mk["point"] for mk in body["markers"]])
        R, p = poses[:, m, :9].reshape(-1, 3, 3), poses[:, m, 9:]
        # R · local + p for every pose at once, as one matrix product: (F·3, 3) @ (3, n) -> (F, 3, n).
        world = (R.reshape(-1, 3) @ local.T).reshape(len(R), 3, -1) + p[:, :, None]
        lo, hi = np.minimum(lo, world.min(axis=(0, 2))), np.maximum(hi, world.max(axis=(0, 2)))
    return np.stack([lo, hi])


def _rotary_scene(motion: RotaryMotion, times: np.ndarray, idx: np.ndarray) -> dict:
    lo, hi = _rotary_limits(motion.angle_min, motion.angle_max)
    scene = rotary_scene_geometry(lo, hi)
    angles = np.asarray(motion.angles, dtype=float)[idx]
    poses = _rotary_poses(angles)
    ghost = None if motion.reference is None else _rotary_poses(np.asarray(motion.reference, dtype=float)[idx])
    scene["bounds"], scene["target"] = _bounds(
        _rotary_extent(scene["bodies"], poses if ghost is None else np.concatenate([poses, ghost]))
    )
    frames = {
        "t": typed(times, "f8"),
        "poses": typed(poses, "f4"),
        "use": typed(_angle_use(angles, lo, hi), "f4"),
        "value": typed(angles, "f4"),
    }
    if ghost is not None:
        frames["ghost"] = typed(ghost, "f4")
    scene["frames"] = frames
    if motion.segments:
        scene["segments"] = [[float(t0), str(name)] for t0, name in motion.segments]
    return scene
