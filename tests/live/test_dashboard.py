"""The live dashboard: the shared-memory snapshot and command word, and the server's checks over real HTTP.

The server tests start the real dashboard process (aiohttp on a real loopback socket) and send it real requests;
the loop tests run the real fixed-rate loop (in a thread) with the dashboard's monitor.
"""

from __future__ import annotations

import http.client
import json
import sys
import threading
import time
from multiprocessing.shared_memory import SharedMemory

import numpy as np
import pytest

from motionbase.errors import ConfigError
from motionbase.live.dashboard import snapshot as sn
from motionbase.live.dashboard.process import parse_address, start_dashboard
from motionbase.live.dashboard.server import host_allowed, origin_allowed
from motionbase.live.loop import MONITOR_ESTOP_REASON, DriveStats, drive
from motionbase.live.safety import SafetyStatus
from motionbase.live.sinks import read_actuator_log
from motionbase.report.assets import scene_scripts

N = 6


class _Counters:
    """A source's counters (only ``stats`` is read by the snapshot)."""

    def __init__(self) -> None:
        self.stats = {"received": 0, "accepted": 0, "malformed": 0}


@pytest.fixture
def block():
    layout = sn.Layout(N)
    shm = SharedMemory(create=True, size=layout.size)
    writer, reader = sn.SnapshotWriter(shm, layout), sn.SnapshotReader(shm, layout)
    yield layout, writer, reader
    writer.release()
    reader.release()
    shm.close()
    shm.unlink()


def _publish(writer: sn.SnapshotWriter, k: int, stats: DriveStats, source: _Counters, ended: bool = False) -> None:
    """A snapshot whose every number says ``k`` (so a torn copy shows as two different numbers)."""
    stats.ticks = stats.late_ticks = stats.missed_ticks = stats.samples_used = stats.implausible = k
    source.stats["received"] = source.stats["accepted"] = source.stats["malformed"] = k
    writer.publish(float(k), float(k), stats, SafetyStatus(k % 7, k % 64), np.full(N, float(k)), source, 0.0, False,
                   ended)  # fmt: skip


def _consistent(data: np.ndarray) -> bool:
    k = data[sn.T]
    fields = [sn.TICKS, sn.LATE, sn.MISSED, sn.SAMPLES_USED, sn.IMPLAUSIBLE, sn.PACKET_AGE, sn.RECEIVED, sn.ACCEPTED]
    return all(data[f] == k for f in fields) and np.all(data[sn.N_SCALARS :] == k) and data[sn.MODE] == int(k) % 7


def test_the_seqlock_never_hands_out_a_torn_snapshot(block):
    """A writer thread hammers snapshots (thread switches every µs); no copy the reader keeps is torn."""
    layout, writer, reader = block
    stats, source = DriveStats(rate_hz=500.0), _Counters()
    stop = threading.Event()

    def write():
        k = 1
        while not stop.is_set():
            _publish(writer, k, stats, source)
            k += 1

    previous = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    thread = threading.Thread(target=write)
    thread.start()
    kept = torn = raw_torn = 0
    words = np.ndarray((layout.snapshot_floats,), dtype=np.float64, buffer=writer._words.obj)
    try:
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            got = reader.read()
            if got is not None:
                kept += 1
                torn += not _consistent(got[0])
            raw = words.copy()  # what a reader that ignored the counter would take
            raw_torn += raw[sn.T] > 0 and not _consistent(raw)
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(previous)
    print(f"kept {kept} copies, {reader.retries} retried; copies ignoring the counter that were torn: {raw_torn}")
    assert kept > 100 and torn == 0


def test_the_last_snapshot_carries_the_exit_reason_and_json(block):
    layout, writer, reader = block
    stats, source = DriveStats(rate_hz=500.0), _Counters()
    _publish(writer, 3, stats, source)
    data, reason = reader.read()
    d = sn.snapshot_dict(data, reason)
    assert not d["ended"] and d["exit_reason"] == "" and d["loop"]["ticks"] == 3 and d["values"] == [3.0] * N
    stats.exit_reason, stats.parked = "source ended", True
    _publish(writer, 4, stats, source, ended=True)
    d = sn.snapshot_dict(*reader.read())
    assert d["ended"] and d["parked"] and d["exit_reason"] == "source ended" and d["telemetry"]["malformed"] == 4
    json.dumps(d)


