"""The hydraulic Monte-Carlo study end to end: a real small sweep, its summary against its table, the report.

And its command (``motionbase experiment hydraulic-montecarlo``), in a subprocess.
"""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from motionbase.errors import ConfigError
from motionbase.experiments import hydraulic_montecarlo as mc
from motionbase.sweep.hydraulic_run import PARAMETERS
from motionbase.sweep.spec import SweepSpec


def test_spreads_are_valid_sweep_distributions_of_the_hydraulic_run_kind():
    """Every spread is a parameter of the run kind with its nominal value, and the spec validates."""
    spec = SweepSpec.from_dict(mc.study_spec(variants=3, duration_s=0.5), "test")
    assert spec.n_variants == 6 and tuple(spec.grid["controller"]) == mc.CONTROLLERS
    assert set(spec.montecarlo.parameters) == set(mc.SPREADS)
    for name, spread in mc.SPREADS.items():
        assert PARAMETERS[name].nominal == spread.nominal, name
        assert PARAMETERS[name].unit == spread.unit, name
        assert spread.reason and spread.source
        d = spec.montecarlo.parameters[name]
        # the nominal machine lies inside the spread (its 0.1 %..99.9 % range, bounds included)
        lo, hi = d.ppf(np.array([1e-3, 1 - 1e-3]))
        assert lo - 1e-9 <= spread.nominal <= hi + 1e-9 or spread.nominal == d.parameters.get("low"), name


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"variants": 0}, "variants"),
        ({"variants": 2.5}, "variants"),
        ({"duration_s": -1.0}, "duration_s"),
        ({"seed": -3}, "seed"),
        ({"plant": "lego"}, "plant"),
        ({"tolerance_mm": float("nan")}, "tolerance_mm"),
        ({"controllers": ["F", "Z"]}, "controllers: unknown controller 'Z'"),
        ({"controllers": []}, "controllers"),
        ({"controllers": ["F", "F"]}, "controllers"),
    ],
)
def test_bad_arguments_name_the_parameter(tmp_path, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        mc.run_hydraulic_montecarlo(tmp_path / "x", **kwargs)
    assert not (tmp_path / "x").exists()  # refused before anything is written


@pytest.mark.slow
def test_small_run_summary_matches_its_table_and_reports(tmp_path):
    out = tmp_path / "mc"
    stages = []
    summary = mc.run_hydraulic_montecarlo(
        out, variants=6, duration_s=0.5, seed=4, workers=2, progress=lambda s, f: stages.append((s, f))
    )
    table = pd.read_parquet(out / "variants.parquet")
    written = json.loads((out / "summary.json").read_text())
    assert written["kind"] == "hydraulic-montecarlo"
    assert written["samples"] == 6 and written["controllers"] == ["F", "D"]
    assert len(table) == written["variants"] == 12
    assert written["ok"] + written["failed"] == 12 and written["computed"] == 12 and written["reused"] == 0
    assert written["wall_s"] > 0 and written["workers"]
    assert set(written["spreads"]) == set(mc.SPREADS) and written["tolerance_mm"] == mc.TOLERANCE_MM
    # paired: the same draw (sample) has the same machine and seed under both controllers
    by = {c: g.set_index("sample").sort_index() for c, g in table.groupby("controller")}
    for name in mc.SPREADS:
        np.testing.assert_array_equal(by["F"][name].to_numpy(), by["D"][name].to_numpy())
    np.testing.assert_array_equal(by["F"]["seed"].to_numpy(), by["D"]["seed"].to_numpy())
    ok = table[table["status"] == "ok"]
    for c in ("F", "D"):
        g = ok[ok["controller"] == c]
        assert written["runs"][c]["ok"] == len(g)
        for m in ("e_p_mm", "e_v_mm_s"):
            y = g[m].to_numpy()
            for q in (50, 90, 99):
                assert written["percentiles"][c][m][f"p{q}"] == pytest.approx(np.percentile(y, q))
        assert written["fraction_over_tolerance"][c] == pytest.approx(np.mean(g["e_p_mm"] > mc.TOLERANCE_MM))
        assert {r["parameter"] for r in written["sensitivity"][c]["e_p_mm"]} == set(mc.SPREADS)
    assert set(written["paired"]) == {"F"} and written["paired"]["F"]["e_p_mm"]["n"] == len(
        set(ok[ok["controller"] == "F"]["sample"]) & set(ok[ok["controller"] == "D"]["sample"])
    )
    for name in written["figures"]:
        assert (out / name).stat().st_size > 1000
    assert "fig2_sensitivity_ranking.png" in written["figures"]
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "hydraulic Monte-Carlo" in html and "Error sources and their spreads" in html
    assert stages and stages[-1][1] <= 1.0
    assert summary["percentiles"] == written["percentiles"]

    # a rerun in the same directory reuses every run and keeps the counts honest
    again = mc.run_hydraulic_montecarlo(out, variants=6, duration_s=0.5, seed=4, workers=2, report=False, force=True)
    assert again["reused"] == 12 and again["computed"] == 0
    assert again["percentiles"] == written["percentiles"]


def _cli(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "motionbase.cli", "experiment", "hydraulic-montecarlo", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.slow
def test_command_short_run(tmp_path):
    out = tmp_path / "mc"
    proc = _cli("--variants", "4", "--duration", "0.3", "--workers", "2", "--tolerance-mm", "2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "hydraulic-montecarlo" and summary["tolerance_mm"] == 2.0
    assert len(pd.read_parquet(out / "variants.parquet")) == 8
    assert (out / "report.html").is_file()
    assert "D − F: e_p median" in proc.stdout  # the paired line (rich may wrap the table)


@pytest.mark.slow
def test_command_bad_arguments_speak_in_flags(tmp_path):
    proc = _cli("--variants", "0", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and proc.stderr.startswith("error: --variants:"), proc.stderr
    proc = _cli("--controllers", "F,Z", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and "--controllers: unknown controller 'Z'" in proc.stderr
    proc = _cli("--tolerance-mm", "-1", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and "--tolerance-mm:" in proc.stderr
    proc = _cli("--plant", "lego", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and "lego" in proc.stderr


def test_holding_a_source_removes_its_parameters_from_the_draws():
    from motionbase.experiments.hydraulic_montecarlo import SPREADS, spreads_holding

    kept = spreads_holding(["valve", "length_noise_um"])
    assert "valve_flow_gain_scale" not in kept and "supply_pressure_scale" not in kept
    assert "length_noise_um" not in kept and "payload_mass_kg" in kept
    assert len(kept) == len(SPREADS) - 3
    with pytest.raises(ConfigError, match="hold: 'valves' is not an error source"):
        spreads_holding(["valves"])
    with pytest.raises(ConfigError, match="nothing would be drawn"):
        spreads_holding(["payload", "friction", "valve", "geometry", "sensor"])
