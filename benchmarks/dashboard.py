"""Dashboard benchmark: the loop's jitter with no page, with a browser drawing the rig *without* the dashboard,
and with the same browser streaming the live dashboard, in one run.

Run: ``python benchmarks/dashboard.py [--rate 1000] [--before 20] [--peer 20] [--with 20] [--after 10]
[--priority N]``

One :func:`motionbase.live.loop.drive` run at ``--rate`` (the Stewart stage, a replayed manoeuvre, a file sink)
with the dashboard serving (its own process, as ``motionbase drive --dashboard`` runs it).  Phases, in order:

1. no page connected, ``--before`` s;
2. a helper process starts headless Chromium (the tests' driver, software rendering) — "browser starting";
3. the peer page, ``--peer`` s: the same browser shows a local ``file://`` page that is *not* connected to the
   dashboard, and draws the same renderer (``scene_scripts(attitude=False)`` inlined, the rig's
   ``stewart_scene_geometry``) at the same rate (``view.showState`` every 33 ms, cycling through precomputed
   ``stewart_frame`` poses) on a canvas of the same size (the dashboard's own HTML and CSS, inlined, without
   ``dashboard.js``).  It is timed by the helper's messages on its stdout; the server's count of connected pages
   must stay 0 (printed);
4. "to dashboard": the peer tab goes blank and the browser opens the dashboard's URL;
5. the browser streams the dashboard ``--with`` s, from its websocket's connection to its disconnection, as the
   server counts pages;
6. ``--after`` s with no page again.

Phase 3 against phase 5 separates the dashboard itself (its stream, its page's DOM updates, the server) from
a software-rendering browser drawing the same scene on the same CPUs.  Per phase: loop jitter
``|period − 1/rate|`` p50/p99/max, the longest period, late and missed ticks (from the loop's own streaming
histograms, differenced at the phase boundaries by ``on_tick``, twice a second); then the draw rates and the
canvas sizes both pages measured, and the stream rate the dashboard page measured (messages per second).

``--priority N`` runs the loop thread under SCHED_FIFO at ``N`` (:func:`motionbase.live.timing.
set_realtime_priority`, as ``motionbase drive --priority`` does; Linux, root or CAP_SYS_NICE), asked just before
the loop starts (after the dashboard and the helper are started, so neither inherits it); the output says
whether it was granted or why it was refused (the loop then runs with ordinary scheduling).
It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import timeit
from importlib import resources
from pathlib import Path

import numpy as np

from motionbase.cueing.algorithm import load_cueing
from motionbase.live.dashboard.process import start_dashboard
from motionbase.live.loop import DriveStats, drive
from motionbase.live.loop_stats import _CENTRES, StreamingStat
from motionbase.live.sinks import open_sink
from motionbase.live.sources import ReplaySource
from motionbase.live.stewart_stage import StewartStage
from motionbase.live.timing import set_realtime_priority
from motionbase.platform.loader import load_stewart_rig
from motionbase.report.assets import scene_scripts, static_text
from motionbase.report.scene import stewart_frame, stewart_scene_geometry

TESTS = Path(__file__).resolve().parents[1] / "tests"
sys.path.insert(0, str(TESTS))  # the test manoeuvre and the browser driver are the tests' own

from live_support import manoeuvre  # noqa: E402

VIEWPORT = (1366, 768)
PEER_POSES = 60  # one 2 s cycle at 30 Hz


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


def peer_page(rig) -> str:
    """The peer page's HTML: the dashboard's own HTML and CSS (so the same layout and canvas size), the scene
    scripts and the rig's static scene inlined, and no ``dashboard.js``: instead ``view.showState`` every 33 ms
    with one of :data:`PEER_POSES` precomputed frames (a smooth cycle of all six axes)."""
    static = resources.files("motionbase.live.dashboard").joinpath("static")
    html = static.joinpath("dashboard.html").read_text("utf-8")
    css = static.joinpath("dashboard.css").read_text("utf-8")
    phase = 2 * np.pi * np.arange(PEER_POSES) / PEER_POSES
    amplitude = np.array([0.04, 0.03, 0.02, 0.05, 0.04, 0.06])  # m, m, m, rad, rad, rad: well inside the limits
    frames = [
        {k: v.tolist() for k, v in stewart_frame(rig, amplitude * np.sin(p + np.arange(6))).items()} for p in phase
    ]
    data = json.dumps({"scene": stewart_scene_geometry(rig), "frames": frames}, separators=(",", ":"))
    data = data.replace("</", "<\\/")  # no "</script>" inside the script
    scripts = "\n".join(f"<script>\n{static_text(name)}\n</script>" for name in scene_scripts(attitude=False))
    peer = (
        "<script>\n(function () {\n"
        f"  var data = {data};\n"
        "  var view = window.MotionbaseScene.create(document.getElementById('rig'), data.scene,"
        " { camera: 'iso', frame: null });\n"
        "  var k = 0;\n"
        "  window.motionbasePeer = { view: view };\n"
        "  setInterval(function () { view.showState(data.frames[k]); k = (k + 1) % data.frames.length; }, 33);\n"
        "})();\n</script>"
    )
    swaps = [
        ('<link rel="stylesheet" href="/static/dashboard.css" />', f"<style>\n{css}\n</style>"),
        ('<script src="/static/dashboard.js"></script>', ""),
        ("<!-- scene scripts -->", scripts + "\n" + peer),
    ]
    for old, new in swaps:
        if old not in html:
            raise RuntimeError(f"dashboard.html no longer has {old!r}: update the peer page")
        html = html.replace(old, new)
    return html


def browse(url: str, peer_url: str, peer_s: float, seconds: float) -> None:
    """The helper: once told on stdin, start headless Chromium; show the peer page for ``peer_s`` (a line on
    stdout when it draws and one when it stops), then the dashboard for ``seconds``; print the rates measured."""
    from browser import Browser

    def say(event: str, **figures) -> None:
        print(json.dumps({"event": event, **figures}), flush=True)

    size = "[document.getElementById('rig').clientWidth, document.getElementById('rig').clientHeight]"
    sys.stdin.readline()  # the loop ran phase 1
    with Browser.launch(width=VIEWPORT[0], height=VIEWPORT[1]) as browser:
        peer = browser.open(peer_url, width=VIEWPORT[0], height=VIEWPORT[1])
        peer.wait_for("window.motionbasePeer && window.motionbasePeer.view.draws > 1", timeout=60)
        q = "[window.motionbasePeer.view.draws, performance.now()]"
        d0, t0 = peer.evaluate(q)
        say("peer on")
        time.sleep(peer_s)
        d1, t1 = peer.evaluate(q)
        peer_canvas, peer_errors = peer.evaluate(size), peer.console_errors()
        peer.send("Page.navigate", {"url": "about:blank"})  # the peer stops drawing; its tab stays, blank
        say("peer off", draws_per_s=(d1 - d0) / ((t1 - t0) / 1e3), canvas=peer_canvas, errors=peer_errors)
        page = browser.open(url, width=VIEWPORT[0], height=VIEWPORT[1])
        page.wait_for("window.motionbaseDashboard && window.motionbaseDashboard.messages > 0", timeout=60)
        q = "[window.motionbaseDashboard.messages, performance.now(), window.motionbaseDashboard.view ? " \
            "window.motionbaseDashboard.view.draws : 0]"  # fmt: skip
        m0, t0, d0 = page.evaluate(q)
        time.sleep(seconds)
        m1, t1, d1 = page.evaluate(q)
        canvas, errors = page.evaluate(size), page.console_errors()
    rate = (m1 - m0) / ((t1 - t0) / 1e3)
    say("dashboard", messages_per_s=rate, draws_per_s=(d1 - d0) / ((t1 - t0) / 1e3), canvas=canvas, errors=errors)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--before", type=float, default=20.0, help="phase 1: seconds with no page")
    ap.add_argument("--peer", type=float, default=20.0, help="phase 3: seconds of the browser on the peer page")
    ap.add_argument("--with", dest="during", type=float, default=20.0, help="phase 5: seconds on the dashboard")
    ap.add_argument("--after", type=float, default=10.0, help="phase 6: seconds with no page again")
    ap.add_argument("--priority", type=int, default=None, help="run the loop under SCHED_FIFO at this priority")
    ap.add_argument("--browse", nargs=2, default=None, help=argparse.SUPPRESS)  # the helper process
    args = ap.parse_args()
    if args.browse:
        browse(args.browse[0], args.browse[1], args.peer, args.during)
        return
    rig = load_stewart_rig("electric-6dof")
    stage = StewartStage(rig, load_cueing("classical:paper-000"), rate_hz=args.rate)
    total = args.before + args.peer + args.during + args.after + 40.0  # the browser's start-ups, with room
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as tmp, start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=args.rate) as board:
        reader = board.reader()
        poll_s, publish_s, quantiles_s = monitor_cost(board, stage)
        peer_file = Path(tmp) / "peer.html"
        peer_file.write_text(peer_page(rig), encoding="utf-8")
        marks: dict[str, Mark] = {}
        said: dict[str, dict] = {}  # the helper's lines, by event (written by the listening thread)
        peer_clients = [0]  # the most pages the server counted during the peer phase

        def on_tick(stats: DriveStats, t: float) -> None:
            clients = reader.clients
            if "start" not in marks:
                marks["start"] = Mark(stats, t)
            elif "go" not in marks and t >= marks["start"].t + args.before:
                marks["go"] = Mark(stats, t)
                try:
                    helper.stdin.write("go\n")  # one write to a pipe, once
                    helper.stdin.flush()
                except OSError:  # the helper is gone: its phases are left out
                    pass
            elif "peer on" not in marks and "peer on" in said:
                marks["peer on"] = Mark(stats, t)
            elif "peer on" in marks and "peer off" not in marks:
                if "peer off" in said:  # (a page counted now may be the dashboard, opened since)
                    marks["peer off"] = Mark(stats, t)
                else:
                    peer_clients[0] = max(peer_clients[0], clients)
            elif "peer off" in marks and "connected" not in marks and clients > 0:
                marks["connected"] = Mark(stats, t)
            elif "connected" in marks and "left" not in marks and clients == 0:
                marks["left"] = Mark(stats, t)
            elif "left" in marks and t >= marks["left"].t + args.after and "end" not in marks:
                marks["end"] = Mark(stats, t)

        helper = subprocess.Popen(
            [sys.executable, __file__, "--browse", board.url, peer_file.as_uri(), "--peer", str(args.peer),
             "--with", str(args.during)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        last: list[dict] = []

        def listen() -> None:  # blocked in a read but for the helper's three lines
            for line in helper.stdout:
                message = json.loads(line)
                said[message["event"]] = message
                last.append(message)

        listener = threading.Thread(target=listen, daemon=True)
        listener.start()
        sink = open_sink(f"file:{os.path.join(tmp, 'out.csv')}", rig)
        source = ReplaySource(manoeuvre(total + 60.0))
        # Asked here, in the loop's thread, after the dashboard, the helper and the listener are started: none
        # of them inherits SCHED_FIFO.
        refused = set_realtime_priority(args.priority)
        try:
            stats = drive(stage, source, sink, rate_hz=args.rate, duration_s=total, on_tick=on_tick,
                          monitor=board.monitor)  # fmt: skip
        finally:
            if args.priority is not None and not refused:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        try:
            helper.wait(timeout=120)
        except subprocess.TimeoutExpired:
            helper.kill()
            helper.wait()
        listener.join(timeout=10)
        reader.release()
    peer, dashboard = said.get("peer off", {}), said.get("dashboard", {})
    names = [
        ("start", "go", "no page"),
        ("go", "peer on", "browser starting"),
        ("peer on", "peer off", "peer (no dash)"),
        ("peer off", "connected", "to dashboard"),
        ("connected", "left", "dashboard"),
        ("left", "end", "no page again"),
    ]
    phases = [(label, phase_figures(marks[a], marks[b])) for a, b, label in names if a in marks and b in marks]
    print(f"loop at {args.rate:g} Hz, {stats.ticks} ticks, exit: {stats.exit_reason}; dashboard streaming at 30 Hz")
    if args.priority is None:
        print("scheduling: ordinary (no --priority)")
    else:
        print(f"scheduling: SCHED_FIFO {args.priority} " + (f"NOT granted ({refused})" if refused else "granted"))
    width = 17
    print(f"  {'phase':<16}" + "".join(f"{label:>{width}}" for label, _ in phases))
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
        print(f"  {title:<16}" + "".join(f"{format(f[key], spec):>{width}}" for _, f in phases))
    if peer:
        print(f"  peer page: {peer['draws_per_s']:.1f} draws/s on a {peer['canvas'][0]}×{peer['canvas'][1]} canvas; "
              f"pages connected meanwhile (the server's count): {peer_clients[0]}; "
              f"console errors: {len(peer['errors'])}")  # fmt: skip
    if dashboard:
        print(f"  dashboard: {dashboard['messages_per_s']:.1f} messages/s received, {dashboard['draws_per_s']:.1f} "
              f"draws/s on a {dashboard['canvas'][0]}×{dashboard['canvas'][1]} canvas; "
              f"console errors: {len(dashboard['errors'])}")  # fmt: skip
    if not (peer and dashboard):
        print(f"  the helper did not finish (exit code {helper.returncode}); its last lines: {last[-3:]}")
    print(f"  the loop's own cost: poll {poll_s * 1e9:.0f} ns a tick; publish {publish_s * 1e6:.1f} µs 30 times a "
          f"second, plus {quantiles_s * 1e6:.0f} µs of jitter quantiles twice a second")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
