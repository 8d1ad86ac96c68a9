"""The sweep engine: a task's result, the streamed table, resume, and real Dask clusters (2 processes, 1 process)."""

import json
import math
import operator
import os

import numpy as np
import pandas as pd
import pytest

from motionbase.errors import ConfigError, DataError
from motionbase.sweep.cluster import WORKER_ENV
from motionbase.sweep.draws import variants
from motionbase.sweep.engine import SweepProgress, error_line, evaluate_variant, map_tasks, run_sweep
from motionbase.sweep.spec import SweepSpec
from motionbase.sweep.store import (
    VARIANTS_FILE,
    TableWriter,
    check_out_dir,
    columns,
    finished_rows,
    table,
    variant_row,
)

METRICS = ("a", "b")

#: 2 controllers x 6 draws; a negative viscous-friction factor (about a fifth of the draws) makes the run raise.
DOC = {
    "seed": 3,
    "base": {"kind": "hydraulic", "duration_s": 0.2},
    "grid": {"controller": ["F", "D"]},
    "montecarlo": {
        "samples": 6,
        "parameters": {
            "payload_mass_kg": {"distribution": "normal", "mean": 50.0, "sd": 10.0, "min": 20.0, "max": 80.0},
            "friction_viscous_scale": {"distribution": "uniform", "low": -0.5, "high": 2.0},
        },
    },
}


def sweep_spec(doc=DOC) -> SweepSpec:
    return SweepSpec.from_dict(doc, "test")


def reference(spec: SweepSpec) -> dict[int, dict]:
    """Every variant evaluated in this process, by index."""
    kind = spec.kind
    return {
        v.index: evaluate_variant(kind.evaluate, spec.settings, kind.values(v.values), v.seed, kind.metrics)
        for v in variants(spec)
    }


# ----------------------------------------------------------------------------- one task


def ok_run(settings, values, seed):
    return {"a": 1.5, "b": np.float64(seed % 7)}


def raising_run(settings, values, seed):
    raise RuntimeError("solver failed\nat step 12")


def nan_run(settings, values, seed):
    return {"a": 1.0, "b": math.nan}


def short_run(settings, values, seed):
    return {"a": 1.0}


def test_evaluate_variant_records_a_result_or_the_error_on_one_line():
    r = evaluate_variant(ok_run, None, {}, 10, METRICS)
    assert r["status"] == "ok" and r["error"] == "" and r["metrics"] == {"a": 1.5, "b": 3.0}
    assert isinstance(r["metrics"]["b"], float) and r["wall_s"] >= 0 and r["worker"] == ""
    r = evaluate_variant(raising_run, None, {}, 10, METRICS)
    assert (r["status"], r["error"], r["metrics"]) == ("failed", "RuntimeError: solver failed", {})
    r = evaluate_variant(nan_run, None, {}, 10, METRICS)
    assert (r["status"], r["error"]) == ("failed", "ValueError: diverged: b is nan")
    r = evaluate_variant(short_run, None, {}, 10, METRICS)
    assert (r["status"], r["error"]) == ("failed", "ValueError: missing metric b")


def test_error_line_keeps_the_type_and_the_first_line():
    assert error_line(ConfigError("friction: bad\nmore")) == "ConfigError: friction: bad"
    assert error_line(ZeroDivisionError()) == "ZeroDivisionError"
    assert len(error_line(ValueError("x" * 5000))) == 500


def test_a_failing_hydraulic_variant_is_a_config_error_inside_the_run():
    spec = sweep_spec()
    kind = spec.kind
    r = evaluate_variant(kind.evaluate, spec.settings, kind.values({"friction_viscous_scale": -1.0}), 1, kind.metrics)
    assert r["status"] == "failed" and r["error"].startswith("ConfigError: friction")


# ----------------------------------------------------------------------------- the table on disk


def fake_result(i: int, status: str = "ok") -> dict:
    metrics = {m: float(i) + k for k, m in enumerate(sweep_spec().kind.metrics)} if status == "ok" else {}
    error = "" if status == "ok" else "E: x"
    return {"metrics": metrics, "status": status, "error": error, "worker": "w", "wall_s": 0.1}


def test_rows_and_table_have_the_documented_columns_and_types():
    spec = sweep_spec()
    vs = variants(spec)
    rows = [variant_row(v, fake_result(v.index, "failed" if v.index == 1 else "ok"), spec.kind.metrics) for v in vs]
    df = table(reversed(rows), spec)
    assert list(df.columns) == columns(spec)
    assert list(df.columns[:5]) == ["variant", "grid_point", "sample", "seed", "key"]
    assert list(df.columns[-4:]) == ["status", "error", "worker", "wall_s"]
    assert df["variant"].tolist() == list(range(12))
    assert df["seed"].dtype == np.int64 and df["payload_mass_kg"].dtype == np.float64
    assert np.isnan(df.loc[1, "e_p_mm"]) and df.loc[2, "e_p_mm"] == 2.0
    assert df.loc[0, "controller"] == "F" and df.loc[6, "controller"] == "D"


