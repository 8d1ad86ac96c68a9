"""``motionbase sweep`` end to end: one-line errors, a remote cluster of `dask` processes, kill and resume."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from motionbase.sweep.cluster import WORKER_ENV
from motionbase.sweep.draws import variants
from motionbase.sweep.engine import evaluate_variant
from motionbase.sweep.spec import load_sweep_spec

SPEC = """seed = 11
[base]
kind = "hydraulic"
duration_s = {duration}
[grid]
controller = ["F", "D"]
[montecarlo]
samples = {samples}
[montecarlo.parameters.payload_mass_kg]
distribution = "normal"
mean = 50.0
sd = 10.0
min = 20.0
max = 80.0
[montecarlo.parameters.supply_pressure_scale]
distribution = "uniform"
low = 0.9
high = 1.1
"""


def write_spec(tmp_path: Path, samples: int, duration: float = 0.2) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(SPEC.format(samples=samples, duration=duration))
    return path


def cli(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "motionbase.cli", "sweep", *args], capture_output=True, text=True, timeout=timeout
    )


def reference_metrics(spec_path: Path) -> pd.DataFrame:
    """Every variant's metrics evaluated in this process, by variant index (fills numba's cache too)."""
    spec = load_sweep_spec(spec_path)
    kind = spec.kind
    rows = {}
    for v in variants(spec):
        r = evaluate_variant(kind.evaluate, spec.settings, kind.values(v.values), v.seed, kind.metrics)
        assert r["status"] == "ok", r["error"]
        rows[v.index] = r["metrics"]
    return pd.DataFrame.from_dict(rows, orient="index")[list(kind.metrics)]


def assert_same_metrics(table: pd.DataFrame, ref: pd.DataFrame) -> None:
    got = table.set_index("variant")[list(ref.columns)].sort_index()
    assert got.index.tolist() == ref.index.tolist()
    np.testing.assert_array_equal(got.to_numpy(), ref.to_numpy())  # bitwise


def one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


@pytest.mark.slow
def test_a_spec_error_is_one_line_from_the_command(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'seed = 1\n[base]\nkind = "hydraulic"\n[montecarlo]\nsamples = 2\n'
        '[montecarlo.parameters.payload_mass_kg]\ndistribution = "normal"\nmean = 50.0\nsd = 0.0\n'
    )
    line = one_error_line(cli(str(bad), "--out", str(tmp_path / "o")))
    assert line == f"error: {bad}: montecarlo.parameters.payload_mass_kg.sd: must be > 0"
    assert not (tmp_path / "o").exists()


def command_error(capsys, spec: Path, out: Path, scheduler=None, workers=None) -> str:
    """``sweep_command`` called in this process: its exit code 2 and its one ``error:`` line."""
    import typer

    from motionbase.cli.sweep import sweep_command

    capsys.readouterr()
    with pytest.raises(typer.Exit) as exit_:
        sweep_command(spec=str(spec), out=str(out), scheduler=scheduler, workers=workers)
    assert exit_.value.exit_code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ")
    return lines[0]


def test_option_errors_name_the_flags(tmp_path, capsys):
    good = write_spec(tmp_path, 2)
    out = tmp_path / "o"
    text = command_error(capsys, good, out, scheduler="localhost")
    assert text.startswith("error: --scheduler: must be an address like tcp://HOST:PORT")
    assert command_error(capsys, good, out, scheduler="tcp://127.0.0.1:9", workers=2).startswith("error: --workers:")
    assert command_error(capsys, good, out, workers=0).startswith("error: --workers: must be a whole number")
    assert command_error(capsys, tmp_path / "none.toml", out) == f"error: spec: no such file '{tmp_path / 'none.toml'}'"
    cue_dir = tmp_path / "cue"
    cue_dir.mkdir()
    (cue_dir / "summary.json").write_text(json.dumps({"kind": "cue"}))
    assert command_error(capsys, good, cue_dir).startswith(f"error: --out: {cue_dir} holds a 'cue' run, not a sweep")
    assert not out.exists()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dask_command(*args: str) -> list[str]:
    script = Path(sys.executable).with_name("dask")
    return [str(script), *args] if script.exists() else [sys.executable, "-m", "dask", *args]


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


@pytest.mark.slow
def test_a_sweep_through_a_scheduler_runs_on_both_dask_worker_processes(tmp_path):
    from distributed import Client

    spec_path = write_spec(tmp_path, 12)
    ref = reference_metrics(spec_path)
    address = f"tcp://127.0.0.1:{free_port()}"
    env = {**os.environ, **WORKER_ENV}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs = [
        subprocess.Popen(
            dask_command("scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1], "--no-dashboard"),
            **quiet,
        )
    ]
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    dask_command("worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"), **quiet
                )
            )
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            workers = set(client.scheduler_info()["workers"])
        out = tmp_path / "out"
        proc = cli(str(spec_path), "--out", str(out), "--scheduler", address)
        assert proc.returncode == 0, proc.stderr
        assert f"24 variants: 24 ok, 0 failed; 0 reused, 24 computed on {address}" in proc.stdout
        table = pd.read_parquet(out / "variants.parquet")
        assert set(table["worker"]) == workers and len(workers) == 2  # both workers ran tasks
        assert_same_metrics(table, ref)  # a remote cluster, same numbers as this process
        summary = json.loads((out / "summary.json").read_text())
        assert summary["scheduler"] == address and sorted(summary["workers"]) == sorted(workers)
    finally:
        stop(procs[1:])
        stop(procs[:1])


def live_processes_in_group(pgid: int) -> list[int]:
    """Processes of process group ``pgid`` that are not zombies."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


@pytest.mark.slow
def test_a_killed_sweep_resumes_and_ends_with_the_uninterrupted_table(tmp_path):
    spec_path = write_spec(tmp_path, 50)
    ref = reference_metrics(spec_path)
    out = tmp_path / "out"
    table_path = out / "variants.parquet"
    proc = subprocess.Popen(
        [sys.executable, "-m", "motionbase.cli", "sweep", str(spec_path), "--out", str(out), "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    pgid = proc.pid
    try:
        deadline = time.monotonic() + 120
        rows = 0
        while time.monotonic() < deadline and proc.poll() is None:
            if table_path.exists():
                rows = len(pd.read_parquet(table_path))
                if rows:
                    break
            time.sleep(0.05)
        assert proc.poll() is None and rows > 0, "the sweep ended before it could be killed"
    finally:
        os.killpg(pgid, signal.SIGKILL)
        proc.wait(timeout=10)
    deadline = time.monotonic() + 10
    while live_processes_in_group(pgid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert live_processes_in_group(pgid) == []  # no orphaned Dask worker
    partial = pd.read_parquet(table_path)  # the file a kill leaves is a complete table
    finished = len(partial)
    assert 0 < finished < 100
    assert json.loads((out / "summary.json").read_text())["status"] == "running"

    again = cli(str(spec_path), "--out", str(out), "--workers", "2")
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "complete"
    assert (summary["reused"], summary["computed"], summary["ok"]) == (finished, 100 - finished, 100)
    assert f"{finished} reused, {100 - finished} computed" in again.stdout
    table = pd.read_parquet(table_path)
    assert_same_metrics(table, ref)
    kept = table.set_index("key").loc[partial["key"]]
    np.testing.assert_array_equal(kept["wall_s"].to_numpy(), partial["wall_s"].to_numpy())  # reused, not rerun
