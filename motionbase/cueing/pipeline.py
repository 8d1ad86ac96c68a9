"""The motion-cueing pipeline: vehicle motion to actuator strokes (paper 000 §III).

::

    VehicleMotion ─ washout ─→ PlatformMotion ─ inverse kinematics ─→ ActuatorMotion
                                     │                                     └─ limit check
                                     └─ simulator cue at the pilot's head ─ cue quality

:func:`run_cue` does it for a whole series, with any cueing algorithm
(:mod:`motionbase.cueing.algorithm`); :func:`run_cue_streaming` does the same
chunk by chunk for a source of any length (the algorithm's state carried from
chunk to chunk, the table written as it goes, the summary accumulated by
:class:`motionbase.cueing.summary_stream.CueSummaryAccumulator`), with the
same result, sample for sample; the live driver calls the same
:mod:`motionbase.cueing.algorithm` and :mod:`motionbase.platform.kinematics` functions one sample
at a time.  The cue the pilot gets is computed at the rig's reference point
(the pilot's head, given in {P}): the platform's specific force moved there by
the same lever-arm transform that moves the aircraft's from its centre of
mass (:func:`motionbase.vehicle.reference_point.at_reference_point`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from motionbase.cueing import algorithm
from motionbase.cueing import quality as cq
from motionbase.cueing.washout import simulator_cue
from motionbase.errors import ConfigError, DataError
from motionbase.io import SUMMARY_FILE, prepare_out_dir, write_atomic, write_json
from motionbase.motion import PlatformMotion, VehicleMotion, numbered_columns, resample_uniform
from motionbase.platform.kinematics import ActuatorMotion, actuator_motion, elongations
from motionbase.platform.rig import StewartRig
from motionbase.platform.workspace import Violation, check_limits
from motionbase.vehicle.reference_point import at_reference_point

if TYPE_CHECKING:
    from motionbase.vehicle import VehicleInput


@dataclass(frozen=True, eq=False)
class CueRun:
    """Everything one cueing run produced."""

    vehicle: VehicleMotion
    platform: PlatformMotion
    actuators: ActuatorMotion
    cue: VehicleMotion  # what the pilot feels, at the rig's reference point, platform axes
    violations: list[Violation]
    rig: StewartRig
    cueing: Any  # the cueing model (any registered algorithm's description)

    @property
    def washout(self) -> Any:
        """The cueing model (the name from when the classical washout was the only algorithm)."""
        return self.cueing


def run_cue(vehicle: VehicleMotion, rig: StewartRig, cueing: Any, *, trim: bool = True) -> CueRun:
    """Wash out a vehicle motion onto a rig and check the actuators against their limits.

    Parameters
    ----------
    cueing : a cueing model of any registered algorithm (:func:`motionbase.cueing.algorithm.load_cueing`).
    trim : start the filters in the steady state of the first sample, so that a
        run starting in steady flight does not begin with a spurious transient.
    """
    vehicle = resample_uniform(vehicle)  # logs may be jittered; the filters need one sample interval
    cueing = algorithm.for_rig(cueing, rig)  # an algorithm that uses the rig's limits gets this rig's
    return cue_run_from_platform(vehicle, rig, cueing, algorithm.run(cueing, vehicle, trim=trim))


def cue_run_from_platform(vehicle: VehicleMotion, rig: StewartRig, cueing: Any, platform: PlatformMotion) -> CueRun:
    """The rest of :func:`run_cue` once ``cueing`` has moved the platform: IK, the cue at the head, the limits.

    For a caller that runs the algorithm itself (the cueing comparison times it apart); ``vehicle`` is
    the uniformly sampled motion the algorithm ran on.

    Raises
    ------
    DataError
        The cueing produced a non-finite pose.
    """
    actuators = actuator_motion(rig, platform)
    if not np.all(np.isfinite(actuators.lengths)):
        raise DataError("the washout produced a non-finite platform pose; check the vehicle motion for spikes")
    cue = at_reference_point(simulator_cue(platform), rig.reference_point)
    violations = check_limits(rig, actuators.lengths, actuators.velocities, actuators.accelerations, vehicle.t)
    return CueRun(vehicle, platform, actuators, cue, violations, rig, cueing)


#: Columns of ``cue.parquet`` / ``cue.csv``, with units.  One row per sample.
CUE_COLUMNS = {
    "t": "s",
    **{f"vehicle_f_{a}": "m/s², vehicle specific force at the reference point, body axes" for a in "xyz"},
    **{f"vehicle_{a}": "rad/s, vehicle body rate" for a in "pqr"},
    **{f"vehicle_{a}": "rad, vehicle attitude (intrinsic Z-Y-X)" for a in ("roll", "pitch", "yaw")},
    **{f"sim_f_{a}": "m/s², simulator specific force at the pilot's head, platform axes" for a in "xyz"},
    **{f"sim_{a}": "rad/s, simulator angular rate, platform axes" for a in "pqr"},
    **{f"platform_{a}": "m, platform offset from neutral in the base frame (z down)" for a in "xyz"},
    **{f"platform_{a}": "rad, platform attitude (intrinsic Z-Y-X)" for a in ("roll", "pitch", "yaw")},
    **{f"length_{j}": "m, actuator length" for j in range(1, 7)},
    **{f"velocity_{j}": "m/s, actuator velocity" for j in range(1, 7)},
    **{f"acceleration_{j}": "m/s², actuator acceleration" for j in range(1, 7)},
}


def cue_frame(run: CueRun) -> pd.DataFrame:
    """The run as one table, columns :data:`CUE_COLUMNS`."""
    cols: dict[str, np.ndarray] = {"t": run.vehicle.t}
    for i, a in enumerate("xyz"):
        cols[f"vehicle_f_{a}"] = run.vehicle.specific_force[:, i]
    for i, a in enumerate("pqr"):
        cols[f"vehicle_{a}"] = run.vehicle.angular_velocity[:, i]
    for i, a in enumerate(("roll", "pitch", "yaw")):
        cols[f"vehicle_{a}"] = run.vehicle.attitude[:, i]
    for i, a in enumerate("xyz"):
        cols[f"sim_f_{a}"] = run.cue.specific_force[:, i]
    for i, a in enumerate("pqr"):
        cols[f"sim_{a}"] = run.cue.angular_velocity[:, i]
    for i, a in enumerate(("x", "y", "z", "roll", "pitch", "yaw")):
        cols[f"platform_{a}"] = run.platform.pose[:, i]
    cols.update(numbered_columns("length", run.actuators.lengths))
    cols.update(numbered_columns("velocity", run.actuators.velocities))
    cols.update(numbered_columns("acceleration", run.actuators.accelerations))
    return pd.DataFrame(cols)


def cue_summary(run: CueRun, source: str | None = None) -> dict:
    """JSON-ready summary: stroke use, violations, cue quality (raw and perceived), false cues.

    ``"cueing"`` records the algorithm, the model's name and every parameter
    (:func:`motionbase.cueing.algorithm.describe`); a classical washout's name is
    also ``"washout"``, the key summaries had before there was more than one algorithm.

    ``source`` names where the vehicle motion came from (e.g. ``jsbsim:b737-takeoff``).
    """
    lim = run.rig.limits
    quality = cq.cue_quality(run.vehicle, run.cue)
    cueing = algorithm.describe(run.cueing)
    classical = {"washout": run.cueing.name} if cueing["algorithm"] == "classical" else {}  # as before "cueing"
    return {
        "kind": "cue",
        "source": source,
        "rig": run.rig.name,
        **classical,
        "cueing": cueing,
        "duration_s": float(run.vehicle.t[-1] - run.vehicle.t[0]),
        "samples": len(run.vehicle),
        "peak_stroke_use_pct": cq.stroke_use(
            run.actuators.lengths, lim.min_length, lim.max_length, run.rig.neutral_lengths
        ),
        "peak_velocity_use_pct": (100 * np.max(np.abs(run.actuators.velocities), axis=0) / lim.max_velocity).tolist(),
        "peak_acceleration_use_pct": (
            100 * np.max(np.abs(run.actuators.accelerations), axis=0) / lim.max_acceleration
        ).tolist(),
        "peak_elongation_m": np.max(np.abs(elongations(run.rig, run.actuators.lengths)), axis=0).tolist(),
        "within_limits": not run.violations,
        "violations": [v.to_dict() for v in run.violations],
        "cue_quality": quality,
        "false_cues": cq.false_cues(run.vehicle, run.cue),
    }


FORMATS = ("parquet", "csv")


def write_cue_run(
    run: CueRun, out_dir: str | Path, fmt: str = "parquet", figures: bool = True, source: str | None = None
) -> dict:
    """Write ``cue.<fmt>``, ``summary.json`` and the figures; return the summary.

    The run's report is the orchestrator's to build
    (:func:`motionbase.report.build.build_report`, from the directory written
    here; the loader is :mod:`motionbase.cueing.report_content`).
    """
    if fmt not in FORMATS:
        raise ConfigError(f"fmt: must be one of {', '.join(FORMATS)}, got {fmt!r}")
    out = prepare_out_dir(out_dir)
    frame = cue_frame(run)
    table = out / f"cue.{fmt}"
    write_atomic(
        table, lambda p: frame.to_parquet(p, index=False) if fmt == "parquet" else frame.to_csv(p, index=False)
    )
    for other in FORMATS:  # a stale table of the other format would be read instead of this run's
        stale = out / f"cue.{other}"
        if other != fmt and stale.is_file():
            stale.unlink()
    summary = cue_summary(run, source)
    summary["columns"] = CUE_COLUMNS
    write_json(out / SUMMARY_FILE, summary)
    if figures:
        write_cue_figures(run, out)
    return summary


def write_cue_figures(run: CueRun, out: Path) -> list[Path]:
    from motionbase.report import figures as fg

    t = run.vehicle.t
    title = f"{run.rig.name} / {run.cueing.name}"
    written = []
    written += fg.save(
        fg.cue_comparison(
            t,
            run.vehicle.specific_force,
            run.cue.specific_force,
            run.vehicle.angular_velocity,
            run.cue.angular_velocity,
            title=f"vehicle vs simulator — {title}",
        ),
        out / "cue_comparison.png",
    )
    lim = run.rig.limits
    written += fg.save(
        fg.actuator_elongations(
            t,
            run.actuators.lengths,
            run.rig.neutral_lengths,
            lim.min_length,
            lim.max_length,
            title=f"actuator elongations — {title}",
        ),
        out / "actuator_elongations.png",
    )
    written += fg.save(
        fg.platform_pose(t, run.platform.pose, title=f"platform pose — {title}"), out / "platform_pose.png"
    )
    return written


# ----------------------------------------------------------------------------- streaming

#: Samples per chunk of :func:`run_cue_streaming`: large enough that the per-chunk overhead vanishes
#: (as fast as 32 768 or 65 536 on a 10⁶-row log), small enough that a chunk's arrays through IK, the cue and the
#: summary (a few kB a sample) stay near 100 MB.
DEFAULT_CHUNK_ROWS = 16_384


def run_cue_streaming(
    vehicle_input: VehicleInput,
    rig: StewartRig,
    cueing: Any,
    out_dir: str | Path,
    fmt: str = "parquet",
    *,
    source: str | None = None,
    chunk_rows: int = DEFAULT_CHUNK_ROWS,
    figures: bool = True,
    progress: Callable[[float], None] | None = None,
    trim: bool = True,
) -> dict:
    """:func:`run_cue` and :func:`write_cue_run` of a source of any length, in chunks; return the summary.

    The cueing runs chunk after chunk with its state carried over
    (:func:`motionbase.cueing.algorithm.run` with ``return_state``), each chunk
    goes through :func:`cue_run_from_platform` as a whole run would, its rows
    are appended to ``cue.<fmt>`` (a Parquet row group each) and it is added to
    the summary (:class:`~motionbase.cueing.summary_stream.CueSummaryAccumulator`).
    The table equals :func:`cue_frame` of :func:`run_cue` on the whole motion,
    bit for bit; the summary equals :func:`cue_summary` (floats to rounding) plus
    the source's ``warnings`` and ``notes``.  Memory does not grow with the run
    (the figures show it decimated).

    Parameters
    ----------
    vehicle_input : :class:`motionbase.vehicle.VehicleInput`
        From :func:`motionbase.vehicle.open_vehicle`.
    rig, cueing : as :func:`run_cue`.
    out_dir : the run directory (created if needed).
    fmt : ``"parquet"`` or ``"csv"``.
    source : named in the summary (e.g. the ``--vehicle`` given).
    chunk_rows : samples per chunk, at least 2 (a chunk's washout needs its sample interval).
    figures : write the PNG figures.
    progress : called with the fraction of samples done after each chunk.
    trim : as :func:`run_cue`.

    Raises
    ------
    ConfigError
        ``fmt`` or ``chunk_rows`` out of range.
    DataError
        A bad row of the source (when its chunk is read), or a non-finite pose.
    """
    from motionbase.cueing.summary_stream import CueSummaryAccumulator

    if fmt not in FORMATS:
        raise ConfigError(f"fmt: must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if isinstance(chunk_rows, bool) or not isinstance(chunk_rows, (int, np.integer)) or chunk_rows < 2:
        raise ConfigError(f"chunk_rows: must be a whole number of samples >= 2, got {chunk_rows!r}")
    out = prepare_out_dir(out_dir)
    cueing = algorithm.for_rig(cueing, rig)
    summary = CueSummaryAccumulator(
        rig, cueing, source=source, dt=vehicle_input.dt, expected_samples=vehicle_input.n_samples
    )
    total = max(vehicle_input.n_samples, 1)

    def write_table(path: Path) -> None:
        done = 0
        with _TableWriter(path, fmt) as table:
            for run in cue_chunks(vehicle_input, rig, cueing, int(chunk_rows), trim=trim):
                table.write(cue_frame(run))
                summary.add(run)
                done += len(run.vehicle)
                if progress is not None:
                    progress(done / total)

    write_atomic(out / f"cue.{fmt}", write_table)
    _release_unused_memory()  # the chunks' freed memory, before the figures take theirs
    _remove_other_tables(out, fmt)
    result = summary.summary()
    result["warnings"] = list(vehicle_input.warnings)
    result["notes"] = list(vehicle_input.notes)
    result["columns"] = CUE_COLUMNS
    write_json(out / SUMMARY_FILE, result)
    if figures:
        write_cue_figures(summary.figure_run(), out)
    return result


def cue_chunks(
    vehicle_input: VehicleInput, rig: StewartRig, cueing: Any, chunk_rows: int, *, trim: bool = True
) -> Iterator[CueRun]:
    """The :class:`CueRun` of each chunk of ``vehicle_input``, the cueing's state carried from one to the next.

    ``cueing`` must be bound to the rig already (:func:`motionbase.cueing.algorithm.for_rig`).
    Concatenated, the chunks are :func:`run_cue` of the whole motion, sample for sample.  An algorithm
    that previews the series (:func:`motionbase.cueing.algorithm.preview_s`: the MPC in ``preview``
    mode) gets each chunk once the chunks after it cover its preview, and those samples as its
    ``lookahead``, so it sees what the whole run sees; the chunks held meanwhile span the preview only.
    """
    state = None
    ahead_s = algorithm.preview_s(cueing, vehicle_input.dt)
    for vehicle, lookahead in _with_lookahead(_without_single_sample_tail(vehicle_input.chunks(chunk_rows)), ahead_s):
        if state is None:  # the first chunk starts as a whole run does: trimmed on its first sample
            platform, state = algorithm.run(cueing, vehicle, trim=trim, return_state=True, lookahead=lookahead)
        else:
            platform, state = algorithm.run(cueing, vehicle, state, return_state=True, lookahead=lookahead)
        yield cue_run_from_platform(vehicle, rig, cueing, platform)


def _with_lookahead(
    chunks: Iterator[VehicleMotion], ahead_s: float
) -> Iterator[tuple[VehicleMotion, VehicleMotion | None]]:
    """Each chunk with the samples after it that lie within ``ahead_s`` of its end (``None`` if 0)."""
    from motionbase.vehicle.logfile import concat_motion

    if ahead_s <= 0.0:
        for chunk in chunks:
            yield chunk, None
        return
    held: list[VehicleMotion] = []

    def lookahead() -> VehicleMotion | None:
        if len(held) < 2:
            return None
        after = concat_motion(held[1:])
        # Through the first sample at or past the preview's end: the preview interpolates up to it.
        return after.slice(slice(0, int(np.searchsorted(after.t, held[0].t[-1] + ahead_s)) + 1))

    for chunk in chunks:
        held.append(chunk)
        while len(held) > 1 and held[-1].t[-1] >= held[0].t[-1] + ahead_s:
            yield held[0], lookahead()
            held.pop(0)
    while held:  # the end of the series: the rest is all there is to see
        yield held[0], lookahead()
        held.pop(0)


def _without_single_sample_tail(chunks: Iterator[VehicleMotion]) -> Iterator[VehicleMotion]:
    """The chunks, a last one of a single sample joined to the one before (the washout needs two)."""
    from motionbase.vehicle.logfile import concat_motion

    pending = None
    for chunk in chunks:
        if pending is not None and len(chunk) < 2:
            pending = concat_motion([pending, chunk])
            continue
        if pending is not None:
            yield pending
        pending = chunk
    if pending is not None:
        yield pending


class _TableWriter:
    """``cue.parquet`` (a row group per chunk) or ``cue.csv`` (a header, then rows), appended chunk by chunk."""

    def __init__(self, path: Path, fmt: str) -> None:
        self.path, self.fmt = path, fmt
        self.writer: Any = None

    def __enter__(self) -> _TableWriter:
        return self

    def write(self, frame: pd.DataFrame) -> None:
        if self.fmt == "csv":
            if self.writer is None:
                self.writer = open(self.path, "w", newline="", encoding="utf-8")  # noqa: SIM115 (closed on exit)
            frame.to_csv(self.writer, index=False, header=self.writer.tell() == 0)
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(frame, preserve_index=False)
        if self.writer is None:
            # No dictionary encoding: float columns never repeat, and trying it made writing 9x slower.
            self.writer = pq.ParquetWriter(self.path, table.schema, use_dictionary=False)
        self.writer.write_table(table)

    def __exit__(self, *exc: object) -> bool:
        if self.writer is not None:
            self.writer.close()
        return False


def _release_unused_memory() -> None:
    """Return memory freed by the chunks to the system: pyarrow's pool, and glibc's heap where it is glibc."""
    import ctypes
    import gc

    import pyarrow as pa

    gc.collect()
    pa.default_memory_pool().release_unused()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _remove_other_tables(out: Path, fmt: str) -> None:
    """A stale table of the other format would be read instead of this run's."""
    for other in FORMATS:
        stale = out / f"cue.{other}"
        if other != fmt and stale.is_file():
            stale.unlink()
