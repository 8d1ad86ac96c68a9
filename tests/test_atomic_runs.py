"""Atomic runs (issue 15 item 4): a run directory is the whole old run or the whole new one, never a mix.

Covers :func:`motionbase.io.run_directory` and :func:`~motionbase.io.verify_run_dir`, a real SIGKILL of a
process writing a run at several points, ``report``'s checks (run.json, a killed run's temporary directory,
``--out`` existing or a directory), ``--force`` on the experiment commands, and the drive log's header line,
end marker and "incomplete run (not parked)" warning.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import motionbase.io as mio
from motionbase.errors import ConfigError, DataError
from motionbase.io import RUN_MANIFEST, check_run_out, is_partial_run_dir, run_directory, verify_run_dir
from motionbase.live.drive_report import INCOMPLETE_RUN, drive_log_warning
from motionbase.live.sinks import LogFileSink, log_markers, read_actuator_log
from motionbase.report.build import check_report_out, check_run_dir

REPO = Path(__file__).resolve().parents[1]


def _cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "motionbase.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )


def _tree(path: Path) -> dict[str, str]:
    """Every file under ``path`` (hidden ones too) and its sha256."""
    return {
        p.relative_to(path).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(path.rglob("*"))
        if p.is_file()
    }


def _write_run(d: Path, rows: int, tag: str) -> None:
    """A small run: a table, a summary that describes it, a figure, a report."""
    pd.DataFrame({"t": np.arange(rows) * 0.01, "tag": [tag] * rows}).to_parquet(d / "cue.parquet", index=False)
    (d / "summary.json").write_text(json.dumps({"kind": "cue", "rows": rows, "tag": tag}))
    (d / "figures").mkdir()
    (d / "figures" / "a.png").write_bytes(b"\x89PNG" + tag.encode())
    (d / "report.html").write_text(f"<html>{tag}</html>")


def _assert_complete(d: Path) -> str:
    """``d`` is one whole run (verified against run.json, its summary matches its table); return its tag."""
    manifest = verify_run_dir(d)
    summary = json.loads((d / "summary.json").read_text())
    table = pd.read_parquet(d / "cue.parquet")
    assert len(table) == summary["rows"] and set(table["tag"]) == {summary["tag"]}
    assert manifest["kind"] == "cue" and (d / "figures" / "a.png").read_bytes().endswith(summary["tag"].encode())
    return summary["tag"]


# ----------------------------------------------------------------------------- run_directory


def test_a_run_is_written_whole_with_its_manifest_last(tmp_path):
    out = tmp_path / "run"
    with run_directory(out) as tmp:
        assert is_partial_run_dir(tmp) and tmp.parent == tmp_path and not out.exists()
        assert re.fullmatch(r"\.run\.partial-\d+-[0-9a-f]{32}", tmp.name)
        _write_run(tmp, 10, "new")
        (tmp / "video.mp4").write_bytes(b"x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary left beside it
    manifest = json.loads((out / RUN_MANIFEST).read_text())
    assert set(manifest) == {"run_id", "created_utc", "motionbase", "kind", "files"}
    assert re.fullmatch(r"[0-9a-f]{32}", manifest["run_id"]) and manifest["kind"] == "cue"
    # derived views (report.html, videos) are not listed: rebuilding them does not invalidate the run
    assert sorted(manifest["files"]) == ["cue.parquet", "figures/a.png", "summary.json"]
    entry = manifest["files"]["cue.parquet"]
    data = (out / "cue.parquet").read_bytes()
    assert entry == {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}
    assert verify_run_dir(out) == manifest and _assert_complete(out) == "new"


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2-exchange", "rename-aside"])
def test_force_replaces_the_old_run_as_a_whole(tmp_path, monkeypatch, exchange):
    out = tmp_path / "run"
    with run_directory(out) as tmp:
        _write_run(tmp, 5, "old")
        (tmp / "only-in-old.txt").write_text("old")
    if not exchange:  # a kernel or file system without RENAME_EXCHANGE
        monkeypatch.setattr(mio, "_exchange", lambda a, b: False)
    with pytest.raises(ConfigError, match=r"^out_dir: .*run exists; use `force` to replace it$"):
        with run_directory(out):
            pytest.fail("must refuse before yielding")
    with run_directory(out, force=True) as tmp:
        _write_run(tmp, 7, "new")
    assert _assert_complete(out) == "new" and not (out / "only-in-old.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize(
    "error",
    [RuntimeError("boom"), KeyboardInterrupt(), SystemExit(3), FileNotFoundError(2, "No such file", "in.csv")],
    ids=["error", "ctrl-c", "exit", "oserror-stays-itself"],
)
def test_a_failed_run_leaves_nothing_and_the_old_run_untouched(tmp_path, error):
    fresh = tmp_path / "a" / "b" / "fresh"  # its missing parents are created, then removed again
    with pytest.raises(type(error)):
        with run_directory(fresh) as tmp:
            _write_run(tmp, 3, "x")
            raise error
    assert list(tmp_path.iterdir()) == []
    out = tmp_path / "run"
    with run_directory(out) as tmp:
        _write_run(tmp, 5, "old")
    before = _tree(tmp_path)
    with pytest.raises(type(error)):
        with run_directory(out, force=True) as tmp:
            _write_run(tmp, 9, "new")
            raise error
    assert _tree(tmp_path) == before and _assert_complete(out) == "old"


def test_bad_out_is_refused_before_any_work_and_creates_nothing(tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "notarun").mkdir()
    (tmp_path / "notarun" / "thesis.tex").write_text("years of work")
    cases = [
        ("", r"^--out: must not be empty$"),
        (tmp_path / "file", r"^--out: .*file exists and is not a directory$"),
        (tmp_path / "file" / "sub", r"^--out: cannot create .*sub: Not a directory"),
        (tmp_path / "notarun", r"^--out: .*notarun exists; use `force` to replace it$"),
    ]
    before = _tree(tmp_path)
    for out, pattern in cases:
        with pytest.raises(ConfigError, match=pattern):
            check_run_out(out, parameter="--out")
        with pytest.raises(ConfigError, match=pattern):
            with run_directory(out, parameter="--out"):
                pytest.fail("must refuse before yielding")
    # --force replaces a run, not any directory
    with pytest.raises(ConfigError, match=r"is not a motionbase run directory .*even with `force`"):
        check_run_out(tmp_path / "notarun", force=True)
    with pytest.raises(ConfigError, match="working directory"):
        check_run_out(Path.cwd(), force=True)
    assert _tree(tmp_path) == before and sorted(p.name for p in tmp_path.iterdir()) == ["file", "notarun"]
    (tmp_path / "empty").mkdir()
    assert check_run_out(tmp_path / "empty") == tmp_path / "empty"  # an empty directory is free to take


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_a_read_only_parent_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(ConfigError, match=r"^out_dir: cannot create .*Permission denied"):
            check_run_out(ro / "run")
    finally:
        ro.chmod(0o700)


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_killed_runs_temporary_is_removed_by_the_next_run_to_the_same_place(tmp_path):
    dead = _dead_pid()
    stale = tmp_path / f".run.partial-{dead}-{'a' * 32}"
    stale.mkdir()
    (stale / "cue.parquet").write_bytes(b"half")
    aside = tmp_path / f".run.old-{dead}-{'b' * 32}"
    aside.mkdir()
    running = tmp_path / f".run.partial-{os.getpid()}-{'c' * 32}"  # a live writer's: left alone
    running.mkdir()
    other = tmp_path / f".other.partial-{dead}-{'d' * 32}"  # another run's: left alone
    other.mkdir()
    with run_directory(tmp_path / "run") as tmp:
        _write_run(tmp, 2, "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([running.name, other.name, "run"])


def test_verify_run_dir_names_the_file_that_does_not_match(tmp_path):
    out = tmp_path / "run"
    with run_directory(out) as tmp:
        _write_run(tmp, 5, "old")
    (out / "report.html").write_text("rebuilt")  # a derived view: not checked
    verify_run_dir(out)
    pd.DataFrame({"t": [0.0], "tag": ["other"]}).to_parquet(out / "cue.parquet", index=False)
    with pytest.raises(DataError) as err:
        verify_run_dir(out)
    assert str(err.value) == (
        f"{out}/cue.parquet does not match run.json (changed or from another run); "
        "re-run, or delete run.json to accept it"
    )
    (out / "cue.parquet").unlink()
    with pytest.raises(DataError, match=r"cue.parquet is listed in run.json but missing"):
        verify_run_dir(out)
    (out / RUN_MANIFEST).write_text("{not json")
    with pytest.raises(DataError, match=r"run.json: cannot read the run manifest"):
        verify_run_dir(out)
    with pytest.raises(DataError, match="incomplete run"):
        verify_run_dir(tmp_path / f".run.partial-1-{'a' * 32}")


# ----------------------------------------------------------------------------- SIGKILL while a run is written

#: A writer that takes its time at each step, printing the step, so that a kill can land there.
_SLOW_WRITER = textwrap.dedent(
    """
    import json, sys, time
    import numpy as np, pandas as pd
    import motionbase.io as mio

    out, rows, tag, stop_at = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    swap = mio._swap_into_place

    def step(name):  # a long pause at the step the test kills in, none elsewhere
        print(name, flush=True)
        if name == stop_at:
            time.sleep(60)

    def slow_swap(tmp, target, run_id):  # the windows around the swap itself
        step("manifest")
        old = swap(tmp, target, run_id)
        step("swapped")
        return old

    mio._swap_into_place = slow_swap
    with mio.run_directory(out, force=True) as d:
        step("started")
        pd.DataFrame({"t": np.arange(rows) * 0.01, "tag": [tag] * rows}).to_parquet(d / "cue.parquet", index=False)
        step("table")
        (d / "summary.json").write_text(json.dumps({"kind": "cue", "rows": rows, "tag": tag}))
        step("summary")
        (d / "figures").mkdir()
        (d / "figures" / "a.png").write_bytes(b"\\x89PNG" + tag.encode())
        (d / "report.html").write_text("<html>" + tag + "</html>")
        step("report")
    print("done", flush=True)
    """
)


def _kill_at(out: Path, stage: str, rows: int, tag: str) -> int:
    """Run the slow writer and SIGKILL it once it reports ``stage``; its return code."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _SLOW_WRITER, str(out), str(rows), tag, stage],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    try:
        for line in proc.stdout:
            if line.strip() == stage:
                break
        else:
            pytest.fail(f"the writer ended before {stage!r}")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    return proc.returncode


