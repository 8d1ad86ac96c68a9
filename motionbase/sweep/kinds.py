"""The registry of built-in run kinds a sweep can vary: the one place to add one.

A kind's module defines its :class:`~motionbase.sweep.run_kind.RunKind` as a module constant and
does not import this registry (that would be an import cycle); this module imports the kinds and
lists them in :data:`RUN_KINDS`.  To add a kind: import its module below and add its constant to the
tuple.
"""

from __future__ import annotations

from motionbase.errors import ConfigError
from motionbase.sweep import hydraulic_run
from motionbase.sweep.run_kind import RunKind

#: Built-in run kinds by name.
RUN_KINDS: dict[str, RunKind] = {kind.name: kind for kind in (hydraulic_run.HYDRAULIC,)}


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


__all__ = ["RUN_KINDS", "run_kind"]
