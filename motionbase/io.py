"""Writing results: the one atomic write, the one atomic run directory, the output checks.

Every file motionbase writes (tables, ``summary.json``, figures, ``report.html``,
drive statistics) goes through :func:`write_atomic`: the bytes go to a
hidden temporary sibling with a unique name, are flushed to disk, then
renamed over the target, so a crash or a full disk never leaves half a file
under the real name.

Every command that writes a *run directory* writes it through
:func:`run_directory`: the whole run goes into a hidden temporary sibling
(``.NAME.partial-PID-RUNID``), gets a manifest ``run.json`` (run id, time,
version, kind and the sha256 of every file) written last, and is then
swapped into place as a whole.  A run killed at any moment leaves either the
complete old run or the complete new one under ``NAME`` (never a mix), and a
temporary directory that the next run to the same place removes.
:func:`verify_run_dir` checks a directory against its manifest.

Errors name the Python parameter (``out_dir``, ``path``); the CLI maps
parameters to its flags.
"""

from __future__ import annotations

import ctypes
import errno
import glob
import hashlib
import json
import os
import re
import shutil
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

from motionbase.errors import ConfigError, DataError

__all__ = [
    "REPORT_FILE",
    "RUN_MANIFEST",
    "SUMMARY_FILE",
    "check_run_out",
    "check_new_file",
    "check_writable_file",
    "final_run_dir",
    "is_partial_run_dir",
    "prepare_out_dir",
    "run_directory",
    "verify_run_dir",
    "write_atomic",
    "write_json",
    "write_text",
]

#: Every run directory has a ``summary.json`` whose ``"kind"`` names the run kind.
SUMMARY_FILE = "summary.json"
#: The HTML report of a run directory.
REPORT_FILE = "report.html"
#: The manifest of a run directory, written last by :func:`run_directory`.
RUN_MANIFEST = "run.json"

#: Suffix of the temporary sibling that :func:`write_atomic` renames into place.
PARTIAL_SUFFIX = ".partial"

#: Views derived from a run's data, rebuilt at will (``report``, video export):
#: not listed in ``run.json``, so rebuilding them does not invalidate it.
_DERIVED_NAMES = frozenset({REPORT_FILE})
_DERIVED_SUFFIXES = (".mp4", ".gif")

#: ``.NAME.partial-PID-RUNID`` and ``.NAME.old-PID-RUNID`` (the pid says whether its writer still lives).
_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<what>partial|old)-(?P<pid>\d+)-(?P<run_id>[0-9a-f]{32})$")
#: ``.NAME.PID.HEX.partial``: a file :func:`write_atomic` is writing (or was, when its process was killed).
_FILE_TEMP_RE = re.compile(r"^\..+\.\d+\.[0-9a-f]{12}\.partial$")


def write_atomic(path: str | Path, write: Callable[[Path], object], *, parameter: str = "path") -> Path:
    """Write ``path`` by calling ``write(tmp)`` on a temporary sibling, then renaming it into place.

    The temporary file is removed if ``write`` fails, so the target is either
    the old file or the complete new one.

    Raises
    ------
    ConfigError
        The file cannot be written (names ``parameter``).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> write_atomic(d / "a.txt", lambda tmp: tmp.write_text("hello")).read_text()
    'hello'
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt']
    """
    path = Path(path)
    # Unique and hidden: two writers of one file never share a temporary, and a
    # leftover of a killed process is recognisable as such (``.NAME.PID.HEX.partial``).
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:12]}{PARTIAL_SUFFIX}")
    _remove_stale_file_temporaries(path)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        tmp.replace(path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise ConfigError(f"{parameter}: cannot write {path}: {err.strerror or err}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text(path: str | Path, text: str, *, parameter: str = "path") -> Path:
    """:func:`write_atomic` of a UTF-8 text."""
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), parameter=parameter)


def write_json(path: str | Path, data: object, *, parameter: str = "path") -> Path:
    """:func:`write_atomic` of ``data`` as indented JSON (``NaN`` written as Python's ``json`` does)."""
    return write_text(path, json.dumps(data, indent=2), parameter=parameter)


def prepare_out_dir(path: str | Path, *, parameter: str = "out_dir") -> Path:
    """Create the output directory ``path`` (or accept an existing one) and check it is writable.

    Called before a long run, so that a bad ``--out`` fails at once and not
    after minutes of computation.

    Raises
    ------
    ConfigError
        ``path`` is empty, is a file, cannot be created or is not writable.
    """
    if not str(path):
        raise ConfigError(f"{parameter}: must not be empty")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{parameter}: {p} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"{parameter}: cannot create {p}: {err.strerror or err}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise ConfigError(f"{parameter}: directory {p} is not writable")
    return p


