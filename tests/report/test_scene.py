"""The SCENE (motionbase.report.scene): what every renderer draws is the rig's kinematics at the run's samples."""

import json

import numpy as np
import pandas as pd
import pytest
from report_support import manoeuvre

from motionbase.cueing import quality as cq
from motionbase.cueing.pipeline import run_cue, write_cue_run
from motionbase.cueing.washout import load_washout
from motionbase.report.content import RigMotion, RotaryMotion, VehicleAttitude
from motionbase.report.scene import (
    build_scene,
    decode_typed,
    frame_indices,
    frame_times,
    rotary_frame,
    rotary_scene_geometry,
    stewart_frame,
    stewart_scene_geometry,
    stroke_use_fraction,
    typed,
)

POSE = [f"platform_{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw")]
LENGTHS = [f"length_{j}" for j in range(1, 7)]


@pytest.fixture(scope="module")
def table(electric, tmp_path_factory):
    """A washout run's table: poses and the actuator lengths the run computed (its own kinematics)."""
    out = tmp_path_factory.mktemp("cue")
    write_cue_run(run_cue(manoeuvre(), electric, load_washout("paper-000")), out, "parquet", figures=False)
    return pd.read_parquet(out / "cue.parquet")


@pytest.fixture(scope="module")
def motion(electric, table):
    return RigMotion(electric, table["t"].to_numpy(), table[POSE].to_numpy())


@pytest.fixture(scope="module")
def scene(motion):
    return build_scene(motion, frame_rate_hz=25.0)


def _frames(scene):
    return {name: decode_typed(spec) for name, spec in scene["frames"].items()}


def _nearest(t, times):
    return np.abs(t[None, :] - times[:, None]).argmin(axis=1)


def _world(pose_row, point):
    """p_world = R · p_local + p, from one body's 12 numbers (row-major R, then p)."""
    R, p = np.asarray(pose_row[:9], float).reshape(3, 3), np.asarray(pose_row[9:], float)
    return R @ np.asarray(point, float) + p


# ----------------------------------------------------------------------------- typed arrays


def test_typed_round_trip():
    a = np.arange(24, dtype=float).reshape(2, 3, 4) / 7
    for dtype, tol in (("f8", 0.0), ("f4", 1e-6)):
        spec = typed(a, dtype)
        assert spec["shape"] == [2, 3, 4] and spec["dtype"] == dtype
        json.dumps(spec)
        np.testing.assert_allclose(decode_typed(spec), a, rtol=tol, atol=0)


# ----------------------------------------------------------------------------- Stewart


def test_scene_is_plain_json(scene):
    again = json.loads(json.dumps(scene))
    assert again["kind"] == "stewart" and again["units"] == "m"
    assert [b["moving"] for b in again["bodies"]] == [False, True]
    assert set(again["cameras"]) == {"iso", "front", "side", "top", "pilot"}


def test_frame_times_are_even_with_first_and_last(scene, motion):
    t = _frames(scene)["t"]
    assert t[0] == motion.t[0] and t[-1] == motion.t[-1]
    dt = np.diff(t)
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)
    assert dt[0] == pytest.approx(1 / 25.0, rel=0.05)
    # Capped: still first and last, evenly spaced.
    capped = frame_times(motion.t, 50.0, max_frames=7)
    assert len(capped) == 7 and capped[0] == motion.t[0] and capped[-1] == motion.t[-1]
    assert len(frame_times(np.array([3.0]))) == 1


def test_links_have_the_run_s_actuator_lengths(scene, motion, table, electric):
    """Each link, drawn from its base joint to its platform joint moved by the frame's pose, is as long as the run's
    actuator at the nearest sample (the run's own kinematics), and the "value" channel is that length."""
    f = _frames(scene)
    k = _nearest(motion.t, f["t"])
    run_lengths = table[LENGTHS].to_numpy()[k]
    poses = f["poses"].astype(float)
    assert poses.shape == (len(k), 1, 12)
    drawn = np.empty((len(k), 6))
    for j, link in enumerate(scene["links"]):
        body_from, p_from = link["from"]
        body_to, p_to = link["to"]
        assert (body_from, body_to) == (0, 1)
        np.testing.assert_allclose(p_from, electric.base_joints[j], atol=1e-6)
        for i in range(len(k)):
            drawn[i, j] = np.linalg.norm(_world(poses[i, 0], p_to) - np.asarray(p_from))
        assert link["stroke"] == [electric.limits.min_length[j], electric.limits.max_length[j]]
        assert link["label"] == str(j + 1)
    # f4 poses: 1e-6 m on lengths of about a metre
    np.testing.assert_allclose(drawn, run_lengths, atol=1e-6)
    np.testing.assert_allclose(f["value"], run_lengths, atol=1e-6)
    assert np.ptp(run_lengths, axis=0).min() > 1e-3, "the test run must move every leg"


