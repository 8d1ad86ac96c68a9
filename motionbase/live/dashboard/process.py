"""Starting and stopping the dashboard: bind, spawn the server process, hand ``drive`` its monitor.

::

    with start_dashboard(stage, rig, "127.0.0.1", 0, rate_hz=500) as board:
        print(board.url)                       # http://127.0.0.1:PORT/#token=…
        drive(stage, source, sink, monitor=board.monitor)

The socket is bound here, in the loop's process, so that a port in use is one line before anything starts (and
port 0 resolves to the real port), then passed to the server process, started with the ``spawn`` method: a
fresh interpreter, whose Python never holds the loop's GIL and which inherits none of the loop's state.
"""

from __future__ import annotations

import errno
import multiprocessing
import secrets
import socket
from multiprocessing.shared_memory import SharedMemory
from typing import Any

import numpy as np

from motionbase.errors import ConfigError
from motionbase.live.dashboard.server import ServerConfig, serve
from motionbase.live.dashboard.snapshot import Layout, SnapshotReader, SnapshotWriter

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "Dashboard", "parse_address", "start_dashboard"]

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
#: How long the server process may take to import, compile and listen, s.
START_TIMEOUT_S = 60.0
#: How long the server may take to send the final state and stop, s.
STOP_TIMEOUT_S = 3.0


def parse_address(text: str | None) -> tuple[str, int]:
    """``HOST:PORT``, ``:PORT``, ``PORT`` or ``HOST`` (empty or None: :data:`DEFAULT_HOST`:``DEFAULT_PORT``).

    Examples
    --------
    >>> parse_address(None), parse_address("0"), parse_address("127.0.0.1:9000"), parse_address("[::1]:80")
    (('127.0.0.1', 8765), ('127.0.0.1', 0), ('127.0.0.1', 9000), ('::1', 80))
    """
    raw = (text or "").strip()
    if not raw:
        return DEFAULT_HOST, DEFAULT_PORT
    if raw.isdigit():
        host, port_text = DEFAULT_HOST, raw
    elif raw.startswith("["):
        host, _, rest = raw[1:].partition("]")
        port_text = rest.removeprefix(":") or str(DEFAULT_PORT)
    elif raw.count(":") == 1:
        host, _, port_text = raw.partition(":")
        host = host or DEFAULT_HOST
    else:
        host, port_text = raw, str(DEFAULT_PORT)
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise ConfigError(f"dashboard: expected HOST:PORT with a port from 0 to 65535, got {text!r}")
    return host, int(port_text)


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    try:
        sock = socket.create_server((host, port), family=family, backlog=16)
    except OSError as err:
        if err.errno == errno.EADDRINUSE:
            raise ConfigError(f"dashboard: {host}:{port} is in use; choose another port (0: any free one)") from None
        raise ConfigError(f"dashboard: cannot listen on {host}:{port}: {err.strerror or err}") from None
    sock.set_inheritable(False)
    return sock


class Dashboard:
    """A running dashboard: its :attr:`url` (with the token), the loop's :attr:`monitor`, :meth:`close`."""

    def __init__(self, process: Any, conn: Any, shm: SharedMemory, layout: Layout, host: str, port: int, token: str):
        self.process, self._conn, self._shm, self.layout = process, conn, shm, layout
        self.host, self.port, self.token = host, port, token
        self.monitor = SnapshotWriter(shm, layout)
        self._closed = False

    @property
    def origin(self) -> str:
        """``http://HOST:PORT`` (a wildcard address is shown as the loopback one)."""
        host = {"0.0.0.0": "127.0.0.1", "::": "::1"}.get(self.host, self.host)
        return f"http://[{host}]:{self.port}" if ":" in host else f"http://{host}:{self.port}"

    @property
    def url(self) -> str:
        """The page's address with the token in the fragment (never sent to any server)."""
        return f"{self.origin}/#token={self.token}"

    def reader(self) -> SnapshotReader:
        """A reader of the shared block (tests; benchmarks): the snapshot, the command word, the pages connected."""
        return SnapshotReader(self._shm, self.layout)

    def close(self) -> None:
        """Tell the server to send the final state and stop; terminate it if it does not, kill it if that fails too
        (a stopped process ignores SIGTERM until continued); free the shared block."""
        if self._closed:
            return
        self._closed = True
        try:
            try:
                self._conn.send("stop")
            except OSError:
                pass
            self.process.join(STOP_TIMEOUT_S)
            if self.process.is_alive():
                self.process.terminate()
                self.process.join(STOP_TIMEOUT_S)
            if self.process.is_alive():  # stopped (SIGSTOP) or stuck: SIGTERM waits; at exit Python would join it
                self.process.kill()
                self.process.join(STOP_TIMEOUT_S)
        finally:
            self._conn.close()
            self.monitor.release()
            self._shm.close()
            self._shm.unlink()

    def __enter__(self) -> Dashboard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start_dashboard(
    stage: Any, rig: Any, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, rate_hz: float, rig_name: str = ""
) -> Dashboard:
    """Bind ``host:port``, start the server process and wait until it serves; the :class:`Dashboard`.

    Parameters
    ----------
    stage : the loop's :class:`~motionbase.live.loop.RigStage` (``n`` setpoints, ``safety_model`` limits).
    rig : the :class:`~motionbase.platform.rig.StewartRig` (drawn from its geometry; lengths → pose by forward
        kinematics) or the rotary rig (drawn from the setpoint angles).
    host, port : where to listen; port 0 takes any free port (:attr:`Dashboard.url` names it).
    rate_hz : the loop's rate (shown on the page).
    rig_name : shown on the page.

    Raises
    ------
    ConfigError
        The port is in use or the address cannot be bound (naming ``dashboard``), or the server did not start.
    """
    sock = _bind(host, port)
    bound_port = sock.getsockname()[1]
    kind = "rotary" if getattr(rig, "kind", "") == "rotary" else "stewart"
    model = stage.safety_model
    n = int(stage.n)
    if kind == "stewart":
        names: tuple[str, ...] = tuple(f"actuator {j + 1}" for j in range(n))
        units = "m"
    else:
        names, units = ("roll", "pitch", "yaw")[:n], "rad"
    layout = Layout(n)
    shm = SharedMemory(create=True, size=layout.size)
    np.ndarray((layout.size,), dtype=np.uint8, buffer=shm.buf)[:] = 0
    token = secrets.token_urlsafe(16)
    config = ServerConfig(
        shm_name=shm.name, n=n, token=token, port=bound_port, kind=kind, rig_name=rig_name or getattr(rig, "name", ""),
        rate_hz=float(rate_hz), names=names, lower=tuple(float(v) for v in model.lower),
        upper=tuple(float(v) for v in model.upper), rig=rig if kind == "stewart" else None, units=units,
    )  # fmt: skip
    ctx = multiprocessing.get_context("spawn")
    parent, child = ctx.Pipe()
    process = ctx.Process(target=serve, args=(sock, config, child), name="motionbase-dashboard", daemon=True)
    try:
        process.start()
    finally:
        sock.close()  # the server process has its own copy
        child.close()
    board = Dashboard(process, parent, shm, layout, host, bound_port, token)
    try:
        message = parent.recv() if parent.poll(START_TIMEOUT_S) else "error: no answer"
    except EOFError:
        message = "error: the dashboard process ended"
    if message != "ready":
        board.close()
        raise ConfigError(f"dashboard: the server did not start ({message.removeprefix('error: ')})")
    return board
