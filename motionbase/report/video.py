"""The rig animation as a video file: ``motionbase report RUN_DIR --video out.mp4|out.gif``.

:func:`write_video` reads a run (:func:`motionbase.report.build.report_content`),
builds its SCENE (:func:`motionbase.report.scene.build_scene`, the description
the report page and the live dashboard draw too) with one frame per video frame,
and renders it off-screen with matplotlib; :func:`render_scene_video` does the
rendering of any scene.

What is drawn, and how
----------------------
:class:`motionbase.report.video_render.SceneRenderer` draws what the report
page draws, with the page's camera presets and lenses: the rig coloured by
stroke use with its stroke ends marked, the actuator numbers, a floor grid, the
time, an axis triad, stroke-use bars and, with the vehicle's attitude, an
artificial horizon.  One figure is built per video and its artists are moved
in place each frame; what never moves is drawn once (blitting).  Each frame's
RGBA pixels go straight to the writer, and the render rate is measured
(:attr:`VideoResult.render_fps`).

Why these writers
-----------------
``.mp4`` is written by matplotlib's :class:`~matplotlib.animation.FFMpegWriter`
as H.264 in ``yuv420p``: of matplotlib's writers only ffmpeg makes the H.264 MP4
that every player, browser and slide program opens (``yuv420p`` is what
QuickTime, Firefox and Safari need, and it needs an even width and height).
ffmpeg is taken from the ``PATH``, else from the ``imageio-ffmpeg`` package, a
dependency of motionbase that ships a static ffmpeg, so ``pip install`` is
enough.  ``.gif`` is written by :class:`~matplotlib.animation.PillowWriter`:
Pillow (already a matplotlib dependency) writes GIF with no external program.
A GIF holds every frame in memory until it is written (one byte per pixel
here) and plays at most 50 frames/s in browsers; long or large animations are
better as MP4.

Files are written atomically (:func:`motionbase.io.write_atomic`): a failure, or
Ctrl-C, leaves no partial file under any name, and an existing file is replaced
only when asked (``force``).

This module is at the top layer: it imports the report's build, scene and renderer.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.animation import FFMpegWriter, PillowWriter
from PIL import Image

from motionbase.errors import ConfigError, DataError
from motionbase.io import write_atomic
from motionbase.report.build import report_content
from motionbase.report.content import RigArgument, RigMotion
from motionbase.report.scene import build_scene
from motionbase.report.video_render import DPI, SceneRenderer

__all__ = [
    "CAMERA_NAMES",
    "FPS_RANGE",
    "SIZE_RANGE",
    "SPEED_RANGE",
    "VideoResult",
    "parse_size",
    "render_scene_video",
    "video_frame_count",
    "write_video",
]

#: Video formats by file suffix, and the matplotlib writer of each (module docstring).
WRITERS = {".mp4": "ffmpeg", ".gif": "pillow"}
CAMERA_NAMES = ("iso", "front", "side", "top", "pilot")
FPS_RANGE = (1, 120)
GIF_MAX_FPS = 50  # browsers play a GIF delay under 2 cs as 10 cs: faster GIFs play slower
SPEED_RANGE = (0.05, 100.0)
SIZE_RANGE = (160, 3840)
MAGNIFY_RANGE = (0.1, 100.0)
MAX_FRAMES = 360_000  # 4 h at 25 frames/s; beyond that, raise --speed
GIF_MAX_BYTES = 1.5e9  # frames x pixels a GIF holds in memory before it is written

Progress = Callable[[int, int], object]


@dataclass(frozen=True)
class VideoResult:
    """What :func:`render_scene_video` wrote, and how fast it drew."""

    path: Path
    frames: int
    width: int
    height: int
    fps: float
    render_s: float  # wall time drawing and encoding the frames
    size_bytes: int

    @property
    def duration_s(self) -> float:
        """How long the video plays."""
        return self.frames / self.fps

    @property
    def render_fps(self) -> float:
        """Frames drawn and encoded per second of wall time."""
        return self.frames / max(self.render_s, 1e-9)


# ----------------------------------------------------------------------------- options


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` → ``(1280, 720)``; width and height even, within :data:`SIZE_RANGE`.

    Raises
    ------
    ConfigError
        Not ``WIDTHxHEIGHT`` or out of range (names ``size``).

    Examples
    --------
    >>> parse_size("640x360")
    (640, 360)
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if m is None:
        raise ConfigError(_size_message(text))
    return check_size((int(m.group(1)), int(m.group(2))))


def _size_message(got: object) -> str:
    lo, hi = SIZE_RANGE
    return f"size: expected WIDTHxHEIGHT with even numbers from {lo} to {hi}, got {got}"


def check_size(size: tuple[int, int]) -> tuple[int, int]:
    """The size, if both numbers are even and in :data:`SIZE_RANGE` (H.264 in yuv420p needs even sizes)."""
    lo, hi = SIZE_RANGE
    w, h = size
    if not all(isinstance(v, int) and lo <= v <= hi and v % 2 == 0 for v in (w, h)):
        raise ConfigError(_size_message(f"{w}x{h}"))
    return int(w), int(h)


def _check_range(name: str, value: float, bounds: tuple[float, float], unit: str = "") -> float:
    lo, hi = bounds
    if not (np.isfinite(value) and lo <= value <= hi):
        raise ConfigError(f"{name}: must be from {lo:g} to {hi:g}{unit}, got {value:g}")
    return float(value)


def _check_target(video: str | Path, force: bool) -> Path:
    """The output path: a known suffix, an existing directory, no file there unless ``force``."""
    path = Path(video)
    if path.suffix.lower() not in WRITERS:
        raise ConfigError(f"video: {path.name}: expected a .mp4 or .gif file name, got suffix {path.suffix!r}")
    if path.is_dir():
        raise ConfigError(f"video: {path} is a directory")
    if not path.parent.is_dir():
        raise ConfigError(f"video: no such directory {str(path.parent)!r}")
    if path.exists() and not force:
        raise ConfigError(f"video: {path} exists; pass `force` to replace it")
    return path


def _check_options(
    video: str | Path, force: bool, fps: float, size: tuple[int, int], magnify: float
) -> tuple[Path, float, tuple[int, int], float]:
    """The checked output path, fps (a GIF's at most :data:`GIF_MAX_FPS`), size and magnification."""
    path = _check_target(video, force)
    top = GIF_MAX_FPS if path.suffix.lower() == ".gif" else FPS_RANGE[1]
    fps = _check_range("fps", fps, (FPS_RANGE[0], top), " frames/s" + (" for a GIF" if top == GIF_MAX_FPS else ""))
    return path, fps, check_size(size), _check_range("magnify", magnify, MAGNIFY_RANGE)


def video_frame_count(duration_s: float, fps: float, speed: float) -> int:
    """Frames of a video that plays ``duration_s`` of run at ``speed`` × real time at ``fps`` (ends included)."""
    return int(round(max(duration_s, 0.0) * fps / speed)) + 1


# ----------------------------------------------------------------------------- writers


def ffmpeg_executable() -> str:
    """ffmpeg from the ``PATH``, else the static binary of the ``imageio-ffmpeg`` package.

    Raises
    ------
    ConfigError
        Neither is there (names ``video``).
    """
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg

        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError):
        raise ConfigError(
            "video: no ffmpeg for MP4: install ffmpeg or the imageio-ffmpeg package, or write a .gif"
        ) from None


