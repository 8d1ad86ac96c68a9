"""The registry of built-in run kinds a sweep can vary: the one place to add one."""

from __future__ import annotations

from motionbase.errors import ConfigError
from motionbase.sweep.run_kind import RunKind

RUN_KINDS: dict[str, RunKind] = {}


def register(kind: RunKind) -> RunKind:
    """Add ``kind`` to :data:`RUN_KINDS` (by its name) and return it."""
    RUN_KINDS[kind.name] = kind
    return kind


def run_kind(name: str) -> RunKind:
    """The registered run kind ``name``.

    Raises
    ------
    ConfigError
        No run kind has that name.
    """
    try:
        return RUN_KINDS[name]
    except KeyError:
        raise ConfigError(f"kind: must be one of {', '.join(sorted(RUN_KINDS))}, got {name!r}") from None


# Built-in kinds register themselves on import (each module ends with `register(...)`).
# from motionbase.sweep import hydraulic_run, cue_run, rotary_run  -- added as they land

__all__ = ["RUN_KINDS", "register", "run_kind"]
