"""The ``motionbase`` command line.

The CLI only parses arguments, calls the library and prints; every user error
is a :class:`~motionbase.errors.MotionbaseError` and ends as one line on stderr
with exit code 2.

* :mod:`motionbase.cli.app`: the Typer app, the flag vocabulary of errors
  (:data:`~motionbase.cli.app.FLAG_FOR_PARAMETER`), shared options and helpers,
  and the core commands (``rig``, ``ik``, ``fk``, ``identify``, ``demo``, ``report``);
* :mod:`motionbase.cli.cue`: ``motionbase cue`` (vehicle motion cued onto a rig; a log of any length, in chunks);
* :mod:`motionbase.cli.live`: ``motionbase drive`` and ``motionbase stream`` (a rig driven live);
* :mod:`motionbase.cli.experiments`: ``motionbase experiment ...``;
* :mod:`motionbase.cli.tune`: ``motionbase tune`` (a cueing algorithm's parameters searched for a rig);
* :mod:`motionbase.cli.sweep`: ``motionbase sweep`` (a base run under parameter variations, on Dask).
* :mod:`motionbase.cli.emulator`: ``motionbase rig-emulator`` (a rig emulator for hardware-in-the-loop).
* :mod:`motionbase.cli.telemetry`: ``motionbase telemetry SOURCE`` (a live source shown and checked).

A new command lives in its own module here, registers on ``app`` (or a
sub-app) from :mod:`motionbase.cli.app`, and is imported below.
"""

import os as _os
import sys as _sys


def _interrupted_while_importing(kind, value, tb):  # Ctrl-C during the imports below: as in main(), exit 130
    if issubclass(kind, KeyboardInterrupt):
        _sys.stderr.write("error: aborted\n")
        _os._exit(130)
    _sys.__excepthook__(kind, value, tb)


_sys.excepthook = _interrupted_while_importing

from motionbase.cli import (  # noqa: E402
    cue,  # noqa: F401  (registers its command)
    emulator,  # noqa: F401  (registers its command)
    experiments,  # noqa: F401  (registers its commands)
    live,  # noqa: F401  (registers its commands)
    sweep,  # noqa: F401  (registers its command)
    telemetry,  # noqa: F401  (registers its command)
    tune,  # noqa: F401  (registers its command)
)
from motionbase.cli.app import FLAG_FOR_PARAMETER, app, flag_words, main  # noqa: E402

_sys.excepthook = _sys.__excepthook__

__all__ = ["FLAG_FOR_PARAMETER", "app", "flag_words", "main"]
