"""Dashboard benchmark: the loop's jitter with and without a browser streaming the live dashboard, in one run.

Run: ``python benchmarks/dashboard.py [--rate 1000] [--before 20] [--with 20] [--after 10]``

One :func:`motionbase.live.loop.drive` run at ``--rate`` (the Stewart stage, a replayed manoeuvre, a file sink)
with the dashboard serving (its own process, as ``motionbase drive --dashboard`` runs it).  Phase 1: no page
connected, ``--before`` s.  Then a helper process starts headless Chromium on the dashboard's URL and keeps it
streaming for ``--with`` s (phase 2: from its websocket's connection to its disconnection, as the server counts
pages).  Phase 3: ``--after`` s with no page again.  Per phase: loop jitter ``|period − 1/rate|`` p50/p99/max,
the longest period, late and missed ticks (from the loop's own streaming histograms, differenced at the phase
boundaries by ``on_tick``, twice a second); and the stream rate the page measured (messages per second).
It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from motionbase.cueing.algorithm import load_cueing
from motionbase.live.dashboard.process import start_dashboard
from motionbase.live.loop import DriveStats, drive
from motionbase.live.loop_stats import _CENTRES, StreamingStat
from motionbase.live.sinks import open_sink
from motionbase.live.sources import ReplaySource
from motionbase.live.stewart_stage import StewartStage
from motionbase.platform.loader import load_stewart_rig

TESTS = Path(__file__).resolve().parents[1] / "tests"
sys.path.insert(0, str(TESTS))  # the test manoeuvre and the browser driver are the tests' own

from live_support import manoeuvre  # noqa: E402


class Mark:
    """The loop's cumulative counters at one moment (histograms copied: a few µs)."""

    def __init__(self, stats: DriveStats, t: float):
        self.t = t
        self.ticks, self.late, self.missed = stats.ticks, stats.late_ticks, stats.missed_ticks
        self.jitter, self.periods = stats.jitter.counts.copy(), stats.periods.counts.copy()


def _between(a: np.ndarray, b: np.ndarray) -> StreamingStat:
    """The values added between two copies of a histogram (min and max to within a bin, ≈ 1 %)."""
    s = StreamingStat()
    s.counts = b - a
    s.count = int(s.counts.sum())
    nz = np.flatnonzero(s.counts)
    if nz.size:
        s.minimum, s.maximum = float(_CENTRES[nz[0]]), float(_CENTRES[nz[-1]])
    return s


def phase_figures(a: Mark, b: Mark) -> dict:
    jit, per = _between(a.jitter, b.jitter), _between(a.periods, b.periods)
    p50, p99 = (float(v) * 1e6 for v in jit.quantiles([0.5, 0.99])) if jit.count else (np.nan, np.nan)
    return {
        "seconds": b.t - a.t,
        "ticks": b.ticks - a.ticks,
        "late": b.late - a.late,
        "missed": b.missed - a.missed,
        "jitter_p50_us": p50,
        "jitter_p99_us": p99,
        "jitter_max_us": jit.maximum * 1e6 if jit.count else np.nan,
        "period_max_ms": per.maximum * 1e3 if per.count else np.nan,
    }


