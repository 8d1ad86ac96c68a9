"""``motionbase tune`` end to end: the command, its files, the tuned description in ``motionbase cue``, bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from motionbase.cueing.algorithm import load_cueing
from motionbase.cueing.washout import preset_names
from motionbase.errors import ConfigError
from motionbase.experiments.tune import check_tune_arguments, run_tune, tune_command

FLIGHT = "jsbsim:b737-takeoff"
OTHER = "jsbsim:b737-turns"


def run(*args: str, timeout: float = 600) -> tuple[int, str, str]:
    proc = subprocess.run(
        [sys.executable, "-m", "motionbase.cli", *args], capture_output=True, text=True, timeout=timeout
    )
    return proc.returncode, proc.stdout, proc.stderr


def assert_one_line_error(code: int, err: str, pattern: str) -> None:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("error: ") and pattern in lines[0], lines[0]


@pytest.fixture(scope="module")
def tuned_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune") / "run"
    code, stdout, err = run(
        "tune",
        "--cueing",
        "classical",
        "--rig",
        "electric-6dof",
        "--vehicle",
        FLIGHT,
        "--validate",
        OTHER,
        "--duration",
        "8",
        "--evaluations",
        "12",
        "--seed",
        "4",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert code == 0, err
    return out, stdout, json.loads((out / "summary.json").read_text())


@pytest.mark.slow
def test_tune_writes_its_run(tuned_run):
    out, stdout, summary = tuned_run
    for name in ("tuned.toml", "summary.json", "history.csv", "convergence.png", "report.html"):
        assert (out / name).is_file(), name
    assert summary["kind"] == "tune" and summary["algorithm"] == "classical" and summary["rig"] == "electric-6dof"
    opt = summary["optimiser"]
    assert opt["evaluations_budget"] == 12 and opt["evaluations"] == 10  # two whole generations of 5
    assert opt["seed"] == 4 and summary["workers"] == 1
    assert summary["cluster"] == {"where": "in-process", "scheduler": None, "workers": 1}
    assert "1 worker (in process)" in stdout
    with open(out / "history.csv", newline="") as fh:
        history = list(csv.DictReader(fh))
    assert len(history) == opt["evaluations"]
    # The first evaluation is the start itself, and nothing returned is worse than it.
    start_mean = summary["training_mean_score"]["before"]
    assert float(history[0]["objective"]) == pytest.approx(start_mean, rel=1e-12)
    assert summary["training_mean_score"]["after"] <= start_mean
    assert min(float(r["objective"]) for r in history) == pytest.approx(summary["objective"]["tuned"])
    assert [r["flight"] for r in summary["training"]] == [FLIGHT]
    assert [r["flight"] for r in summary["validation"]] == [OTHER]
    assert {p["name"] for p in summary["parameters"]} >= {"translational.x.omega_n", "tilt.pitch.rate_limit_deg_s"}
    assert "tuned.toml" in stdout and "mean (training)" in stdout
    text = (out / "tuned.toml").read_text()
    assert text.startswith("# tuned-electric-6dof: classical cueing tuned for rig electric-6dof")
    assert "# command: motionbase tune --cueing classical --rig electric-6dof --vehicle jsbsim:b737-takeoff" in text
    assert 'algorithm = "classical"' in text and "seed: 4" in text


@pytest.mark.slow
def test_tuned_toml_is_a_cueing_for_motionbase_cue(tuned_run, tmp_path):
    out, _, summary = tuned_run
    model = load_cueing(str(out / "tuned.toml"))
    assert model.name == "tuned-electric-6dof"
    code, stdout, err = run(
        "cue",
        "--cueing",
        str(out / "tuned.toml"),
        "--rig",
        "electric-6dof",
        "--vehicle",
        FLIGHT,
        "--duration",
        "8",
        "--out",
        str(tmp_path / "cue"),
        "--json",
        "--no-report",
    )
    assert code == 0, err
    cue = json.loads(stdout)
    assert cue["cueing"]["name"] == "tuned-electric-6dof"
    # The same flight through `motionbase cue` scores what the tuning run recorded for the tuned description.
    assert cue["cue_quality"]["score"] == pytest.approx(summary["training"][0]["after"]["score"], rel=1e-12)
    assert len(cue["violations"]) == summary["training"][0]["after"]["violations"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, pattern",
    [
        (["--cueing", "nope"], "error: --cueing: unknown algorithm 'nope'"),
        (["--cueing", "classical:nope"], "--cueing: unknown classical preset 'nope'"),
        (["--evaluations", "0"], "error: --evaluations: must be ≥ 1, got 0"),
        (["--workers", "0"], "error: --workers: must be ≥ 1, got 0"),
        (["--seed", "-1"], "error: --seed: must be an integer ≥ 0"),
        (["--margin", "0.7"], "error: --margin: must be in [0, 0.5)"),
        (
            ["--vehicle", FLIGHT, "--validate", FLIGHT],
            "error: --validate: jsbsim:b737-takeoff is a training flight too",
        ),
        (["--vehicle", "jsbsim:no-such-flight"], "error: --vehicle: jsbsim:no-such-flight: JSBSim script not found"),
        (["--rig", "no-such-rig"], "error: --rig"),
        (["--scheduler", "localhost"], "error: --scheduler: must be an address like tcp://HOST:PORT, got 'localhost'"),
        (["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "error: --workers: sizes the local cluster"),
    ],
)
def test_bad_input_is_one_error_line(args, pattern, tmp_path):
    out = tmp_path / "run"
    extra = [] if "--workers" in args or "--scheduler" in args else ["--workers", "1"]
    code, _, err = run("tune", *args, "--duration", "3", "--out", str(out), "--no-report", *extra)
    assert_one_line_error(code, err, pattern)
    assert not (out / "tuned.toml").exists()


def test_arguments_are_checked_in_the_library_words():
    assert check_tune_arguments([FLIGHT], [], 10, 0, 3) == 3
    with pytest.raises(ConfigError, match="evaluations: must be ≥ 1, got 0"):
        check_tune_arguments([FLIGHT], [], 0, 0, 1)
    with pytest.raises(ConfigError, match="vehicles: give at least one training flight"):
        check_tune_arguments([], [], 10, 0, 1)
    with pytest.raises(ConfigError, match="workers: must be ≥ 1"):
        check_tune_arguments([FLIGHT], [], 10, 0, 0)
    with pytest.raises(ConfigError, match="evaluations: must be ≥ 1"):
        run_tune("unused", evaluations=0)
    assert check_tune_arguments([FLIGHT], [], 10, 0, None, scheduler="tcp://10.0.0.1:8786") == 0
    with pytest.raises(ConfigError, match="scheduler: must be an address like tcp://HOST:PORT"):
        check_tune_arguments([FLIGHT], [], 10, 0, None, scheduler="10.0.0.1")
    with pytest.raises(ConfigError, match="workers: sizes the local cluster"):
        check_tune_arguments([FLIGHT], [], 10, 0, 2, scheduler="tcp://10.0.0.1:8786")


def test_the_command_line_reproduces_the_run():
    text = tune_command("classical", "electric-6dof", [FLIGHT, OTHER], ["x y.csv"], 500, 2, "out", 10.0, None, 0.1)
    assert text == (
        "motionbase tune --cueing classical --rig electric-6dof --vehicle jsbsim:b737-takeoff "
        "--vehicle jsbsim:b737-turns --validate 'x y.csv' --evaluations 500 --seed 2 --duration 10 --margin 0.1 "
        "--out out"
    )


@pytest.mark.slow
def test_the_result_does_not_depend_on_the_worker_count(tmp_path):
    """In process, on a local Dask cluster of 2 workers, and on a running cluster by its scheduler's address."""
    from distributed import LocalCluster

    kwargs = dict(vehicles=[FLIGHT], duration_s=5.0, evaluations=10, seed=1, report=False)
    one = run_tune(tmp_path / "one", workers=1, **kwargs)
    two = run_tune(tmp_path / "two", workers=2, **kwargs)
    assert two["cluster"]["where"] == "local" and two["workers"] == 2
    assert one["parameters"] == two["parameters"] and one["training"] == two["training"]
    assert (tmp_path / "one" / "tuned.toml").read_text().replace("one", "two") == (
        tmp_path / "two" / "tuned.toml"
    ).read_text()
    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address=None) as cluster:
        remote = run_tune(tmp_path / "remote", scheduler=cluster.scheduler_address, **kwargs)
    assert remote["cluster"] == {"where": "scheduler", "scheduler": cluster.scheduler_address, "workers": 1}
    assert remote["parameters"] == one["parameters"] and remote["training"] == one["training"]


def test_the_tuned_presets_are_listed_and_load():
    for rig in ("electric-6dof", "hydraulic-6dof"):
        name = f"tuned-{rig}"
        assert name in preset_names()
        model = load_cueing(f"classical:{name}")
        assert model.name == name and rig in model.description
