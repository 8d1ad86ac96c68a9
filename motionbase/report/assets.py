"""The page assets shipped as package data (``motionbase/report/static/``): style sheets and scripts.

The report (:mod:`motionbase.report.render`) and the live dashboard
(:mod:`motionbase.live.dashboard`) embed or serve the same files, so the rig is
drawn by one renderer (``scene3d.js`` and the files it needs, named in load order
by :func:`scene_scripts`) in both.  Foundation layer: standard library only.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

__all__ = ["scene_scripts", "static_bytes", "static_text"]

#: The rig renderer's scripts in load order: each needs only those before it.
_SCENE_SCRIPTS = ("canvas_fit.js", "scene_geometry.js", "scene_overlay.js", "scene3d.js")


def scene_scripts(attitude: bool) -> tuple[str, ...]:
    """The scripts that draw the rig (``window.MotionbaseScene``), in load order, and with ``attitude`` the
    artificial horizon's (``window.MotionbaseAttitude``, which needs ``canvas_fit.js``) after them.

    Examples
    --------
    >>> scene_scripts(attitude=False)
    ('canvas_fit.js', 'scene_geometry.js', 'scene_overlay.js', 'scene3d.js')
    >>> scene_scripts(attitude=True)[-1]
    'attitude.js'
    """
    return (*_SCENE_SCRIPTS, "attitude.js") if attitude else _SCENE_SCRIPTS


@cache
def static_text(name: str) -> str:
    """A file of ``motionbase/report/static/`` as text (UTF-8)."""
    return resources.files("motionbase.report").joinpath("static", name).read_text(encoding="utf-8")


@cache
def static_bytes(name: str) -> bytes:
    """A file of ``motionbase/report/static/`` as bytes."""
    return resources.files("motionbase.report").joinpath("static", name).read_bytes()