def test_use_is_the_stroke_use_definition(scene, motion, table, electric):
    f = _frames(scene)
    lengths = table[LENGTHS].to_numpy()[_nearest(motion.t, f["t"])]
    lim = electric.limits
    expected = np.array(
        [cq.stroke_use(row[None], lim.min_length, lim.max_length, electric.neutral_lengths) for row in lengths]
    )
    np.testing.assert_allclose(f["use"], expected / 100.0, atol=1e-5)
    assert f["use"].max() > 0.05
    np.testing.assert_allclose(
        stroke_use_fraction(lengths, lim.min_length, lim.max_length, electric.neutral_lengths),
        expected / 100.0,
        atol=1e-12,
    )


def test_live_frame_is_the_scene_row(scene, motion):
    f = _frames(scene)
    k = _nearest(motion.t, f["t"])
    for i in (0, len(k) // 2, len(k) - 1):
        one = stewart_frame(motion.rig, motion.pose[k[i]])
        assert one["poses"].dtype == np.float32 and one["poses"].shape == (12,)
        np.testing.assert_array_equal(one["poses"], f["poses"][i].ravel())
        np.testing.assert_array_equal(one["use"], f["use"][i])
        np.testing.assert_array_equal(one["value"], f["value"][i])


def test_pose_rotation_convention(electric):
    """Yaw 90° turns the platform's forward axis to the right, pitch 90° nose-up to −z (up)."""
    yaw = stewart_frame(electric, [0, 0, 0, 0, 0, np.pi / 2])["poses"].astype(float)
    np.testing.assert_allclose(yaw[:9].reshape(3, 3) @ [1, 0, 0], [0, 1, 0], atol=1e-7)
    np.testing.assert_allclose(yaw[9:], electric.neutral_position, atol=1e-7)
    lift = stewart_frame(electric, [0.1, 0, -0.05, 0, 0.3, 0])["poses"].astype(float)
    np.testing.assert_allclose(lift[9:], electric.neutral_position + [0.1, 0, -0.05], atol=1e-7)
    np.testing.assert_allclose(lift[:9].reshape(3, 3) @ [1, 0, 0], [np.cos(0.3), 0, -np.sin(0.3)], atol=1e-7)


def test_geometry(electric):
    g = stewart_scene_geometry(electric)
    assert "frames" not in g
    base, platform = g["bodies"]
    # Outlines go round the joints by azimuth: a convex polygon, every turn the same way.
    for pts in (np.array(base["lines"][0]["points"]), np.array(platform["lines"][0]["points"])):
        assert len(pts) == 6
        d = np.roll(pts, -1, axis=0) - pts
        turns = np.cross(d, np.roll(d, -1, axis=0))[:, 2]
        assert np.all(turns > 0) or np.all(turns < 0)
    # Actuator numbers sit outside their base joints.
    for j, label in enumerate(base["labels"]):
        assert label["text"] == str(j + 1)
        assert np.linalg.norm(label["point"][:2]) > np.linalg.norm(electric.base_joints[j][:2]) * 1.05
    head = [m for m in platform["markers"] if m["name"] == "pilot's head"]
    assert head and head[0]["point"] == pytest.approx(list(electric.reference_point))
    assert g["cameras"]["pilot"]["eye"] == pytest.approx(list(electric.reference_point))
    np.testing.assert_allclose(
        g["neutral"][0]["points"], np.array(platform["lines"][0]["points"]) + electric.neutral_position
    )
    assert [c["limits"] for c in g["channels"]] == [
        [lo, hi] for lo, hi in zip(electric.limits.min_length, electric.limits.max_length)
    ]


def test_bounds_contain_everything_drawn(scene):
    f = _frames(scene)
    lo, hi = np.array(scene["bounds"][0]), np.array(scene["bounds"][1])
    np.testing.assert_allclose(scene["target"], (lo + hi) / 2)
    points = [p for n in scene["neutral"] for p in n["points"]]
    for b, body in enumerate(scene["bodies"]):
        local = [p for ln in body["lines"] for p in ln["points"]] + [m["point"] for m in body["markers"]]
        if body["moving"]:
            m = sum(bb["moving"] for bb in scene["bodies"][:b])
            points += [_world(row, p) for row in f["poses"][:, m].astype(float) for p in local]
        else:
            points += local
    points = np.array(points)
    assert np.all(points >= lo - 1e-6) and np.all(points <= hi + 1e-6)


def test_attitude_at_the_frame_times(motion):
    t = np.linspace(motion.t[0], motion.t[-1], 333)
    att = VehicleAttitude(t, np.sin(t), 0.5 * np.cos(t), 0.1 * t)
    scene = build_scene(motion, att, frame_rate_hz=10.0)
    f = _frames(scene)
    k = _nearest(t, f["t"])
    np.testing.assert_allclose(f["attitude"], np.stack([np.sin(t), 0.5 * np.cos(t), 0.1 * t], axis=1)[k], atol=1e-6)


# ----------------------------------------------------------------------------- rotary

LIMITS = np.radians([[-45.0, -30.0, -40.0], [45.0, 35.0, 50.0]])


def _rotary_motion():
    t = np.linspace(0.0, 6.0, 601)
    angles = np.stack([0.6 * np.sin(t), 0.4 * np.sin(1.3 * t), -0.7 * np.sin(0.5 * t)], axis=1)
    reference = np.clip(1.2 * angles, LIMITS[0], LIMITS[1])
    return RotaryMotion(t, angles, LIMITS[0], LIMITS[1], reference, ((0.0, "steps"), (3.0, "sine")))


def test_rotary_body_rotations_follow_the_gimbal_order():
    """Yaw turns everything about the vertical, pitch the pitch frame and body, roll the body alone."""
    yaw = rotary_frame([0.0, 0.0, np.pi / 2])["poses"].astype(float).reshape(3, 12)
    for body in range(3):
        np.testing.assert_allclose(yaw[body, :9].reshape(3, 3) @ [1, 0, 0], [0, 1, 0], atol=1e-7)
        np.testing.assert_allclose(yaw[body, 9:], 0.0)
    pitch = rotary_frame([0.0, np.pi / 2, 0.0])["poses"].astype(float).reshape(3, 12)
    np.testing.assert_allclose(pitch[0, :9].reshape(3, 3), np.eye(3), atol=1e-7)  # the yaw fork does not pitch
    for body in (1, 2):  # nose up: forward turns to −z (up)
        np.testing.assert_allclose(pitch[body, :9].reshape(3, 3) @ [1, 0, 0], [0, 0, -1], atol=1e-7)
    roll = rotary_frame([np.pi / 2, 0.0, 0.0])["poses"].astype(float).reshape(3, 12)
    np.testing.assert_allclose(roll[1, :9].reshape(3, 3), np.eye(3), atol=1e-7)
    np.testing.assert_allclose(roll[2, :9].reshape(3, 3) @ [0, 1, 0], [0, 0, 1], atol=1e-7)  # right wing down
    # Combined: the body's rotation is the roll-pitch-yaw matrix, built here from the elementary rotations.
    r, p, y = 0.3, -0.2, 0.7

    def rz(a):
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    def ry(a):
        return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])

    def rx(a):
        return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])

    both = rotary_frame([r, p, y])["poses"].astype(float).reshape(3, 12)
    np.testing.assert_allclose(both[0, :9].reshape(3, 3), rz(y), atol=1e-7)
    np.testing.assert_allclose(both[1, :9].reshape(3, 3), rz(y) @ ry(p), atol=1e-7)
    np.testing.assert_allclose(both[2, :9].reshape(3, 3), rz(y) @ ry(p) @ rx(r), atol=1e-7)