def test_the_command_word_is_read_once_and_acknowledged(block):
    layout, writer, reader = block
    stats, source = DriveStats(rate_hz=500.0), _Counters()
    assert writer.poll() is None
    seq = reader.send_command("park")
    assert writer.poll() == "park" and writer.poll() is None
    _publish(writer, 1, stats, source)
    assert reader.read()[0][sn.ACK] == seq
    # Two commands between two ticks: the loop sees the newer (the server waits for each acknowledgement).
    reader.send_command("pause")
    last = reader.send_command("estop")
    assert writer.poll() == "estop" and writer.poll() is None and last == seq + 2
    assert sn.decode_command(sn.encode_command(41, "resume")) == (41, "resume")
    assert sn.decode_command(0.0) == (0, None) and sn.decode_command(float("nan")) == (0, None)


def test_a_failing_publish_never_raises_into_the_loop_and_the_next_one_recovers(block):
    layout, writer, reader = block
    stats = DriveStats(rate_hz=500.0)

    class Broken:
        @property
        def stats(self):
            raise OSError("socket gone")

    writer.publish(1.0, 1.0, stats, SafetyStatus(2, 0), np.zeros(N), Broken(), 0.0, False)
    assert writer.failures == 1
    _publish(writer, 5, stats, _Counters())
    data, _ = reader.read()
    assert _consistent(data) and data[sn.T] == 5.0


def test_host_and_origin_rules():
    assert host_allowed("127.0.0.1:80", 80) and host_allowed("LOCALHOST:80", 80) and host_allowed("[::1]:80", 80)
    assert not host_allowed("127.0.0.1", 80) and not host_allowed("attacker.example:80", 80)
    assert not host_allowed("127.0.0.1.nip.io:80", 80) and not host_allowed("", 80)
    assert origin_allowed(None, "127.0.0.1:80") and origin_allowed("http://127.0.0.1:80", "127.0.0.1:80")
    assert not origin_allowed("http://evil.example", "127.0.0.1:80") and not origin_allowed("null", "127.0.0.1:80")
    assert not origin_allowed("http://localhost:80", "127.0.0.1:80")  # another origin, though the same machine
    assert parse_address("localhost:0") == ("localhost", 0)
    with pytest.raises(ConfigError, match="dashboard:"):
        parse_address("127.0.0.1:99999")


# ----------------------------------------------------------------------------- the real server


def _stage(rate_hz: float = 200.0):
    from motionbase.cueing.algorithm import load_cueing
    from motionbase.live.stewart_stage import StewartStage
    from motionbase.platform.loader import load_stewart_rig

    rig = load_stewart_rig("electric-6dof")
    return StewartStage(rig, load_cueing("classical:paper-000"), rate_hz=rate_hz), rig


def request(board, method: str, path: str, body: bytes | None = None, headers: dict | None = None):
    """One real HTTP request; (status, headers, JSON or text)."""
    conn = http.client.HTTPConnection("127.0.0.1", board.port, timeout=10)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        raw = r.read().decode()
        try:
            payload = json.loads(raw)
        except ValueError:
            payload = raw
        return r.status, {k.lower(): v for k, v in r.getheaders()}, payload
    finally:
        conn.close()


def command(board, name: str, token: str | None = None, **headers):
    h = {"Content-Type": "application/json", **{k.replace("_", "-"): v for k, v in headers.items()}}
    if token is not None:
        h["X-Motionbase-Token"] = token
    return request(board, "POST", "/api/command", json.dumps({"command": name}).encode(), h)


@pytest.fixture(scope="module")
def board():
    stage, rig = _stage()
    with start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=200.0, rig_name="electric-6dof") as b:
        yield b