def test_the_writer_rewrites_the_file_at_most_every_interval(tmp_path):
    spec = sweep_spec()
    vs = variants(spec)
    writer = TableWriter(tmp_path, spec, flush_interval_s=3600)
    writer.add(variant_row(vs[0], fake_result(0), spec.kind.metrics))  # the first row is written at once
    writer.add(variant_row(vs[1], fake_result(1), spec.kind.metrics))
    assert len(pd.read_parquet(tmp_path / VARIANTS_FILE)) == 1
    writer.flush()
    assert len(pd.read_parquet(tmp_path / VARIANTS_FILE)) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [VARIANTS_FILE]  # no temporary sibling left


def test_resume_reuses_ok_rows_by_key_and_recomputes_failed_ones(tmp_path):
    spec = sweep_spec()
    vs = variants(spec)
    rows = [variant_row(v, fake_result(v.index, "failed" if v.index % 4 == 0 else "ok"), spec.kind.metrics) for v in vs]
    TableWriter(tmp_path, spec, rows[:8]).flush()
    reused = finished_rows(tmp_path, spec, vs)
    assert sorted(r["variant"] for r in reused.values()) == [1, 2, 3, 5, 6, 7]
    # a spec with another grid value: the rows keep their keys but take their new index
    doc = {**DOC, "grid": {"controller": ["E", "F", "D"]}}
    wider = sweep_spec(doc)
    again = finished_rows(tmp_path, wider, variants(wider))
    assert sorted(r["variant"] for r in again.values()) == [7, 8, 9, 11, 12, 13]
    assert {r["e_p_mm"] for r in again.values()} == {r["e_p_mm"] for r in reused.values()}
    # another seed: nothing matches
    other = sweep_spec({**DOC, "seed": 4})
    assert finished_rows(tmp_path, other, variants(other)) == {}


def test_a_rerun_of_a_finished_sweep_reuses_everything_without_a_cluster(tmp_path):
    spec = sweep_spec()
    vs = variants(spec)
    TableWriter(tmp_path, spec, [variant_row(v, fake_result(v.index), spec.kind.metrics) for v in vs]).flush()
    calls = []
    out, summary = run_sweep(spec, tmp_path, scheduler="tcp://127.0.0.1:1", progress=lambda *a: calls.append(a))
    assert (summary["reused"], summary["computed"], summary["ok"], summary["status"]) == (12, 0, 12, "complete")
    assert out["e_p_mm"].tolist() == [float(i) for i in range(12)]
    assert calls[-1][:2] == (12, 12) and isinstance(calls[-1][2], SweepProgress)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["kind"] == "sweep" and on_disk["spec"] == spec.to_dict()
    stats = on_disk["percentiles"]
    assert [p["values"] for p in stats] == [{"controller": "F"}, {"controller": "D"}]
    assert stats[0]["metrics"]["e_p_mm"]["p50"] == pytest.approx(2.5)  # median of 0..5
    assert stats[1]["metrics"]["e_p_mm"]["p90"] == pytest.approx(np.percentile(np.arange(6, 12), 90))


def test_another_run_kind_in_the_directory_is_refused(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"kind": "cue"}))
    with pytest.raises(ConfigError, match=r"^out_dir: .* holds a 'cue' run, not a sweep"):
        check_out_dir(tmp_path)
    with pytest.raises(ConfigError, match="holds a 'cue' run"):
        run_sweep(sweep_spec(), tmp_path)
    check_out_dir(tmp_path, "cue")  # an experiment built on a sweep names its own kind
    (tmp_path / "summary.json").write_text("{")
    with pytest.raises(DataError):
        check_out_dir(tmp_path)


def test_a_table_that_is_not_a_sweeps_is_refused(tmp_path):
    pd.DataFrame({"x": [1.0]}).to_parquet(tmp_path / VARIANTS_FILE)
    spec = sweep_spec()
    with pytest.raises(DataError, match="not a sweep's table"):
        finished_rows(tmp_path, spec, variants(spec))


# ----------------------------------------------------------------------------- real clusters


@pytest.fixture(scope="module")
def expected():
    """The sweep evaluated in this process (which also fills numba's cache before the workers start)."""
    spec = sweep_spec()
    return spec, reference(spec)