@pytest.mark.parametrize(
    "stage, expected",
    [
        ("started", "old"),
        ("table", "old"),
        ("summary", "old"),
        ("report", "old"),
        ("manifest", "old"),
        ("swapped", "new"),  # in place, the old run not yet deleted
    ],
)
def test_sigkill_at_any_point_leaves_the_old_run_or_the_new_one(tmp_path, stage, expected):
    out = tmp_path / "run"
    with run_directory(out) as tmp:
        _write_run(tmp, 55, "old")
    assert _kill_at(out, stage, 600, "new") == -signal.SIGKILL
    assert _assert_complete(out) == expected  # never a mix: verified file by file against its run.json
    assert check_run_dir(out) == []
    leftovers = [p for p in tmp_path.iterdir() if p.name != "run"]
    assert len(leftovers) == 1 and is_partial_run_dir(leftovers[0])  # hidden, and says what it is
    with pytest.raises(DataError, match="incomplete run"):
        check_run_dir(leftovers[0])
    # the next run to the same place clears it
    with run_directory(out, force=True) as tmp:
        _write_run(tmp, 3, "next")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"] and _assert_complete(out) == "next"


def test_sigkill_of_a_first_run_leaves_no_run_directory(tmp_path):
    out = tmp_path / "run"
    _kill_at(out, "summary", 10, "new")
    assert not out.exists()
    assert all(is_partial_run_dir(p) for p in tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.skipif(not (REPO / "motionbase" / "cli" / "cue.py").exists(), reason="cue not yet on run_directory")
def test_sigkill_of_motionbase_cue_never_leaves_a_mix(tmp_path):
    """The real command: kill ``motionbase cue`` when its temporary directory, then its table, first appear."""
    t = np.arange(0.0, 60.0, 0.01)
    log = pd.DataFrame({"t": t, "f_x": 2.0 * np.sin(0.5 * t), "f_y": 0.0, "f_z": -9.80665})
    log = log.assign(p=0.05 * np.sin(0.7 * t), q=0.0, r=0.0, roll=0.0, pitch=0.0, yaw=0.0)
    path = tmp_path / "flight.csv"
    log.to_csv(path, index=False)
    short = tmp_path / "short.csv"
    log.iloc[:1000].to_csv(short, index=False)
    out = tmp_path / "run"
    first = _cli("cue", "--vehicle", str(short), "--out", str(out), "--no-report")
    assert first.returncode == 0, first.stderr
    old = _tree(out)
    kept_old = []
    for watch in ("dir", "cue.parquet", "summary.json"):
        proc = subprocess.Popen(
            [sys.executable, "-m", "motionbase.cli", "cue", "--vehicle", str(path), "--out", str(out), "--force"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        )
        try:
            while proc.poll() is None:
                temps = [p for p in tmp_path.iterdir() if is_partial_run_dir(p)]
                if temps and (watch == "dir" or (temps[0] / watch).exists()):
                    break
                time.sleep(0.002)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        verify_run_dir(out)
        summary = json.loads((out / "summary.json").read_text())
        table = pd.read_parquet(out / "cue.parquet")
        assert summary["source"] in (str(short), str(path))
        assert (_tree(out) == old) == (summary["source"] == str(short))  # the old run exactly, or all new
        assert len(table) == (1000 if summary["source"] == str(short) else 6000)
        kept_old.append(summary["source"] == str(short))
        for p in tmp_path.iterdir():
            if is_partial_run_dir(p):
                refused = _cli("report", str(p))
                assert refused.returncode == 2 and "incomplete run" in refused.stderr
    assert kept_old[0]  # killed as soon as its temporary directory appeared: the old run, untouched


# ----------------------------------------------------------------------------- drive logs


def _drive_log(path: Path, *, ended: bool | None, samples: int = 200, **kwargs) -> LogFileSink:
    """A short drive log of electric-6dof (lengths around neutral); ``ended``: None = killed (no marker)."""
    from motionbase.rigs import load_rig

    neutral = load_rig("electric-6dof").neutral_lengths
    sink = LogFileSink(path, 6, **kwargs)
    with sink:
        for k in range(samples):
            sink.write(k * 0.004, neutral + 0.01 * np.sin(0.05 * k) * np.ones(6))
        if ended is not None:
            sink.end_run(parked=ended, ticks=samples)
    return sink


def test_a_drive_log_has_a_header_line_and_an_end_marker(tmp_path):
    path = tmp_path / "drive.csv"
    sink = _drive_log(path, ended=True, run_id="abc123")
    lines = path.read_text().splitlines()
    assert re.fullmatch(r"# motionbase drive log; run_id=abc123; started_utc=\d{4}-\d\d-\d\dT[\d:]+\+00:00", lines[0])
    assert lines[1] == "t,length_1,length_2,length_3,length_4,length_5,length_6"
    assert lines[-1] == "# end; parked=true; ticks=200; run_id=abc123"
    t, lengths = read_actuator_log(path)
    assert len(t) == 200 and lengths.shape == (200, 6)
    assert pd.read_csv(path, comment="#").shape == (200, 7)  # what a user reading it elsewhere does
    markers = log_markers(path)
    assert markers["header"]["run_id"] == sink.run_id == "abc123"
    assert markers["end"] == {"parked": True, "ticks": 200, "run_id": "abc123"}
    assert drive_log_warning(path) is None


def test_a_killed_drive_log_is_an_incomplete_run(tmp_path):
    path = tmp_path / "drive.csv"
    _drive_log(path, ended=None)
    assert log_markers(path)["end"] is None
    assert drive_log_warning(path) == INCOMPLETE_RUN == "incomplete run (not parked)"
    assert check_run_dir(tmp_path) == [f"{tmp_path}: incomplete run (not parked)"]
    ended = tmp_path / "estop"
    ended.mkdir()
    _drive_log(ended / "drive.csv", ended=False)
    assert "without parking" in drive_log_warning(ended / "drive.csv")


def test_statistics_of_another_run_are_refused(tmp_path):
    _drive_log(tmp_path / "drive.csv", ended=True, run_id="aaa")
    (tmp_path / "stats.json").write_text(json.dumps({"kind": "drive", "run_id": "bbb", "parked": True}))
    with pytest.raises(DataError, match=r"run_id aaa is not that of the statistics beside it \(bbb\)"):
        check_run_dir(tmp_path)


def test_old_logs_without_a_header_still_read(tmp_path):
    path = tmp_path / "drive.csv"
    path.write_text("t,length_1,length_2\n0.0,1.5,1.6\n0.01,1.51,1.61\n")
    t, values = read_actuator_log(path)
    np.testing.assert_array_equal(values, [[1.5, 1.6], [1.51, 1.61]])
    assert log_markers(path) == {"header": None, "end": None} and drive_log_warning(path) is None


def test_the_live_loop_writes_the_end_marker_when_it_parks(tmp_path, electric):
    from live_support import manoeuvre

    from motionbase.cueing import washout as wo
    from motionbase.live.loop import drive
    from motionbase.live.sinks import open_sink
    from motionbase.live.sources import ReplaySource
    from motionbase.live.stewart_stage import StewartStage

    path = tmp_path / "drive.csv"
    stage = StewartStage(electric, wo.load_washout("paper-000"), rate_hz=250)
    stats = drive(stage, ReplaySource(manoeuvre(10.0), speed=4.0), open_sink(f"file:{path}", electric), rate_hz=250,
                  duration_s=1.0)  # fmt: skip
    assert stats.parked
    end = log_markers(path)["end"]
    assert end["parked"] is True and end["ticks"] == stats.ticks == len(read_actuator_log(path)[0])
    assert end["run_id"] == log_markers(path)["header"]["run_id"]


def test_report_of_a_killed_drive_log_says_incomplete(tmp_path):
    run = tmp_path / "killed"
    run.mkdir()
    _drive_log(run / "drive.csv", ended=None)
    proc = _cli("report", str(run))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [f"warning: {run}: incomplete run (not parked)"]
    assert "incomplete run (not parked)" in (run / "report.html").read_text()


# ----------------------------------------------------------------------------- report and --force


def test_report_refuses_to_overwrite_or_to_write_into_a_directory(tmp_path):
    run = tmp_path / "drive"
    run.mkdir()
    _drive_log(run / "drive.csv", ended=True)
    existing = tmp_path / "existing.html"
    existing.write_text("keep me")
    before = _tree(tmp_path)
    proc = _cli("report", str(run), "--out", str(existing))  # P06
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"error: --out: {existing} exists; use --force to replace it"]
    proc = _cli("report", str(run), "--out", str(tmp_path))  # P04: nothing left beside it
    assert proc.returncode == 2 and proc.stderr.splitlines() == [f"error: --out: {tmp_path} is a directory"]
    assert _tree(tmp_path) == before
    assert sorted(p.name for p in tmp_path.parent.iterdir() if p.name.startswith(tmp_path.name)) == [tmp_path.name]
    proc = _cli("report", str(run), "--out", str(existing), "--force")
    assert proc.returncode == 0, proc.stderr
    assert "drive log" in existing.read_text()
    with pytest.raises(ConfigError, match="exists; use `force`"):
        check_report_out(existing)
    assert check_report_out(existing, force=True) == existing


def test_report_refuses_a_mixed_run_and_warns_on_one_without_a_manifest(tmp_path):
    run = tmp_path / "run"
    with run_directory(run) as tmp:
        _write_run(tmp, 5, "new")
    (run / "summary.json").write_text(json.dumps({"kind": "cue", "rows": 55, "tag": "old"}))  # a mix
    proc = _cli("report", str(run))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"error: {run}/summary.json does not match run.json (changed or from another run); "
        "re-run, or delete run.json to accept it"
    ]
    (run / RUN_MANIFEST).unlink()
    assert check_run_dir(run) == [
        f"{run} has no run.json (written before motionbase wrote run manifests, or by hand); its files are not checked"
    ]


