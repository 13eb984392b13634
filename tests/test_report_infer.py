"""The report's section on an infer folder (report/infer.py) reads state.json only."""

from __future__ import annotations

import json

from millacoustic.report.infer import infer_section


def _state(tmp_path, **kw):
    doc = {
        "in_library": True,
        "warnings": [],
        "speed_rpm": 24.1,
        "speed_rpm_uncertainty": 0.2,
        "filling": 0.3,
        "filling_uncertainty": 0.02,
        "toe_deg": -40.0,
        "shoulder_deg": 60.0,
        "inversion": {"dynamic_peak_deg": -30, "dynamic_start_deg": -50, "resolution_deg": 15},
        "figure": "state.png",
        **kw,
    }
    (tmp_path / "state.json").write_text(json.dumps(doc))
    return tmp_path


def test_values_uncertainties_and_truth_are_tabled(tmp_path):
    d = _state(tmp_path)
    text = "\n".join(infer_section(d, truth={"filling": 0.31}, rel=lambda p: p.name))
    assert "| filling | 0.3 ± 0.02 | 0.31 |" in text
    assert "| speed [rpm] | 24.1 ± 0.2 | n/a |" in text
    assert "| power [W] | n/a | n/a |" in text  # not in state.json: said, not invented
    assert "![state](state.png)" in text
    assert "Outside the library" not in text


def test_a_state_outside_the_library_carries_its_warnings(tmp_path):
    d = _state(tmp_path, in_library=False, warnings=["filling 0.45 above the library's 0.4"])
    text = "\n".join(infer_section(d))
    assert "**Outside the library**" in text and "above the library's 0.4" in text


def test_the_nuisances_marginalised_are_reported_a_categorys_as_probabilities(tmp_path):
    nus = {
        "contact.friction": {"mean": 0.49, "sigma": 0.1},
        "contact.model": {"probabilities": {"hertz_mindlin": 0.72, "linear": 0.28}},
    }
    text = "\n".join(infer_section(_state(tmp_path, library={"nuisance": nus})))
    assert "`contact.friction` 0.49 ± 0.1" in text
    assert "`contact.model`: hertz_mindlin 0.72, linear 0.28" in text
    assert "Marginalised" not in "\n".join(infer_section(_state(tmp_path)))
