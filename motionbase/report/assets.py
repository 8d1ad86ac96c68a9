"""The page assets shipped as package data (``motionbase/report/static/``): style sheets and scripts.

The report (:mod:`motionbase.report.render`) and the live dashboard
(:mod:`motionbase.live.dashboard`) embed or serve the same files, so the rig is
drawn by one renderer (``scene3d.js``) in both.  Foundation layer: standard
library only.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

__all__ = ["static_bytes", "static_text"]


@cache
def static_text(name: str) -> str:
    """A file of ``motionbase/report/static/`` as text (UTF-8)."""
    return resources.files("motionbase.report").joinpath("static", name).read_text(encoding="utf-8")


@cache
def static_bytes(name: str) -> bytes:
    """A file of ``motionbase/report/static/`` as bytes."""
    return resources.files("motionbase.report").joinpath("static", name).read_bytes()
