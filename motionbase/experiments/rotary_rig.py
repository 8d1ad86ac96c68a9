"""Paper 001 end to end on the simulated 3-DOF rig (``motionbase experiment rotary-rig``).

Workflow (paper 001 §§II–V), per axis, on :mod:`motionbase.rotary.plant` built
from the ``rotary-3dof`` preset, everything sampled at the controller's
sample time (:data:`~motionbase.rotary.plant.PAPER_SAMPLE_TIME_S`), all I/O
8-bit:

1. **Jog tests** (§II.E): constant PWM offsets from the centre, both
   directions → dead-band and gain per direction.
2. **Identification** (§II.D–E): open-loop logarithmic chirp on the PWM byte;
   at the paper's orders ARX(3, 2, 0) — one linear model (as eqs 13–15),
   separate positive and negative direction models, and the ARX driven
   through the jog-test dead-band (:class:`~motionbase.rotary.identification.DeadbandArx`);
   and the dead-band ARX at orders chosen per axis by validation fit
   (:func:`~motionbase.rotary.identification.select_arx_orders`, MATLAB
   ``arxstruc``/``selstruc``).  The paper's three poles suit roll and pitch;
   yaw's sprung mass (§V.D) adds a lightly damped pair to the integrator and
   the drive lag.  Models act on deviations: PWM byte − 128 in, ADC count −
   127.5 out.  To fix the orders instead, give one-element ``order_na``,
   ``order_nb``, ``order_nk``.
3. **Validation** (Figs 8–10): open-loop Schroeder multisine with flight-like
   frequencies and amplitudes; MATLAB ``compare`` fit of the simulated
   output.  ``fit_pct`` is the selected-order dead-band ARX's.
4. **Tuning** (§III.B): a grid of gains — PI for roll and yaw, PID with the
   paper's ``τ_f = 0.077 s`` for pitch — closed around the identified model
   (the selected dead-band ARX); every candidate the model calls stable is
   then judged by a 5° step on the rig (:func:`~motionbase.rotary.analysis.tune_pid_on_rig`;
   paper 001 validated its gains "with data collection on the platform
   itself"): shortest 2 % settling with overshoot ≤ ``max_overshoot_pct``,
   settled within the window and within ``max_final_error_counts`` of the
   reference.  The model alone can mislead: on yaw it misses the spring mode's
   ringing (see ``step_model_only``).  If no gains meet the spec on the rig,
   the summary says so (``tuning.<axis>.meets_spec``, ``reason``) and uses
   the least overshoot among the gains that settle in the window.  With integral
   action around an integrating plant a linear step response always
   overshoots a little (the loop is type 2); the default bound, 0.5 %, is
   under a tenth of an ADC count on the 5° step, i.e. no visible overshoot.
   Proportional gains are kept at or below 8 (one count of ADC noise then
   moves the PWM by at most 8 counts, 1.5 V).
5. **Closed-loop step** (Table 1): a 5° step on the rig, metrics by
   ``control.step_info`` on the platform angle; also the model's prediction,
   the gains the model alone would have chosen, and the paper's gains on both
   the paper's models and ours.
6. **Closed-loop chirp** (Figs 12–14) and a flight-like multisine reference
   (Figs 15–17); −3 dB bandwidth of the model loop and of the rig record.
7. **Rate limits** (Table 2): ±30° steps that saturate the voltage; the rate
   through the centre, next to the closed-form voltage-saturation limit.
8. **Manoeuvres** (Figs 18–21): hover, hover → forward, hover → sideways,
   hovering turns, flown by JSBSim's AH-1S (:mod:`motionbase.rotary.manoeuvres`).

Yaw.  The yaw platform is a sprung mass (1.5 Hz, damping ratio 0.03) behind
±1° of free play, held only by its bearing's friction inside the play
(``rotary-3dof`` preset).  The paper's three-pole model cannot hold the spring
mode (validation fit under 40 %); the selected orders reach about 75 %, but
the linear model still predicts ringing that the bearing's friction damps on
the rig, which is why the spec is judged there.  Within the step window the
tuned yaw step settles without overshoot; over longer holds the integral term
takes up the free play and the platform sticks and slips about one ADC count
at a time, as paper 001 saw ("does not track the reference smoothly", §V.D),
and near the spring mode the closed loop amplifies the chirp reference.

Writes to ``out_dir``: ``summary.json``, ``models.json``, ``models.md``,
``table1.csv``/``.md``, ``table2.csv``/``.md``, ``manoeuvres.csv``/``.md``,
``manoeuvres.parquet`` (each manoeuvre's reference, measured angles and PWM on
one time line, for the report's animation), ``fig05_*.png`` … ``fig21_*.png``
(plus ``fig_steps.png``) and ``report.html`` (:mod:`motionbase.report.build`;
``summary.json`` says ``"kind": "rotary-rig"``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionbase.errors import MotionbaseError
from motionbase.experiments.rotary_rig_outputs import (
    MANOEUVRES_SERIES_FILE,
    PAPER_TABLE1,
    _draw,
    _Figures,
    _json_ready,
    _summarise,
    _write_outputs,
)
from motionbase.io import SUMMARY_FILE, run_directory, write_text
from motionbase.rigs import load_rig
from motionbase.rotary import analysis as ra
from motionbase.rotary import excitation as ex
from motionbase.rotary import identification as idf
from motionbase.rotary import manoeuvres as mv
from motionbase.rotary import plant as rp
from motionbase.rotary.pid import PidModel

AXES = rp.AXES


@dataclass(frozen=True)
class RotaryRigConfig:
    """Everything the experiment needs besides the rig (counts are 8-bit PWM/ADC counts)."""

    rig: str = "rotary-3dof"
    sample_time_s: float = rp.PAPER_SAMPLE_TIME_S
    #: The paper's ARX orders (eqs 13–15), always fitted and reported.
    na: int = 3
    nb: int = 2
    nk: int = 0
    #: Candidate orders for the tuning model, chosen per axis by validation fit; the paper's are kept unless
    #: another candidate validates better by more than ``order_tolerance_pct``.
    order_na: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    order_nb: tuple[int, ...] = (1, 2, 3, 4, 5)
    order_nk: tuple[int, ...] = (0,)
    #: Validation fits within this many percentage points count as equal.
    order_tolerance_pct: float = 0.5
    jog_levels: tuple[float, ...] = (15.0, 25.0, 35.0, 45.0)
    jog_hold_s: float = 4.0
    jog_settle_s: float = 1.0
    chirp_f0_hz: float = 0.1
    chirp_f1_hz: float = 3.0
    chirp_duration_s: float = 30.0
    chirp_amplitude_counts: float = 100.0
    chirp_method: str = "logarithmic"
    multisine_period_s: float = 20.0
    multisine_f_min_hz: float = 0.05
    multisine_f_max_hz: float = 0.5
    multisine_amplitude_counts: float = 60.0
    multisine_duration_s: float = 40.0
    ema_alpha: float = 0.5
    pitch_tau_f: float = 0.077
    tuning_kp: tuple[float, ...] = tuple(np.round(np.arange(1.0, 8.01, 0.5), 3))
    tuning_ki: tuple[float, ...] = (0.1, 0.2, 0.3, 0.5)
    tuning_kd_pitch: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3)
    max_overshoot_pct: float = 0.5
    #: Largest final error of the tuning step on the rig, ADC counts (the controller sees counts).
    max_final_error_counts: float = 2.0
    step_deg: float = 5.0
    #: Window of the rig's step record.  After the transient the platform creeps under gravity inside the
    #: motor dead-band (about 0.05°/s at 5°) until the integral term catches it; a longer window measures
    #: that creep instead of the controller.
    step_duration_s: float = 4.0
    cl_chirp_amplitude_deg: float = 10.0
    cl_chirp_f0_hz: float = 0.05
    cl_chirp_f1_hz: float = 1.5
    cl_chirp_duration_s: float = 40.0
    flight_amplitude_deg: float = 8.0
    flight_f_max_hz: float = 0.4
    flight_duration_s: float = 40.0
    rate_step_deg: float = 30.0
    rate_step_duration_s: float = 7.0
    rate_band_deg: float = 8.0
    #: The yaw platform rings on its spring (about 1.5 Hz): its rate is averaged over a wider band.
    rate_band_yaw_deg: float = 20.0
    manoeuvre_source: str = "jsbsim"
    figure_dpi: int = 110


#: Shorter signals and a coarser tuning grid, for tests (a few seconds).
QUICK = RotaryRigConfig(
    chirp_duration_s=20.0,
    multisine_duration_s=20.0,
    tuning_kp=(2.0, 3.5, 6.0, 8.0),
    tuning_ki=(0.1, 0.3, 0.5),
    tuning_kd_pitch=(0.0, 0.2),
    cl_chirp_duration_s=20.0,
    flight_duration_s=20.0,
    figure_dpi=60,
)


# ----------------------------------------------------------------------------- helpers


def _open_loop(plant: rp.RotaryPlant, axis: int, offset_counts: np.ndarray, dt: float):
    """Open-loop run of one axis from the centre, the others at 0 V.

    Returns the PWM deviation from 128, the ADC deviation from 127.5 and the states.
    """
    zero = np.array([m.pwm_zero_count for m in plant.motors])
    pwm = np.tile(zero, (offset_counts.size, 1))
    pwm[:, axis] = zero[axis] + np.round(offset_counts)
    _, counts, states = rp.simulate(plant, rp.initial_state(plant), pwm, dt)
    return pwm[:, axis] - zero[axis], counts[:, axis] - plant.motors[axis].adc_zero_count, states


def _model_entry(model, fit_val: float, fit_est: float) -> dict:
    if isinstance(model, idf.DeadbandArx):
        return {
            **model.model.to_dict(),
            "deadband_pos_counts": model.deadband_pos,
            "deadband_neg_counts": model.deadband_neg,
            "fit_pct": fit_val,
            "estimation_fit_pct": fit_est,
        }
    return {**model.to_dict(), "fit_pct": fit_val, "estimation_fit_pct": fit_est}


def _safe_metrics(fn) -> dict:
    try:
        return fn()
    except MotionbaseError as err:
        return {"rise_s": math.nan, "settling_s": math.nan, "overshoot_pct": math.nan, "note": str(err)}


# ----------------------------------------------------------------------------- stages


def _identify(plant, cfg: RotaryRigConfig, dt: float) -> dict:
    """Jog tests, chirp identification and multisine validation of every axis."""
    out = {}
    t_id = ex.sample_times(cfg.chirp_duration_s, dt)
    t_val = ex.sample_times(cfg.multisine_duration_s, dt)
    u_id = ex.chirp(
        t_id,
        cfg.chirp_f0_hz,
        cfg.chirp_f1_hz,
        cfg.chirp_duration_s,
        cfg.chirp_amplitude_counts,
        method=cfg.chirp_method,
    )
    u_val = ex.schroeder_multisine(
        t_val, cfg.multisine_period_s, cfg.multisine_f_min_hz, cfg.multisine_f_max_hz, cfg.multisine_amplitude_counts
    )
    for j, axis in enumerate(AXES):
        jogs = ra.jog_test(plant, axis, cfg.jog_levels, dt, hold_s=cfg.jog_hold_s, settle_s=cfg.jog_settle_s)
        db = ra.deadband_from_jogs(jogs)
        u, y, states = _open_loop(plant, j, u_id, dt)
        uv, yv, states_v = _open_loop(plant, j, u_val, dt)
        orders = (cfg.na, cfg.nb, cfg.nk)
        linear = idf.fit_arx(u, y, *orders, dt)
        directional = idf.fit_arx_directional(u, y, *orders, dt)
        dead = idf.fit_arx_deadband(u, y, *orders, dt, db["positive"][0], db["negative"][0])
        selection = idf.select_arx_orders(
            u,
            y,
            uv,
            yv,
            dt,
            cfg.order_na,
            cfg.order_nb,
            cfg.order_nk,
            deadband=(db["positive"][0], db["negative"][0]),
            tolerance_pct=cfg.order_tolerance_pct,
            preferred=orders,
        )
        models, sims = {}, {}
        for key, model in (
            ("arx", linear),
            ("directional", directional),
            ("deadband_arx", dead),
            ("selected", selection.model),
        ):
            fit_v, yhat = idf.compare(model, uv, yv)
            fit_e, _ = idf.compare(model, u, y)
            sims[key] = yhat
            if key == "directional":
                models[key] = {
                    "positive": directional.positive.to_dict(),
                    "negative": directional.negative.to_dict(),
                    "fit_pct": fit_v,
                    "estimation_fit_pct": fit_e,
                }
            else:
                models[key] = _model_entry(model, fit_v, fit_e)
        models["selected"]["order_search"] = selection.table
        out[axis] = {
            "jogs": jogs,
            "deadband": db,
            "models": models,
            "tuning_model": selection.model,
            "orders": {"na": selection.na, "nb": selection.nb, "nk": selection.nk},
            "id": (t_id, u, y, states[:, 2 * j]),
            "val": (t_val, uv, yv, sims),
        }
    return out


def _tune(plant, ident: dict, cfg: RotaryRigConfig, dt: float) -> dict:
    out = {}
    for j, axis in enumerate(AXES):
        g = idf.to_transfer_function(ident[axis]["tuning_model"].model)
        pitch = axis == "pitch"
        base = PidModel(kp=1.0, tau_f=cfg.pitch_tau_f if pitch else 0.0, ema_alpha=cfg.ema_alpha)
        tuning = ra.tune_pid_on_rig(
            plant,
            axis,
            g,
            base,
            cfg.tuning_kp,
            cfg.tuning_ki,
            cfg.tuning_kd_pitch if pitch else (0.0,),
            max_overshoot_pct=cfg.max_overshoot_pct,
            step=math.radians(cfg.step_deg),
            duration_s=cfg.step_duration_s,
            max_final_error=cfg.max_final_error_counts * plant.motors[j].adc_lsb,
        )
        paper_pid = PidModel(ema_alpha=cfg.ema_alpha, **{k: PAPER_TABLE1[axis][k] for k in ("kp", "ki", "kd", "tau_f")})
        paper_model = rp.paper_arx_model(axis, dt)
        # Oriented as the paper's driver scales it: positive PWM raises the count (pitch's gain is negative).
        paper_g = idf.to_transfer_function(paper_model) * float(np.sign(np.sum(paper_model.b)))
        model_only = tuning.model_choice
        out[axis] = {
            "pid": tuning.pid,
            "model_metrics": tuning.model_metrics,
            "rig_metrics": tuning.metrics,
            "meets_spec": tuning.meets_spec,
            "reason": tuning.reason,
            "candidates": len(tuning.candidates),
            "tried_on_rig": sum(c["rig"] is not None for c in tuning.candidates),
            "model_only_pid": model_only,
            "model_only_metrics": (
                _safe_metrics(lambda: ra.step_metrics(ra.closed_loop_tf(g, model_only)))
                if model_only is not None
                else None
            ),
            "paper_pid": paper_pid,
            "model_tf": g,
            "paper_gains_on_our_model": _safe_metrics(lambda: ra.step_metrics(ra.closed_loop_tf(g, paper_pid))),
            # Without the EMA, as the sample time of eqs 13–15 was chosen (rotary_plant.PAPER_SAMPLE_TIME_S).
            "paper_gains_on_paper_model": _safe_metrics(
                lambda: ra.step_metrics(ra.closed_loop_tf(paper_g, paper_pid.with_gains(ema_alpha=1.0)))
            ),
            "bandwidth_model_hz": ra.bandwidth_hz(ra.closed_loop_tf(g, tuning.pid)),
        }
    return out


def _step_runs(plant, controllers: dict, cfg, dt) -> dict:
    """The 5° step on all three axes at once, for each set of gains in ``controllers`` (key → three PIDs)."""
    n = int(round(cfg.step_duration_s / dt))
    step = math.radians(cfg.step_deg)
    ref = np.full((n, 3), step)
    out = {}
    for key, ctl in controllers.items():
        run = ra.simulate_closed_loop(plant, ctl, ref, dt)
        # Final value: the mean of the last second (the platform creeps inside the dead-band, yaw may ring).
        out[key] = {"run": run, "metrics": {a: ra.closed_loop_step_metrics(run, a, step) for a in AXES}}
    return out


def _model_only_steps(plant, tune, cfg, dt) -> dict:
    """The step on the rig, one axis at a time, with the gains the identified model alone would have chosen."""
    out = {}
    for axis in AXES:
        model = tune[axis]["model_only_pid"]
        if model is None:  # no gains keep the overshoot within the bound on the model
            out[axis] = None
            continue
        metrics, run = ra.rig_step_test(plant, axis, model, math.radians(cfg.step_deg), cfg.step_duration_s, dt)
        out[axis] = {"run": run, "metrics": metrics}
    return out


def _rate_limits(plant, pids, cfg, dt) -> dict:
    n = int(round(cfg.rate_step_duration_s / dt))
    a = math.radians(cfg.rate_step_deg)
    analytic = ra.saturation_rate_limits(plant)
    runs, measured = {}, {axis: {} for axis in AXES}
    for key, sign in (("positive", 1.0), ("negative", -1.0)):
        run = ra.simulate_closed_loop(plant, pids, np.full((n, 3), sign * a), dt, initial_angles=(-sign * a,) * 3)
        runs[key] = run
        angles = rp.counts_to_angles(plant, run.measured)
        for j, axis in enumerate(AXES):
            band = math.radians(cfg.rate_band_yaw_deg if axis == "yaw" else cfg.rate_band_deg)
            measured[axis][key] = abs(ra.measured_rate_limit(run.t, angles[:, j], band=band))
    return {"measured": measured, "analytic": analytic, "runs": runs}


def _tracking(plant, pids, ref_angles, dt):
    """Closed-loop tracking from the reference's first attitude; the measured (ADC) angles at the reference's instants.

    ``run.measured[k]`` is read at the end of sample k, i.e. at the instant of
    reference sample k + 1; the first reading is the one before the run.
    """
    start = np.clip(ref_angles[0], plant.angle_min, plant.angle_max)
    run = ra.simulate_closed_loop(plant, pids, ref_angles, dt, initial_angles=start)
    first = rp.angles_to_counts(plant, start)
    return run, rp.counts_to_angles(plant, np.vstack([first, run.measured[:-1]]))


# ----------------------------------------------------------------------------- public


def run_rotary_rig(
    out_dir: Path,
    *,
    quick: bool = False,
    progress: Callable[[str, float], None] | None = None,
    config: RotaryRigConfig | None = None,
    report: bool = True,
    force: bool = False,
) -> dict:
    """Run paper 001's workflow on the simulated rig and write tables, figures and ``summary.json``.

    Parameters
    ----------
    out_dir : directory to write into (created if missing).
    quick : shorter signals and a coarser tuning grid (a few seconds).
    progress : optional ``progress(stage_name, fraction)`` with the overall fraction in [0, 1].
    config : override the whole configuration (default :class:`RotaryRigConfig`, or :data:`QUICK`).
    report : also write ``report.html`` (:func:`motionbase.report.build.build_report`: the tables and the figures).
    force : replace an existing run in ``out_dir`` (:func:`motionbase.io.run_directory`; else it is refused).

    Returns
    -------
    dict
        The content of ``summary.json``: ``fit_pct`` (per axis), ``step`` (per
        axis: ``rise_s``, ``settling_s``, ``overshoot_pct``),
        ``rate_limits_deg_s`` (per axis: ``positive``, ``negative``),
        ``tuning`` (per axis: ``meets_spec`` on the rig and the ``reason``), and
        more (orders, gains, model predictions, the model-only choice, analytic
        rate limits, bandwidths, manoeuvre figures, paper values, files written).

    Raises
    ------
    ConfigError
        The output directory cannot be written, or a bad configuration or rig.
    ConvergenceError
        JSBSim failed to trim, or every gain on an axis's grid is unstable on its identified model.
        (Gains that are stable but miss the spec on the rig are reported in ``tuning``, not raised.)
    """
    cfg = config if config is not None else (QUICK if quick else RotaryRigConfig())
    with run_directory(out_dir, force=force) as out_dir:
        stages = [
            "identify",
            "tune",
            "closed-loop step",
            "closed-loop chirp",
            "flight reference",
            "rate limits",
            "manoeuvres",
            "figures",
            "tables",
        ]

        def advance(stage: str, within: float = 0.0) -> None:
            if progress is not None:
                progress(stage, min(1.0, (stages.index(stage) + within) / len(stages)))

        dt = cfg.sample_time_s
        rig = load_rig(cfg.rig)
        plant = rp.plant_from_rig(rig)

        advance("identify")
        ident = _identify(plant, cfg, dt)
        advance("tune")
        tune = _tune(plant, ident, cfg, dt)
        pids = [tune[a]["pid"] for a in AXES]
        controllers = {"tuned": pids, "paper_gains": [tune[a]["paper_pid"] for a in AXES]}

        advance("closed-loop step")
        steps = _step_runs(plant, controllers, cfg, dt)
        steps["model_only"] = _model_only_steps(plant, tune, cfg, dt)

        advance("closed-loop chirp")
        t_c = ex.sample_times(cfg.cl_chirp_duration_s, dt)
        chirp_ref = math.radians(cfg.cl_chirp_amplitude_deg) * ex.chirp(
            t_c, cfg.cl_chirp_f0_hz, cfg.cl_chirp_f1_hz, cfg.cl_chirp_duration_s
        )
        # The platform starts level, off the reference's first value: the first seconds saturate (paper 001 §IV).
        chirp_run = ra.simulate_closed_loop(plant, pids, np.tile(chirp_ref[:, None], (1, 3)), dt)
        chirp_meas = rp.counts_to_angles(plant, chirp_run.measured)
        bw_rig = {
            a: ra.empirical_bandwidth_hz(chirp_ref, chirp_meas[:, j], dt, cfg.cl_chirp_f0_hz, cfg.cl_chirp_f1_hz)
            for j, a in enumerate(AXES)
        }

        advance("flight reference")
        t_f = ex.sample_times(cfg.flight_duration_s, dt)
        flight_ref = math.radians(cfg.flight_amplitude_deg) * ex.schroeder_multisine(
            t_f, min(20.0, cfg.flight_duration_s), 0.05, cfg.flight_f_max_hz
        )
        flight_run, flight_meas = _tracking(plant, pids, np.tile(flight_ref[:, None], (1, 3)), dt)
        flight_metrics = mv.tracking_metrics(
            t_f, np.tile(flight_ref[:, None], (1, 3)), flight_meas, flight_run.saturated, dt
        )

        advance("rate limits")
        rates = _rate_limits(plant, pids, cfg, dt)

        manoeuvres = {}
        for k, name in enumerate(mv.manoeuvre_names()):
            advance("manoeuvres", k / len(mv.MANOEUVRES))
            ref = mv.manoeuvre_reference(name, dt, plant.angle_min, plant.angle_max, source=cfg.manoeuvre_source)
            run, meas = _tracking(plant, pids, ref.angles, dt)
            manoeuvres[name] = {
                "reference": ref,
                "run": run,
                "measured": meas,
                "metrics": mv.tracking_metrics(ref.t, ref.angles, meas, run.saturated, dt),
            }

        advance("figures")
        figs = _Figures(out_dir, cfg.figure_dpi)
        _draw(
            figs,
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
        )

        advance("tables")
        summary = _summarise(cfg, quick, ident, tune, steps, rates, bw_rig, flight_metrics, manoeuvres, figs.files)
        # The travel, for the report's animation and stroke-use readouts (the rig file may move after the run).
        summary["angle_limits_deg"] = {
            a: {"min": math.degrees(plant.angle_min[j]), "max": math.degrees(plant.angle_max[j])}
            for j, a in enumerate(AXES)
        }
        _write_outputs(out_dir, summary, ident, tune, steps, rates, manoeuvres)
        summary["files"] = sorted(
            summary["files"]
            + [
                "summary.json",
                "models.json",
                "models.md",
                "table1.csv",
                "table1.md",
                "table2.csv",
                "table2.md",
                "manoeuvres.csv",
                "manoeuvres.md",
                MANOEUVRES_SERIES_FILE,
            ]
            + (["report.html"] if report else [])
        )
        summary = _json_ready(summary)
        write_text(out_dir / SUMMARY_FILE, json.dumps(summary, indent=2) + "\n")
        if report:
            from motionbase.report.build import build_report

            build_report(out_dir)
        if progress is not None:
            progress("done", 1.0)
        return summary

    # ----------------------------------------------------------------------------- outputs
