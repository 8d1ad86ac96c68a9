"""The dashboard's web server (aiohttp), run in a process of its own by :func:`serve`.

Routes:

- ``GET /``: the page (``static/dashboard.html``, with the rig renderer's script elements); ``GET /static/NAME``:
  its script and style sheet and the report's ``scene3d.js`` and the scripts it needs
  (:func:`motionbase.report.assets.scene_scripts`, :func:`~motionbase.report.assets.static_text`): one renderer
  for the report and the dashboard.  Nothing is fetched from anywhere else: the page works offline.
- ``GET /scene.json``: the rig's static scene (:func:`motionbase.report.scene.stewart_scene_geometry` or
  :func:`~motionbase.report.scene.rotary_scene_geometry`) and the run's facts (rig, rate, channel names).
- ``GET /ws``: a websocket streaming the state (:meth:`StateBuilder.state`) at :data:`STREAM_HZ`; each page is
  sent the newest state (a slow page skips states, it never queues them).  Its first message must be the run's
  token, ``{"token": "…"}`` (not in the URL, which servers and proxies log), within :data:`WS_AUTH_TIMEOUT_S`;
  until then nothing is sent, and a wrong one closes the socket (code 4403).
- ``POST /api/command`` ``{"command": "pause" | "resume" | "park" | "estop"}``: written into the command word of
  the shared block (:mod:`~motionbase.live.dashboard.snapshot`); answered once the loop acknowledged it.  An
  E-stop sets the block's E-stop latch instead (never cleared), outside the rate limit and the command lock, so
  no burst of other commands can delay or overwrite it.

**Who may command the rig, and who may watch it.**  Every request must carry a ``Host`` that is ``localhost`` or
an IP literal with the bound port: a DNS-rebinding attack reaches the server under the attacker's *domain name*,
so it is refused on every route.  A command needs the run's token in the ``X-Motionbase-Token`` header
(compared in constant time), and so does the state stream (the websocket's first message); the token is printed
on the terminal, in the URL's fragment (``#token=…``), which a browser never sends in a request line or a
``Referer``.  An ``Origin`` header, when present (a browser always sends one on a POST and a websocket
handshake), must be the dashboard's own.  No CORS header is ever sent, so a page of another origin can neither
read an answer nor send the custom header (its preflight fails, and a ``no-cors`` request cannot carry it).
Only the page, its static files and ``/scene.json`` (the rig's geometry) are served without the token: with a
non-loopback bind anyone on that network can load those, but sees no state and commands nothing.  Commands
other than E-stop are rate-limited (:data:`COMMAND_RATE_HZ`).  The page may not be framed
(``frame-ancestors 'none'``), so another page cannot overlay it and steer a user's click onto E-stop.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import math
import os
import signal
import socket
import time
from collections import deque
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
from typing import Any

import numpy as np
from aiohttp import WSMsgType, web

from motionbase.errors import MotionbaseError
from motionbase.live.dashboard.snapshot import COMMANDS, Layout, SnapshotReader, snapshot_dict
from motionbase.report.assets import scene_scripts, static_text

__all__ = ["COMMAND_RATE_HZ", "STREAM_HZ", "ServerConfig", "StateBuilder", "host_allowed", "make_app", "serve"]

#: States streamed to each page per second.
STREAM_HZ = 30.0
#: Commands accepted per second (a token bucket of :data:`COMMAND_BURST`): a page cannot flood the loop.
COMMAND_RATE_HZ, COMMAND_BURST = 20.0, 5
#: How long a command's answer waits for the loop's acknowledgement, s.
ACK_TIMEOUT_S = 1.0
#: How long a websocket may take to send the token, s.
WS_AUTH_TIMEOUT_S = 10.0
#: Pages streamed to at once (the server's work is bounded whatever connects).
MAX_CLIENTS = 8
#: The header carrying the run's token.
TOKEN_HEADER = "X-Motionbase-Token"
#: Samples-used history for the telemetry rate, s.
RATE_WINDOW_S = 1.0
_STATIC = {
    "dashboard.js": ("dashboard", "application/javascript"),
    "dashboard.css": ("dashboard", "text/css"),
    **{name: ("report", "application/javascript") for name in scene_scripts(attitude=True)},
}
#: Where ``dashboard.html`` wants the rig renderer's script elements.
_SCENE_SCRIPTS_MARK = "<!-- scene scripts -->"
_SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    "X-Frame-Options": "DENY",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


@dataclass(frozen=True)
class ServerConfig:
    """What the dashboard process is told (pickled to it): the shared block, the token, the rig and its limits.

    ``kind`` is ``"stewart"`` (``rig`` the :class:`~motionbase.platform.rig.StewartRig`, setpoints are actuator
    lengths) or ``"rotary"`` (setpoints are roll, pitch, yaw in rad, ``lower``/``upper`` their limits).
    """

    shm_name: str
    n: int
    token: str
    port: int
    kind: str
    rig_name: str
    rate_hz: float
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    rig: Any = None
    units: str = "m"
    extra: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- request checks


def host_allowed(host: str | None, port: int) -> bool:
    """Is ``host`` (a ``Host`` header) ``localhost`` or an IP literal, with ``port``? (The DNS-rebinding guard.)

    Examples
    --------
    >>> host_allowed("127.0.0.1:8765", 8765), host_allowed("localhost:8765", 8765), host_allowed("[::1]:8765", 8765)
    (True, True, True)
    >>> host_allowed("evil.example:8765", 8765), host_allowed("127.0.0.1:9999", 8765), host_allowed(None, 8765)
    (False, False, False)
    """
    if not host:
        return False
    name, sep, port_text = host.strip().lower().rpartition(":")
    if not sep or port_text != str(port):
        return False
    if name == "localhost":
        return True
    try:
        ipaddress.ip_address(name[1:-1] if name.startswith("[") and name.endswith("]") else name)
    except ValueError:
        return False
    return True


def origin_allowed(origin: str | None, host: str) -> bool:
    """An ``Origin`` header, when present, must be this server's own (``http://`` + the checked ``Host``)."""
    return origin is None or origin.strip().lower() == f"http://{host.strip().lower()}"


