"""Paper 002's robustness study as data: the conclusions it checks (the trajectory is re-exported).

:mod:`motionbase.experiments.hydraulic_robustness` runs the study;
:mod:`motionbase.experiments.hydraulic_robustness_report` shows a run.  Both
need the trajectory (the report draws the rig along it, recomputed from the
summary's constants) and the conclusions (the runner checks them, the report
words them), so both live here, below either.

The trajectory (eq. 53), its change of frames and its constants are in
:mod:`motionbase.hydraulic.reference_trajectory` (re-exported here).

Conclusions
-----------
:data:`CONCLUSION_TEXT` names each of paper 002's conclusions the study checks
and says what it claims; :func:`check_conclusions` checks them on a run's e_p
and e_v (written to ``summary.json`` as ``conclusions``).
"""

from __future__ import annotations

from motionbase.hydraulic.reference_trajectory import (
    BASE_FROM_PAPER,
    PAPER_PLATFORM_FROM_P,
    TrajectoryParams,
    paper_to_base,
    paper_trajectory,
    robustness_trajectory,
)

__all__ = [
    "BASE_FROM_PAPER",
    "CONCLUSION_TEXT",
    "PAPER_PLATFORM_FROM_P",
    "TrajectoryParams",
    "check_conclusions",
    "paper_to_base",
    "paper_trajectory",
    "robustness_trajectory",
]

# ----------------------------------------------------------------------------- conclusions


#: Paper 002's conclusions: the key :func:`check_conclusions` returns → what it claims (the report's wording).
CONCLUSION_TEXT = {
    "A_smallest": "A (friction and leg masses neglected on both sides) has the smallest e_p and e_v",
    "friction_neglect_worse_than_mass_neglect": "neglecting friction (C, D, G) costs more than twice neglecting the "
    "leg masses (B), in e_p and e_v",
    "mass_correction_helps": "correcting the platform mass by the pistons' helps: F < E in e_p",
    "friction_errors_between": "a friction estimate off by ±50 % (H, I) lies between exact (F) and none (G)",
    "geometry_error_hurts": "a 1 % geometry error hurts: J > F in e_p",
    "payloads_hurt": "unmodelled payloads hurt: K and L > F in e_p",
    "larger_gains_help": "larger gains help against the flexible payload: M < L in e_p and e_v",
}


def check_conclusions(results: dict[str, tuple[float, float]]) -> dict[str, bool | None]:
    """Paper 002's conclusions as checks on ``{case: (e_p, e_v)}`` (``None`` if a case is missing).

    The keys and what each claims are :data:`CONCLUSION_TEXT`.
    """

    def have(*names: str) -> bool:
        return all(n in results for n in names)

    ep = {k: v[0] for k, v in results.items()}
    ev = {k: v[1] for k, v in results.items()}
    out: dict[str, bool | None] = {}
    out["A_smallest"] = (
        all(ep["A"] <= ep[k] and ev["A"] <= ev[k] for k in results) if "A" in results and len(results) > 1 else None
    )
    out["friction_neglect_worse_than_mass_neglect"] = (
        all(ep[k] > 2 * ep["B"] and ev[k] > 2 * ev["B"] for k in "CDG") if have("B", "C", "D", "G") else None
    )
    out["mass_correction_helps"] = ep["F"] < ep["E"] if have("E", "F") else None
    out["friction_errors_between"] = (
        all(ep["F"] < ep[k] < ep["G"] and ev["F"] < ev[k] < ev["G"] for k in "HI") if have("F", "G", "H", "I") else None
    )
    out["geometry_error_hurts"] = ep["J"] > ep["F"] if have("F", "J") else None
    out["payloads_hurt"] = ep["K"] > ep["F"] and ep["L"] > ep["F"] if have("F", "K", "L") else None
    out["larger_gains_help"] = ep["M"] < ep["L"] and ev["M"] < ev["L"] if have("L", "M") else None
    return out