def check_new_file(path: str | Path, *, force: bool = False, parameter: str = "path") -> Path:
    """:func:`check_writable_file`, and an existing file is refused unless ``force``.

    Raises
    ------
    ConfigError
        As :func:`check_writable_file`, or ``"PARAMETER: PATH exists; use `force` to replace it"``.
    """
    p = check_writable_file(path, parameter=parameter)
    if p.exists() and not force:
        raise ConfigError(f"{parameter}: {p} exists; use `force` to replace it")
    return p


def check_writable_file(path: str | Path, *, parameter: str = "path") -> Path:
    """Fail before a long run, not after it, if its result file cannot be written.

    Raises
    ------
    ConfigError
        ``path`` is a directory, its directory does not exist or is not writable.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ConfigError(f"{parameter}: {p} is a directory")
    if not parent.is_dir():
        raise ConfigError(f"{parameter}: no such directory {str(parent)!r}")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"{parameter}: directory {str(parent)!r} is not writable")
    return p


# --------------------------------------------------------------------------- run directories


def is_partial_run_dir(path: str | Path) -> bool:
    """Whether ``path`` is the temporary directory of a run still being written (or killed)."""
    m = _TEMP_RE.match(Path(path).name)
    return m is not None and m.group("what") == "partial"


def final_run_dir(path: str | Path) -> Path:
    """The run directory a temporary ``.NAME.partial-…`` becomes (``path`` itself for any other)."""
    path = Path(path)
    m = _TEMP_RE.match(path.name)
    return path.with_name(m.group("name")) if m and m.group("what") == "partial" else path


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, someone else's
        return True
    return True


def _remove_stale_temporaries(parent: Path, name: str) -> None:
    """Remove ``.NAME.partial-*`` / ``.NAME.old-*`` left by killed runs to the same ``NAME``."""
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for entry in entries:
        m = _TEMP_RE.match(entry.name)
        if m and m.group("name") == name and not _pid_alive(int(m.group("pid"))):
            if entry.is_symlink():
                entry.unlink(missing_ok=True)
            else:
                shutil.rmtree(entry, ignore_errors=True)


def _remove_stale_file_temporaries(path: Path) -> None:
    """Remove the ``.NAME.PID.HEX.partial`` of ``path`` that killed writers left (their process is gone)."""
    try:
        entries = list(path.parent.glob(f".{glob.escape(path.name)}.*{PARTIAL_SUFFIX}"))
    except OSError:
        return
    for entry in entries:
        pid = entry.name[len(path.name) + 2 :].split(".", 1)[0]
        if _FILE_TEMP_RE.match(entry.name) and pid.isdigit() and not _pid_alive(int(pid)):
            entry.unlink(missing_ok=True)


def _is_derived(rel: Path) -> bool:
    return rel.name in _DERIVED_NAMES or rel.suffix.lower() in _DERIVED_SUFFIXES


def _sha256(path: Path) -> tuple[str, int]:
    h = hashlib.sha256()
    n = 0
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
            n += len(block)
    return h.hexdigest(), n


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _manifest_files(root: Path, *, sync: bool) -> dict[str, dict[str, object]]:
    files: dict[str, dict[str, object]] = {}
    for rel in _run_files(root):
        full = root / rel
        if sync:
            _fsync_path(full)
        digest, size = _sha256(full)
        files[rel] = {"sha256": digest, "bytes": size}
    return files


def _run_kind(root: Path) -> str | None:
    try:
        kind = json.loads((root / SUMMARY_FILE).read_text(encoding="utf-8")).get("kind")
    except (OSError, ValueError, AttributeError):
        return None
    return kind if isinstance(kind, str) else None


def _write_manifest(root: Path, run_id: str) -> None:
    from motionbase import __version__

    files = _manifest_files(root, sync=True)
    manifest = {
        "run_id": run_id,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "motionbase": __version__,
        "kind": _run_kind(root),
        "files": files,
    }
    write_json(root / RUN_MANIFEST, manifest)
    for dirpath, _dirnames, _filenames in os.walk(root):
        _fsync_path(Path(dirpath))


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False when unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EPERM):
        return False  # kernel or file system without it: fall back to two renames
    raise OSError(err, os.strerror(err), str(b))


def _swap_into_place(tmp: Path, out: Path, run_id: str) -> Path | None:
    """Put ``tmp`` at ``out``; return the directory now holding the old run (to remove), if any."""
    if not out.exists():
        os.rename(tmp, out)
        return None
    if _exchange(tmp, out):
        return tmp  # now holds the old run
    # Without an exchange there is a moment with no run at ``out``; the old one
    # waits aside under a recognisable name until the new one is in place.
    aside = out.with_name(f".{out.name}.old-{os.getpid()}-{run_id}")
    os.rename(out, aside)
    try:
        os.rename(tmp, out)
    except OSError:
        os.rename(aside, out)
        raise
    return aside


def _existing_ancestor(p: Path) -> Path:
    while not p.exists() and p.parent != p:
        p = p.parent
    return p


def check_run_out(out: str | Path, *, force: bool = False, parameter: str = "out_dir") -> Path:
    """Check, creating nothing, that a run may be written to ``out``; return its absolute path.

    What :func:`run_directory` checks before it starts; commands call it before
    any long work, so that a bad ``--out`` fails at once and leaves nothing behind.

    Raises
    ------
    ConfigError
        ``out`` is empty, is a file, is or contains the working directory, its
        nearest existing ancestor is a file or not writable, or ``out`` exists,
        is not empty and not ``force`` (``"PARAMETER: OUT exists; use `force` to
        replace it"``); with ``force``, a non-empty directory that is not a run
        (no ``summary.json`` nor ``run.json``) is refused too.
    """
    if not str(out):
        raise ConfigError(f"{parameter}: must not be empty")
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{parameter}: {p} exists and is not a directory")
    p = Path(os.path.realpath(p))  # a symbolic link: the run replaces the directory it points to
    cwd = Path(os.path.realpath(os.getcwd()))
    if p.parent == p or cwd == p or p in cwd.parents:
        raise ConfigError(f"{parameter}: {out} is or contains the working directory; choose another directory")
    if p.is_dir():
        try:
            non_empty = any(p.iterdir())
        except OSError as err:
            raise ConfigError(f"{parameter}: cannot read {out}: {err.strerror or err}") from None
        if non_empty and not force:
            raise ConfigError(f"{parameter}: {out} exists; use `force` to replace it")
        # --force replaces a run, never an arbitrary directory (``--out ~ --force``), nor files a user put in one.
        if non_empty:
            _check_replaceable_run(p, out, parameter)
    base = _existing_ancestor(p.parent)
    if not base.is_dir():
        raise ConfigError(f"{parameter}: cannot create {p}: Not a directory ({base} is a file)")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ConfigError(f"{parameter}: cannot create {p}: Permission denied ({base} is not writable)")
    return p


def _is_run_summary(path: Path) -> bool:
    """Whether ``path`` is a motionbase ``summary.json``: a JSON object naming its run ``kind``."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and isinstance(data.get("kind"), str)


def _check_replaceable_run(p: Path, out: str | Path, parameter: str) -> None:
    """``p`` is a run that ``force`` may replace: its manifest or summary says so, and every file is the run's.

    A ``summary.json`` is a common name; without ``run.json`` it must name a run ``kind``.  With
    ``run.json``, a file it does not list (other than a derived view) is someone's own: refused.
    """
    refuse = "refusing to replace it, even with `force`"
    if (p / RUN_MANIFEST).is_file():
        try:
            manifest = json.loads((p / RUN_MANIFEST).read_text(encoding="utf-8"))
            listed = set(manifest["files"])
        except (OSError, ValueError, KeyError, TypeError):
            raise ConfigError(f"{parameter}: {out}/{RUN_MANIFEST} is not a run manifest; {refuse}") from None
        foreign = next((rel for rel in _run_files(p) if rel not in listed), None)
        if foreign is not None:
            raise ConfigError(f"{parameter}: {out}/{foreign} is not a file of the run in {out}; {refuse}")
        return
    if not _is_run_summary(p / SUMMARY_FILE):
        raise ConfigError(f"{parameter}: {out} is not a motionbase run directory (no {SUMMARY_FILE}); {refuse}")


def _run_files(root: Path) -> Iterator[str]:
    """Relative paths of the files of a run directory, but its manifest, derived views and write temporaries."""
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        for fname in sorted(filenames):
            rel = (Path(dirpath) / fname).relative_to(root)
            if rel.as_posix() == RUN_MANIFEST or _is_derived(rel) or _FILE_TEMP_RE.match(fname):
                continue
            yield rel.as_posix()


def _make_parents(parent: Path, parameter: str) -> list[Path]:
    """Create ``parent`` and its missing ancestors; return those created (innermost first)."""
    created = []
    q = parent
    while not q.exists():
        created.append(q)
        q = q.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"{parameter}: cannot create {parent}: {err.strerror or err}") from None
    return created