def test_experiment_commands_refuse_an_existing_out_without_force(tmp_path):
    from motionbase.experiments.hydraulic_robustness import run_hydraulic_robustness

    out = tmp_path / "hr"
    run_hydraulic_robustness(out, duration_s=0.05, cases=["A"], report=False)
    verify_run_dir(out)
    before, before_manifest = _tree(tmp_path), (out / RUN_MANIFEST).read_text()
    for command in (
        ["demo"],
        ["experiment", "hydraulic-robustness"],
        ["experiment", "hydraulic-montecarlo"],
        ["experiment", "rotary-rig"],
        ["experiment", "cueing-comparison"],
        ["tune"],
    ):
        proc = _cli(*command, "--out", str(out))
        assert proc.returncode == 2, (command, proc.stderr)
        assert proc.stderr.splitlines() == [f"error: --out: {out} exists; use --force to replace it"], command
    assert _tree(tmp_path) == before
    with pytest.raises(ConfigError, match="exists; use `force`"):
        run_hydraulic_robustness(out, duration_s=0.05, cases=["A"], report=False)
    run_hydraulic_robustness(out, duration_s=0.05, cases=["B"], report=False, force=True)
    assert verify_run_dir(out)["run_id"] != json.loads(before_manifest)["run_id"]  # replaced, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hr"]


