"""The content model's run-kind registry, filled by the modules that write each kind of run."""

import json
import subprocess
import sys

import numpy as np
import pytest

from motionbase.report.build import run_kind
from motionbase.report.content import RUN_KINDS, ReportContent, register_run_kind


def _empty(run_dir, rig):
    return ReportContent("x", "x", np.zeros(0), None, (), (), ())


def test_the_content_model_imports_no_other_layer():
    """Producers in any layer import the content model; it must not pull in the report (a cycle) or anything else."""
    code = (
        "import sys, motionbase.report.content; "
        "print(' '.join(sorted(m for m in sys.modules if m.startswith('motionbase'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == ["motionbase", "motionbase.report", "motionbase.report.content"]


def test_the_built_in_kinds_are_registered_by_their_producers():
    where = {name: kind.load.__module__ for name, kind in RUN_KINDS.items()}
    assert where == {
        "cue": "motionbase.cueing.report_content",
        "cueing-comparison": "motionbase.experiments.cueing_comparison_report",
        "hydraulic-robustness": "motionbase.experiments.hydraulic_robustness_report",
        "hydraulic-montecarlo": "motionbase.experiments.hydraulic_montecarlo_report",
        "rotary-rig": "motionbase.experiments.rotary_rig_report",
        "tune": "motionbase.experiments.tune_report",
        "drive": "motionbase.live.drive_report",
    }


def test_registering_twice():
    kind = register_run_kind("test-kind", _empty)
    try:
        assert register_run_kind("test-kind", _empty) == kind  # a module imported again
        with pytest.raises(ValueError, match="already registered"):
            register_run_kind("test-kind", lambda run_dir, rig: _empty(run_dir, rig))
    finally:
        RUN_KINDS.pop("test-kind")


def test_runs_without_a_kind_are_recognised_by_their_files(tmp_path):
    def kind_of(summary, *files):
        d = tmp_path / str(len(list(tmp_path.iterdir())))
        d.mkdir()
        (d / "summary.json").write_text(json.dumps(summary))
        for name in files:
            (d / name).write_text("")
        return run_kind(d)

    assert kind_of({"cue_quality": {}}, "cue.csv") == "cue"
    assert kind_of({"experiment": "hydraulic-robustness (paper 002 Table 1)"}) == "hydraulic-robustness"
    assert kind_of({"fit_pct": {}, "rate_limits_deg_s": {}, "step": {}}) == "rotary-rig"
    assert kind_of({"kind": "rotary-rig", "cue_quality": {}}, "cue.csv") == "rotary-rig"  # a written kind wins
    from motionbase.errors import DataError

    with pytest.raises(DataError, match="kind: missing, and the files match no known run kind"):
        kind_of({"cue_quality": {}})  # no cue table beside it