def _remove_empty(dirs: list[Path]) -> None:
    for d in dirs:
        try:
            d.rmdir()
        except OSError:
            return


@contextmanager
def run_directory(out: str | Path, *, force: bool = False, parameter: str = "out_dir") -> Iterator[Path]:
    """Write a whole run into a temporary sibling of ``out``, then put it in place of ``out`` at once.

    Yields a fresh hidden directory ``.NAME.partial-PID-RUNID`` beside ``out``.
    On normal exit writes :data:`RUN_MANIFEST` last (``run_id``,
    ``created_utc``, ``motionbase`` version, ``kind`` from ``summary.json``
    and ``files``: ``{relative path: {"sha256", "bytes"}}`` of every file
    except derived views ``report.html``, ``*.mp4``, ``*.gif``), flushes files
    and directories to disk, then swaps it with ``out`` in one step (Linux
    ``renameat2(RENAME_EXCHANGE)``; elsewhere the old run is renamed aside
    first) and removes the old run.  On any exception (``KeyboardInterrupt``
    and ``SystemExit`` too) the temporary directory is removed and ``out``
    is left as it was.  Temporaries of killed runs to the same ``out`` (their
    process is gone) are removed before the run starts.

    Parameters
    ----------
    out
        The run directory.
    force
        Replace an existing non-empty run directory.
    parameter
        Named in errors (the CLI passes its option, e.g. ``"--out"``).

    Raises
    ------
    ConfigError
        ``out`` is empty, is a file, its parent cannot be created or written, or
        it exists, is not empty and ``force`` is false.  Raised before yielding,
        i.e. before any work.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp()) / "run"
    >>> with run_directory(d) as tmp:
    ...     _ = (tmp / "summary.json").write_text('{"kind": "demo"}')
    >>> sorted(p.name for p in d.iterdir())
    ['run.json', 'summary.json']
    >>> verify_run_dir(d)["kind"]
    'demo'
    """
    target = check_run_out(out, force=force, parameter=parameter)
    parent = target.parent
    created = _make_parents(parent, parameter)
    _remove_stale_temporaries(parent, target.name)
    run_id = uuid.uuid4().hex
    name = f".{target.name}.partial-{os.getpid()}-{run_id}"
    # As the caller wrote ``out`` (relative stays relative): what a run records of its own path reads naturally.
    tmp = Path(out).parent / name if Path(out).name == target.name else parent / name
    try:
        tmp.mkdir()
    except OSError as err:
        _remove_empty(created)
        raise ConfigError(f"{parameter}: cannot create {tmp}: {err.strerror or err}") from None
    try:
        yield tmp
    except BaseException:  # the run failed (KeyboardInterrupt, SystemExit too): nothing of it stays
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(created)
        raise
    try:
        _write_manifest(tmp, run_id)
        # ``out`` may have appeared or changed while the run ran (another run, a user): check it again.
        check_run_out(out, force=force, parameter=parameter)
        old = _swap_into_place(tmp, target, run_id)
    except BaseException as err:
        shutil.rmtree(tmp, ignore_errors=True)  # not yet swapped: still the new run's directory
        _remove_empty(created)
        if isinstance(err, OSError):
            raise ConfigError(f"{parameter}: cannot write {out}: {err.strerror or err}") from None
        raise
    try:
        _fsync_path(parent)  # the swap itself on disk
    except OSError:
        pass  # the run is in place; a file system without directory fsync is no reason to fail it
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _mismatch(path: Path, rel: str, what: str) -> DataError:
    return DataError(
        f"{path / rel} {what} (changed or from another run); re-run, or delete {RUN_MANIFEST} to accept it"
    )