class _Mp4Writer(FFMpegWriter):
    """matplotlib's ffmpeg pipe writer, fed the renderer's blitted frame instead of a full ``savefig``."""

    def __init__(self, renderer: SceneRenderer, **kwargs: Any):
        super().__init__(**kwargs)
        self.renderer = renderer
        self.frame = 0

    def grab_frame(self, **savefig_kwargs: Any) -> None:
        self._proc.stdin.write(self.renderer.render(self.frame))  # type: ignore[attr-defined]  # raw RGBA, the writer's frame format
        self.frame += 1


class _GifWriter(PillowWriter):
    """matplotlib's Pillow writer, fed the renderer's blitted frame, holding each as a palette image.

    A palette image is a third of RGB's memory (one byte per pixel); the fast
    octree quantizer is five times quicker than median cut here, with the same
    look for these flat colours.  The frame delays are whole centiseconds (the
    GIF format's unit) chosen so that their running sum tracks ``k / fps``: the
    GIF plays at ``fps`` on average even when 100 / fps is not a whole number.
    """

    def __init__(self, renderer: SceneRenderer, **kwargs: Any):
        super().__init__(**kwargs)
        self.renderer = renderer
        self.images: list[Image.Image] = []

    def grab_frame(self, **savefig_kwargs: Any) -> None:
        pixels = self.renderer.render(len(self.images))
        rgb = Image.frombuffer("RGBA", self.frame_size, bytes(pixels), "raw", "RGBA", 0, 1).convert("RGB")
        self.images.append(rgb.quantize(256, method=Image.Quantize.FASTOCTREE))

    def finish(self) -> None:
        n = len(self.images)
        ends = np.round(np.arange(n + 1) * 100.0 / self.fps) * 10  # ms, on the centisecond grid
        durations = np.diff(ends).astype(int).tolist()
        self.images[0].save(
            self.outfile, format="GIF", save_all=True, append_images=self.images[1:], duration=durations, loop=0
        )
        self.images = []