@pytest.mark.slow
def test_the_page_its_files_and_the_scene_are_served_without_cors(board):
    status, headers, html = request(board, "GET", "/")
    scripts = [f'<script src="/static/{name}">' for name in (*scene_scripts(attitude=False), "dashboard.js")]
    assert status == 200 and all(tag in html for tag in scripts), html
    assert [html.index(tag) for tag in scripts] == sorted(html.index(tag) for tag in scripts)  # in load order
    assert "frame-ancestors 'none'" in headers["content-security-policy"]
    for name in ("dashboard.js", "dashboard.css", *scene_scripts(attitude=True)):
        status, headers, text = request(board, "GET", f"/static/{name}")
        assert status == 200 and len(text) > 500, name
    status, _, scene = request(board, "GET", "/scene.json")
    assert status == 200 and scene["kind"] == "stewart" and len(scene["links"]) == 6
    assert scene["live"]["rig"] == "electric-6dof" and scene["live"]["rate_hz"] == 200.0
    assert request(board, "GET", "/static/../../etc/passwd")[0] == 404
    # A preflight is never answered with CORS headers: another origin's page cannot send the token header.
    status, headers, _ = request(board, "OPTIONS", "/api/command", headers={
        "Origin": "http://evil.example", "Access-Control-Request-Method": "POST",
        "Access-Control-Request-Headers": "x-motionbase-token"})  # fmt: skip
    assert status >= 400 and not any(k.startswith("access-control-") for k in headers)


@pytest.mark.slow
def test_commands_without_the_token_or_from_another_origin_are_refused_and_not_acted_on(board):
    monitor, origin = board.monitor, board.origin
    monitor.poll()  # forget earlier tests' commands
    refused = [
        command(board, "estop"),  # no token
        command(board, "estop", "not-the-token"),
        command(board, "estop", board.token[:-1]),
        command(board, "estop", board.token, Origin="http://evil.example"),
        command(board, "estop", board.token, Origin="null"),
        command(board, "estop", board.token, Host=f"evil.example:{board.port}"),  # DNS rebinding
        command(board, "estop", board.token, Host="127.0.0.1:1"),
    ]
    for status, headers, body in refused:
        assert status == 403 and "error" in body, body
        assert not any(k.startswith("access-control-") for k in headers)
    assert monitor.poll() is None  # the loop would have seen nothing
    status, _, body = command(board, "explode", board.token, Origin=origin)
    assert status == 400 and monitor.poll() is None
    status, _, body = command(board, "park", board.token, Origin=origin)
    assert status == 200 and body["ok"] and body["seq"] >= 1
    assert monitor.poll() == "park"


@pytest.mark.slow
def test_commands_are_rate_limited(board):
    from concurrent.futures import ThreadPoolExecutor

    time.sleep(0.5)  # a full bucket
    with ThreadPoolExecutor(30) as pool:  # at once (each accepted one waits up to 1 s for a loop's acknowledgement)
        statuses = list(pool.map(lambda _: command(board, "resume", board.token)[0], range(30)))
    print("statuses:", statuses)
    assert statuses.count(429) > 0 and statuses.count(200) >= 1
    board.monitor.poll()


@pytest.mark.slow
def test_a_port_in_use_is_one_line_naming_the_dashboard(board):
    stage, rig = _stage()
    with pytest.raises(ConfigError, match=rf"^dashboard: 127.0.0.1:{board.port} is in use"):
        start_dashboard(stage, rig, "127.0.0.1", board.port, rate_hz=200.0)


