"""Paper 001's workflow, written out: the paper's tables for comparison, the run's summary, tables and figures.

:func:`motionbase.experiments.rotary_rig.run_rotary_rig` computes the stages;
this module turns their results into ``summary.json``, ``models.*``,
``table1.*``, ``table2.*``, ``manoeuvres.*`` (the tracking table, and
``manoeuvres.parquet``: every manoeuvre's time series for the report's
animation and plots) and the PNG figures.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

import control
import numpy as np
import pandas as pd

from motionbase.io import write_atomic, write_text
from motionbase.rotary import analysis as ra
from motionbase.rotary import manoeuvres as mv
from motionbase.rotary import plant as rp
from motionbase.rotary.pid import PidModel

AXES = rp.AXES

#: The manoeuvres' time series: one continuous time line, the manoeuvres one after another.
MANOEUVRES_SERIES_FILE = "manoeuvres.parquet"
MANOEUVRE_COLUMNS = (
    "t",
    "manoeuvre",
    *(f"ref_{a}" for a in AXES),
    *AXES,
    *(f"pwm_{j + 1}" for j in range(len(AXES))),
)

#: Paper 001 Table 1 and Table 2, for comparison.
PAPER_TABLE1 = {
    "roll": {
        "kp": 5.0,
        "ki": 0.2,
        "kd": 0.0,
        "tau_f": 0.0,
        "rise_s": 0.4195,
        "settling_s": 1.0137,
        "overshoot_pct": 0.0,
    },
    "pitch": {
        "kp": 6.0,
        "ki": 0.2,
        "kd": 0.239,
        "tau_f": 0.077,
        "rise_s": 0.7941,
        "settling_s": 1.0088,
        "overshoot_pct": 0.0,
    },
    "yaw": {
        "kp": 1.83,
        "ki": 0.05,
        "kd": 0.0,
        "tau_f": 0.0,
        "rise_s": 0.6877,
        "settling_s": 1.0117,
        "overshoot_pct": 0.0,
    },
}

_STEP_KEYS = ("rise_s", "settling_s", "overshoot_pct")

PAPER_TABLE2_DEG_S = {"roll": {"positive": 16.99, "negative": 16.06}, "pitch": {"positive": 11.63, "negative": 11.80}}


def _deg(x):
    return np.degrees(x)


def _gains(model: PidModel) -> dict:
    return {"kp": model.kp, "ki": model.ki, "kd": model.kd, "tau_f": model.tau_f}


def _json_ready(obj):
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _json_ready(obj.tolist())
    return obj


def _fmt(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def _write_table(
    path_csv: Path, path_md: Path, title: str, header: list[str], rows: list[list], note: str = ""
) -> None:
    def write_csv(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(header)
            for r in rows:
                w.writerow(["" if (isinstance(v, float) and not math.isfinite(v)) else v for v in r])

    write_atomic(path_csv, write_csv)
    lines = [f"# {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(v) if isinstance(v, float) else str(v) for v in r) + " |")
    if note:
        lines += ["", note]
    write_text(path_md, "\n".join(lines) + "\n")


class _Figures:
    """Matplotlib figures on the Agg canvas (no global backend change)."""

    def __init__(self, out_dir: Path, dpi: int):
        self.out_dir, self.dpi, self.files = out_dir, dpi, []

    def save(self, name: str, title: str, panels: list[tuple[str, list[tuple]]], xlabel: str = "time (s)") -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8.0, 2.4 * len(panels) + 0.6))
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
        for ax, (ylabel, lines) in zip(axes, panels):
            for x, y, label, *style in lines:
                ax.plot(x, y, style[0] if style else "-", label=label, lw=1.1)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel(xlabel)
        axes[0].set_title(title, fontsize=10)
        single = len(panels) == 1
        fig.subplots_adjust(
            left=0.1, right=0.97, top=0.88 if single else 0.93, bottom=0.2 if single else 0.1, hspace=0.15
        )
        path = self.out_dir / name
        write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=self.dpi))
        self.files.append(name)


def _summarise(cfg, quick, ident, tune, steps, rates, bw_rig, flight_metrics, manoeuvres, files) -> dict:
    deg = math.degrees
    return {
        "kind": "rotary-rig",
        "rig": cfg.rig,
        "quick": bool(quick),
        "sample_time_s": cfg.sample_time_s,
        "orders": {a: ident[a]["orders"] for a in AXES},
        "paper_orders": {"na": cfg.na, "nb": cfg.nb, "nk": cfg.nk},
        "fit_pct": {a: ident[a]["models"]["selected"]["fit_pct"] for a in AXES},
        "fit_pct_by_model": {
            a: {k: ident[a]["models"][k]["fit_pct"] for k in ("arx", "directional", "deadband_arx", "selected")}
            for a in AXES
        },
        "deadband_counts": {
            a: {"positive": ident[a]["deadband"]["positive"][0], "negative": ident[a]["deadband"]["negative"][0]}
            for a in AXES
        },
        "gains": {a: _gains(tune[a]["pid"]) for a in AXES},
        "tuning_spec": {
            "max_overshoot_pct": cfg.max_overshoot_pct,
            "ema_alpha": cfg.ema_alpha,
            "integral_limit_counts": tune["roll"]["pid"].integral_limit,
            "judged_on": "rig",
            "step_window_s": cfg.step_duration_s,
            "max_final_error_counts": cfg.max_final_error_counts,
        },
        "tuning": {
            a: {
                "meets_spec": tune[a]["meets_spec"],
                "reason": tune[a]["reason"],
                "candidates": tune[a]["candidates"],
                "tried_on_rig": tune[a]["tried_on_rig"],
            }
            for a in AXES
        },
        "step": {a: {k: steps["tuned"]["metrics"][a][k] for k in _STEP_KEYS} for a in AXES},
        "step_final_error_deg": {a: deg(steps["tuned"]["metrics"][a]["final_error"]) for a in AXES},
        "step_deg": cfg.step_deg,
        "step_model": {a: {k: tune[a]["model_metrics"][k] for k in _STEP_KEYS} for a in AXES},
        "step_model_only": {
            a: (
                {
                    "gains": _gains(tune[a]["model_only_pid"]),
                    "rig": {k: steps["model_only"][a]["metrics"][k] for k in _STEP_KEYS},
                    "model": {k: tune[a]["model_only_metrics"][k] for k in _STEP_KEYS},
                }
                if steps["model_only"][a] is not None
                else None
            )
            for a in AXES
        },
        "step_paper_gains": {
            a: {
                "rig": {k: steps["paper_gains"]["metrics"][a][k] for k in _STEP_KEYS},
                "our_model": {k: tune[a]["paper_gains_on_our_model"][k] for k in _STEP_KEYS},
                "paper_model": {k: tune[a]["paper_gains_on_paper_model"][k] for k in _STEP_KEYS},
            }
            for a in AXES
        },
        "rate_limits_deg_s": {a: {k: deg(rates["measured"][a][k]) for k in ("positive", "negative")} for a in AXES},
        "rate_limits_analytic_deg_s": {
            a: {k: deg(rates["analytic"][a][k]) for k in ("positive", "negative")} for a in AXES
        },
        "bandwidth_hz": {a: {"model": tune[a]["bandwidth_model_hz"], "rig_chirp": bw_rig[a]} for a in AXES},
        "flight_reference": flight_metrics,
        "manoeuvres": {
            name: {"source": m["reference"].source, "metrics": m["metrics"]} for name, m in manoeuvres.items()
        },
        "paper": {
            "table1": PAPER_TABLE1,
            "table2_deg_s": PAPER_TABLE2_DEG_S,
            "arx": {a: {"b": list(rp.PAPER_ARX[a][0]), "a": list(rp.PAPER_ARX[a][1])} for a in AXES},
            "arx_sample_time_s": rp.PAPER_SAMPLE_TIME_S,
        },
        "config": _json_ready(asdict(cfg)),
        "files": list(files),
    }


def _write_outputs(out_dir: Path, summary, ident, tune, steps, rates, manoeuvres) -> None:
    models = {a: {"deadband_counts": summary["deadband_counts"][a], **ident[a]["models"]} for a in AXES}
    models["paper_eqs_13_15"] = summary["paper"]["arx"]
    models["sample_time_s"] = summary["sample_time_s"]
    write_text(out_dir / "models.json", json.dumps(_json_ready(models), indent=2) + "\n")

    po = summary["paper_orders"]
    lines = [
        "# Identified models (PWM counts − 128 in, ADC counts − 127.5 out)",
        "",
        f"Sample time {summary['sample_time_s']:g} s. Fit: MATLAB `compare` on the multisine validation record. "
        f"Paper orders: na={po['na']}, nb={po['nb']}, nk={po['nk']}; selected (used for tuning): the dead-band "
        "ARX at the paper's orders unless another candidate validates better by more than "
        f"{summary['config']['order_tolerance_pct']:g} points, then the fewest coefficients among those within "
        "that of the best.",
        "",
        "| axis | model | orders (na, nb, nk) | a | b | dead-band +/− (counts) | fit % (validation) | "
        "fit % (estimation) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for a in AXES:
        m = ident[a]["models"]
        db = summary["deadband_counts"][a]
        so = summary["orders"][a]
        for key, label in (
            ("arx", "linear ARX"),
            ("deadband_arx", "ARX through dead-band"),
            ("selected", "ARX through dead-band, selected orders"),
        ):
            band = f"{_fmt(db['positive'], 1)} / {_fmt(db['negative'], 1)}" if key != "arx" else "–"
            orders = so if key == "selected" else po
            orders = f"{orders['na']}, {orders['nb']}, {orders['nk']}"
            lines.append(
                f"| {a} | {label} | {orders} | {np.round(m[key]['a'], 5).tolist()} | "
                f"{np.round(m[key]['b'], 5).tolist()} | {band} | {_fmt(m[key]['fit_pct'], 1)} | "
                f"{_fmt(m[key]['estimation_fit_pct'], 1)} |"
            )
        d = m["directional"]
        lines.append(
            f"| {a} | positive / negative | {po['na']}, {po['nb']}, {po['nk']} | "
            f"{np.round(d['positive']['a'], 4).tolist()} / "
            f"{np.round(d['negative']['a'], 4).tolist()} | {np.round(d['positive']['b'], 4).tolist()} / "
            f"{np.round(d['negative']['b'], 4).tolist()} | – | {_fmt(d['fit_pct'], 1)} | "
            f"{_fmt(d['estimation_fit_pct'], 1)} |"
        )
    lines += [
        "",
        "Paper 001 eqs 13–15 (bytes in, bytes out): "
        + "; ".join(f"{a}: b = {list(rp.PAPER_ARX[a][0])}, a = {list(rp.PAPER_ARX[a][1])}" for a in AXES),
    ]
    write_text(out_dir / "models.md", "\n".join(lines) + "\n")

    header = [
        "axis",
        "gains",
        "kp",
        "ki",
        "kd",
        "tau_f",
        "rise_s (rig)",
        "settling_s (rig)",
        "overshoot_pct (rig)",
        "final_error_deg (rig)",
        "rise_s (model)",
        "settling_s (model)",
        "overshoot_pct (model)",
    ]
    rows = []
    for a in AXES:
        t = tune[a]
        g = _gains(t["pid"])
        rig, mod = steps["tuned"]["metrics"][a], t["model_metrics"]
        label = "tuned (judged on rig)" if t["meets_spec"] else "tuned (spec NOT met on rig)"
        rows.append(
            [
                a,
                label,
                g["kp"],
                g["ki"],
                g["kd"],
                g["tau_f"],
                rig["rise_s"],
                rig["settling_s"],
                rig["overshoot_pct"],
                math.degrees(rig["final_error"]),
                mod["rise_s"],
                mod["settling_s"],
                mod["overshoot_pct"],
            ]
        )
        if steps["model_only"][a] is not None:
            g = _gains(t["model_only_pid"])
            rig, mod = steps["model_only"][a]["metrics"], t["model_only_metrics"]
            rows.append(
                [
                    a,
                    "tuned on model only",
                    g["kp"],
                    g["ki"],
                    g["kd"],
                    g["tau_f"],
                    rig["rise_s"],
                    rig["settling_s"],
                    rig["overshoot_pct"],
                    math.degrees(rig["final_error"]),
                    mod["rise_s"],
                    mod["settling_s"],
                    mod["overshoot_pct"],
                ]
            )
        else:
            rows.append(
                [a, "tuned on model only: no gains meet the bound on the model", math.nan, math.nan, math.nan, math.nan]
                + [math.nan] * 7
            )
        p = PAPER_TABLE1[a]
        rig, mod = steps["paper_gains"]["metrics"][a], t["paper_gains_on_our_model"]
        rows.append(
            [
                a,
                "paper 001",
                p["kp"],
                p["ki"],
                p["kd"],
                p["tau_f"],
                rig["rise_s"],
                rig["settling_s"],
                rig["overshoot_pct"],
                math.degrees(rig["final_error"]),
                mod["rise_s"],
                mod["settling_s"],
                mod["overshoot_pct"],
            ]
        )
        pm = t["paper_gains_on_paper_model"]
        rows.append(
            [
                a,
                "paper 001 on eqs 13-15 (no EMA)",
                p["kp"],
                p["ki"],
                p["kd"],
                p["tau_f"],
                math.nan,
                math.nan,
                math.nan,
                math.nan,
                pm["rise_s"],
                pm["settling_s"],
                pm["overshoot_pct"],
            ]
        )
        rows.append(
            [
                a,
                "paper 001 Table 1",
                p["kp"],
                p["ki"],
                p["kd"],
                p["tau_f"],
                math.nan,
                math.nan,
                math.nan,
                math.nan,
                p["rise_s"],
                p["settling_s"],
                p["overshoot_pct"],
            ]
        )
    spec = summary["tuning_spec"]
    verdicts = "; ".join(
        f"{a}: {'meets the spec' if tune[a]['meets_spec'] else 'DOES NOT meet the spec'} ({tune[a]['reason']})"
        for a in AXES
    )
    _write_table(
        out_dir / "table1.csv",
        out_dir / "table1.md",
        "Table 1 analogue: gains and step response",
        header,
        rows,
        note=(
            f"Rig: {summary['step_deg']:g}° step on the simulated rig (true platform angle, "
            f"{spec['step_window_s']:g} s window, final value the mean of its last "
            "second; after it the platform creeps under gravity inside the motor dead-band); model: "
            "unit step of the linear loop on the identified model (dead-band ARX at the selected "
            "orders) with the EMA filter; `control.step_info`, rise 10–90 %, settling 2 %. Gains in "
            "counts and seconds. Tuned: the grid's gains judged on the rig (overshoot ≤ "
            f"{spec['max_overshoot_pct']:g} %, settled within the window, final error ≤ "
            f"{spec['max_final_error_counts']:g} ADC counts), shortest settling; tuned on model only: "
            f"what the same rule picks on the identified model alone. {verdicts}."
        ),
    )

    header = [
        "axis",
        "positive (deg/s)",
        "negative (deg/s)",
        "analytic positive",
        "analytic negative",
        "paper positive",
        "paper negative",
    ]
    rows = []
    for a in AXES:
        m, an = summary["rate_limits_deg_s"][a], summary["rate_limits_analytic_deg_s"][a]
        p = PAPER_TABLE2_DEG_S.get(a, {"positive": math.nan, "negative": math.nan})
        rows.append([a, m["positive"], m["negative"], an["positive"], an["negative"], p["positive"], p["negative"]])
    note = (
        "Measured: rate through the centre (roll, pitch ±8°; yaw ±20°, it rings on its spring) of a ±30° "
        "closed-loop step at full voltage, from the ADC record; analytic: k_t (V_max − V_db) / (n (k_t k_b + "
        "c_m R_a)), on yaw less the share of its bearing's friction (rotary_analysis.saturation_rate_limits)."
    )
    _write_table(
        out_dir / "table2.csv",
        out_dir / "table2.md",
        "Table 2 analogue: rate limits from voltage saturation",
        header,
        rows,
        note=note,
    )

    header = ["manoeuvre", "source", "axis", "rms_error_deg", "max_error_deg", "lag_s", "rate_limited_s"]
    rows = []
    for name, m in manoeuvres.items():
        for a in AXES:
            x = m["metrics"][a]
            rows.append(
                [
                    name,
                    m["reference"].source,
                    a,
                    x["rms_error_deg"],
                    x["max_error_deg"],
                    x["lag_s"],
                    x["rate_limited_s"],
                ]
            )
    _write_table(
        out_dir / "manoeuvres.csv",
        out_dir / "manoeuvres.md",
        "Flight manoeuvres: tracking",
        header,
        rows,
        note="Error and lag of the measured (ADC) platform angle against the reference; rate-limited: time "
        "the controller commanded the full supply voltage.",
    )
    write_manoeuvre_series(out_dir, manoeuvres, summary["sample_time_s"])


def manoeuvre_series(manoeuvres: dict, dt: float) -> pd.DataFrame:
    """The manoeuvres' reference and measured angles and PWM as one table on one continuous time line.

    Each manoeuvre is placed after the previous one, one sample ``dt`` after
    its last sample, so that ``t`` increases throughout and a manoeuvre starts
    where its ``manoeuvre`` name first appears.  Row k of a manoeuvre is its
    reference sample k, the measured (ADC) angles read at that instant and the
    PWM the controller sent from it (the alignment of
    :func:`motionbase.experiments.rotary_rig._tracking`).

    Parameters
    ----------
    manoeuvres : name → ``{"reference": ManoeuvreReference, "run": ClosedLoopRun, "measured": (N, 3) rad}``.
    dt : control sample time, s.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`MANOEUVRE_COLUMNS`: ``t`` (s), ``manoeuvre``, ``ref_roll``,
        ``ref_pitch``, ``ref_yaw``, ``roll``, ``pitch``, ``yaw`` (rad),
        ``pwm_1`` … ``pwm_3`` (counts, roll, pitch, yaw).
    """
    parts, start = [], 0.0
    for name, m in manoeuvres.items():
        ref = m["reference"]
        t = np.asarray(ref.t, dtype=float)
        n = len(t)
        part = {"t": start + (t - t[0]), "manoeuvre": [name] * n}
        for j, a in enumerate(AXES):
            part[f"ref_{a}"] = np.asarray(ref.angles, dtype=float)[:, j]
        for j, a in enumerate(AXES):
            part[a] = np.asarray(m["measured"], dtype=float)[:n, j]
        for j in range(len(AXES)):
            part[f"pwm_{j + 1}"] = np.asarray(m["run"].pwm, dtype=float)[:n, j]
        parts.append(pd.DataFrame(part, columns=list(MANOEUVRE_COLUMNS)))
        start = float(part["t"][-1]) + dt if n else start
    if not parts:
        return pd.DataFrame({c: [] for c in MANOEUVRE_COLUMNS})
    return pd.concat(parts, ignore_index=True)


def write_manoeuvre_series(out_dir: Path, manoeuvres: dict, dt: float) -> Path:
    """Write :func:`manoeuvre_series` as ``manoeuvres.parquet`` (atomically)."""
    frame = manoeuvre_series(manoeuvres, dt)
    return write_atomic(out_dir / MANOEUVRES_SERIES_FILE, lambda tmp: frame.to_parquet(tmp, index=False))


def _draw(
    figs: _Figures,
    cfg,
    ident,
    steps,
    tune,
    t_c,
    chirp_ref,
    chirp_run,
    chirp_meas,
    t_f,
    flight_ref,
    flight_run,
    flight_meas,
    manoeuvres,
    dt,
) -> None:
    """Figures like paper 001 Figs 5–10 and 12–21, and the Table 1 steps."""
    for k, a in enumerate(AXES):
        t, u, y, _ = ident[a]["id"]
        figs.save(
            f"fig{5 + k:02d}_{a}_open_loop_chirp.png",
            f"Open-loop {a} response to chirp excitation (cf. paper 001 Fig. {5 + k})",
            [("PWM − 128 (counts)", [(t, u, "input")]), ("ADC − 127.5 (counts)", [(t, y, "measured")])],
        )
    for k, a in enumerate(AXES):
        t, u, y, sims = ident[a]["val"]
        fit = {key: ident[a]["models"][key]["fit_pct"] for key in sims}
        figs.save(
            f"fig{8 + k:02d}_{a}_validation.png",
            f"Open-loop validation of {a} (cf. paper 001 Fig. {8 + k})",
            [
                ("PWM − 128 (counts)", [(t, u, "multisine input")]),
                (
                    "ADC − 127.5 (counts)",
                    [
                        (t, y, "measured"),
                        (
                            t,
                            sims["selected"],
                            f"ARX{tuple(ident[a]['orders'].values())} + dead-band (selected), "
                            f"fit {fit['selected']:.1f} %",
                            "--",
                        ),
                        (
                            t,
                            sims["deadband_arx"],
                            f"ARX({cfg.na}, {cfg.nb}, {cfg.nk}) + dead-band, fit {fit['deadband_arx']:.1f} %",
                            "-.",
                        ),
                        (t, sims["arx"], f"linear ARX({cfg.na}, {cfg.nb}, {cfg.nk}), fit {fit['arx']:.1f} %", ":"),
                    ],
                ),
            ],
        )
    for k, a in enumerate(AXES):
        figs.save(
            f"fig{12 + k:02d}_{a}_closed_loop_chirp.png",
            f"Closed-loop {a} with chirp reference (cf. paper 001 Fig. {12 + k})",
            [
                (
                    f"{a} (deg)",
                    [(t_c, _deg(chirp_ref), "reference"), (chirp_run.t, _deg(chirp_meas[:, k]), "measured")],
                ),
                ("PWM (counts)", [(chirp_run.t, chirp_run.pwm[:, k], "controller output")]),
            ],
        )
    for k, a in enumerate(AXES):
        figs.save(
            f"fig{15 + k:02d}_{a}_flight_reference.png",
            f"Platform {a} tracking a flight-like reference (cf. paper 001 Fig. {15 + k})",
            [(f"{a} (deg)", [(t_f, _deg(flight_ref), "reference"), (t_f, _deg(flight_meas[:, k]), "measured")])],
        )
    hv = manoeuvres["hover"]
    figs.save(
        "fig18_hover.png",
        f"Hover ({hv['reference'].source}) (cf. paper 001 Fig. 18)",
        [
            (
                f"{a} (deg)",
                [
                    (hv["reference"].t, _deg(hv["reference"].angles[:, k]), "reference"),
                    (hv["reference"].t, _deg(hv["measured"][:, k]), "measured"),
                ],
            )
            for k, a in enumerate(AXES)
        ],
    )
    for fig_no, name, axis in ((19, "forward", "pitch"), (20, "sideways", "roll"), (21, "turns", "yaw")):
        m = manoeuvres[name]
        k = AXES.index(axis)
        figs.save(
            f"fig{fig_no}_{name}.png",
            f"{mv.MANOEUVRES[name].description} ({m['reference'].source})",
            [
                (
                    f"{axis} (deg)",
                    [
                        (m["reference"].t, _deg(m["reference"].angles[:, k]), "reference"),
                        (m["reference"].t, _deg(m["measured"][:, k]), "measured"),
                    ],
                ),
                ("PWM (counts)", [(m["reference"].t, m["run"].pwm[:, k], "controller output")]),
            ],
        )
    panels = []
    tt = np.arange(int(round(cfg.step_duration_s / dt)) + 1) * dt
    tuned, paper = steps["tuned"]["run"], steps["paper_gains"]["run"]
    for k, a in enumerate(AXES):
        model = control.step_response(ra.closed_loop_tf(tune[a]["model_tf"], tune[a]["pid"]), T=tt)
        # Fixed colours: the model-only line is missing where no gains meet the bound on the model.
        lines = [
            (tt, cfg.step_deg * np.squeeze(model.outputs), "identified model (tuned gains)", "C0--"),
            (np.r_[0.0, tuned.t], np.r_[0.0, _deg(tuned.angles[:, k])], "rig (tuned, judged on rig)", "C1-"),
        ]
        if steps["model_only"][a] is not None:
            mo = steps["model_only"][a]["run"]
            lines.append((np.r_[0.0, mo.t], np.r_[0.0, _deg(mo.angles[:, k])], "rig (tuned on model only)", "C2-."))
        lines.append((np.r_[0.0, paper.t], np.r_[0.0, _deg(paper.angles[:, k])], "rig (paper gains)", "C3:"))
        panels.append((f"{a} (deg)", lines))
    figs.save("fig_steps.png", f"Closed-loop {cfg.step_deg:g}° steps (Table 1)", panels)
