"""Experiment reports name their parameters in words with units, not by their Python field names."""

from dataclasses import asdict

import pytest

from motionbase.experiments.hydraulic_robustness_report import _GAIN_LABELS, _PARAMETER_LABELS, _labelled
from motionbase.friction import FrictionParams
from motionbase.hydraulic.servovalve import ServovalveParams


def test_friction_and_servovalve_fields_have_names_and_units():
    friction = {k: v for k, v in asdict(FrictionParams()).items() if k != "packed"}
    valve = {k: v for k, v in asdict(ServovalveParams()).items() if k != "packed"}
    assert set(friction) | set(valve) <= set(_PARAMETER_LABELS), "a new field needs a label"
    rows = dict(_labelled(valve, _PARAMETER_LABELS))
    assert rows["supply pressure p_S"] == f"{ServovalveParams().p_s * 1e-6:.4g} MPa"
    assert rows["rated current i_max"] == "10 mA"
    assert rows["piston-side area A1"] == f"{ServovalveParams().a1 * 1e4:.4g} cm²"
    assert (
        dict(_labelled(friction, _PARAMETER_LABELS))["Coulomb friction force"] == f"{FrictionParams().coulomb_n:.4g} N"
    )
    gains = dict(_labelled({"paper": {"kp": 400.0, "kv": 40.0}}, _GAIN_LABELS))
    assert gains == {"paper: k_p": "400 1/s²", "paper: k_v": "40 1/s"}
    assert not set(rows) & set(valve), "no row is labelled by its field name"


@pytest.mark.parametrize("unknown", [{"new_field": 3}, {"mode": "measured"}])
def test_unknown_fields_keep_their_words(unknown):
    ((label, text),) = _labelled(unknown, _PARAMETER_LABELS)
    assert "_" not in label and text == str(next(iter(unknown.values())))