@pytest.mark.slow
def test_the_loop_holds_on_pause_and_estops_on_the_dashboards_command(tmp_path):
    """The real loop (in a thread) with the real server: refused requests change nothing; pause holds, resume
    runs again, e-stop brakes to a hold and ends the run with the e-stop recorded."""
    from motionbase.live.sinks import open_sink
    from motionbase.live.sources import ReplaySource
    from motionbase.motion import STANDARD_GRAVITY, VehicleMotion

    t = np.arange(0.0, 60.0, 0.01)
    f = np.zeros((len(t), 3))
    f[:, 2] = -STANDARD_GRAVITY
    f[:, 0] = 2.0 * np.sin(2 * np.pi * 0.3 * t)
    w = np.zeros((len(t), 3))
    stage, rig = _stage(200.0)
    out = tmp_path / "drive.csv"
    with start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=200.0) as b:
        reader = b.reader()
        events: list[str] = []
        result: dict = {}
        source = ReplaySource(VehicleMotion(t, f, w, np.zeros_like(w), np.zeros_like(w)))

        def run():
            result["stats"] = drive(stage, source, open_sink(f"file:{out}", rig), rate_hz=200.0, duration_s=60.0,
                                    monitor=b.monitor, on_event=events.append)  # fmt: skip

        loop = threading.Thread(target=run)
        loop.start()
        try:

            def mode():
                got = reader.read()
                return None if got is None else sn.snapshot_dict(*got)

            deadline = time.monotonic() + 60
            while (m := mode()) is None or m["mode"] != "running":
                assert time.monotonic() < deadline and loop.is_alive()
                time.sleep(0.05)
            assert (
                command(b, "estop")[0] == 403 and command(b, "estop", b.token, Origin="http://evil.example")[0] == 403
            )
            time.sleep(0.3)
            assert mode()["mode"] == "running" and not mode()["estopped"]
            status, _, body = command(b, "pause", b.token, Origin=b.origin)
            assert status == 200 and body["acknowledged"]
            time.sleep(0.3)
            m = mode()
            assert m["paused"] and m["mode"] == "holding", m
            status, _, body = command(b, "resume", b.token)
            assert body["acknowledged"]
            time.sleep(0.3)
            assert mode()["mode"] == "running" and not mode()["paused"]
            status, _, body = command(b, "estop", b.token, Origin=b.origin)
            assert status == 200 and body["acknowledged"]
            loop.join(30)
            assert not loop.is_alive()
            final = mode()
        finally:
            loop.join(60)
            reader.release()
    stats = result["stats"]
    assert stats.exit_reason == MONITOR_ESTOP_REASON and stats.estopped and not stats.parked
    assert stats.modes.get("holding", 0) > 0 and stats.modes.get("estop", 0) >= 2
    assert any("dashboard: e-stop" in e for e in events)
    assert final["ended"] and final["exit_reason"] == MONITOR_ESTOP_REASON and final["mode"] == "estop"
    _, lengths = read_actuator_log(out)
    np.testing.assert_array_equal(lengths[-1], lengths[-2])  # braked to a hold
    np.testing.assert_array_equal(final["values"], lengths[-1])  # the last snapshot is the last tick


@pytest.mark.slow
def test_drive_with_a_dashboard_port_in_use_is_one_line_and_commands_nothing(tmp_path):
    import socket
    import subprocess

    from motionbase.vehicle.logfile import write_motion

    log = write_motion(_level_flight(5.0), tmp_path / "m.csv")
    out = tmp_path / "drive.csv"
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        proc = subprocess.run(
            [sys.executable, "-m", "motionbase.cli", "drive", "--source", f"replay:{log}", "--sink", f"file:{out}",
             "--dashboard", f"127.0.0.1:{port}"],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        f"error: --dashboard: 127.0.0.1:{port} is in use; choose another port (0: any free one)"
    ), proc.stderr
    assert not out.exists() and "dashboard: http" not in proc.stdout


def _level_flight(seconds: float):
    from motionbase.motion import STANDARD_GRAVITY, VehicleMotion

    t = np.arange(0.0, seconds, 0.01)
    f, z = np.zeros((len(t), 3)), np.zeros((len(t), 3))
    f[:, 2] = -STANDARD_GRAVITY
    return VehicleMotion(t, f, z, z, z)


# ----------------------------------------------------------------------------- review fixes


def test_the_estop_latch_outlives_a_later_command_word(block):
    """E-stop then Pause before the loop's first poll: the latch makes the loop see the E-stop (the word says
    pause, last one wins there), once; the pause after it is still returned."""
    layout, writer, reader = block
    assert layout.estop not in (layout.command, layout.clients) and layout.estop < layout.floats
    reader.latch_estop()
    reader.send_command("pause")
    assert writer.poll() == "estop"
    assert writer.poll() == "pause" and writer.poll() is None


def test_a_block_without_a_snapshot_yet_is_not_read_as_zeros(block):
    layout, writer, reader = block
    d = sn.snapshot_dict(*reader.read())
    assert d["seq"] == 0 and d["mode"] is None and d["t"] is None
    assert d["telemetry"]["packet_age_ms"] is None and d["telemetry"]["received"] is None
    assert d["loop"]["ticks"] is None and d["values"] == [None] * N
    json.dumps(d)


