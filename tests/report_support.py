"""Helpers shared by the report tests: a test manoeuvre, decoding the page's embedded data."""

import base64
import json
import os
import re
from pathlib import Path

import numpy as np

from motionbase.motion import STANDARD_GRAVITY, VehicleMotion


def manoeuvre(duration=12.0, rate=50.0, scale=1.0) -> VehicleMotion:
    """From rest: a surge, a sway and a heave pulse with roll, pitch and yaw rate pulses, so that all six legs move."""
    t = np.arange(int(round(duration * rate)) + 1) / rate

    def bump(t0, width):
        return np.exp(-0.5 * ((t - t0) / width) ** 2)

    f = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (len(t), 1))
    f[:, 0] += scale * 3.0 * bump(3.0, 0.8)
    f[:, 1] += scale * 1.5 * bump(6.0, 0.6)
    f[:, 2] -= scale * 2.0 * bump(9.0, 0.5)
    w = np.zeros((len(t), 3))
    w[:, 0] = scale * 0.3 * bump(5.0, 0.7)
    w[:, 1] = scale * 0.15 * bump(7.0, 0.5)
    w[:, 2] = scale * 0.2 * bump(8.0, 0.8)
    return VehicleMotion(t, f, w, np.gradient(w, t, axis=0), np.cumsum(w, axis=0) / rate)


def embedded(text: str, element_id: str):
    m = re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', text, re.S)
    assert m, f"no embedded {element_id}"
    return json.loads(m.group(1))


def decode(array):
    """A plotly.js typed-array spec ({dtype, bdata}) or a plain list, as a NumPy array."""
    if isinstance(array, dict):
        return np.frombuffer(base64.b64decode(array["bdata"]), dtype="<" + array["dtype"])
    return np.asarray(array, dtype=float)


def xyz(trace):
    return np.stack([np.asarray(trace[a], dtype=float) for a in "xyz"], axis=-1)


def leg_traces(fig):
    return fig["meta"]["leg_traces"]


def plotly_in(text: str) -> bool:
    """Whether the page carries plotly.js (gzip + base64 in its ``mb-plotly-gz`` element)."""
    return 'id="mb-plotly-gz"' in text


def assert_self_contained(text: str) -> None:
    """The page embeds plotly.js at most once (packed) and names nothing to fetch (shared by the report tests)."""
    import gzip

    from plotly.offline import get_plotlyjs

    bundle = get_plotlyjs()
    assert bundle not in text, "plotly.js is embedded packed, not as text"
    packed = re.findall(r'<script type="application/octet-stream" id="mb-plotly-gz">([^<]*)</script>', text)
    assert len(packed) <= 1, "the plotly.js bundle must be embedded at most once"
    if packed:
        assert gzip.decompress(base64.b64decode(packed[0])).decode("utf-8") == bundle
    rest = text.replace(packed[0], "") if packed else text
    # Nothing outside the bundle may name a resource to fetch.
    fetches = re.findall(r"""(?:src|href|action|poster|data)\s*=\s*["']?\s*(?:https?:)?//""", rest, re.I)
    assert fetches == []
    assert not re.search(r"url\(\s*['\"]?\s*(?:https?:)?//", rest, re.I)
    assert not re.search(r"@import|<link\b|<iframe\b|<script[^>]*\bsrc=", rest, re.I)
    assert not re.search(r"\bfetch\(|XMLHttpRequest|cdn\.plot\.ly|https?://", rest)
    # Images (an experiment's figures) are inline.
    assert all(src.startswith("data:") for src in re.findall(r"""\bsrc\s*=\s*["']([^"']*)""", rest, re.I))


def artifacts_dir(tmp_path: Path) -> Path:
    """Where screenshots go: ``$MOTIONBASE_ARTIFACTS``, else the test's tmp_path."""
    path = Path(os.environ.get("MOTIONBASE_ARTIFACTS") or tmp_path)
    path.mkdir(parents=True, exist_ok=True)
    return path