def _refuse(status: int, message: str) -> web.Response:
    return web.json_response({"error": message}, status=status)


def _token_ok(request: web.Request, token: str) -> bool:
    return _same_token(request.headers.get(TOKEN_HEADER, ""), token)


def _same_token(given: str, token: str) -> bool:
    return hmac.compare_digest(given.encode("utf-8", "replace"), token.encode("utf-8"))


def _ws_token(msg: Any) -> str:
    """The token in a websocket's first message ``{"token": "…"}`` ("" if it is not that)."""
    if msg.type != WSMsgType.TEXT:
        return ""
    try:
        body = json.loads(msg.data)
    except ValueError:
        return ""
    token = body.get("token") if isinstance(body, dict) else None
    return token if isinstance(token, str) else ""


class _Bucket:
    """A token bucket: ``rate`` per second, at most ``burst`` at once."""

    def __init__(self, rate: float, burst: int) -> None:
        self.rate, self.burst = rate, float(burst)
        self.level, self.at = float(burst), time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.level = min(self.burst, self.level + (now - self.at) * self.rate)
        self.at = now
        if self.level < 1.0:
            return False
        self.level -= 1.0
        return True


# ----------------------------------------------------------------------------- state


class StateBuilder:
    """The streamed state: the snapshot (:func:`~motionbase.live.dashboard.snapshot.snapshot_dict`) plus the
    3D frame, stroke use and telemetry rate.

    A Stewart rig's pose is solved from the safe lengths by the library's forward kinematics, warm-started
    from the previous pose; when it fails the last pose is kept and ``pose_error`` says why (the legs and the
    use bars still show the current lengths).
    """

    def __init__(self, config: ServerConfig) -> None:
        self.config = config
        self.pose = np.zeros(6)
        self.pose_error: str | None = None
        self._values: np.ndarray | None = None
        self._frame: dict | None = None
        self._history: deque[tuple[float, int]] = deque()

    def scene(self) -> dict:
        """The static scene and the run's facts."""
        from motionbase.report import scene

        c = self.config
        if c.kind == "stewart":
            geometry = scene.stewart_scene_geometry(c.rig)
        else:
            geometry = scene.rotary_scene_geometry(np.array(c.lower), np.array(c.upper))
        geometry["live"] = {"rig": c.rig_name, "kind": c.kind, "rate_hz": c.rate_hz, "names": list(c.names),
                            "units": c.units, "lower": list(c.lower), "upper": list(c.upper)}  # fmt: skip
        return geometry

    def frame(self, values: np.ndarray) -> dict:
        """The 3D frame for the setpoints ``values`` (cached while they do not change)."""
        if self._frame is not None and self._values is not None and np.array_equal(values, self._values):
            return self._frame
        from motionbase.report import scene

        c = self.config
        if c.kind == "stewart":
            from motionbase.platform.kinematics import forward_kinematics

            try:
                self.pose = forward_kinematics(c.rig, values, self.pose, check_limits=False).pose
                self.pose_error = None
            except MotionbaseError as err:  # keep the last pose, say so
                self.pose_error = str(err)
            out = scene.stewart_frame(c.rig, self.pose)
            lim = c.rig.limits
            use = scene.stroke_use_fraction(values, lim.min_length, lim.max_length, c.rig.neutral_lengths)
        else:
            out = scene.rotary_frame(values, np.array(c.lower), np.array(c.upper))
            use = np.asarray(out["use"], dtype=float)
        self._values = values.copy()
        self._frame = {
            "poses": _rounded(out["poses"]),
            "use": _rounded(use),
            "value": _rounded(values, 7),
        }
        return self._frame

    def telemetry_rate(self, t: float, samples_used: int) -> float | None:
        """Samples used per second over the last :data:`RATE_WINDOW_S` of loop time."""
        h = self._history
        if not h or t > h[-1][0]:
            h.append((t, samples_used))
        while len(h) > 2 and h[-1][0] - h[1][0] >= RATE_WINDOW_S:
            h.popleft()
        if len(h) < 2 or h[-1][0] <= h[0][0]:
            return None
        return (h[-1][1] - h[0][1]) / (h[-1][0] - h[0][0])

    def state(self, data: np.ndarray, reason: str) -> dict:
        """The JSON state of one snapshot (``started`` False until the loop published its first)."""
        snap = snapshot_dict(data, reason)
        snap["started"] = snap["seq"] > 0
        if snap["started"]:
            values = np.asarray(snap["values"], dtype=float)
            snap["frame"] = self.frame(values)
            snap["use"] = snap["frame"]["use"]
            snap["telemetry"]["rate_hz"] = self.telemetry_rate(snap["t"], snap["telemetry"]["samples_used"])
        else:
            snap["frame"], snap["use"] = None, None
            snap["telemetry"]["rate_hz"] = None
        snap["pose"] = _rounded(self.pose, 7) if self.config.kind == "stewart" else None
        snap["pose_error"] = self.pose_error
        return snap