def _ws_messages(board, first: str | None, count: int, timeout: float = 10.0) -> tuple[list, int | None]:
    """Connect to ``/ws``, send ``first`` (if any), read up to ``count`` messages; (texts, close code)."""
    import asyncio

    import aiohttp

    async def go():
        texts: list[str] = []
        async with aiohttp.ClientSession() as s, s.ws_connect(f"http://127.0.0.1:{board.port}/ws") as ws:
            if first is not None:
                await ws.send_str(first)
            while len(texts) < count:
                msg = await ws.receive(timeout=timeout)
                if msg.type != aiohttp.WSMsgType.TEXT:
                    break
                texts.append(msg.data)
            return texts, ws.close_code

    return asyncio.run(go())


@pytest.mark.slow
def test_the_state_stream_needs_the_token_as_its_first_message(board):
    for first in (None, json.dumps({"token": "wrong"}), board.token, json.dumps({"token": board.token[:-1]})):
        texts, code = _ws_messages(board, first, 1, timeout=15.0)
        assert texts == [] and code == 4403, (first, texts, code)
    texts, _ = _ws_messages(board, json.dumps({"token": board.token}), 3)
    assert len(texts) == 3


@pytest.mark.slow
def test_before_the_loop_starts_the_state_says_starting_with_no_pose_error_or_packet_age(board):
    texts, _ = _ws_messages(board, json.dumps({"token": board.token}), 2)
    state = json.loads(texts[-1])
    assert not state["started"] and state["mode"] is None and state["frame"] is None
    assert state["pose_error"] is None, state["pose_error"]
    assert state["telemetry"]["packet_age_ms"] is None and state["loop"]["ticks"] is None
    assert state["pose"] is not None and all(v is not None for v in state["pose"])  # the neutral pose, solved


@pytest.mark.slow
def test_an_estop_is_never_lost_to_a_later_pause_or_a_burst_of_commands(tmp_path):
    """E-stop before the loop's first tick, then a 429-level burst of Pause/Resume, then E-stop again: both
    E-stops are accepted (no 429, no wait on the command lock) and the loop, started afterwards, e-stops."""
    from concurrent.futures import ThreadPoolExecutor

    from motionbase.live.sinks import open_sink
    from motionbase.live.sources import ReplaySource

    stage, rig = _stage(200.0)
    with start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=200.0) as b:
        status, _, body = command(b, "estop", b.token, Origin=b.origin)
        assert status == 200 and body["ok"], body
        with ThreadPoolExecutor(30) as pool:
            futures = [pool.submit(command, b, ("pause", "resume")[i % 2], b.token) for i in range(30)]
            time.sleep(0.05)  # the burst has emptied the bucket and holds the command lock
            t0 = time.monotonic()
            status, _, body = command(b, "estop", b.token)
            estop_s = time.monotonic() - t0
            statuses = [f.result()[0] for f in futures]
        print("burst:", statuses, f"e-stop answered in {estop_s:.2f} s")
        assert statuses.count(429) > 0  # the burst was rate-limited ...
        assert status == 200 and body["ok"]  # ... the E-stop was not,
        assert estop_s < 1.0 + 1.5  # nor queued behind the accepted ones (each waits 1 s for an acknowledgement)
        time.sleep(0.5)
        assert command(b, "pause", b.token)[0] == 200  # the last word written says pause
        stats = drive(stage, ReplaySource(_level_flight(30.0)), open_sink(f"file:{tmp_path / 'd.csv'}", rig),
                      rate_hz=200.0, duration_s=20.0, monitor=b.monitor)  # fmt: skip
    assert stats.estopped and stats.exit_reason == MONITOR_ESTOP_REASON, stats.exit_reason


@pytest.mark.slow
def test_close_kills_a_stopped_server_instead_of_leaving_it_for_exit_to_join():
    import os
    import signal

    stage, rig = _stage()
    b = start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=200.0)
    pid = b.process.pid
    os.kill(pid, signal.SIGSTOP)
    try:
        closer = threading.Thread(target=b.close)
        closer.start()
        closer.join(timeout=20)
        assert not closer.is_alive()
        assert not b.process.is_alive()  # else Python's exit would join the (daemon) process for ever
    finally:
        if b.process.is_alive():
            os.kill(pid, signal.SIGKILL)
            os.kill(pid, signal.SIGCONT)