@pytest.fixture(scope="module")
def two_workers(expected):
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None, env=WORKER_ENV
        ) as cluster,
        Client(cluster) as client,
    ):
        yield cluster.scheduler_address, client


def assert_matches(df: pd.DataFrame, spec: SweepSpec, expected: dict[int, dict]) -> None:
    for v in variants(spec):
        row, ref = df.loc[v.index], expected[v.index]
        assert row["status"] == ref["status"] and row["error"] == ref["error"]
        for m in spec.kind.metrics:
            got = row[m]
            assert (np.isnan(got) and m not in ref["metrics"]) or got == ref["metrics"][m]  # bitwise


@pytest.mark.slow
def test_a_sweep_on_two_worker_processes_records_failures_and_finishes_the_rest(expected, two_workers, tmp_path):
    spec, ref = expected
    address, client = two_workers
    states = []
    df, summary = run_sweep(spec, tmp_path, scheduler=address, progress=lambda d, t, s: states.append(s))
    negative = [v.index for v in variants(spec) if v.values["friction_viscous_scale"] < 0]
    assert 0 < len(negative) < 12
    assert df.index[df["status"] == "failed"].tolist() == negative
    assert all(e.startswith("ConfigError: friction") for e in df.loc[negative, "error"])
    assert (df.drop(index=negative)["error"] == "").all()
    assert (summary["ok"], summary["failed"], summary["computed"]) == (12 - len(negative), len(negative), 12)
    assert_matches(df, spec, ref)
    workers = set(client.scheduler_info()["workers"])
    assert set(df["worker"]) <= workers and set(summary["workers"]) == set(df["worker"])
    assert summary["scheduler"] == address
    on_disk = pd.read_parquet(tmp_path / VARIANTS_FILE)
    pd.testing.assert_frame_equal(on_disk, df, check_dtype=False)
    assert states[-1].done == 12 and states[-1].failed == len(negative)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:Port .* is already in use")  # another cluster on this machine holds 8787
def test_one_local_worker_gives_the_same_table(expected, two_workers, tmp_path):
    spec, ref = expected
    df, summary = run_sweep(spec, tmp_path, workers=1)
    assert summary["scheduler"] == "local 1 worker" and len(summary["workers"]) == 1
    assert_matches(df, spec, ref)


@pytest.mark.slow
def test_map_tasks_keeps_item_order_and_scatters_common_arguments(two_workers):
    _, client = two_workers
    assert map_tasks(client, operator.add, range(10), common=(100,)) == list(range(100, 110))
    assert map_tasks(client, abs, []) == []
    with pytest.raises(ZeroDivisionError):
        map_tasks(client, operator.truediv, [0, 1], common=(1,), retries=0)


@pytest.mark.slow
def test_an_interrupted_sweep_keeps_its_finished_rows_and_says_so(expected, two_workers, tmp_path):
    spec, ref = expected
    address, _ = two_workers

    def interrupt(done, total, state):
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path, scheduler=address, progress=interrupt)
    summary = json.loads((tmp_path / "summary.json").read_text())
    table_ = pd.read_parquet(tmp_path / VARIANTS_FILE)
    assert summary["status"] == "interrupted" and 3 <= len(table_) < 12
    assert summary["ok"] + summary["failed"] == len(table_)
    df, summary = run_sweep(spec, tmp_path, scheduler=address)
    assert summary["reused"] == int((table_["status"] == "ok").sum()) and summary["status"] == "complete"
    assert_matches(df, spec, ref)


@pytest.mark.slow
def test_a_lost_worker_has_its_tasks_rerun_elsewhere(two_workers, tmp_path):
    doc = {**DOC, "montecarlo": {**DOC["montecarlo"], "samples": 20}}
    doc["montecarlo"]["parameters"] = {"payload_mass_kg": DOC["montecarlo"]["parameters"]["payload_mass_kg"]}
    spec = sweep_spec(doc)
    ref = reference(spec)
    address, client = two_workers
    victims = []

    def kill_one_worker(done, total, state):
        busy = [w for w, keys in client.processing().items() if keys]  # a worker with tasks in hand
        if done >= 2 and not victims and busy:
            victims.append(busy[0])
            try:
                client.run(os._exit, 1, workers=victims)
            except Exception:  # the worker died before it could answer: the point
                pass

    df, summary = run_sweep(spec, tmp_path, scheduler=address, progress=kill_one_worker)
    assert victims and summary["ok"] == 40 and summary["failed"] == 0
    assert_matches(df, spec, ref)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts it, for the tests after this one
