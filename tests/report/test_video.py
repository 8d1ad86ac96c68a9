"""Video export of the rig animation: frames, timing, cameras, atomic writes, the CLI's options and errors."""

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image, ImageSequence
from report_support import manoeuvre

from motionbase.cueing.pipeline import run_cue, write_cue_run
from motionbase.cueing.washout import load_washout
from motionbase.errors import ConfigError, DataError
from motionbase.io import run_directory
from motionbase.report import content as report_content_module
from motionbase.report.content import ReportContent, RigMotion, RotaryMotion, register_run_kind
from motionbase.report.plotly_figures import USE_COLOURS, use_colour
from motionbase.report.scene import build_scene, typed
from motionbase.report.video import parse_size, render_scene_video, video_frame_count, write_video
from motionbase.report.video_render import SceneRenderer, css_rgba, magnified, orbit_camera

DURATION = 12.0  # s, the test manoeuvre's


@pytest.fixture(scope="module")
def run_dir(electric, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "cue"
    with run_directory(out) as tmp:  # as motionbase cue writes it: with its run.json
        write_cue_run(
            run_cue(manoeuvre(duration=DURATION), electric, load_washout("paper-000")), tmp, "parquet", figures=False
        )
    return out


def frames_of(path):
    with Image.open(path) as im:
        return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)], im.size


def rig_area(frame):
    """The middle of the picture: the rig only (the time is top left, the readouts right, the camera bottom)."""
    h, w = frame.shape[:2]
    return frame[int(0.12 * h) : int(0.9 * h), int(0.2 * w) : int(0.7 * w)].astype(int)


def pixels(renderer, k):
    w, h = renderer.size
    return np.asarray(renderer.render(k)).reshape(h, w, 4)[..., :3].copy()


def pose_motion(rig, poses, rate=25.0):
    poses = np.asarray(poses, dtype=float)
    return RigMotion(rig, np.arange(len(poses)) / rate, poses)


def leftovers(directory, keep=()):
    return sorted(p.name for p in directory.iterdir() if p.name not in keep)


# ----------------------------------------------------------------------------- GIF


def test_gif_frames_size_timing_and_motion(run_dir, tmp_path):
    fps, speed = 10, 2.0
    out = tmp_path / "rig.gif"
    done = []
    result = write_video(run_dir, out, size=(320, 240), fps=fps, speed=speed, progress=lambda k, n: done.append((k, n)))
    expected = video_frame_count(DURATION, fps, speed)
    print(
        f"GIF: {result.frames} frames at 320x240 in {result.render_s:.2f} s ({result.render_fps:.1f} frames/s), "
        f"{result.size_bytes / 1e3:.0f} kB"
    )
    assert expected == 61
    assert abs(result.frames - expected) <= 1
    assert done[-1] == (result.frames, result.frames) and len(done) == result.frames
    frames, size = frames_of(out)
    assert size == (320, 240) and frames[0].shape == (240, 320, 3)
    assert abs(len(frames) - expected) <= 1
    with Image.open(out) as im:
        total_ms = 0
        for f in ImageSequence.Iterator(im):
            total_ms += f.info["duration"]
    # The GIF plays the run at `speed`: frames / fps seconds.
    assert total_ms == pytest.approx(1000 * len(frames) / fps, abs=10)
    # During the pulses (3 s to 9 s of the run: frames 15 to 45) the rig moves between every pair of frames.
    moving = [k for k in range(15, 45) if not np.array_equal(rig_area(frames[k]), rig_area(frames[k + 1]))]
    assert len(moving) == 30
    assert out.parent.joinpath(".rig.gif.partial").exists() is False and leftovers(tmp_path) == ["rig.gif"]