def test_rotary_scene_frames():
    motion = _rotary_motion()
    scene = json.loads(json.dumps(build_scene(motion, frame_rate_hz=20.0)))
    assert scene["kind"] == "rotary" and scene["links"] == []
    assert [b["moving"] for b in scene["bodies"]] == [False, True, True, True]
    assert [c["name"] for c in scene["channels"]] == ["roll", "pitch", "yaw"]
    assert [c["unit"] for c in scene["channels"]] == ["rad"] * 3
    np.testing.assert_allclose([c["limits"] for c in scene["channels"]], LIMITS.T)
    assert scene["segments"] == [[0.0, "steps"], [3.0, "sine"]]
    assert scene["cameras"]["pilot"]["body"] == 3
    f = _frames(scene)
    assert f["t"][0] == 0.0 and f["t"][-1] == 6.0 and len(f["t"]) == 121
    k = _nearest(motion.t, f["t"])
    angles = motion.angles[k]
    np.testing.assert_allclose(f["value"], angles, atol=1e-6)
    # use: the angle over the limit on its side
    expected = np.where(angles >= 0, angles / LIMITS[1], angles / LIMITS[0])
    np.testing.assert_allclose(f["use"], expected, atol=1e-6)
    assert f["poses"].shape == f["ghost"].shape == (len(k), 3, 12)
    for i in (0, 50, len(k) - 1):
        np.testing.assert_array_equal(f["poses"][i].ravel(), rotary_frame(angles[i])["poses"])
        np.testing.assert_array_equal(f["ghost"][i].ravel(), rotary_frame(motion.reference[k[i]])["poses"])
        np.testing.assert_array_equal(f["use"][i], rotary_frame(angles[i], *LIMITS)["use"])
    # The scene's bounds hold every point drawn in every frame, measured and ghost.
    _assert_inside(scene, [*f["poses"].astype(float), *f["ghost"].astype(float)])
    # The static geometry's bounds (the live view's) hold every body at any attitude.
    rng = np.random.default_rng(3)
    attitudes = rng.uniform(-np.pi, np.pi, size=(50, 3))
    _assert_inside(
        rotary_scene_geometry(*LIMITS), [rotary_frame(a)["poses"].astype(float).reshape(3, 12) for a in attitudes]
    )
    lo, hi = np.array(scene["bounds"][0]), np.array(scene["bounds"][1])
    np.testing.assert_allclose(scene["target"], (lo + hi) / 2)


