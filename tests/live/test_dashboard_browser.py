"""``motionbase drive --dashboard`` end to end: the CLI in a subprocess, headless Chromium on its page.

The rig moves with the telemetry (the drawn states change and the lengths shown are the log's), the mode badge
says running, a click on E-stop brakes the rig to a hold and the stats record it; requests without the token,
and from a page of another origin, are refused.
"""

from __future__ import annotations

import http.server
import json
import re
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import live_support
import numpy as np
import pytest
from browser import Browser, find_chromium

from motionbase.live.loop import MONITOR_ESTOP_REASON
from motionbase.live.sinks import read_actuator_log
from motionbase.vehicle.logfile import write_motion

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(find_chromium() is None, reason="no chromium"),
]


def manoeuvre(path: Path, seconds: float = 120.0) -> Path:
    """The shared test manoeuvre (:func:`live_support.manoeuvre`) written as a motion log at ``path``."""
    return write_motion(live_support.manoeuvre(seconds), path)


def start_drive(*args: str) -> tuple[subprocess.Popen, str]:
    """``motionbase drive ... --dashboard 127.0.0.1:0``; the process and the URL it printed."""
    proc = subprocess.Popen([sys.executable, "-m", "motionbase.cli", "drive", *args, "--dashboard", "127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    line = proc.stdout.readline()
    m = re.match(r"dashboard: (http://127\.0\.0\.1:\d+/#token=[\w-]+)$", line.strip())
    assert m, (line, proc.communicate(timeout=60))
    return proc, m.group(1)


def post(base: str, body: dict, headers: dict) -> int:
    req = urllib.request.Request(base + "api/command", json.dumps(body).encode(), headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as err:
        return err.code


#: The page's last state and the lengths its bars show, as JSON.
SHOWN = (
    "JSON.stringify([window.motionbaseDashboard.lastState,"
    " Array.from(document.querySelectorAll('#bars .value')).map(e => e.textContent)])"
)
#: A command from the dashboard's own page, without the token.
NO_TOKEN_FETCH = (
    "fetch('/api/command', {method: 'POST', body: JSON.stringify({command: 'estop'}),"
    " headers: {'Content-Type': 'application/json'}}).then(r => r.status)"
)


def button_centre(page, selector: str) -> tuple[float, float]:
    r = page.evaluate(f"(() => {{ const b = document.querySelector({selector!r}).getBoundingClientRect();"
                      " return [b.x + b.width / 2, b.y + b.height / 2]; })()")  # fmt: skip
    return r[0], r[1]


def test_the_dashboard_shows_the_rig_live_and_its_estop_parks_nothing_but_brakes_and_is_recorded(tmp_path):
    log, out, stats_path = manoeuvre(tmp_path / "m.csv"), tmp_path / "drive.csv", tmp_path / "stats.json"
    proc, url = start_drive("--source", f"replay:{log}", "--sink", f"file:{out}", "--rate", "500",
                            "--stats", str(stats_path))  # fmt: skip
    base = url.split("#")[0]
    try:
        with Browser.launch() as browser:
            page = browser.open(url, width=1366, height=768)
            api = "window.motionbaseDashboard"
            page.wait_for(f"{api}.lastState && {api}.lastState.mode === 'running'", timeout=120)
            assert page.evaluate("location.hash") == ""  # the token left the address bar
            assert page.evaluate("document.getElementById('mode').textContent") == "running"
            assert "mode-running" in page.evaluate("document.getElementById('mode').className")
            # The stream: count messages over 3 s of the browser's own clock.
            m0, d0 = page.evaluate(f"[{api}.messages, {api}.view.draws]")
            t0 = time.monotonic()
            states = []
            while time.monotonic() - t0 < 3.0:
                states.append(page.evaluate(SHOWN))
                time.sleep(0.2)
            rate = page.evaluate(f"{api}.rate()")
            m1, d1 = page.evaluate(f"[{api}.messages, {api}.view.draws]")
            print(f"stream: {(m1 - m0) / (time.monotonic() - t0):.1f} messages/s (page's own count: {rate:.1f}/s); "
                  f"{d1 - d0} draws")  # fmt: skip
            assert m1 - m0 >= 20 * 2 and d1 - d0 >= 20 * 2  # >= 20 Hz, with slack for a busy machine
            # A request without the token is refused; one from this page's origin without it too.
            assert post(base, {"command": "estop"}, {"Content-Type": "application/json"}) == 403
            no_token = page.evaluate(NO_TOKEN_FETCH)
            assert no_token == 403
            # Pause and Resume with real clicks: the safety stage holds, then runs again.
            visible = "(id => document.getElementById(id).getClientRects().length > 0)"
            assert not page.evaluate(f"{visible}('paused')")
            page.click(*button_centre(page, "#pause"))
            page.wait_for(f"{api}.lastState.mode === 'holding' && {api}.lastState.paused", timeout=10)
            assert page.evaluate(f"{visible}('paused') && document.getElementById('pause').textContent") == "Resume"
            page.click(*button_centre(page, "#pause"))
            page.wait_for(f"{api}.lastState.mode === 'running' && !{api}.lastState.paused", timeout=10)
            assert not page.evaluate(f"{visible}('paused')")
            # E-stop: a real click on the big red button.
            x, y = button_centre(page, "#estop")
            page.click(x, y)
            page.wait_for(f"{api}.ended", timeout=30)
            banner = page.evaluate("document.getElementById('ended').textContent")
            final = page.evaluate(f"{api}.lastState")
            answers = page.evaluate(f"{api}.commands")
            errors = [e for e in page.console_errors() if "status of 403" not in e]  # the refused request above
            assert errors == []
            assert all(u.startswith(base) for u in page.requested_urls()), page.requested_urls()
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    print(stdout, stderr)
    assert [a["command"] for a in answers] == ["pause", "resume", "estop"]
    assert all(a["ok"] and a["acknowledged"] for a in answers), answers
    assert proc.returncode == 1 and "dashboard: e-stop" in stderr and "Traceback" not in stderr
    stats = json.loads(stats_path.read_text())
    assert stats["exit_reason"] == MONITOR_ESTOP_REASON and stats["estopped"] and not stats["parked"]
    assert stats["modes"].get("holding", 0) > 0 and stats["modes"].get("estop", 0) >= 2
    assert "run ended" in banner and "e-stop" in banner and final["mode"] == "estop"
    t, lengths = read_actuator_log(out)
    np.testing.assert_array_equal(lengths[-1], lengths[-2])  # braked to a hold: at rest
    np.testing.assert_allclose(final["values"], lengths[-1], atol=1e-6)
    # The rig moved with the telemetry: the states differ, and each shows the log's lengths at its time.
    seen = [json.loads(s) for s in states]
    shown = {round(s["t"], 9): (s, labels) for s, labels in seen if s and s["started"]}
    assert len(shown) >= 5
    poses = {tuple(s["frame"]["poses"]) for s, _ in shown.values()}
    assert len(poses) >= 5  # the platform was drawn moving
    for tt, (s, labels) in shown.items():
        k = int(np.argmin(np.abs(t - tt)))
        assert abs(t[k] - tt) < 1e-6, (tt, t[k])  # the snapshot's tick is a logged tick
        np.testing.assert_allclose(s["values"], lengths[k], atol=1e-9)
        assert labels == [f"{v * 1000:.1f} mm" for v in s["values"]]  # the page shows those lengths


ATTACK_PAGE = """<!doctype html><html><body><script>
const target = "%(base)sapi/command", token = "%(token)s";
const body = JSON.stringify({command: "estop"});
window.results = {};
async function attempt(name, init) {
  try { const r = await fetch(target, init); window.results[name] = r.type + ":" + r.status; }
  catch (e) { window.results[name] = "error:" + e; }
}
window.done = Promise.all([
  attempt("cors", {method: "POST", body, headers: {"Content-Type": "application/json", "X-Motionbase-Token": token}}),
  attempt("no-cors", {method: "POST", mode: "no-cors", body,
                      headers: {"Content-Type": "text/plain", "X-Motionbase-Token": token}}),
  attempt("simple", {method: "POST", mode: "no-cors", body}),
  new Promise(resolve => { const ws = new WebSocket("%(ws)s");
    ws.onmessage = () => { window.results.ws = "message"; resolve(); };
    ws.onerror = () => { window.results.ws = "refused"; resolve(); }; }),
]).then(() => JSON.stringify(window.results));
</script></body></html>"""


def test_a_page_of_another_origin_cannot_command_the_rig_even_knowing_the_token(tmp_path):
    """Another local origin (a second HTTP server on another port) fetches POSTs to the dashboard, CORS and
    no-cors, with the token even, and opens its websocket: all refused; the run is not stopped."""
    log, out, stats_path = manoeuvre(tmp_path / "m.csv", 30.0), tmp_path / "drive.csv", tmp_path / "stats.json"
    proc, url = start_drive("--source", f"replay:{log}", "--sink", f"file:{out}", "--rate", "200",
                            "--duration", "12", "--stats", str(stats_path))  # fmt: skip
    base, token = url.split("#")[0], url.split("#token=")[1]
    ws = base.replace("http://", "ws://") + "ws"
    (tmp_path / "attack.html").write_text(ATTACK_PAGE % {"base": base, "token": token, "ws": ws})
    handler = lambda *a, **kw: http.server.SimpleHTTPRequestHandler(*a, directory=str(tmp_path), **kw)  # noqa: E731
    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    try:
        with Browser.launch() as browser:
            page = browser.open(f"http://127.0.0.1:{evil.server_address[1]}/attack.html")
            results = json.loads(page.evaluate("window.done", timeout=30))
        print(results)
        assert results["cors"].startswith("error:")  # the preflight got no CORS answer: nothing was sent
        assert results["no-cors"] == "opaque:0" and results["simple"] == "opaque:0"  # sent, refused, unreadable
        assert results["ws"] == "refused"
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        evil.shutdown()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    stats = json.loads(stats_path.read_text())
    assert stats["exit_reason"] == "duration reached" and stats["parked"] and not stats["estopped"]


def test_the_rotary_rig_on_its_simulated_plant_is_shown_live_until_the_run_ends(tmp_path):
    out, stats_path = tmp_path / "rotary.csv", tmp_path / "stats.json"
    proc, url = start_drive("--rig", "rotary-3dof", "--plant", "sim", "--source", "jsbsim:b737-turns", "--sink",
                            f"file:{out}", "--rate", "200", "--duration", "8", "--stats", str(stats_path))  # fmt: skip
    try:
        with Browser.launch() as browser:
            page = browser.open(url, width=1366, height=768)
            api = "window.motionbaseDashboard"
            page.wait_for(f"{api}.lastState && {api}.lastState.mode === 'running'", timeout=240)
            assert page.evaluate("document.querySelectorAll('#bars .bar').length") == 3
            first = page.evaluate(f"[{api}.lastState.values, {api}.view.draws]")
            time.sleep(2.0)
            later = page.evaluate(f"[{api}.lastState.values, {api}.view.draws]")
            labels = page.evaluate("Array.from(document.querySelectorAll('#bars .value')).map(e => e.textContent)")
            page.wait_for(f"{api}.ended", timeout=60)
            banner = page.evaluate("document.getElementById('ended').textContent")
            assert page.console_errors() == []
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert first[0] != later[0] and later[1] > first[1]  # the rig turned, and was drawn turning
    assert all(label.endswith("°") for label in labels)
    assert "run ended: duration reached (parked)" in banner
    assert json.loads(stats_path.read_text())["parked"]