def _rounded(a: Any, digits: int = 6) -> list[float | None]:
    return [round(float(v), digits) if math.isfinite(float(v)) else None for v in np.asarray(a).ravel()]


# ----------------------------------------------------------------------------- the app


class _Hub:
    """The newest state text, its version, and the pages waiting for the next one."""

    def __init__(self) -> None:
        self.text = "{}"
        self.version = 0
        self.changed = asyncio.Condition()
        self.sockets: set[web.WebSocketResponse] = set()
        self.ended = False

    async def put(self, text: str) -> None:
        async with self.changed:
            self.text, self.version = text, self.version + 1
            self.changed.notify_all()


def make_app(config: ServerConfig, reader: SnapshotReader, builder: StateBuilder) -> web.Application:
    """The aiohttp application (routes and checks in the module docstring); :func:`serve` runs it."""
    app = web.Application(middlewares=[_guard], client_max_size=4096)
    app["config"], app["reader"], app["builder"], app["hub"] = config, reader, builder, _Hub()
    app["bucket"] = _Bucket(COMMAND_RATE_HZ, COMMAND_BURST)
    app["command_lock"] = asyncio.Lock()
    app["counts"] = {"commands": 0, "refused": 0}
    app["scene_text"] = json.dumps(builder.scene(), separators=(",", ":"))
    app.router.add_get("/", _index)
    app.router.add_get("/static/{name}", _static)
    app.router.add_get("/scene.json", _scene)
    app.router.add_get("/ws", _websocket)
    app.router.add_post("/api/command", _command)
    return app


@web.middleware
async def _guard(request: web.Request, handler: Any) -> web.StreamResponse:
    """The Host check on every route, and the security headers on every answer."""
    config: ServerConfig = request.app["config"]
    if not host_allowed(request.headers.get("Host"), config.port):
        request.app["counts"]["refused"] += 1
        response: web.StreamResponse = _refuse(403, "Host must be localhost or an IP address with the dashboard's port")
    else:
        try:
            response = await handler(request)
        except web.HTTPException as exc:  # 404, 405: JSON too, with the same headers
            response = _refuse(exc.status, exc.reason)
    if not response.prepared:
        response.headers.update(_SECURITY_HEADERS)
    return response