def _assert_inside(scene, frames):
    lo, hi = np.array(scene["bounds"][0]), np.array(scene["bounds"][1])
    for poses in frames:
        for b, body in enumerate(scene["bodies"]):
            local = [p for ln in body["lines"] for p in ln["points"]] + [m["point"] for m in body["markers"]]
            pts = np.array(local if b == 0 else [_world(poses[b - 1], p) for p in local])
            assert np.all(pts >= lo - 1e-5) and np.all(pts <= hi + 1e-5)


def test_rotary_geometry_is_static():
    g = rotary_scene_geometry(*LIMITS)
    assert "frames" not in g
    helicopter = g["bodies"][3]
    assert {m["name"] for m in helicopter["markers"]} >= {"nose", "pilot's head"}
    rotors = [ln for ln in helicopter["lines"] if len(ln["points"]) == 24]
    assert len(rotors) == 2 and all(ln["closed"] for ln in rotors)
    with pytest.raises(ValueError):
        rotary_scene_geometry([0.1, 0, 0], [0.0, 1, 1])


def test_frames_never_outnumber_samples_unless_a_video_must_keep_time():
    t = np.linspace(0.0, 1.0, 11)  # 10 Hz
    assert len(frame_times(t, frame_rate_hz=100.0)) == 11  # the page: every sample once
    slow = frame_times(t, frame_rate_hz=100.0, repeat_samples=True)  # a video at 10x slow motion
    assert len(slow) == 101 and np.allclose(np.diff(slow), 0.01)
    assert np.array_equal(np.unique(frame_indices(t, slow)), np.arange(11))
