"""Flood soak of the live loop: ``motionbase drive`` at 1 kHz under a hostile UDP flood, with a telemetry gap.

Run: ``python benchmarks/soak.py --minutes M [--rate 1000] [--pps 50000] [--out DIR] [--drive-cpu N]``, or
``python benchmarks/soak.py --bare --minutes M`` for the machine's own floor.

What it runs (all separate processes, over loopback UDP, as a user would):

- ``motionbase drive --source fgnetfdm://127.0.0.1:P --rate R --duration 60 M --sink file:DIR/drive.csv
  --stats DIR/stats.json --telemetry-timeout 0.5`` (the Stewart rig ``electric-6dof``, classical washout);
- the simulator: a long JSBSim flight (take-off and turns, repeated to cover the run) sent as net-FDM at
  60 packets/s by ``motionbase.live.stream.stream_fgnetfdm`` (what ``motionbase stream --rate 60`` does);
- a flooder (this script, ``--flood MODE``) on the same port, ``--pps`` datagrams per second, in phases of
  the run ``T``: **unlocked** 0–8 % (garbage and implausible packets from the start, before the simulator,
  which starts at 4 %, has locked the receiver: every datagram is decoded), **garbage** 10–40 % (random
  bytes, random payloads behind a v24 header, truncated and NaN/Inf packets, wrong versions),
  **implausible** 40–55 % (valid net-FDM, |A| up to 1e4 ft/s², rates
  100 rad/s), a **spoofer** 68–76 % (plausible net-FDM from another port, a ±2.5 g surge square wave at
  60 packets/s), **mixed** 78–95 % (all three interleaved);
- a **telemetry gap** at 60 %: the streamer is stopped (SIGSTOP) for 6 s, then continued.

The simulator and every flooder are separate processes started, imported and set up *before* the loop
runs; each waits for the loop's start and then for its phase (a Python process starting up takes a second
of CPU, which would compete with the loop and is not what a flood is).  ``--no-unlocked`` skips the first
flood.  In it, a random payload behind a valid header that decodes to a plausible sample (about 1 in 400)
must not lock the receiver to the flooder before the simulator starts (the lock takes a streak of
plausible samples); if it did, the simulator would be shut out for the run, and the report would say so
("live motion from the simulator").

``--bare`` runs, instead, the least a 1 kHz loop can do (spin to each deadline and drain the socket
within 200 µs; no motionbase at all) under the same flood: its longest period is the floor this machine's
kernel and hypervisor set for any process, the peer figure for the drive's.  The report also prints the
host's steal time during the run (``/proc/stat``) and whether the long periods coincide with it.
``--drive-cpu N`` pins the drive to one CPU (``taskset``).

The drive's RSS is sampled from ``/proc`` every 2 s.  Afterwards it prints, each beside its floor
(issue 13, item 1, for 8 minutes on an idle 2-core machine): maximum loop period ≤ 5 ms, p99 jitter ≤ 500 µs,
fade to neutral during the gap within ``telemetry_timeout + fade_time + settle_time`` (the safety stage's
guarantee), outputs outside the limits 0 (stroke, and velocity/acceleration in the sink's own time), RSS growth
≤ 10 MB over 8 minutes (the fitted slope × 8 min), and the ticks expected against the rows written; then the
same figures per phase, and the receiver's counters.  It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

CLI = [sys.executable, "-m", "motionbase.cli"]
G = 9.80665

# Phases, as fractions of the run: (name, start, end).
FLOODS = [
    ("unlocked", 0.0, 0.08),  # garbage and implausible packets before and while the simulator starts (no lock yet)
    ("garbage", 0.10, 0.40),
    ("implausible", 0.40, 0.55),
    ("spoof", 0.68, 0.76),
    ("mixed", 0.78, 0.95),
]
STREAM_AT = 0.04  # the simulator starts sending 4 % into the run, in the middle of the unlocked flood
GAP_AT, GAP_S = 0.60, 6.0
TELEMETRY_TIMEOUT = 0.5
RIG = "electric-6dof"


# ----------------------------------------------------------------------------- the flooder


def _netfdm(f, w, att, t_ms):
    from motionbase.live.telemetry import fgnetfdm

    return fgnetfdm.encode(fgnetfdm.record_from_motion(f, w, att, cur_time=int(t_ms)))


def _garbage_pool(rng: random.Random, n: int = 2000) -> list[bytes]:
    valid = _netfdm([0.0, 0.0, -G], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0)
    pool = []
    for k in range(n):
        kind = k % 5
        if kind == 0:
            pool.append(rng.randbytes(rng.randrange(0, 600)))
        elif kind == 1:  # a random payload behind a version-24 header: the right length, any values
            pool.append(struct.pack(">I", 24) + rng.randbytes(len(valid) - 4))
        elif kind == 2:
            pool.append(valid[: rng.randrange(0, len(valid))])
        elif kind == 3:  # NaN / Inf in the float fields
            b = bytearray(valid)
            for _ in range(8):
                i = rng.randrange(8, len(b) - 4) & ~3
                b[i : i + 4] = struct.pack(">f", rng.choice([math.nan, math.inf, -math.inf, 1e38]))
            pool.append(bytes(b))
        else:
            pool.append(struct.pack(">I", rng.choice([0, 23, 25, 99, 2**31])) + valid[4:])
    return pool


def _implausible_pool(rng: random.Random, n: int = 400) -> list[bytes]:
    pool = []
    for _ in range(n):
        f = [rng.uniform(-3000, 3000) for _ in range(3)]  # up to 1e4 ft/s²
        w = [rng.uniform(-100, 100) for _ in range(3)]
        att = [rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)]
        pool.append(_netfdm(f, w, att, rng.randrange(0, 10**9)))
    return pool


def wait_for_start(go: Path, at: float) -> None:
    """Sleep until the run's loop has started (``go`` holds its ``time.monotonic()``) and ``at`` s more.

    Every helper process is started, imported and set up *before* the loop runs and only waits here:
    a Python process starting up is a second of CPU that would compete with the loop, and no rig's
    telemetry source starts up that way mid-flight.  ``time.monotonic`` is one clock for all processes.
    """
    while not go.exists() or not go.read_text().strip():
        time.sleep(0.01)
    time.sleep(max(0.0, float(go.read_text()) + at - time.monotonic()))


def flood(mode: str, port: int, seconds: float, pps: float, go: Path | None = None, at: float = 0.0,
          seed: int = 1) -> int:  # fmt: skip
    """Send ``mode`` datagrams to 127.0.0.1:``port`` at ``pps`` for ``seconds``, from ``at`` s after the
    loop's start (with ``go``; without it, now); return how many were sent."""
    rng = random.Random(seed)
    pools = {"garbage": _garbage_pool(rng), "implausible": _implausible_pool(rng)}
    spoof_rate = 60.0
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        if go is not None:
            wait_for_start(go, at)
        start = time.perf_counter()
        next_spoof = start
        kinds = {
            "garbage": ["garbage"],
            "implausible": ["implausible"],
            "unlocked": ["garbage", "implausible"],
            "mixed": ["garbage", "implausible"],
        }
        burst = max(1, int(pps / 1000.0))  # datagrams per millisecond
        k = 0
        while True:
            now = time.perf_counter()
            if now - start >= seconds:
                return sent
            if mode in ("spoof", "mixed") and now >= next_spoof:
                next_spoof += 1.0 / spoof_rate
                surge = 2.5 * G * (1 if int((now - start) * 1.0) % 2 == 0 else -1)
                pkt = _netfdm([surge, 0.0, -G], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], (now - start) * 1000)
                try:
                    sock.sendto(pkt, ("127.0.0.1", port))
                    sent += 1
                except OSError:
                    pass
            if mode == "spoof":
                time.sleep(max(0.0, min(next_spoof - time.perf_counter(), 0.01)))
                continue
            names = kinds[mode]
            for _ in range(burst):
                pool = pools[names[k % len(names)]]
                try:
                    sock.sendto(pool[k % len(pool)], ("127.0.0.1", port))
                    sent += 1
                except OSError:  # a full buffer: the kernel drops it, as a network would
                    pass
                k += 1
            target = start + sent / pps
            delay = target - time.perf_counter()
            if delay > 0:
                time.sleep(delay)