def test_a_known_pitch_differs_from_neutral_and_tilts_the_platform(electric):
    poses = np.zeros((4, 6))
    poses[2:, 4] = np.radians(8.0)  # pitch up 8 degrees
    scene = build_scene(pose_motion(electric, poses), frame_rate_hz=25.0)
    side = SceneRenderer(scene, (640, 480), camera="side")
    neutral, pitched = pixels(side, 0), pixels(side, 3)
    assert np.array_equal(rig_area(neutral), rig_area(pixels(side, 1)))
    assert not np.array_equal(rig_area(neutral), rig_area(pitched))
    # Seen from the right (x to the right of the picture, z down the picture), pitch up raises the front:
    # the platform's forward bar (+x of the platform) tilts up by the pitch angle (nearly: perspective).
    cam = side.fixed_camera
    rot, pos = np.array(decode_pose(scene, 3)[0]), np.array(decode_pose(scene, 3)[1])
    tip = cam.to_pixels(cam.to_camera(rot @ [0.5, 0, 0] + pos))
    root = cam.to_pixels(cam.to_camera(pos))
    assert tip[0] > root[0]  # forward is to the right in the side view
    angle = np.degrees(np.arctan2(tip[1] - root[1], tip[0] - root[0]))
    assert angle == pytest.approx(8.0, abs=1.0)


def decode_pose(scene, k):
    from motionbase.report.scene import decode_typed

    row = np.asarray(decode_typed(scene["frames"]["poses"]), dtype=float)[k, 0]
    return row[:9].reshape(3, 3), row[9:]


def test_camera_presets_follow_the_frame_conventions():
    """{B}: x forward, y right, z down; the presets' directions point from the target to the eye."""
    target, pts = np.zeros(3), np.array([[1.0, 1, 1], [-1, -1, -1]])
    cams = {
        "front": {"direction": [1, 0, 0], "up": [0, 0, -1]},
        "side": {"direction": [0, 1, 0], "up": [0, 0, -1]},
        "top": {"direction": [0, 0, -1], "up": [1, 0, 0]},
    }

    def screen(name, p):
        cam = orbit_camera(cams[name], target, pts, (640, 480))
        return cam.to_pixels(cam.to_camera(np.asarray(p, dtype=float))) - [320, 240]

    # From ahead, looking aft, the rig's right (+y) is on the picture's left, down (+z) is down.
    assert screen("front", [0, 0.5, 0])[0] < 0 and screen("front", [0, 0, 0.5])[1] < 0
    # From the right: forward is right, down is down.
    assert screen("side", [0.5, 0, 0])[0] > 0 and screen("side", [0, 0, 0.5])[1] < 0
    # From above: forward is up the picture, right is right.
    assert screen("top", [0.5, 0, 0])[1] > 0 and screen("top", [0, 0.5, 0])[0] > 0
    # The fitted distance frames every point.
    cam = orbit_camera(cams["front"], target, pts, (640, 480))
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    px = cam.to_pixels(cam.to_camera(corners))
    assert np.all((px >= 0) & (px <= [640, 480]))


def test_magnify_scales_the_offset_from_neutral():
    neutral = np.concatenate([np.eye(3).ravel(), [0, 0, -1.0]])[None, :]
    small = np.concatenate([_rot_x(0.02).ravel(), [0.01, 0, -1.0]])
    out = magnified(small[None, None, :], neutral, 5.0)[0, 0]
    np.testing.assert_allclose(out[:9].reshape(3, 3), _rot_x(0.1), atol=1e-9)
    np.testing.assert_allclose(out[9:], [0.05, 0, -1.0], atol=1e-12)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_magnified_motion_and_pilot_camera_draw_differently(electric):
    poses = np.zeros((3, 6))
    poses[1:, 3] = np.radians(2.0)
    scene = build_scene(pose_motion(electric, poses), frame_rate_hz=25.0)
    scene["neutral_pose"] = [[*np.eye(3).ravel(), *electric.neutral_position]]
    true, five = SceneRenderer(scene, (320, 240)), SceneRenderer(scene, (320, 240), magnify=5.0)
    assert np.array_equal(rig_area(pixels(true, 0)), rig_area(pixels(five, 0)))  # neutral is neutral either way
    assert not np.array_equal(rig_area(pixels(true, 2)), rig_area(pixels(five, 2)))
    pilot = SceneRenderer(scene, (320, 240), camera="pilot")
    iso = pixels(true, 2)
    assert not np.array_equal(pixels(pilot, 2), iso)
    assert not np.array_equal(rig_area(pixels(pilot, 0)), rig_area(pixels(pilot, 2)))  # the view rolls with the body


