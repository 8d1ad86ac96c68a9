"""The one atomic write and the one output-directory check."""

import os
import subprocess
import sys

import pytest

from motionbase.errors import ConfigError
from motionbase.io import check_writable_file, prepare_out_dir, write_atomic, write_json, write_text


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_text(tmp_path / "summary.json", "old")

    def boom(tmp):
        tmp.write_text("half a fi")
        raise RuntimeError("killed mid-write")

    with pytest.raises(RuntimeError):
        write_atomic(target, boom)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_temporary_names_are_hidden_unique_and_say_what_they_are(tmp_path):
    """``.NAME.PID.HEX.partial``: two writers of one file never share one; a SIGKILL leftover is recognisable."""
    import re
    import threading

    seen = []
    barrier = threading.Barrier(2)

    def write(tmp):
        seen.append(tmp.name)
        barrier.wait(5)  # both writers hold their temporaries at once
        tmp.write_text(tmp.name)

    writers = [threading.Thread(target=write_atomic, args=(tmp_path / "a.json", write)) for _ in range(2)]
    for w in writers:
        w.start()
    for w in writers:
        w.join(10)
    assert len(set(seen)) == 2
    assert all(re.fullmatch(rf"\.a\.json\.{os.getpid()}\.[0-9a-f]{{12}}\.partial", name) for name in seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"] and (tmp_path / "a.json").read_text() in seen


def test_write_json_round_trips(tmp_path):
    import json

    path = write_json(tmp_path / "a.json", {"x": [1.0, 2.5], "kind": "cue"})
    assert json.loads(path.read_text()) == {"x": [1.0, 2.5], "kind": "cue"}


def test_unwritable_target_names_the_parameter(tmp_path):
    with pytest.raises(ConfigError, match=r"^out_path: cannot write"):
        write_text(tmp_path / "missing-dir" / "r.html", "x", parameter="out_path")


def test_prepare_out_dir(tmp_path):
    assert prepare_out_dir(tmp_path / "a" / "b").is_dir()
    (tmp_path / "file").write_text("")
    with pytest.raises(ConfigError, match=r"^out_dir: .* exists and is not a directory"):
        prepare_out_dir(tmp_path / "file")
    with pytest.raises(ConfigError, match=r"^out_dir: must not be empty"):
        prepare_out_dir("")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_prepare_out_dir_refuses_a_read_only_directory(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    with pytest.raises(ConfigError, match="not writable"):
        prepare_out_dir(ro)


def test_check_writable_file(tmp_path):
    assert check_writable_file(tmp_path / "stats.json") == tmp_path / "stats.json"
    with pytest.raises(ConfigError, match=r"^stats: .* is a directory"):
        check_writable_file(tmp_path, parameter="stats")
    with pytest.raises(ConfigError, match="no such directory"):
        check_writable_file(tmp_path / "nope" / "x.json")


def test_write_atomic_removes_the_temporaries_killed_writers_left(tmp_path):
    """A SIGKILL during a write leaves ``.NAME.PID.HEX.partial``; the next write of NAME removes it when its
    process is gone, and never a live writer's (this process's own pid) or another file's."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    stale = tmp_path / f".report.html.{dead_pid}.0123456789ab.partial"
    live = tmp_path / f".report.html.{os.getpid()}.0123456789ab.partial"
    other = tmp_path / f".cue.csv.{dead_pid}.0123456789ab.partial"
    for p in (stale, live, other):
        p.write_text("half a file")
    write_text(tmp_path / "report.html", "<html>")
    assert not stale.exists() and live.exists() and other.exists()