def stream(flight: Path, port: int, go: Path, at: float) -> int:
    """The simulator: the flight as net-FDM at 60 packets/s from ``at`` s into the run (what
    ``motionbase stream --rate 60`` sends)."""
    from motionbase.live.stream import stream_fgnetfdm
    from motionbase.vehicle.logfile import read_motion

    motion = read_motion(flight)
    wait_for_start(go, at)
    return stream_fgnetfdm(motion, ("127.0.0.1", port), rate_hz=60.0)


# ----------------------------------------------------------------------------- the run


def long_flight(path: Path, seconds: float) -> Path:
    """Take-off and turns, repeated until the flight is at least ``seconds`` long (a CSV log)."""
    from motionbase.motion import VehicleMotion
    from motionbase.vehicle import load_vehicle_motion
    from motionbase.vehicle.logfile import write_motion

    parts = [load_vehicle_motion(f"jsbsim:{s}", 100.0) for s in ("b737-takeoff", "b737-turns")]
    ts, fs, ws, es, atts, t0 = [], [], [], [], [], 0.0
    while t0 < seconds:
        for m in parts:
            ts.append(m.t - m.t[0] + t0)
            fs.append(m.specific_force)
            ws.append(m.angular_velocity)
            es.append(m.angular_acceleration)
            atts.append(m.attitude)
            t0 = ts[-1][-1] + 0.01
    motion = VehicleMotion(np.concatenate(ts), np.concatenate(fs), np.concatenate(ws), np.concatenate(es),
                           np.concatenate(atts))  # fmt: skip
    return write_motion(motion, path)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def steal_jiffies() -> int:
    """The machine's cumulative "steal" time (/proc/stat, all CPUs), in USER_HZ jiffies (10 ms): time the
    hypervisor gave this VM's virtual CPUs to something else.  No process in the VM can run then."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8])
    except (OSError, IndexError, ValueError):
        return 0


def run(args) -> None:
    out = Path(args.out or tempfile.mkdtemp(prefix="motionbase-soak-"))
    out.mkdir(parents=True, exist_ok=True)
    T = 60.0 * args.minutes
    log, stats_path = out / "drive.csv", out / "stats.json"
    for f in (log, stats_path):
        f.unlink(missing_ok=True)
    flight = long_flight(out / "long_flight.csv", T + 30.0)
    port = free_port()
    print(f"soak: {args.minutes:g} min at {args.rate:g} Hz, flood {args.pps:g} packets/s, output in {out}")
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    go = out / "go"
    go.unlink(missing_ok=True)
    me = [sys.executable, __file__, "--port", str(port), "--go", str(go)]
    floods = [
        (name, a * T, subprocess.Popen([*me, "--flood", name, "--at", str(a * T), "--seconds", str((b - a) * T),
                                        "--pps", str(60.0 if name == "spoof" else args.pps)],
                                       stdout=subprocess.PIPE, text=True))
        for name, a, b in FLOODS
        if name != "unlocked" or args.unlocked
    ]  # fmt: skip
    streamer = subprocess.Popen([*me, "--stream", str(flight), "--at", str(STREAM_AT * T)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        run_with_helpers(args, out, T, log, stats_path, flight, port, go, floods, streamer)
    finally:
        for proc in [streamer, *(p for _, _, p in floods)]:
            if proc.poll() is None:
                proc.kill()


def run_with_helpers(args, out, T, log, stats_path, flight, port, go, floods, streamer) -> None:
    pin = ["taskset", "-c", str(args.drive_cpu)] if args.drive_cpu is not None else []
    drive = subprocess.Popen(
        [*pin, *CLI, "drive", "--source", f"fgnetfdm://127.0.0.1:{port}", "--rig", RIG, "--rate", str(args.rate),
         "--duration", str(T), "--sink", f"file:{log}", "--stats", str(stats_path),
         "--telemetry-timeout", str(TELEMETRY_TIMEOUT)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 300
    while not (log.exists() and log.stat().st_size > 200):
        if drive.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"drive did not start: {drive.stderr.read()}")
        time.sleep(0.01)
    t_loop = time.perf_counter()  # about the loop's start (refined from stats.json's clock_start afterwards)
    go.write_text(repr(time.monotonic()))  # the helpers start their phases from here
    rss: list[tuple[float, int]] = []
    stop = threading.Event()

    def sample_rss():
        while not stop.is_set() and drive.poll() is None:
            kb = rss_kb(drive.pid)
            if kb is not None:
                rss.append((time.perf_counter() - t_loop, kb))
            stop.wait(2.0)

    steal: list[tuple[float, int]] = []

    def sample_steal():
        while not stop.is_set() and drive.poll() is None:
            steal.append((time.perf_counter(), steal_jiffies()))
            stop.wait(0.05)

    sampler = threading.Thread(target=sample_rss, daemon=True)
    sampler.start()
    threading.Thread(target=sample_steal, daemon=True).start()
    gap_wall = None
    time.sleep(max(0.0, t_loop + GAP_AT * T - time.perf_counter()))
    if drive.poll() is None:  # the telemetry gap: the simulator stops sending, then resumes
        streamer.send_signal(signal.SIGSTOP)
        gap_wall = time.perf_counter()
        time.sleep(GAP_S)
        streamer.send_signal(signal.SIGCONT)
    stdout, stderr = drive.communicate(timeout=T + 600)
    stop.set()
    sent = {}
    for name, _at, proc in floods:
        text, _ = proc.communicate(timeout=60)
        sent[name] = int(text.strip() or 0)
    print(f"drive exit {drive.returncode}: {stdout.strip()}")
    if stderr.strip():
        print(f"drive stderr: {stderr.strip()[-500:]}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    report(out, stats_path, log, T, args.rate, rss, gap_wall, sent, steal)


def report(out, stats_path, log, T, rate, rss, gap_wall, sent, steal=()) -> None:
    from motionbase.live.safety import SafetyModel
    from motionbase.live.sinks import read_actuator_log
    from motionbase.platform.loader import load_stewart_rig

    stats = json.loads(stats_path.read_text())
    t, lengths = read_actuator_log(log)
    rig = load_stewart_rig(RIG)
    model = SafetyModel.from_rig(rig, telemetry_timeout=TELEMETRY_TIMEOUT)
    dt = 1.0 / rate
    periods = np.diff(t)
    per, jit = stats["loop_period_ms"], stats["loop_jitter_us"]

    def line(label, value, floor, ok):
        print(f"  {label:<44} {value:<26} floor {floor:<22} {'PASS' if ok else 'FAIL'}")

    print("figures (issue 13 item 1 floors: 8 min on an idle 2-core machine):")
    line("max loop period", f"{per['max']:.2f} ms", "<= 5 ms", per["max"] <= 5.0)
    line("p99 jitter", f"{jit['p99']:.0f} us (max {jit['max']:.0f} us)", "<= 500 us", jit["p99"] <= 500.0)
    # Outside the limits: the stroke less the margin, and velocity / acceleration in the sink's own time.
    lo, hi = model.lower, model.upper
    outside = int(np.sum(np.any((lengths < lo - 1e-9) | (lengths > hi + 1e-9) | ~np.isfinite(lengths), axis=1)))
    v = np.diff(lengths, axis=0) / periods[:, None]
    a = np.diff(v, axis=0) / periods[1:, None]
    v_bad = int(np.sum(np.any(np.abs(v) > model.max_velocity * (1 + 1e-6) + 1e-9, axis=1)))
    a_bad = int(np.sum(np.any(np.abs(a) > model.max_acceleration * (1 + 1e-6) + 1e-6, axis=1)))
    line(
        "outputs outside limits (stroke / v / a)",
        f"{outside} / {v_bad} / {a_bad} of {len(t)}",
        "0",
        not (outside or v_bad or a_bad),
    )
    # The fade during the gap.
    bound = TELEMETRY_TIMEOUT + model.fade_time + model.settle_time
    if gap_wall is not None and math.isfinite(stats.get("clock_start_s", math.nan)):
        t_gap = gap_wall - stats["clock_start_s"]
        after = (t > t_gap) & (t < t_gap + GAP_S)
        at_neutral = after & np.all(np.abs(lengths - model.neutral) <= 1e-6, axis=1)
        if at_neutral.any():
            reached = float(t[np.argmax(at_neutral)] - t_gap)
            stays = bool(np.all(at_neutral[np.argmax(at_neutral) :][after[np.argmax(at_neutral) :]]))
            distance = float(np.abs(lengths[np.argmax(t > t_gap)] - model.neutral).max() * 1e3)
            line(
                "fade to neutral in the gap (1 um)",
                f"{reached:.2f} s from {distance:.0f} mm{'' if stays else ', left it'}",
                f"<= {bound:.2f} s (timeout+fade {TELEMETRY_TIMEOUT + model.fade_time:.2f})",
                reached <= bound and stays,
            )
        else:
            line("fade to neutral in the gap", "never reached", f"<= {bound:.2f} s", False)
    if len(rss) >= 4:
        r = np.array(rss, dtype=float)
        steady = r[r[:, 0] >= 0.1 * T]
        if len(steady) < 2:
            steady = r
        slope = np.polyfit(steady[:, 0] / 60.0, steady[:, 1] / 1024.0, 1)[0]
        growth = (steady[-1, 1] - steady[0, 1]) / 1024.0
        line(
            "RSS growth (MB)",
            f"{growth:+.2f} MB in {(steady[-1, 0] - steady[0, 0]) / 60:.1f} min ({slope:+.3f} MB/min)",
            "<= 10 MB / 8 min",
            slope * 8.0 <= 10.0,
        )
        print(
            f"    RSS {r[0, 1] / 1024:.1f} MB at start, {r[:, 1].max() / 1024:.1f} MB max, "
            f"{r[-1, 1] / 1024:.1f} MB at the end"
        )
    expected = int(round((t[-1] - t[0]) * rate)) + 1
    print(
        f"  ticks: {len(t)} rows written, {stats['ticks']} ticks, {expected} expected over {t[-1] - t[0]:.1f} s "
        f"({100.0 * len(t) / expected:.2f} %); late {stats['late_ticks']}, missed {stats['missed_ticks']}; "
        f"min period {periods.min() * 1e3:.3f} ms (never back to back: >= {0.5 * dt * 1e3:.2f} ms)"
    )
    print(f"  exit: {stats['exit_reason']}; parked {stats['parked']}; ticks per mode {stats['modes']}")
    report_steal(stats, t, periods, steal)
    # Was the simulator driving the rig?  (A flooder that locks the receiver first shuts it out for the run.)
    running = stats["modes"].get("running", 0) / max(1, stats["ticks"])
    locked = stats["packets"].get("locked_to")
    line(
        "live motion from the simulator (running ticks)",
        f"{100 * running:.1f} % (locked to {locked})",
        ">= 50 %",
        running >= 0.5,
    )
    print("per phase (from the sink's timestamps):")
    print(f"  {'phase':<14} {'ticks/s':>8} {'p99 jitter us':>14} {'max period ms':>14} {'sent':>10}")
    phases = [(n, a, b) for n, a, b in FLOODS] + [("quiet", 0.56, GAP_AT), ("gap", GAP_AT, GAP_AT + GAP_S / T)]
    for name, a, b in phases:
        m = (t[1:] >= a * T) & (t[1:] < b * T)
        if m.sum() < 2:
            continue
        p = periods[m]
        j = np.abs(p - dt) * 1e6
        print(
            f"  {name:<14} {m.sum() / ((b - a) * T):8.0f} {np.percentile(j, 99):14.0f} {p.max() * 1e3:14.2f} "
            f"{sent.get(name, 0):10d}"
        )
    pk = stats["packets"]
    print(f"receiver: {json.dumps(pk)}")
    print(f"figures written to {out}")


def bare_loop(args) -> None:
    """The floor of this machine: the least a 1 kHz loop can do (spin to each deadline, drain a socket
    within 200 µs; no motionbase) under the same flood, for ``--minutes``.  Its longest period is what the
    kernel and the hypervisor impose on any process here, whatever the loop does."""
    T = 60.0 * args.minutes
    port = free_port()
    go = Path(tempfile.mkdtemp(prefix="motionbase-bare-")) / "go"
    me = [sys.executable, __file__, "--port", str(port), "--go", str(go)]
    flooder = subprocess.Popen([*me, "--flood", "mixed", "--at", "0", "--seconds", str(T), "--pps", str(args.pps)],
                               stdout=subprocess.PIPE, text=True)  # fmt: skip
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 32768)
        sock.setblocking(False)
        time.sleep(3.0)  # the flooder's start-up
        go.write_text(repr(time.monotonic()))
        dt, periods = 1.0 / args.rate, []
        start = prev = deadline = time.perf_counter()
        while prev - start < T:
            now = time.perf_counter()
            periods.append(now - prev)
            prev = now
            for _ in range(64):
                if time.perf_counter() - now > 200e-6:
                    break
                try:
                    sock.recvfrom(65535)
                except BlockingIOError:
                    break
            deadline += dt
            while time.perf_counter() < deadline:
                pass
    sent = flooder.communicate(timeout=60)[0].strip()
    p = np.array(periods[1:]) * 1e3
    jitter_us = np.percentile(np.abs(p - 1e3 * dt), 99) * 1e3
    print(f"bare 1 kHz loop (spin + bounded recv, no motionbase) for {T:g} s under a {args.pps:g} pps flood "
          f"({sent} sent): max period {p.max():.2f} ms, p99 jitter {jitter_us:.0f} us, "
          f"periods > 5 ms: {int((p > 5).sum())}")  # fmt: skip


def report_steal(stats, t, periods, steal, long_s=0.005, near_s=0.1) -> None:
    """Host steal during the run, and which long periods it explains (a stall no process can avoid)."""
    if len(steal) < 2 or not math.isfinite(stats.get("clock_start_s", math.nan)):
        return
    s = np.array(steal, dtype=float)
    s[:, 0] -= stats["clock_start_s"]  # both perf_counter (CLOCK_MONOTONIC): the sink's time axis
    total_ms = (s[-1, 1] - s[0, 1]) * 10.0
    rises = s[1:, 0][np.diff(s[:, 1]) > 0]  # sampling instants right after the steal counter moved
    long_idx = np.where(periods > long_s)[0]
    ends = t[1:][long_idx]
    near = np.array([bool(np.any(np.abs(rises - e) <= near_s + 0.05)) for e in ends], dtype=bool)
    worst_clear = float(periods[long_idx[~near]].max() * 1e3) if np.any(~near) else float("nan")
    print(
        f"  host steal (hypervisor time taken from this VM's CPUs) during the run: {total_ms:.0f} ms; periods over "
        f"{long_s * 1e3:g} ms: {len(long_idx)}, of which {int(near.sum())} within {near_s:g} s of a steal; "
        f"longest period with no steal near it: " + ("none" if not np.any(~near) else f"{worst_clear:.2f} ms")
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=8.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--pps", type=float, default=50000.0, help="flood datagrams per second")
    ap.add_argument(
        "--no-unlocked",
        dest="unlocked",
        action="store_false",
        help="skip the flood before the simulator has locked the receiver",
    )
    ap.add_argument("--drive-cpu", type=int, default=None, help="pin the drive process to this CPU (taskset)")
    ap.add_argument("--bare", action="store_true", help="only the bare-loop floor of this machine (see bare_loop)")
    ap.add_argument("--out", default=None, help="folder for drive.csv, stats.json (default: a new temporary one)")
    ap.add_argument("--flood", default=None, help=argparse.SUPPRESS)  # the flooder process
    ap.add_argument("--port", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=0.0, help=argparse.SUPPRESS)
    ap.add_argument("--stream", default=None, help=argparse.SUPPRESS)  # the simulator process
    ap.add_argument("--go", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--at", type=float, default=0.0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.flood:
        print(flood(args.flood, args.port, args.seconds, args.pps, Path(args.go) if args.go else None, args.at))
        return
    if args.stream:
        stream(Path(args.stream), args.port, Path(args.go), args.at)
        return
    if args.bare:
        bare_loop(args)
        return
    run(args)


if __name__ == "__main__":
    main()