def test_leg_colours_are_the_reports_stroke_use_scale():
    assert css_rgba(use_colour(0.0))[:3] == pytest.approx(np.array(USE_COLOURS[0][1]) / 255)
    assert css_rgba("rgba(184,190,198,0.55)") == pytest.approx((184 / 255, 190 / 255, 198 / 255, 0.55))
    assert css_rgba("#5b6470") == pytest.approx((0x5B / 255, 0x64 / 255, 0x70 / 255, 1.0))


def test_attitude_inset_follows_the_vehicle(electric):
    from motionbase.report.content import VehicleAttitude

    t = np.arange(3) / 25.0
    scene = build_scene(
        pose_motion(electric, np.zeros((3, 6))),
        VehicleAttitude(t, np.array([0, 0, 0.5]), np.zeros(3), np.zeros(3)),
        frame_rate_hz=25.0,
    )
    r = SceneRenderer(scene, (640, 360))
    a, b, c = pixels(r, 0), pixels(r, 1), pixels(r, 2)
    top_right = (slice(0, 110), slice(460, 640))  # the horizon, above the stroke-use bars
    assert np.array_equal(a[top_right], b[top_right])
    assert not np.array_equal(b[top_right], c[top_right])  # the horizon banks


# ----------------------------------------------------------------------------- rotary