def test_a_bare_dashboard_option_gets_the_default_address():
    from motionbase.cli.argv import DEFAULT_DASHBOARD, with_dashboard_default

    assert with_dashboard_default(["drive", "--dashboard"]) == ["drive", "--dashboard", DEFAULT_DASHBOARD]
    assert with_dashboard_default(["drive", "--dashboard", "--rate", "5"]) == [
        "drive", "--dashboard", DEFAULT_DASHBOARD, "--rate", "5"]  # fmt: skip
    assert with_dashboard_default(["drive", "--dashboard", ":0"]) == ["drive", "--dashboard", ":0"]
    assert with_dashboard_default(["drive", "--rate", "5"]) == ["drive", "--rate", "5"]


@pytest.mark.slow
@pytest.mark.parametrize("where", ["last", "before another option"])
def test_drive_with_a_bare_dashboard_listens_on_the_default_address(tmp_path, where):
    """The default port held here: both spellings fail with the default address in use, naming it (had the
    option swallowed ``--sink``, or wanted a value, the error would be another one)."""
    import contextlib
    import socket
    import subprocess

    from motionbase.cli.live import DEFAULT_DASHBOARD
    from motionbase.vehicle.logfile import write_motion

    host, port = parse_address(DEFAULT_DASHBOARD)
    log = write_motion(_level_flight(5.0), tmp_path / "m.csv")
    out = tmp_path / "drive.csv"
    tail = ["--sink", f"file:{out}", "--dashboard"]
    if where != "last":
        tail = ["--dashboard", "--sink", f"file:{out}"]
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(socket.create_server((host, port)))
        except OSError:
            pass  # in use already: as good
        proc = subprocess.run([sys.executable, "-m", "motionbase.cli", "drive", "--source", f"replay:{log}", *tail],
                              capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        f"error: --dashboard: {host}:{port} is in use; choose another port (0: any free one)"
    ), proc.stderr


@pytest.mark.slow
def test_ctrl_c_parks_and_the_dashboard_stays_up_with_its_estop(tmp_path):
    """SIGINT to drive's process group (as a terminal sends it): the server ignores it, so during the park the
    page keeps receiving states and an E-stop is accepted; no traceback anywhere."""
    import asyncio
    import os
    import re
    import signal
    import subprocess

    import aiohttp

    from motionbase.vehicle.logfile import write_motion

    log = write_motion(_level_flight(120.0), tmp_path / "m.csv")
    stats_path = tmp_path / "stats.json"
    args = ["drive", "--source", f"replay:{log}", "--sink", f"file:{tmp_path / 'd.csv'}", "--rate", "200",
            "--stats", str(stats_path), "--dashboard", "127.0.0.1:0"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "motionbase.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    try:
        line = proc.stdout.readline()
        m = re.match(r"dashboard: (http://127\.0\.0\.1:\d+/)#token=([\w-]+)$", line.strip())
        assert m, (line, proc.communicate(timeout=60))
        base, token = m.groups()

        async def scenario():
            modes_after: list[str] = []
            answer = None
            async with aiohttp.ClientSession() as s, s.ws_connect(base + "ws") as ws:
                await ws.send_str(json.dumps({"token": token}))
                while True:
                    state = json.loads(await ws.receive_str(timeout=120))
                    if state["started"] and state["mode"] == "running" and state["t"] > 1.0:
                        break
                os.killpg(proc.pid, signal.SIGINT)  # once
                while True:
                    msg = await ws.receive(timeout=30)
                    if msg.type != aiohttp.WSMsgType.TEXT:
                        break
                    state = json.loads(msg.data)
                    modes_after.append(state["mode"])
                    if answer is None and state["mode"] in ("parking", "parked") and len(modes_after) >= 5:
                        async with s.post(base + "api/command", json={"command": "estop"},
                                          headers={"X-Motionbase-Token": token}) as r:  # fmt: skip
                            answer = (r.status, await r.json())
            return modes_after, answer

        modes_after, answer = asyncio.run(scenario())
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    print(stdout, stderr, modes_after[:3], modes_after[-3:], answer)
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert modes_after.count("parking") >= 5, modes_after
    stats = json.loads(stats_path.read_text())
    assert answer is not None
    assert (answer[0] == 200 and answer[1]["acknowledged"]) or stats["estopped"], (answer, stats["exit_reason"])