def _writer(renderer: SceneRenderer, suffix: str, fps: float) -> tuple[Any, dict]:
    """The writer for a suffix, and the rc settings it runs under."""
    if suffix == ".gif":
        return _GifWriter(renderer, fps=fps), {}
    # -f mp4: the temporary file's name does not end in .mp4; faststart: players start before the whole download.
    extra = ["-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4"]
    writer = _Mp4Writer(renderer, fps=fps, codec="h264", extra_args=extra)
    return writer, {"animation.ffmpeg_path": ffmpeg_executable()}


def _stop(writer: Any) -> str:
    """Stop a writer that will not finish, at once; return what ffmpeg said on stderr (if it ran).

    matplotlib's ``saving()`` context calls ``finish()`` even on an error,
    which waits for ffmpeg to encode and close a partial movie; after a failure
    or Ctrl-C the partial file is deleted anyway, so there is nothing to wait for.
    """
    said = b""
    proc = getattr(writer, "_proc", None)  # FFMpegWriter's pipe to ffmpeg (set by setup)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        try:
            said = proc.communicate()[1] or b""
        except (OSError, ValueError):  # pipes already closed
            pass
    if isinstance(writer, _GifWriter):
        writer.images = []
    return said.decode(errors="replace") if isinstance(said, bytes) else str(said)


def _ffmpeg_failure(stderr: str | bytes | None) -> ConfigError:
    """A one-line error from ffmpeg's exit (its last stderr line says why)."""
    text = stderr.decode(errors="replace") if isinstance(stderr, bytes) else (stderr or "")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return ConfigError("video: ffmpeg failed" + (f": {lines[-1]}" if lines else ""))


def _encode(renderer: SceneRenderer, tmp: Path, suffix: str, fps: float, progress: Progress | None) -> None:
    """Draw every frame into the writer for ``suffix``, writing ``tmp``."""
    writer, rc = _writer(renderer, suffix, fps)
    n = renderer.frame_count
    with mpl.rc_context(rc):
        writer.setup(renderer.fig, str(tmp), dpi=DPI)
        try:
            for k in range(n):
                writer.grab_frame()  # draws frame k
                if progress is not None:
                    progress(k + 1, n)
        except BrokenPipeError:  # ffmpeg stopped reading: what it said is why
            raise _ffmpeg_failure(_stop(writer)) from None
        except BaseException:
            _stop(writer)
            raise
        try:
            writer.finish()
        except subprocess.CalledProcessError as err:
            raise _ffmpeg_failure(err.stderr) from None


# ----------------------------------------------------------------------------- the entry points