def rotary_scene(n=6):
    """A rotary-rig scene as the contract describes it: three nested moving bodies, no links."""
    ring = [[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)]
    box = [[0.3, 0.2, 0], [0.3, -0.2, 0], [-0.3, -0.2, 0], [-0.3, 0.2, 0]]

    def body(name, pts):
        fills = [{"points": box, "color": "rgba(74,127,181,0.6)"}] if name == "body" else []
        lines = [{"points": pts, "color": "#1d4f85", "width": 3, "closed": True}]
        return {"name": name, "moving": True, "markers": [], "labels": [], "lines": lines, "fills": fills}

    angles = np.zeros((n, 3))
    angles[n // 2 :, 0] = 0.3
    poses = []
    for roll, pitch, yaw in angles:
        rz, ry, rx = (_rot_z(yaw), _rot_y(pitch), _rot_x(roll))
        chain = [rz, rz @ ry, rz @ ry @ rx]
        poses.append([np.concatenate([r.ravel(), [0, 0, -1.0]]) for r in chain])
    poses = np.array(poses)
    return {
        "kind": "rotary",
        "units": "m",
        "frame": "B",
        "bodies": [
            {
                "name": "ground",
                "moving": False,
                "lines": [],
                "fills": [],
                "markers": [],
                "labels": [{"point": [0, 0, 0], "text": "pivot"}],
            },
            body("yaw frame", ring),
            body("pitch frame", [[0.8 * x, 0.8 * y, z] for x, y, z in ring]),
            body("body", box),
        ],
        "links": [],
        "neutral": [],
        "bounds": [[-1, -1, -2], [1, 1, 0]],
        "target": [0, 0, -1],
        "cameras": {
            "iso": {"direction": [1.3, -1.1, -0.85], "up": [0, 0, -1]},
            "pilot": {"body": 3, "eye": [0, 0, -0.3], "forward": [1, 0, 0], "up": [0, 0, -1]},
        },
        "channels": [{"name": a, "unit": "rad", "limits": [-1, 1]} for a in ("roll", "pitch", "yaw")],
        "frames": {
            "t": typed(np.arange(n) / 10.0, "f8"),
            "poses": typed(poses),
            "use": typed(np.abs(angles)),
            "value": typed(angles),
            "ghost": typed(poses),
        },
        "segments": [[0.0, "hold"], [0.3, "roll step"]],
    }


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_rotary_scene_renders_with_the_same_code(tmp_path):
    out = tmp_path / "rotary.gif"
    result = render_scene_video(rotary_scene(), out, fps=10, size=(320, 240))
    frames, size = frames_of(out)
    assert result.frames == len(frames) == 6 and size == (320, 240)
    assert np.array_equal(rig_area(frames[0]), rig_area(frames[1]))
    assert not np.array_equal(rig_area(frames[2]), rig_area(frames[3]))  # the roll step


def test_rotary_run_scene_from_build_scene(tmp_path):
    n = 20
    t = np.arange(n) / 10.0
    angles = np.zeros((n, 3))
    angles[10:, 1] = 0.2
    motion = RotaryMotion(t, angles, np.full(3, -0.5), np.full(3, 0.5), reference=angles)
    try:
        scene = build_scene(motion, frame_rate_hz=10.0)
    except NotImplementedError:
        pytest.skip("the rotary SCENE builder is not in yet")
    assert scene["kind"] == "rotary" and scene["links"] == []
    r = SceneRenderer(scene, (320, 240))
    assert not np.array_equal(rig_area(pixels(r, 0)), rig_area(pixels(r, n - 1)))


# ----------------------------------------------------------------------------- atomic writes, errors


@pytest.mark.parametrize("suffix", [".gif", pytest.param(".mp4", marks=pytest.mark.slow)])
def test_interrupt_leaves_no_file(run_dir, tmp_path, suffix):
    out = tmp_path / f"cut{suffix}"

    def stop(done, total):
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_video(run_dir, out, size=(320, 240), fps=10, progress=stop)
    assert leftovers(tmp_path) == []


def test_writer_failure_is_one_error_and_leaves_no_file(run_dir, tmp_path, monkeypatch):
    """An ffmpeg that fails (here: one on the PATH that reads a little and exits 1) leaves nothing behind."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = bin_dir / "ffmpeg"
    fake.write_text('#!/bin/sh\nhead -c 100000 > /dev/null\necho "boom: encoder failed" >&2\nexit 1\n')
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    with pytest.raises(ConfigError, match=r"^video: ffmpeg failed: boom: encoder failed$"):
        write_video(run_dir, out_dir / "v.mp4", size=(320, 240), fps=10)
    assert leftovers(out_dir) == []


def test_existing_file_needs_force(run_dir, tmp_path):
    out = tmp_path / "v.gif"
    out.write_bytes(b"keep me")
    with pytest.raises(ConfigError, match=r"^video: .*v\.gif exists; pass `force` to replace it$"):
        write_video(run_dir, out, size=(320, 240), fps=2, speed=10)
    assert out.read_bytes() == b"keep me"
    write_video(run_dir, out, size=(320, 240), fps=2, speed=10, force=True)
    assert out.read_bytes()[:6] == b"GIF89a"
    assert leftovers(tmp_path) == ["v.gif"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"video": "x.avi"}, r"^video: x\.avi: expected a \.mp4 or \.gif file name"),
        ({"fps": 0}, r"^fps: must be from 1 to 120 frames/s, got 0$"),
        ({"fps": 121}, r"^fps: must be from 1 to 120"),
        ({"video": "x.gif", "fps": 60}, r"^fps: must be from 1 to 50 frames/s for a GIF, got 60$"),
        ({"speed": 0.01}, r"^speed: must be from 0.05 to 100x real time, got 0.01$"),
        ({"speed": 101}, r"^speed: must be from 0.05 to 100"),
        ({"size": (321, 240)}, r"^size: expected WIDTHxHEIGHT with even numbers from 160 to 3840, got 321x240$"),
        ({"size": (100, 80)}, r"^size: expected WIDTHxHEIGHT"),
        ({"camera": "rear"}, r"^camera: expected one of iso, front, side, top, pilot, got 'rear'$"),
        ({"magnify": 0}, r"^magnify: must be from 0.1 to 100"),
    ],
)
def test_bad_options_fail_before_reading_the_run(tmp_path, kwargs, message):
    options = {"video": tmp_path / "x.mp4", **kwargs}
    if isinstance(options["video"], str):
        options["video"] = tmp_path / options["video"]
    with pytest.raises(ConfigError, match=message):
        write_video(tmp_path / "no-such-run", **options)


def test_parse_size():
    assert parse_size("1280x720") == (1280, 720)
    for bad in ("1280", "1280x", "axb", "1281x720", "4000x720", "-2x4"):
        with pytest.raises(ConfigError, match=rf"^size: expected WIDTHxHEIGHT .*got {re.escape(bad)}$"):
            parse_size(bad)


def test_run_without_motion_is_one_error(tmp_path):
    run = tmp_path / "still"
    run.mkdir()
    (run / "summary.json").write_text('{"kind": "test-still"}')
    register_run_kind("test-still", lambda d, rig: ReportContent("test-still", "still", np.zeros(0), None, (), (), ()))
    try:
        with pytest.raises(DataError, match=r"^video: run .*still has no rig motion to animate$"):
            write_video(run, tmp_path / "v.mp4")
    finally:
        report_content_module.RUN_KINDS.pop("test-still", None)
    assert leftovers(tmp_path) == ["still"]


# ----------------------------------------------------------------------------- the command line


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "motionbase.cli", *args], capture_output=True, text=True, timeout=600, cwd=cwd
    )


@pytest.mark.slow
def test_cli_mp4_plays_back_with_the_right_frames(run_dir, tmp_path):
    import imageio_ffmpeg

    out = tmp_path / "rig.mp4"
    started = time.perf_counter()
    proc = cli("report", str(run_dir), "--video", str(out), "--size", "320x240", "--fps", "10", "--speed", "2")
    assert proc.returncode == 0, proc.stderr
    print(proc.stdout.strip(), f"(command {time.perf_counter() - started:.1f} s)")
    assert re.search(r"wrote .*rig\.mp4: 61 frames, 320x240 at 10 frames/s \(6\.1 s\)", proc.stdout)
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    count = sum(1 for _ in reader)
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p") and meta["size"] == (320, 240)
    assert abs(count - video_frame_count(DURATION, 10, 2.0)) <= 1
    # The ffmpeg binary decodes the whole file without an error.
    dec = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(out), "-f", "null", "-"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert dec.returncode == 0 and dec.stderr == ""
    assert leftovers(tmp_path) == ["rig.mp4"]
    # --force: refused without, replaced with.
    before = out.stat().st_mtime_ns
    proc = cli("report", str(run_dir), "--video", str(out), "--size", "320x240", "--fps", "2", "--speed", "10")
    assert proc.returncode == 2 and proc.stderr == f"error: --video: {out} exists; pass --force to replace it\n"
    assert out.stat().st_mtime_ns == before
    proc = cli(
        "report", str(run_dir), "--video", str(out), "--size", "320x240", "--fps", "2", "--speed", "10", "--force"
    )
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_mtime_ns != before and leftovers(tmp_path) == ["rig.mp4"]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "line"),
    [
        (
            ["--size", "1281x720"],
            "error: --size: expected WIDTHxHEIGHT with even numbers from 160 to 3840, got 1281x720",
        ),
        (["--size", "big"], "error: --size: expected WIDTHxHEIGHT with even numbers from 160 to 3840, got big"),
        (["--fps", "500"], "error: --fps: must be from 1 to 120 frames/s, got 500"),
        (["--speed", "0"], "error: --speed: must be from 0.05 to 100x real time, got 0"),
        (["--camera", "rear"], "error: --camera: expected one of iso, front, side, top, pilot, got 'rear'"),
    ],
)
def test_cli_errors_are_one_line(run_dir, tmp_path, args, line):
    proc = cli("report", str(run_dir), "--video", str(tmp_path / "v.mp4"), *args)
    assert proc.returncode == 2
    assert proc.stderr == line + "\n"
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_cli_ctrl_c_leaves_no_file(run_dir, tmp_path):
    out = tmp_path / "v.mp4"
    args = ["report", str(run_dir), "--video", str(out), "--size", "640x360", "--fps", "50", "--speed", "0.5"]
    proc = subprocess.Popen([sys.executable, "-m", "motionbase.cli", *args], stderr=subprocess.PIPE, text=True)

    def partial():  # write_atomic's temporary: hidden, unique per writer (.v.mp4.PID.HEX.partial)
        return list(tmp_path.glob(".v.mp4.*.partial"))

    deadline = time.monotonic() + 120
    while not partial() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert partial(), "the render did not start"
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err  # the CLI's exit status for an interrupt
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_cli_bad_suffix_is_one_line(run_dir, tmp_path):
    proc = cli("report", str(run_dir), "--video", "out.webm", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr == "error: --video: out.webm: expected a .mp4 or .gif file name, got suffix '.webm'\n"