async def _index(request: web.Request) -> web.Response:
    from importlib import resources

    html = resources.files("motionbase.live.dashboard").joinpath("static", "dashboard.html").read_text("utf-8")
    tags = "\n    ".join(f'<script src="/static/{name}"></script>' for name in scene_scripts(attitude=False))
    return web.Response(text=html.replace(_SCENE_SCRIPTS_MARK, tags), content_type="text/html", charset="utf-8")


async def _static(request: web.Request) -> web.Response:
    name = request.match_info["name"]
    if name not in _STATIC:
        return _refuse(404, f"no such file: {name}")
    package, content_type = _STATIC[name]
    if package == "report":
        text = static_text(name)
    else:
        from importlib import resources

        text = resources.files("motionbase.live.dashboard").joinpath("static", name).read_text("utf-8")
    return web.Response(text=text, content_type=content_type, charset="utf-8")


async def _scene(request: web.Request) -> web.Response:
    return web.Response(text=request.app["scene_text"], content_type="application/json")


async def _websocket(request: web.Request) -> web.StreamResponse:
    hub: _Hub = request.app["hub"]
    if not origin_allowed(request.headers.get("Origin"), request.headers["Host"]):
        request.app["counts"]["refused"] += 1
        return _refuse(403, "Origin is not the dashboard's own")
    if len(hub.sockets) >= MAX_CLIENTS:
        return _refuse(503, f"at most {MAX_CLIENTS} pages at once")
    ws = web.WebSocketResponse(max_msg_size=4096, compress=False)
    await ws.prepare(request)
    try:  # the token first (nothing is sent before it)
        first = await ws.receive(timeout=WS_AUTH_TIMEOUT_S)
    except TimeoutError:
        first = None
    if first is None or not _same_token(_ws_token(first), request.app["config"].token):
        request.app["counts"]["refused"] += 1
        await ws.close(code=4403, message=b"the first message must be the run's token")
        return ws
    if len(hub.sockets) >= MAX_CLIENTS:
        await ws.close(code=1013, message=f"at most {MAX_CLIENTS} pages at once".encode())
        return ws
    hub.sockets.add(ws)
    request.app["reader"].set_clients(len(hub.sockets))
    sender = asyncio.create_task(_send_states(ws, hub))
    try:
        async for msg in ws:  # the page sends nothing that matters; commands go by POST with the token
            if msg.type == WSMsgType.ERROR:
                break
    finally:
        sender.cancel()
        hub.sockets.discard(ws)
        request.app["reader"].set_clients(len(hub.sockets))
    return ws


async def _send_states(ws: web.WebSocketResponse, hub: _Hub) -> None:
    """The newest state each time there is one (never a queue of old ones)."""
    seen = -1
    try:
        while not ws.closed:
            async with hub.changed:
                await hub.changed.wait_for(lambda: hub.version != seen)
                seen, text = hub.version, hub.text
            await ws.send_str(text)
    except (ConnectionError, RuntimeError, asyncio.CancelledError):
        pass


async def _command(request: web.Request) -> web.Response:
    app = request.app
    config: ServerConfig = app["config"]
    counts = app["counts"]
    if not origin_allowed(request.headers.get("Origin"), request.headers["Host"]):
        counts["refused"] += 1
        return _refuse(403, "Origin is not the dashboard's own")
    if not _token_ok(request, config.token):
        counts["refused"] += 1
        return _refuse(403, f"missing or wrong {TOKEN_HEADER} (the token printed on the terminal)")
    try:
        body = json.loads(await request.text())
        name = body["command"]
        if name not in COMMANDS:
            raise ValueError(name)
    except (ValueError, KeyError, TypeError):
        return _refuse(400, 'expected {"command": "pause" | "resume" | "park" | "estop"}')
    if app["hub"].ended:
        return _refuse(409, "the run has ended")
    reader: SnapshotReader = app["reader"]
    if name == "estop":  # the latch: no rate limit, no lock, nothing can overwrite it
        reader.latch_estop()
        counts["commands"] += 1
        return web.json_response({"ok": True, "command": name, "seq": None, "acknowledged": await _estopped(reader)})
    if not app["bucket"].take():
        counts["refused"] += 1
        return _refuse(429, f"at most {COMMAND_RATE_HZ:g} commands per second")
    async with app["command_lock"]:  # one at a time: a command is never overwritten before the loop saw it
        seq = reader.send_command(name)
        counts["commands"] += 1
        acknowledged = await _acknowledged(reader, seq)
    return web.json_response({"ok": True, "command": name, "seq": seq, "acknowledged": acknowledged})


