"""The registry of built-in run kinds a sweep can vary: the one place to add one.

A kind's module defines its :class:`~motionbase.sweep.run_kind.RunKind` as a module constant and
does not import this registry (that would be an import cycle).  :func:`run_kind` imports a kind's
module only when that kind is asked for: a hydraulic sweep does not pay for importing the cueing stack
(seconds).  To add a kind: add its name to :data:`KIND_NAMES` and its import to :func:`run_kind`.
"""

from __future__ import annotations

from motionbase.errors import ConfigError
from motionbase.sweep.run_kind import RunKind

#: Names of the built-in run kinds.
KIND_NAMES = ("cue", "hydraulic", "rotary")


def run_kind(name: str) -> RunKind:
    """The built-in run kind ``name``.

    Raises
    ------
    ConfigError
        No run kind has that name.
    """
    if name == "hydraulic":
        from motionbase.sweep.hydraulic_run import HYDRAULIC

        return HYDRAULIC
    if name == "cue":
        from motionbase.sweep.cue_run import CUE

        return CUE
    if name == "rotary":
        from motionbase.sweep.rotary_run import ROTARY

        return ROTARY
    raise ConfigError(f"kind: must be one of {', '.join(KIND_NAMES)}, got {name!r}")


def run_kinds() -> dict[str, RunKind]:
    """Every built-in run kind by name (imports them all)."""
    return {name: run_kind(name) for name in KIND_NAMES}


__all__ = ["KIND_NAMES", "run_kind", "run_kinds"]