def monitor_cost(board, stage) -> tuple[float, float, float]:
    """What the dashboard costs the loop per call, s: ``poll`` (each tick), ``publish`` (30 times a second) and
    the jitter quantiles ``publish`` adds twice a second; best of 5 repeats (a replay source's counters)."""
    from motionbase.live.safety import SafetyStatus

    stats = DriveStats(rate_hz=1000.0)
    for x in (1e-5, 2e-5, 3e-4):
        stats.jitter.add(x)
        stats.periods.add(1e-3 + x)
    source = ReplaySource(manoeuvre(1.0))
    safe = np.asarray(stage.safety_model.neutral, dtype=float)
    m = board.monitor
    n = 20000
    poll = min(timeit.repeat(m.poll, number=n, repeat=5)) / n
    publish = min(timeit.repeat(lambda: m.publish(1.0, 1.0, stats, SafetyStatus(2, 0), safe, source, 0.9, False),
                                number=n // 10, repeat=5)) / (n // 10)  # fmt: skip
    quantiles = min(timeit.repeat(lambda: stats.jitter.quantiles([0.5, 0.99]), number=200, repeat=5)) / 200
    return poll, publish, quantiles


def browse(url: str, seconds: float) -> None:
    """The helper: once told on stdin, open the dashboard in headless Chromium for ``seconds``; print its rate."""
    from browser import Browser

    sys.stdin.readline()  # the loop ran phase 1
    with Browser.launch() as browser:
        page = browser.open(url, width=1366, height=768)
        page.wait_for("window.motionbaseDashboard && window.motionbaseDashboard.messages > 0", timeout=60)
        q = "[window.motionbaseDashboard.messages, performance.now(), window.motionbaseDashboard.view ? " \
            "window.motionbaseDashboard.view.draws : 0]"  # fmt: skip
        m0, t0, d0 = page.evaluate(q)
        time.sleep(seconds)
        m1, t1, d1 = page.evaluate(q)
        errors = page.console_errors()
    rate = (m1 - m0) / ((t1 - t0) / 1e3)
    print(json.dumps({"messages_per_s": rate, "draws_per_s": (d1 - d0) / ((t1 - t0) / 1e3), "errors": errors}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--before", type=float, default=20.0, help="phase 1: seconds with no page")
    ap.add_argument("--with", dest="during", type=float, default=20.0, help="phase 2: seconds with a browser")
    ap.add_argument("--after", type=float, default=10.0, help="phase 3: seconds with no page again")
    ap.add_argument("--browse", default=None, help=argparse.SUPPRESS)  # the helper process
    args = ap.parse_args()
    if args.browse:
        browse(args.browse, args.during)
        return
    rig = load_stewart_rig("electric-6dof")
    stage = StewartStage(rig, load_cueing("classical:paper-000"), rate_hz=args.rate)
    total = args.before + args.during + args.after + 30.0  # the browser's start-up, with room
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as tmp, start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=args.rate) as board:
        reader = board.reader()
        poll_s, publish_s, quantiles_s = monitor_cost(board, stage)
        marks: dict[str, Mark] = {}

        def on_tick(stats: DriveStats, t: float) -> None:
            clients = reader.clients
            if "start" not in marks:
                marks["start"] = Mark(stats, t)
            elif "go" not in marks and t >= marks["start"].t + args.before:
                marks["go"] = Mark(stats, t)
                helper.stdin.write("go\n")  # one write to a pipe, once
                helper.stdin.flush()
            elif "connected" not in marks and clients > 0:
                marks["connected"] = Mark(stats, t)
            elif "connected" in marks and "left" not in marks and clients == 0:
                marks["left"] = Mark(stats, t)
            elif "left" in marks and t >= marks["left"].t + args.after and "end" not in marks:
                marks["end"] = Mark(stats, t)

        helper = subprocess.Popen([sys.executable, __file__, "--browse", board.url, "--with", str(args.during)],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)  # fmt: skip
        sink = open_sink(f"file:{os.path.join(tmp, 'out.csv')}", rig)
        source = ReplaySource(manoeuvre(total + 60.0))
        stats = drive(stage, source, sink, rate_hz=args.rate, duration_s=total, on_tick=on_tick,
                      monitor=board.monitor)  # fmt: skip
        out, _ = helper.communicate(timeout=120)
        reader.release()
    browser = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    names = [
        ("start", "go", "no page"),
        ("go", "connected", "browser starting"),
        ("connected", "left", "browser streaming"),
        ("left", "end", "no page again"),
    ]
    phases = [(label, phase_figures(marks[a], marks[b])) for a, b, label in names if a in marks and b in marks]
    print(f"loop at {args.rate:g} Hz, {stats.ticks} ticks, exit: {stats.exit_reason}; dashboard streaming at 30 Hz")
    print(f"  {'phase':<20}" + "".join(f"{label:>20}" for label, _ in phases))
    rows = [
        ("seconds", "seconds", ".1f"),
        ("ticks", "ticks", "d"),
        ("jitter p50 µs", "jitter_p50_us", ".1f"),
        ("jitter p99 µs", "jitter_p99_us", ".1f"),
        ("jitter max µs", "jitter_max_us", ".0f"),
        ("max period ms", "period_max_ms", ".3f"),
        ("late ticks", "late", "d"),
        ("missed ticks", "missed", "d"),
    ]
    for title, key, spec in rows:
        print(f"  {title:<20}" + "".join(f"{format(f[key], spec):>20}" for _, f in phases))
    if browser:
        print(f"  browser: {browser['messages_per_s']:.1f} messages/s received, {browser['draws_per_s']:.1f} draws/s; "
              f"console errors: {len(browser['errors'])}")  # fmt: skip
    print(f"  the loop's own cost: poll {poll_s * 1e9:.0f} ns a tick; publish {publish_s * 1e6:.1f} µs 30 times a "
          f"second, plus {quantiles_s * 1e6:.0f} µs of jitter quantiles twice a second")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