async def _estopped(reader: SnapshotReader) -> bool:
    """Did the loop e-stop within :data:`ACK_TIMEOUT_S` (its snapshot says so)?"""
    from motionbase.live.dashboard.snapshot import ENDED, ESTOPPED

    deadline = time.monotonic() + ACK_TIMEOUT_S
    while time.monotonic() < deadline:
        got = reader.read()
        if got is not None and (got[0][ESTOPPED] or got[0][ENDED]):
            return bool(got[0][ESTOPPED])
        await asyncio.sleep(0.005)
    return False


async def _acknowledged(reader: SnapshotReader, seq: int) -> bool:
    from motionbase.live.dashboard.snapshot import ACK, ENDED

    deadline = time.monotonic() + ACK_TIMEOUT_S
    while time.monotonic() < deadline:
        got = reader.read()
        if got is not None and (got[0][ACK] >= seq or got[0][ENDED]):
            return bool(got[0][ACK] >= seq)
        await asyncio.sleep(0.005)
    return False


# ----------------------------------------------------------------------------- the process


async def _stream(app: web.Application, stop: asyncio.Event) -> None:
    """Read the snapshot and publish the state at :data:`STREAM_HZ` until ``stop``; then the final state."""
    reader: SnapshotReader = app["reader"]
    builder: StateBuilder = app["builder"]
    hub: _Hub = app["hub"]
    loop = asyncio.get_running_loop()
    period, due = 1.0 / STREAM_HZ, loop.time()
    last: dict | None = None
    while True:
        stopping = stop.is_set()
        got = reader.read()
        if got is not None:
            last = builder.state(*got)
        if last is not None:
            if stopping:
                last["ended"] = True
                last["exit_reason"] = last["exit_reason"] or "drive stopped"
            last["server"] = {"clients": len(hub.sockets), **app["counts"], "stream_hz": STREAM_HZ}
            hub.ended = hub.ended or last["ended"]
            await hub.put(json.dumps(last, separators=(",", ":")))
        if stopping:
            return
        due = max(due + period, loop.time())
        try:
            await asyncio.wait_for(stop.wait(), due - loop.time())
        except TimeoutError:
            pass


async def _main(config: ServerConfig, sock: socket.socket, conn: Connection, reader: SnapshotReader) -> None:
    builder = StateBuilder(config)
    app = make_app(config, reader, builder)
    if config.kind == "stewart":
        got = reader.read()
        started = got is not None and got[0][0] > 0  # SEQ 0: no snapshot yet (zero lengths are no pose)
        builder.frame(np.asarray(got[0][-config.n :] if started else config.rig.neutral_lengths, dtype=float))
    runner = web.AppRunner(app, handle_signals=False, access_log=None)
    await runner.setup()
    await web.SockSite(runner, sock).start()
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()

    def on_parent() -> None:  # "stop" from the parent, or EOF: the parent is gone
        loop.remove_reader(conn.fileno())
        stop.set()

    loop.add_reader(conn.fileno(), on_parent)
    conn.send("ready")
    await _stream(app, stop)
    await asyncio.sleep(0.1)  # let the senders hand the final state to every page
    for ws in list(app["hub"].sockets):
        await ws.close(message=b"run ended")
    await runner.cleanup()


def serve(sock: socket.socket, config: ServerConfig, conn: Connection) -> None:
    """The dashboard process: attach to the shared block, serve on ``sock`` (bound by the parent) until the
    parent says stop (or goes away); ``conn`` gets ``"ready"`` once the server accepts connections, or the
    error that stopped it.

    SIGINT is ignored: a Ctrl-C at the terminal reaches the whole process group, and the page (and its E-stop)
    must stay up while the loop parks; the server ends when the parent says stop or its pipe closes.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # before asyncio.run (which then installs no handler of its own)
    try:
        os.nice(10)  # on a small machine the loop comes first
    except OSError:
        pass
    shm = SharedMemory(name=config.shm_name)
    reader = SnapshotReader(shm, Layout(config.n))
    try:
        asyncio.run(_main(config, sock, conn, reader))
    except BaseException as err:  # noqa: BLE001 - tell the parent, whatever it was
        try:
            conn.send(f"error: {type(err).__name__}: {err}")
        except OSError:
            pass
        raise
    finally:
        reader.release()
        shm.close()
