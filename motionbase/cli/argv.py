"""The command line's words before Click parses them (imports nothing of the CLI, so every module can use it)."""

from __future__ import annotations

__all__ = ["DEFAULT_DASHBOARD", "with_dashboard_default"]

#: Where ``--dashboard`` alone listens (loopback only).
DEFAULT_DASHBOARD = "127.0.0.1:8765"


def with_dashboard_default(argv: list[str]) -> list[str]:
    """``argv`` with :data:`DEFAULT_DASHBOARD` after a bare ``--dashboard`` (the last word, or followed by an
    option): Click has no optional option values, so :func:`motionbase.cli.app.main` rewrites the words first.

    Examples
    --------
    >>> with_dashboard_default(["drive", "--dashboard"])
    ['drive', '--dashboard', '127.0.0.1:8765']
    >>> with_dashboard_default(["drive", "--dashboard", "--rate", "50", "--dashboard", ":0"])
    ['drive', '--dashboard', '127.0.0.1:8765', '--rate', '50', '--dashboard', ':0']
    >>> with_dashboard_default(["drive", "--", "--dashboard"])
    ['drive', '--', '--dashboard']
    """
    out: list[str] = []
    for i, word in enumerate(argv):
        if word == "--":
            return out + argv[i:]
        out.append(word)
        if word == "--dashboard" and (i + 1 == len(argv) or argv[i + 1].startswith("-")):
            out.append(DEFAULT_DASHBOARD)
    return out
