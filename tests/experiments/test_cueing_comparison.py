"""The cueing comparison (issue 11 item 6): table, summary, verdicts, report, command line."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from motionbase.cueing import algorithm
from motionbase.cueing.pipeline import run_cue
from motionbase.errors import ConfigError
from motionbase.experiments import cueing_comparison as cc
from motionbase.report.build import report_content
from motionbase.vehicle.jsbsim_flight import load_scenario

# A stand-in for a model, through the parameter (never in the shipped experiment).
STAND_IN = {cc.TUNED: "classical:hexapod-typical"}


def _row(scenario, name, score, violations=0):
    return {"scenario": scenario, "algorithm": name, "score": score, "violations": violations}


# ----------------------------------------------------------------------------- data and verdicts (fast)


def test_the_study_covers_five_scenarios_and_the_five_algorithms():
    assert cc.SCENARIOS == ("b737-takeoff", "b737-turns", "b737-landing", "b737-pitch", "b737-yaw")
    assert cc.ALGORITHM_NAMES == (cc.PAPER000, cc.TUNED, cc.OPTIMAL, cc.MPC_PREVIEW, cc.MPC_CAUSAL)
    specs = {a.name: (a.spec_for("hydraulic-6dof"), a.mode) for a in cc.ALGORITHMS}
    assert specs[cc.PAPER000] == ("classical:paper-000", None)
    assert specs[cc.TUNED] == ("classical:tuned-hydraulic-6dof", None)  # the shipped spelling, no stand-in
    assert specs[cc.MPC_PREVIEW] == ("mpc:hydraulic-6dof", "preview")
    assert specs[cc.MPC_CAUSAL] == ("mpc:hydraulic-6dof", "causal")
    assert set(cc.TABLE_COLUMNS[:6]) == {
        "scenario",
        "algorithm",
        "score",
        "violations",
        "peak_stroke_use_pct",
        "us_per_step",
    }
    assert cc.TABLE_COLUMNS[6:] == tuple(f"perceived_corr_{a}" for a in ("fx", "fy", "fz", "p", "q", "r"))


def test_select_names_the_parameter_and_the_known_names():
    assert cc.select(None, ("a", "b"), "scenarios") == ("a", "b")
    assert cc.select([" b", "a"], ("a", "b"), "scenarios") == ("b", "a")
    with pytest.raises(ConfigError, match=r"^scenarios: unknown 'x' \(known: a, b\)$"):
        cc.select(["a", "x"], ("a", "b"), "scenarios")
    with pytest.raises(ConfigError, match="^algorithms: none chosen"):
        cc.select([], ("a",), "algorithms")


def test_done_when_and_winners_follow_the_rows():
    rows = [
        _row("s1", cc.PAPER000, 0.8),
        _row("s1", cc.TUNED, 0.7),
        _row("s1", cc.MPC_PREVIEW, 0.5),
        _row("s2", cc.PAPER000, 0.6),
        _row("s2", cc.TUNED, 0.65),
        _row("s2", cc.MPC_PREVIEW, 0.4, violations=2),
    ]
    assert cc.done_when(rows) == {
        "mpc_preview_beats_paper000_everywhere": False,  # lower on s2, but with violations
        "tuned_beats_paper000_everywhere": False,  # loses on s2
        "zero_violations_everywhere": False,
    }
    assert cc.winners(rows) == {"s1": cc.MPC_PREVIEW, "s2": cc.PAPER000}  # a run with violations never wins
    rows[-1]["violations"], rows[-2]["score"] = 0, 0.55
    assert cc.done_when(rows) == dict.fromkeys(cc.DONE_WHEN, True)
    assert cc.done_when([r for r in rows if r["algorithm"] != cc.TUNED])["tuned_beats_paper000_everywhere"] is None
    assert (
        cc.done_when([r for r in rows if r["scenario"] == "s1" or r["algorithm"] != cc.MPC_PREVIEW])[
            "mpc_preview_beats_paper000_everywhere"
        ]
        is None
    )  # not run on s2
    rows[0]["score"] = None  # undefined score: never better
    assert cc.winners(rows)["s1"] == cc.MPC_PREVIEW


def test_a_mode_needs_a_model_with_one():
    entry = cc.ComparedAlgorithm("x", "classical:paper-000", mode="causal")
    with pytest.raises(ConfigError, match="^algorithms: 'x': a ClassicalWashout has no reference mode"):
        cc.load_model(entry, "electric-6dof")
    assert cc.load_model(cc.ALGORITHMS[0], "electric-6dof").name == "paper-000"
    assert cc.load_model(cc.ALGORITHMS[1], "electric-6dof", STAND_IN[cc.TUNED]).name == "hexapod-typical"


def test_mode_override_sets_the_mpc_reference_mode():
    preview = cc.load_model(cc.ALGORITHMS[3], "electric-6dof")
    causal = cc.load_model(cc.ALGORITHMS[4], "electric-6dof")
    assert (preview.mode, causal.mode) == ("preview", "causal")
    assert preview.rig == causal.rig == "electric-6dof"


def test_bad_arguments_fail_before_flying(tmp_path):
    out = tmp_path / "x"
    with pytest.raises(ConfigError, match="^scenarios: unknown 'b747-crash'"):
        cc.run_cueing_comparison(out, scenarios=["b737-pitch", "b747-crash"])
    with pytest.raises(ConfigError, match="^algorithms: unknown 'washout'"):
        cc.run_cueing_comparison(out, algorithms=["washout"])
    with pytest.raises(ConfigError, match="^specs: 'optimal' is not a chosen algorithm"):
        cc.run_cueing_comparison(out, algorithms=[cc.PAPER000], specs={"optimal": "optimal"})
    with pytest.raises(ConfigError, match="^duration_s: must be a positive"):
        cc.run_cueing_comparison(out, duration_s=0.0)
    with pytest.raises(ConfigError, match="^cueing: unknown classical preset 'nope'"):
        cc.run_cueing_comparison(out, algorithms=[cc.PAPER000], specs={cc.PAPER000: "classical:nope"})


# ----------------------------------------------------------------------------- runs (JSBSim, slow)


@pytest.mark.slow
def test_timed_run_is_run_cue(electric):
    """The timed run takes the same steps as the pipeline's run_cue: the same platform, cue and violations."""
    vehicle = load_scenario("b737-yaw", 100.0, 4.0)
    model = algorithm.load_cueing("classical:paper-000")
    timed = cc.timed_cue_run(vehicle, electric, model)
    reference = run_cue(vehicle, electric, model)
    np.testing.assert_array_equal(timed.run.platform.pose, reference.platform.pose)
    np.testing.assert_array_equal(timed.run.actuators.lengths, reference.actuators.lengths)
    np.testing.assert_array_equal(timed.run.cue.specific_force, reference.cue.specific_force)
    assert timed.run.violations == reference.violations
    assert timed.fallbacks is None and timed.cueing_wall_s > 0.0 and timed.us_per_step > 0.0


