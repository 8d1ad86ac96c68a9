"""A classical washout in a report's words: each filter in engineering form (ω_n, ζ, breaks), its scaling and limits.

The "cue" run kind's report (:mod:`motionbase.cueing.report_content`) and the cueing comparison's
(:mod:`motionbase.experiments.cueing_comparison_report`) show a washout through these tables.
"""

from __future__ import annotations

import math

import numpy as np

from motionbase.report.content import Cell, Table
from motionbase.report.tables import short

__all__ = ["filter_terms", "is_washout", "washout_table"]


#: The classical washout's filters (:func:`motionbase.cueing.washout.parameters`), as the report names them.
_WASHOUT_CHANNELS = (
    *(("translational", a, f"translational {a} (high-pass of f_{a})") for a in "xyz"),
    ("tilt", "roll", "tilt roll (low-pass of f_y)"),
    ("tilt", "pitch", "tilt pitch (low-pass of f_x)"),
    *(("rotational", a, f"rotational {a} (high-pass of its rate)") for a in ("roll", "pitch", "yaw")),
)
#: Relative spread within which two real poles count as one repeated pole (np.roots splits a double root by
#: about √ε, a triple one by ∛ε ≈ 6e-6): a repeated real pair is a critically damped second-order term.
_REPEATED_POLE_RTOL = 1e-4


def is_washout(params: dict) -> bool:
    """Whether cueing parameters are a classical washout's (:func:`motionbase.cueing.washout.parameters`)."""
    return all(isinstance(params.get(group), dict) for group in ("translational", "tilt", "rotational"))


def filter_terms(num: list[float], den: list[float]) -> dict:
    """A rational filter in engineering form, from the roots of its denominator.

    A complex pole pair is a second-order term with natural frequency
    ``ω_n = |p|`` and damping ``ζ = −Re p / |p|`` (a repeated real pole counts as
    one with ζ = 1); a filter with neither reads its two fastest real poles
    ``−b₁, −b₂`` as an overdamped one (``ω_n = √(b₁b₂)``, ``ζ = (b₁+b₂)/(2ω_n)``),
    the form the presets give (paper 000's ``s² + 8.68 s + 9.61``: ω_n 3.1, ζ 1.4);
    any other real pole ``p`` is a first-order break at ``−p`` rad/s.  The
    numerator says the kind: ``c sᵏ`` with ``k`` the order is a high-pass (gain
    ``c`` at high frequency), a constant a low-pass (its DC gain).

    Returns
    -------
    dict
        ``kind`` (text), ``order`` (of the denominator), ``pairs`` [(ω_n, ζ)], ``breaks`` [rad/s], fastest last.

    Examples
    --------
    >>> t = filter_terms([1, 0, 0, 0], [1.0, 5.5, 8.75, 3.125])  # s²/(s²+5s+6.25) · s/(s+0.5)
    >>> t["kind"], t["order"], [(round(w, 6), round(z, 6)) for w, z in t["pairs"]], [round(b, 6) for b in t["breaks"]]
    ('high-pass', 3, [(2.5, 1.0)], [0.5])
    >>> filter_terms([4.0], [1.0, 2.8, 4.0])["kind"]
    'low-pass, DC gain 1'
    >>> t = filter_terms([1, 0, 0, 0], [1.0, 8.88, 11.346, 1.922])  # s²/(s²+8.68s+9.61) · s/(s+0.2)
    >>> [(round(w, 3), round(z, 3)) for w, z in t["pairs"]], [round(b, 6) for b in t["breaks"]]
    ([(3.1, 1.4)], [0.2])
    """
    num_a = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den_a = np.trim_zeros(np.asarray(den, dtype=float), "f")
    order = len(den_a) - 1
    if num_a.size == 0 or not np.any(num_a):
        return {"kind": "off", "order": 0, "pairs": [], "breaks": []}
    zeros_at_origin = len(num_a) - len(np.trim_zeros(num_a, "b"))
    if zeros_at_origin == order and zeros_at_origin == len(num_a) - 1:
        gain = num_a[0] / den_a[0]
        kind = "high-pass" + ("" if np.isclose(gain, 1.0) else f", gain {gain:.3g}")
    elif len(num_a) == 1:
        kind = f"low-pass, DC gain {num_a[0] / den_a[-1]:.3g}"
    else:
        kind = f"{len(num_a) - 1}/{order} rational, {zeros_at_origin} zero(s) at s = 0"
    poles = list(np.roots(den_a)) if order > 0 else []
    pairs = [(float(abs(p)), float(-p.real / abs(p))) for p in poles if p.imag > 1e-9 * max(abs(p), 1.0)]
    rates = sorted(float(-p.real) for p in poles if abs(p.imag) <= 1e-9 * max(abs(p), 1.0))  # break rates
    breaks = []
    while rates:
        b = rates.pop()
        if rates and abs(rates[-1] - b) <= _REPEATED_POLE_RTOL * max(abs(b), 1e-12):
            pairs.append(((b + rates.pop()) / 2, 1.0))  # the two halves of a split double root
        else:
            breaks.append(b)
    if not pairs and len(breaks) >= 2 and all(b > 0 for b in breaks[:2]):
        # An overdamped second-order term, as the presets write one (paper 000's s² + 8.68 s + 9.61): the two
        # fastest real poles, ω_n = √(b₁b₂), ζ = (b₁ + b₂)/(2ω_n) > 1; the same filter as the two breaks.
        b1, b2 = breaks.pop(0), breaks.pop(0)
        w = math.sqrt(b1 * b2)
        pairs.append((w, (b1 + b2) / (2 * w)))
    pairs.sort()
    breaks.sort()
    return {"kind": kind, "order": order, "pairs": pairs, "breaks": breaks}