def test_a_report_built_in_the_temporary_directory_names_the_final_one(tmp_path):
    from motionbase.report.build import build_report

    with run_directory(tmp_path / "run") as tmp:
        _drive_log(tmp / "drive.csv", ended=True)
        html = build_report(tmp).read_text(encoding="utf-8")
    assert f'<div class="sub">{tmp_path / "run"}</div>' in html and ".partial" not in html
    assert (tmp_path / "run" / "report.html").read_text(encoding="utf-8") == html


def test_a_symbolic_link_to_a_run_keeps_pointing_at_the_new_run(tmp_path):
    real = tmp_path / "real"
    with run_directory(real) as tmp:
        _write_run(tmp, 5, "old")
    link = tmp_path / "link"
    link.symlink_to(real)
    with run_directory(link, force=True) as tmp:
        _write_run(tmp, 6, "new")
    assert link.is_symlink() and _assert_complete(link) == "new" and _assert_complete(real) == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_a_run_never_replaces_what_appeared_at_out_while_it_ran(tmp_path):
    """``--out`` is checked again just before the swap: a directory made meanwhile (by a user, or a second
    run to the same place) is not swapped away without ``force``, and the finished run's temporary goes."""
    out = tmp_path / "X"
    with pytest.raises(ConfigError, match=r"X exists; use `force` to replace it"):
        with run_directory(out) as tmp:
            (tmp / "summary.json").write_text('{"kind": "demo"}')
            out.mkdir()
            (out / "thesis.tex").write_text("precious")
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]
    assert [p.name for p in tmp_path.iterdir()] == ["X"]