def verify_run_dir(path: str | Path) -> dict:
    """Check the run directory ``path`` against its manifest; return the manifest.

    Raises
    ------
    DataError
        ``run.json`` is missing or garbled, or a file it lists is missing or has
        another size or sha256 (names the file), or the directory is the
        temporary directory of an incomplete run.
    """
    p = Path(path)
    if is_partial_run_dir(p):
        raise DataError(f"{p}: incomplete run (the temporary directory of a run that was killed or is running)")
    mpath = p / RUN_MANIFEST
    try:
        manifest = json.loads(mpath.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError(f"{mpath}: no such file (not a complete run directory)") from None
    except (OSError, ValueError) as err:
        raise DataError(f"{mpath}: cannot read the run manifest: {err}") from None
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, dict) or not isinstance(manifest.get("run_id"), str):
        raise DataError(f"{mpath}: not a run manifest (needs 'run_id' and 'files')")
    for rel, entry in files.items():
        full = p / rel
        if not isinstance(entry, dict) or not isinstance(entry.get("sha256"), str):
            raise DataError(f"{mpath}: entry {rel!r} has no sha256")
        if not full.is_file():
            raise _mismatch(p, rel, f"is listed in {RUN_MANIFEST} but missing")
        digest, size = _sha256(full)
        if size != entry.get("bytes") or digest != entry["sha256"]:
            raise _mismatch(p, rel, f"does not match {RUN_MANIFEST}")
    foreign = next((rel for rel in _run_files(p) if rel not in files), None)
    if foreign is not None:  # a table copied in from another run would be read in place of this run's
        raise _mismatch(p, foreign, f"is not listed in {RUN_MANIFEST}")
    return manifest