def washout_table(params: dict, where: str = "") -> list[Table]:
    """A classical washout (:func:`motionbase.cueing.washout.parameters`) in engineering form, three tables.

    "Washout filters": per channel its kind, order, natural frequencies ω_n
    (rad/s) and damping ζ, and first-order break frequencies (rad/s)
    (:func:`filter_terms`); "Washout scaling and limits" (the input stage and the
    tilt-rate limit, in deg/s); the filters' raw coefficients, collapsed.
    """
    rows, coefficients = [], []
    for group, axis, label in _WASHOUT_CHANNELS:
        f = params[group].get(axis) if isinstance(params.get(group), dict) else None
        if not isinstance(f, dict) or "num" not in f or "den" not in f:
            rows.append((label, "–", "–", "–", "–", "–"))
            continue
        terms = filter_terms(f["num"], f["den"])
        rows.append(
            (
                label,
                terms["kind"],
                str(terms["order"]),
                ", ".join(f"{w:.3g}" for w, _ in terms["pairs"]) or "–",
                ", ".join(f"{z:.3g}" for _, z in terms["pairs"]) or "–",
                ", ".join(f"{b:.3g}" for b in terms["breaks"]) or "–",
            )
        )
        coefficients.append((label, _coefficients(f["num"]), _coefficients(f["den"])))
    tables = [
        Table(
            f"Washout filters ({params.get('name', '?')})",
            ("channel", "filter", "order", "natural frequency ω_n (rad/s)", "damping ζ", "break frequency (rad/s)"),
            tuple(rows),
            "From the roots of each filter's denominator: a complex pair (or a repeated real pole) is a "
            "second-order term s² + 2ζω_n s + ω_n²; a real pole a first-order break s + ω_b. " + where,
        )
    ]

    def per_axis(key: str, unit: str = "", scale: float = 1.0) -> str:
        values = params.get(key)
        if not isinstance(values, list) or not values:
            return "–"
        if all(v is None for v in values):
            return "none"
        return ", ".join("none" if v is None else f"{scale * v:.3g}" for v in values) + (f" {unit}" if unit else "")

    deg = float(np.degrees(1.0))
    gravity = params.get("gravity")
    scaling = (
        ("name", str(params.get("name", "–"))),
        ("description", Cell(str(params.get("description") or "–"), wrap=True)),
        ("source", Cell(str(params.get("source") or "–"), wrap=True)),
        ("specific-force gain (x, y, z)", per_axis("specific_force_gain")),
        ("specific-force limit (x, y, z)", per_axis("specific_force_limit", "m/s²")),
        ("angular-rate gain (roll, pitch, yaw)", per_axis("angular_velocity_gain")),
        ("angular-rate limit (roll, pitch, yaw)", per_axis("angular_velocity_limit", "deg/s", deg)),
        ("tilt-rate limit (roll, pitch)", per_axis("tilt_rate_limit", "deg/s", deg)),
        ("gravity", f"{gravity:.6g} m/s²" if isinstance(gravity, (int, float)) else "–"),
    )
    tables.append(
        Table(
            f"Washout scaling and limits ({params.get('name', '?')})",
            ("", ""),
            scaling,
            "Gains and limits act on the vehicle's specific force as its deviation from 1 g at rest.",
        )
    )
    tables.append(
        Table(
            f"Washout filter coefficients ({params.get('name', '?')})",
            ("channel", "numerator", "denominator"),
            tuple(coefficients),
            "Highest power of s first.",
            collapsed=True,
        )
    )
    return tables


def _coefficients(values: list) -> str:
    """Polynomial coefficients to 6 significant digits (``8.88``, not the product's ``8.879999999999999``)."""
    return ", ".join(f"{float(c):.6g}" for c in values) if isinstance(values, list) else short(values)