@pytest.mark.slow
def test_timed_run_is_run_cue_for_an_mpc_bound_to_the_rig(hydraulic):
    """An MPC preset of another rig is bound to the rig it moves, as run_cue binds it.

    Equal to OSQP's tolerance, not bit for bit: the untimed warm-up leaves the one solver in another
    state (its adaptive step size), and its history changes the solutions within the tolerance.
    """
    vehicle = load_scenario("b737-pitch", 100.0, 3.0)
    model = cc.load_model(cc.ALGORITHMS[3], "electric-6dof")  # the electric preset, run on the hydraulic rig
    timed = cc.timed_cue_run(vehicle, hydraulic, model)
    reference = run_cue(vehicle, hydraulic, model)
    assert timed.run.cueing.rig == reference.cueing.rig == "hydraulic-6dof"
    np.testing.assert_allclose(timed.run.platform.pose, reference.platform.pose, atol=1e-4)  # m, rad
    assert timed.fallbacks is not None and timed.fallbacks >= 0


@pytest.mark.slow
def test_short_comparison_writes_table_summary_figures_and_report(tmp_path):
    out = tmp_path / "run"
    names = (cc.PAPER000, cc.TUNED, cc.OPTIMAL, cc.MPC_PREVIEW)
    scenarios = ("b737-pitch", "b737-landing")
    summary = cc.run_cueing_comparison(out, scenarios=scenarios, algorithms=names, duration_s=2.0, report=True)
    with open(out / "table.csv", newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == cc.TABLE_COLUMNS
        table = list(reader)
    assert [(r["scenario"], r["algorithm"]) for r in table] == [(s, a) for s in scenarios for a in names]
    for r in table:
        assert 0.0 <= float(r["score"]) and int(r["violations"]) >= 0 and float(r["us_per_step"]) > 0.0
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["kind"] == "cueing-comparison" and on_disk["rig"] == "electric-6dof"
    assert [s["name"] for s in on_disk["scenarios"]] == list(scenarios)
    assert [a["name"] for a in on_disk["algorithms"]] == list(names)
    tuned = on_disk["algorithms"][1]
    assert tuned["spec"] == "classical:tuned-electric-6dof" and tuned["stand_in_for"] is None  # the shipped preset
    assert tuned["cueing"]["name"] == "tuned-electric-6dof"
    assert on_disk["algorithms"][3]["mode"] == "preview" and on_disk["algorithms"][3]["cueing"]["algorithm"] == "mpc"
    assert all(set(a["cueing"]) == {"algorithm", "name", "parameters"} for a in on_disk["algorithms"])
    # the booleans and the winners are those of the table
    rows = [
        {
            "scenario": r["scenario"],
            "algorithm": r["algorithm"],
            "score": float(r["score"]),
            "violations": int(r["violations"]),
        }
        for r in table
    ]
    for key, value in cc.done_when(rows).items():
        assert on_disk[key] == value, key
    assert on_disk["winners"] == cc.winners(rows)
    assert on_disk["zero_violations_everywhere"] == all(r["violations"] == 0 for r in rows)
    assert summary["rows"][0]["score"] == pytest.approx(float(table[0]["score"]), rel=1e-5)
    for name in ("score_by_scenario.png", "cues_b737-pitch.png", "cues_b737-landing.png", "perceived.parquet"):
        assert (out / name).is_file(), name
    assert set(on_disk["figures"]) == {"score_by_scenario.png", "cues_b737-pitch.png", "cues_b737-landing.png"}
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "cueing comparison — electric-6dof" in html and "Cue score by scenario and algorithm" in html
    content = report_content(out)
    assert content.kind == "cueing-comparison" and content.motion is None
    titles = [panel.title for panel in content.panels]
    assert titles == [f"{s} · perceived {a}" for s in scenarios for a in ("fx", "fy", "fz", "p", "q", "r")]
    assert [series.name for series in content.panels[0].series] == ["aircraft", *names]
    assert all(len(series.y) == len(content.t) for panel in content.panels for series in panel.series)
    # A classical washout's parameters in engineering form (paper 000's translational filter: ω_n 3.1, ζ 1.4).
    config = {t.title: t for t in content.config}
    rows = {r[0]: r[1:] for r in config["Washout filters (paper-000)"].rows}
    assert rows["translational x (high-pass of f_x)"] == ("high-pass", "3", "3.1", "1.4", "0.2")
    assert config["Washout filter coefficients (paper-000)"].collapsed


# ----------------------------------------------------------------------------- the command line (slow)


def run(*args):
    return subprocess.run([sys.executable, "-m", "motionbase.cli", *args], capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_command_short_run(tmp_path):
    out = tmp_path / "cmp"
    proc = run(
        "experiment",
        "cueing-comparison",
        "--scenarios",
        "b737-yaw,b737-pitch",
        "--algorithms",
        "classical-paper-000,classical-tuned,optimal",
        "--spec",
        "classical-tuned=classical:hexapod-typical",
        "--duration",
        "2",
        "--out",
        str(out),
        "--no-report",
    )
    assert proc.returncode == 0, proc.stderr
    assert "classical-paper-000" in proc.stdout and "b737-yaw" in proc.stdout
    assert (
        "zero_violations_everywhere:" in proc.stdout and "mpc_preview_beats_paper000_everywhere: not run" in proc.stdout
    )
    with open(out / "table.csv", newline="", encoding="utf-8") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 2 * 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_cap_s"] == 2.0 and not (out / "report.html").exists()
    tuned = summary["algorithms"][1]
    assert (tuned["spec"], tuned["stand_in_for"]) == ("classical:hexapod-typical", "classical:tuned-electric-6dof")


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, message",
    [
        (("--scenarios", "b737-takeoff,nowhere"), "error: --scenarios: unknown 'nowhere' (known: "),
        (("--algorithms", "classical-paper-000,magic"), "error: --algorithms: unknown 'magic' (known: "),
        (("--spec", "classical-tuned"), "error: --spec: expected ALGORITHM=SPEC"),
        (("--duration", "-1"), "error: --duration: must be a positive"),
    ],
)
def test_command_bad_arguments_are_one_line_errors(tmp_path, args, message):
    proc = run("experiment", "cueing-comparison", *args, "--out", str(tmp_path / "x"), "--no-report")
    assert proc.returncode == 2
    assert proc.stderr.startswith(message), proc.stderr
    assert proc.stderr.count("\n") == 1