def test_force_replaces_only_a_run_and_only_its_own_files(tmp_path):
    """A ``summary.json`` alone is a common name: without a run ``kind`` it is no run to replace; a run with
    a manifest that holds a file it does not list (the user's) is not replaced either."""
    lookalike = tmp_path / "V"
    lookalike.mkdir()
    (lookalike / "summary.json").write_text("{}")
    (lookalike / "thesis.tex").write_text("keep")
    with pytest.raises(ConfigError, match=r"not a motionbase run directory"):
        check_run_out(lookalike, force=True)
    run = tmp_path / "R"
    with run_directory(run) as tmp:
        (tmp / "summary.json").write_text('{"kind": "demo"}')
    check_run_out(run, force=True)  # a run of its own files: replaceable
    (run / "report.html").write_text("<html>")  # a derived view does not count
    check_run_out(run, force=True)
    (run / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match=r"R/notes.txt is not a file of the run"):
        check_run_out(run, force=True)


def test_verify_run_dir_refuses_a_file_the_manifest_does_not_list(tmp_path):
    """A table copied in from another run would be read in place of this run's (a Parquet beside a CSV run)."""
    run = tmp_path / "B"
    with run_directory(run) as tmp:
        (tmp / "summary.json").write_text('{"kind": "cue"}')
        (tmp / "cue.csv").write_text("t\n0\n")
    verify_run_dir(run)
    (run / ".cue.csv.123.0123456789ab.partial").write_text("a killed write's leftover is not the run's")
    verify_run_dir(run)
    (run / "cue.parquet").write_bytes(b"from another run")
    with pytest.raises(DataError, match=r"B/cue.parquet is not listed in run.json"):
        verify_run_dir(run)
