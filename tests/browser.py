"""A tiny headless-Chromium driver for tests, over the DevTools protocol on a pipe.

Chromium is started with ``--remote-debugging-pipe``: it reads protocol
messages (JSON, each ended by a NUL byte) from file descriptor 3 and writes its
answers and events to descriptor 4.  That needs no port, no HTTP and no
websocket library; only the standard library.

::

    with Browser.launch() as browser:
        page = browser.open("file:///tmp/report.html")
        page.evaluate("document.title")
        png = page.screenshot()
        page.console_errors()   # console.error calls and uncaught exceptions

The browser process is always killed on exit from the ``with`` block, even
when a test fails or a call times out.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

#: The flags the workplace asks for (root, no GPU, no network chatter), plus a
#: software WebGL so that 3D plots render without a GPU.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--hide-scrollbars",
    "--mute-audio",
    "--disable-dev-shm-usage",
)

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")


def find_chromium() -> str | None:
    """Path of a Chromium binary: ``$MOTIONBASE_CHROMIUM`` or the first on ``PATH``."""
    env = os.environ.get("MOTIONBASE_CHROMIUM")
    if env:
        return env if Path(env).is_file() else shutil.which(env)
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


class BrowserError(RuntimeError):
    """The browser died, timed out or answered a command with an error."""


class Browser:
    """One headless Chromium process and its DevTools pipe."""

    def __init__(
        self, proc: subprocess.Popen, to_browser: int, from_browser: int, profile: tempfile.TemporaryDirectory
    ):
        self._proc = proc
        self._out = to_browser
        self._in = from_browser
        self._profile = profile
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []

    @classmethod
    def launch(cls, binary: str | None = None, width: int = 1400, height: int = 1000) -> Browser:
        binary = binary or find_chromium()
        if binary is None:
            raise BrowserError("no chromium binary found (set MOTIONBASE_CHROMIUM or install chromium)")
        profile = tempfile.TemporaryDirectory(prefix="motionbase-chromium-")
        # Two pipes: ours → browser's fd 3, browser's fd 4 → ours.  Python's own
        # descriptors are non-inheritable (PEP 446), so with close_fds=False the
        # child keeps only 0-2 and the two made in child_fds.
        cmd_r, cmd_w = os.pipe()
        evt_r, evt_w = os.pipe()

        def child_fds():
            # Lift both ends clear of 3 and 4 first, so neither dup2 clobbers the other.
            high_r, high_w = fcntl.fcntl(cmd_r, fcntl.F_DUPFD, 10), fcntl.fcntl(evt_w, fcntl.F_DUPFD, 10)
            os.dup2(high_r, 3)
            os.dup2(high_w, 4)
            os.close(high_r)
            os.close(high_w)

        args = [
            binary,
            *FLAGS,
            f"--user-data-dir={profile.name}",
            f"--window-size={width},{height}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        # The browser's own log goes to $MOTIONBASE_CHROMIUM_LOG when set (for debugging a failing launch).
        with open(os.environ.get("MOTIONBASE_CHROMIUM_LOG") or os.devnull, "ab") as log:
            proc = subprocess.Popen(
                args,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=log,
                close_fds=False,
                preexec_fn=child_fds,
                start_new_session=True,
            )
        os.close(cmd_r)
        os.close(evt_w)
        return cls(proc, cmd_w, evt_r, profile)

    # ------------------------------------------------------------------ protocol

    def send(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 10.0) -> dict:
        """Send one command and wait for its answer; events met meanwhile go to :attr:`events`."""
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._out, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for_event(self, method: str, session: str | None = None, timeout: float = 10.0) -> dict:
        """The first event ``method`` (already received or arriving within ``timeout``)."""
        for i, e in enumerate(self.events):
            if e.get("method") == method and (session is None or e.get("sessionId") == session):
                return self.events.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            e = self._read(deadline)
            if e.get("method") == method and (session is None or e.get("sessionId") == session):
                return e
            self.events.append(e)

    def _read(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError("timed out waiting for the browser")
            ready, _, _ = select.select([self._in], [], [], left)
            if not ready:
                continue
            chunk = os.read(self._in, 1 << 20)
            if not chunk:
                raise BrowserError(f"the browser closed its pipe (exit code {self._proc.poll()})")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    # ------------------------------------------------------------------ pages

    def open(
        self, url: str, width: int = 1400, height: int = 1000, timeout: float = 20.0, init_script: str | None = None
    ) -> Page:
        """A new tab showing ``url``, with console, exceptions and network recorded; waits for load.

        ``init_script``, when given, runs in the page before any of its own scripts (an observer).
        """
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        page = Page(self, session)
        for domain in ("Runtime", "Page", "Network", "Log"):
            page.send(f"{domain}.enable")
        page.send(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
        )
        if init_script:
            page.send("Page.addScriptToEvaluateOnNewDocument", {"source": init_script})
        page.send("Page.navigate", {"url": url})
        self.wait_for_event("Page.loadEventFired", session, timeout)
        return page

    def close(self) -> None:
        try:
            if self._proc.poll() is None:
                try:
                    self.send("Browser.close", timeout=3.0)
                except (BrowserError, OSError):
                    pass
                try:
                    self._proc.wait(timeout=3.0)
                except subprocess.TimeoutExpired:
                    pass
        finally:
            if self._proc.poll() is None:
                os.killpg(self._proc.pid, 9)  # its own session: the browser and its helpers only
                self._proc.wait(timeout=5.0)
            for fd in (self._out, self._in):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Page:
    """One attached tab."""

    def __init__(self, browser: Browser, session: str):
        self.browser = browser
        self.session = session

    def send(self, method: str, params: dict | None = None, timeout: float = 10.0) -> dict:
        return self.browser.send(method, params, self.session, timeout)

    def evaluate(self, expression: str, timeout: float = 10.0):
        """Value of a JavaScript expression (promises awaited); a thrown error raises BrowserError."""
        result = self.send(
            "Runtime.evaluate", {"expression": expression, "awaitPromise": True, "returnByValue": True}, timeout
        )
        if "exceptionDetails" in result:
            d = result["exceptionDetails"]
            raise BrowserError(f"JavaScript error: {d.get('exception', {}).get('description') or d.get('text')}")
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 10.0, interval: float = 0.1):
        """Poll a JavaScript expression until it is truthy; return its value."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise BrowserError(f"timed out waiting for {expression!r}")
            time.sleep(interval)

    def click(self, x: float, y: float) -> None:
        """A real left click (press and release) at page coordinates, as a user's mouse gives."""
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1})

    def screenshot(self, full_page: bool = True) -> bytes:
        """PNG of the viewport, or of the whole page."""
        params: dict = {"format": "png"}
        if full_page:
            size = self.send("Page.getLayoutMetrics")["cssContentSize"]
            params["clip"] = {"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1}
            params["captureBeyondViewport"] = True
        return base64.b64decode(self.send("Page.captureScreenshot", params, timeout=30.0)["data"])

    def _events(self, method: str) -> list[dict]:
        return [
            e["params"] for e in self.browser.events if e.get("method") == method and e.get("sessionId") == self.session
        ]

    def console_errors(self) -> list[str]:
        """``console.error``/``console.assert`` calls, uncaught exceptions and error log entries so far."""
        self.evaluate("0")  # flush: events sent before this answer are now in the list
        errors = []
        for p in self._events("Runtime.consoleAPICalled"):
            if p["type"] in ("error", "assert"):
                errors.append(
                    "console."
                    + p["type"]
                    + ": "
                    + " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
                )
        for p in self._events("Runtime.exceptionThrown"):
            d = p["exceptionDetails"]
            errors.append("exception: " + (d.get("exception", {}).get("description") or d.get("text", "")))
        for p in self._events("Log.entryAdded"):
            if p["entry"]["level"] == "error":
                errors.append(f"log: {p['entry']['text']} {p['entry'].get('url', '')}".strip())
        return errors

    def requested_urls(self) -> list[str]:
        """Every URL the page asked the network stack for (documents, scripts, images, XHR, fetch)."""
        self.evaluate("0")
        return [p["request"]["url"] for p in self._events("Network.requestWillBeSent")]

    def wheel(self, x: float, y: float, delta_y: float = -120.0) -> None:
        """A real mouse-wheel turn at page coordinates (negative ``delta_y``: away from the user, zoom in)."""
        self.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y})
        self.send("Input.dispatchMouseEvent", {"type": "mouseWheel", "x": x, "y": y, "deltaX": 0, "deltaY": delta_y})

    def drag(self, x0: float, y0: float, x1: float, y1: float, steps: int = 8) -> None:
        """A real left-button drag from (x0, y0) to (x1, y1) in ``steps`` moves."""
        left = {"button": "left", "clickCount": 1}
        self.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x0, "y": y0})
        self.send("Input.dispatchMouseEvent", {"type": "mousePressed", "x": x0, "y": y0, **left})
        for i in range(1, steps + 1):
            x, y = x0 + (x1 - x0) * i / steps, y0 + (y1 - y0) * i / steps
            self.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y, "buttons": 1, **left})
        self.send("Input.dispatchMouseEvent", {"type": "mouseReleased", "x": x1, "y": y1, **left})

    def double_click(self, x: float, y: float) -> None:
        """A real left double click at page coordinates."""
        self.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y})
        for count in (1, 2):
            for kind in ("mousePressed", "mouseReleased"):
                self.send(
                    "Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left", "clickCount": count}
                )

    def hover(self, x: float, y: float) -> None:
        """Move the mouse (no button) to page coordinates."""
        self.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y})