def render_scene_video(
    scene: dict,
    video: str | Path,
    *,
    fps: float = 25.0,
    size: tuple[int, int] = (1280, 720),
    camera: str = "iso",
    magnify: float = 1.0,
    force: bool = False,
    progress: Progress | None = None,
) -> VideoResult:
    """Render every frame of ``scene`` into ``video`` (``.mp4`` or ``.gif``), one frame per scene frame, at ``fps``.

    Parameters
    ----------
    scene : a SCENE with ``frames`` (:func:`motionbase.report.scene.build_scene`).
    video : the output file; its suffix picks the writer (module docstring).
    fps : frames per second of the video.
    size : (width, height) in px, even, within :data:`SIZE_RANGE`.
    camera : a camera preset of the scene (:data:`CAMERA_NAMES`).
    magnify : motion magnification about neutral (1 = true motion).
    force : replace an existing file.
    progress : called as ``progress(frames_done, frames_total)`` after each frame; an exception
        it raises (e.g. ``KeyboardInterrupt``) stops the render and leaves no file.

    Raises
    ------
    ConfigError
        A bad option, an existing file without ``force``, no ffmpeg for MP4, or the writer failed
        (names ``video`` or the option).
    """
    path, fps, size, magnify = _check_options(video, force, fps, size, magnify)
    suffix = path.suffix.lower()
    renderer = SceneRenderer(scene, size, camera, magnify)
    if suffix == ".gif" and renderer.frame_count * size[0] * size[1] > GIF_MAX_BYTES:
        raise ConfigError(
            f"video: a GIF of {renderer.frame_count} frames at {size[0]}x{size[1]} would hold "
            f"{renderer.frame_count * size[0] * size[1] / 1e9:.1f} GB in memory; write an .mp4, "
            "or lower `size` or `fps`, or raise `speed`"
        )
    started = time.perf_counter()
    write_atomic(path, lambda tmp: _encode(renderer, tmp, suffix, fps, progress), parameter="video")
    elapsed = time.perf_counter() - started
    return VideoResult(path, renderer.frame_count, size[0], size[1], fps, elapsed, path.stat().st_size)


def write_video(
    run_dir: str | Path,
    video: str | Path,
    *,
    rig: RigArgument = None,
    speed: float = 1.0,
    fps: float = 25.0,
    size: tuple[int, int] = (1280, 720),
    camera: str = "iso",
    magnify: float = 1.0,
    force: bool = False,
    progress: Progress | None = None,
) -> VideoResult:
    """Render a run's rig animation to ``video``, playing at ``speed`` × real time at ``fps``.

    The scene gets one frame every ``speed / fps`` s of the run (first and last
    sample included, each the nearest sample), so the video lasts the run's
    duration over ``speed``.  Other parameters as :func:`render_scene_video`.

    Raises
    ------
    ConfigError
        A bad option (checked before the run is read), or as :func:`render_scene_video`.
    DataError
        Not a run directory, or a run with no rig motion to animate (names ``video``).
    """
    path, fps, size, magnify = _check_options(video, force, fps, size, magnify)
    speed = _check_range("speed", speed, SPEED_RANGE, "x real time")
    if camera not in CAMERA_NAMES:
        raise ConfigError(f"camera: expected one of {', '.join(CAMERA_NAMES)}, got {camera!r}")
    content = report_content(run_dir, rig)
    if content.motion is None:
        raise DataError(f"video: run {run_dir} has no rig motion to animate")
    t = np.asarray(content.motion.t, dtype=float)
    frames = video_frame_count(float(t[-1] - t[0]) if t.size else 0.0, fps, speed)
    if frames > MAX_FRAMES:
        raise ConfigError(f"speed: {frames} frames is more than {MAX_FRAMES}; raise `speed` or lower `fps`")
    # Slow motion repeats samples: every video frame keeps time, whatever the run's sample rate.
    scene = build_scene(
        content.motion, content.attitude, frame_rate_hz=fps / speed, max_frames=frames + 1, repeat_samples=True
    )
    if isinstance(content.motion, RigMotion) and "neutral_pose" not in scene:
        # Magnify about the rig's neutral (not the first frame, which need not be neutral).
        scene["neutral_pose"] = [[*np.eye(3).ravel(), *np.asarray(content.motion.rig.neutral_position, dtype=float)]]
    return render_scene_video(
        scene, path, fps=fps, size=size, camera=camera, magnify=magnify, force=force, progress=progress
    )
