"""Long-log benchmark: ``motionbase cue`` on 10⁶- and 10⁷-row Parquet logs, rows/s and peak RSS.

Run: ``python benchmarks/long_log.py [--sizes 1e6,1e7] [--keep DIR] [--cueing classical:paper-000]``

Writes flight-like logs at 1 kHz (13 columns: t, specific force, body rates, their derivatives and the
attitude; generated and written in chunks of 10⁵ rows, so making a 10⁷-row file needs no GBs) into a
temporary directory, then runs ``python -m motionbase.cli cue --vehicle LOG --out DIR --no-report`` as a
subprocess under ``/usr/bin/time -v`` (or, without it, ``resource.getrusage(RUSAGE_CHILDREN)``) and prints,
per size, the wall time, rows/s and peak RSS; then the same with ``--duration 60`` (only the first minute
is needed). Floors of issue 15: peak RSS <= 1 GB for 10⁷ rows (goal <= 500 MB), and rows/s not below the
figure before streaming (10⁶ rows in 37 s, about 27 000 rows/s, on the review's machine).

``--generate-only`` writes the logs and stops; ``--python-path DIR`` puts DIR first on the subprocess's
``PYTHONPATH`` (to time another copy of the package). It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

RATE_HZ = 1000.0
GENERATE_CHUNK = 100_000
FLOOR_RSS_MB = 1000.0
GOAL_RSS_MB = 500.0
COLUMNS = (
    "t",
    "f_x",
    "f_y",
    "f_z",
    "p",
    "q",
    "r",
    "p_dot",
    "q_dot",
    "r_dot",
    "roll",
    "pitch",
    "yaw",
)


def flight_chunk(start: int, n: int, seed: int = 1) -> dict[str, np.ndarray]:
    """Rows ``start .. start + n`` of a manoeuvring flight: multi-sine rates and forces plus a little noise.

    Every quantity is a sum of sines of the sample index, so any chunk is the same as a slice of the whole
    series; the noise is seeded by the chunk's start (the file is reproducible for a given chunk size).
    """
    i = start + np.arange(n)
    t = i / RATE_HZ
    rng = np.random.default_rng([seed, start])
    noise = 0.05 * rng.standard_normal((n, 3))
    # rates (rad/s) and their exact derivatives: a few slow manoeuvres and a faster buffet
    amp = np.array([[0.10, 0.05, 0.04], [0.02, 0.015, 0.01]])
    omega = np.array([[0.5, 0.8, 0.2], [3.1, 2.3, 1.7]])
    phase = np.array([[0.0, 2.0, 0.5], [1.0, 0.3, 2.2]])
    w = np.zeros((n, 3))
    wd = np.zeros((n, 3))
    for a, o, ph in zip(amp, omega, phase):
        w += a * np.sin(np.outer(t, o) + ph)
        wd += a * o * np.cos(np.outer(t, o) + ph)
    f = np.stack(
        [
            1.5 * np.sin(0.3 * t) + 0.5 * np.sin(2.1 * t),
            1.0 * np.sin(0.45 * t + 1),
            -9.80665 + 0.8 * np.sin(0.7 * t),
        ],
        axis=1,
    )
    f += noise
    att = np.stack(
        [0.3 * np.sin(0.05 * t), 0.1 * np.sin(0.07 * t + 1.0), 0.01 * t + 0.5 * np.sin(0.01 * t)],
        axis=1,
    )
    cols = {"t": t}
    for names, arr in ((COLUMNS[1:4], f), (COLUMNS[4:7], w), (COLUMNS[7:10], wd), (COLUMNS[10:13], att)):
        cols.update({name: arr[:, k] for k, name in enumerate(names)})
    return cols


def write_log(path: Path, rows: int) -> Path:
    """A ``rows``-row Parquet log written chunk by chunk (one row group per chunk)."""
    schema = pa.schema([(name, pa.float64()) for name in COLUMNS])
    with pq.ParquetWriter(path, schema) as writer:
        for start in range(0, rows, GENERATE_CHUNK):
            chunk = flight_chunk(start, min(GENERATE_CHUNK, rows - start))
            writer.write_table(pa.table(chunk, schema=schema))
    return path


def run_cue(log: Path, out: Path, extra: list[str], python_path: str | None, cueing: str) -> dict:
    """One ``motionbase cue`` subprocess: wall time, peak RSS (MB), exit code and the last stderr line."""
    cmd = [sys.executable, "-m", "motionbase.cli", "cue", "--vehicle", str(log), "--out", str(out)]
    cmd += ["--no-report", "--json", "--cueing", cueing, *extra]
    env = dict(os.environ)
    if python_path:
        env["PYTHONPATH"] = python_path + os.pathsep + env.get("PYTHONPATH", "")
    timed = Path("/usr/bin/time").is_file()
    if timed:
        cmd = ["/usr/bin/time", "-v", *cmd]
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    started = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - started
    rss_kb = None
    if timed:
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
        rss_kb = int(m.group(1)) if m else None
    if rss_kb is None:  # RUSAGE_CHILDREN is the largest child so far: right only if this one is the largest
        rss_kb = max(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, before)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not ln.startswith("\t")]
    last = next((ln for ln in reversed(lines) if "Command exited" not in ln), "")
    return {"wall_s": wall, "rss_mb": rss_kb / 1024.0, "rc": proc.returncode, "last": last if proc.returncode else ""}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e6,1e7", help="comma-separated row counts (default 1e6,1e7)")
    ap.add_argument("--cueing", default="classical:paper-000")
    ap.add_argument("--keep", default=None, help="write the logs here and keep them (default: a temp dir)")
    ap.add_argument("--generate-only", action="store_true", help="write the logs and stop")
    ap.add_argument("--python-path", default=None, help="prepend to the subprocess's PYTHONPATH")
    ap.add_argument("--no-duration", action="store_true", help="skip the --duration 60 runs")
    args = ap.parse_args()
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="motionbase-long-log-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        print(f"long-log benchmark: cue {args.cueing}, logs at {RATE_HZ:g} Hz in {work}; load {os.getloadavg()}")
        for rows in sizes:
            log = work / f"rows_{rows:.0e}.parquet".replace("+0", "")
            if not log.is_file():
                started = time.perf_counter()
                write_log(log, rows)
                size_mb = log.stat().st_size / 1e6
                print(f"  wrote {log.name}: {rows} rows, {size_mb:.0f} MB in {time.perf_counter() - started:.1f} s")
            if args.generate_only:
                continue
            for label, extra in (("whole log", []), ("--duration 60", ["--duration", "60"])):
                if extra and args.no_duration:
                    continue
                out = work / f"out_{rows}"
                shutil.rmtree(out, ignore_errors=True)
                r = run_cue(log, out, extra, args.python_path, args.cueing)
                shutil.rmtree(out, ignore_errors=True)
                n = rows if not extra else int(60 * RATE_HZ) + 1
                status = "ok" if r["rc"] == 0 else f"exit {r['rc']}: {r['last']}"
                verdict = ""
                if not extra and rows >= 10_000_000:
                    verdict = "  PASS" if r["rss_mb"] <= FLOOR_RSS_MB else "  FAIL"
                    verdict += f" (floor <= {FLOOR_RSS_MB:.0f} MB, goal <= {GOAL_RSS_MB:.0f} MB)"
                print(
                    f"  {rows:>9} rows, {label:<14}: {r['wall_s']:7.1f} s, {n / r['wall_s']:9.0f} rows/s, "
                    f"peak RSS {r['rss_mb']:7.0f} MB, {status}{verdict}"
                )
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
