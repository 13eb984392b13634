"""millac calibrate over categories (the lifter profile, the contact model): each category
calibrated on its own, then the one whose handed-on run sounds closest chosen only when the
sound tells it apart (millacoustic.inverse.calchoice)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

import millacoustic.inverse.calibrate as calibrate_mod
from millacoustic.cli import main
from millacoustic.config import load_config
from millacoustic.errors import ParameterError
from millacoustic.inverse import calchoice
from millacoustic.inverse.calcheck import misfit_margin

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
PROFILE = "mill.lifters.profile"


def test_split_vary_tells_ranges_from_categories_and_refuses_a_mixture():
    num, cats = calchoice.split_vary(
        ["contact.friction=0.2:0.8", f"{PROFILE}=rectangular, trapezoid,round"]
    )
    assert num == ["contact.friction=0.2:0.8"]
    assert cats == {PROFILE: ["rectangular", "trapezoid", "round"]}
    for bad, msg in (
        ("contact.friction=0.2,0.8", "a numeric key takes a range LO:HI"),
        (f"{PROFILE}=round,round", "two distinct categories"),
    ):
        with pytest.raises(ParameterError, match=msg):
            calchoice.split_vary([bad])


def test_a_category_is_chosen_only_when_it_beats_the_others_by_the_margin():
    m = misfit_margin(12)
    assert m == pytest.approx(2.0 * 2.0 * math.sqrt(12))
    got = calchoice.choose_category({"a": 10.0, "b": 10.0 + m + 0.1}, 12, "b")
    assert got == ("a", True, None)
    label, determined, warning = calchoice.choose_category(
        {"a": 10.0, "b": 10.0 + m - 0.1}, 12, "b"
    )
    assert (label, determined) == ("b", False)  # the configuration's own is kept
    assert "does not tell a from b" in warning and "configuration's b" in warning
    label, determined, warning = calchoice.choose_category({"a": 10.0, "c": 11.0}, 12, None)
    assert (label, determined) == ("a", False) and "closest, a, not determined" in warning
    with pytest.raises(ParameterError, match="nothing to compare"):
        calchoice.choose_category({"a": math.nan}, 12, None)


def test_the_handed_on_misfit_is_that_of_the_run_calibrated_yaml_holds():
    comp = {"calibrated": {"feature_misfit": 7.0}, "uncalibrated": {"feature_misfit": 9.0}}
    assert calchoice.handed_on_misfit({"comparison": comp, "calibrated_from": "posterior"}) == 7
    assert calchoice.handed_on_misfit({"comparison": comp, "calibrated_from": "configuration"}) == 9
    doc = {
        "comparison": comp,
        "calibrated_from": "best simulated run",
        "calibrated_run": "r1_003",
        "calibrated_candidates": [
            {"label": "r1_002", "misfit": 3.0},
            {"label": "r1_003", "misfit": 4.0},
        ],
    }
    assert calchoice.handed_on_misfit(doc) == 4.0
    assert math.isnan(calchoice.handed_on_misfit({}))


#: the damping each profile's fake calibration finds (the paper's configuration: 0.3)
DAMPING = {
    "*": {"value": 0.33, "interval": [0.25, 0.4], "identifiable": True, "configuration_value": 0.3}
}


@pytest.fixture
def fake_calibrate(monkeypatch):
    """calibrate replaced by one that writes a sub-calibration whose handed-on misfit is
    ``MISFITS[profile]``; records the calls."""
    calls = []
    misfits = {}

    def fake(recording, *, outdir, vary, mill, overrides, force=False, **kw):
        prof = next(o.split("=", 1)[1] for o in overrides if o.startswith(PROFILE + "="))
        calls.append((prof, list(vary)))
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        doc = {
            "inputs": {"recording": {"path": str(recording)}},
            "state": {
                "filling": 0.3,
                "filling_source": "given",
                "speed_rpm": 24.0,
                "speed_fraction_critical": 0.7,
            },
            "method": {"credible_level": 0.9},
            "figures": {"comparison": "comparison.png", "posterior": {}},
            "features": [f"f{i}" for i in range(12)],
            "calibrated_from": "posterior",
            "comparison": {"calibrated": {"feature_misfit": misfits[prof]}},
            "keys": {
                "contact.friction": {"value": 0.4, "interval": [0.3, 0.5], "identifiable": True},
                "contact.normal_damping_ratio": DAMPING.get(prof, DAMPING["*"]),
            },
            "simulations": {"total": 5, "built": 5, "skipped": 0},
            "warnings": [],
        }
        (out / "calibration.json").write_text(json.dumps(doc))
        damping = doc["keys"]["contact.normal_damping_ratio"]["value"]  # what it hands on
        rest = [o for o in overrides if not o.startswith("contact.normal_damping_ratio=")]
        cfg = load_config(mill, [*rest, f"contact.normal_damping_ratio={damping}"])
        (out / "calibrated.yaml").write_text(cfg.text)
        return {}

    monkeypatch.setattr(calibrate_mod, "calibrate", fake)
    return calls, misfits


def _rec(tmp_path) -> Path:
    p = tmp_path / "rec.h5"
    p.write_bytes(b"a recording")
    return p


def _cli(tmp_path, *extra):
    bank = tmp_path / "bank.h5"
    bank.write_bytes(b"a bank")
    args = ["calibrate", str(_rec(tmp_path)), "--bank", str(bank), "--mill", str(PAPER),
            "-o", str(tmp_path / "cal"), "--filling", "0.3", "--vary", "contact.friction=0.2:0.8",
            "--vary", f"{PROFILE}=rectangular,trapezoid", *extra]  # fmt: skip
    return CliRunner().invoke(main, args)


def test_a_profile_that_sounds_closer_is_handed_on_and_a_rerun_rewrites(tmp_path, fake_calibrate):
    calls, misfits = fake_calibrate
    misfits |= {"rectangular": 40.0, "trapezoid": 12.0}
    r = _cli(tmp_path)
    assert r.exit_code == 0, r.output
    assert calls == [
        ("rectangular", ["contact.friction=0.2:0.8"]),
        ("trapezoid", ["contact.friction=0.2:0.8"]),
    ]
    cal = tmp_path / "cal"
    doc = json.loads((cal / "calibration.json").read_text())
    assert doc["chosen"] == {PROFILE: "trapezoid"} and doc["determined"] is True
    assert doc["keys"][PROFILE]["value"] == "trapezoid"
    assert doc["keys"][PROFILE]["configuration"] == "rectangular"
    assert doc["keys"]["contact.friction"]["value"] == 0.4
    assert [c["folder"] for c in doc["combinations"]] == [
        f"{PROFILE}-rectangular",
        f"{PROFILE}-trapezoid",
    ]
    cfg = load_config(cal / "calibrated.yaml")
    assert cfg.mill.lifters.profile == "trapezoid"
    md = (cal / "calibration.md").read_text()
    assert "determined by the sound" in md and f"({PROFILE}-trapezoid/calibration.md)" in md
    r = _cli(tmp_path)  # the same setup: the outputs are brought up to date
    assert r.exit_code == 0, r.output


def test_profiles_the_sound_cannot_tell_apart_keep_the_configurations(tmp_path, fake_calibrate):
    _, misfits = fake_calibrate
    misfits |= {"rectangular": 14.0, "trapezoid": 12.0}
    r = _cli(tmp_path)
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    assert doc["chosen"] == {PROFILE: "rectangular"} and doc["determined"] is False
    assert doc["keys"][PROFILE]["identifiable"] is False
    assert any("does not tell trapezoid from rectangular" in w for w in doc["warnings"])
    assert load_config(tmp_path / "cal" / "calibrated.yaml").mill.lifters.profile == "rectangular"


@pytest.mark.parametrize(
    "extra, msg",
    [
        ((f"--vary={PROFILE}=rectangular,zigzag",), "zigzag"),
        ((f"--set={PROFILE}=round",), f"--set {PROFILE}"),
    ],
)
def test_a_bad_category_is_refused_before_any_run(tmp_path, fake_calibrate, extra, msg):
    calls, _ = fake_calibrate
    bank = tmp_path / "bank.h5"
    bank.write_bytes(b"a bank")
    args = ["calibrate", str(_rec(tmp_path)), "--bank", str(bank), "--mill", str(PAPER),
            "-o", str(tmp_path / "cal"), "--filling", "0.3", "--vary", "contact.friction=0.2:0.8",
            *extra]  # fmt: skip
    if "--set" in extra[0]:
        args += ["--vary", f"{PROFILE}=rectangular,trapezoid"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code != 0 and msg in r.output and "Traceback" not in r.output
    assert not calls


def test_categories_alone_are_refused_with_the_fix(tmp_path, fake_calibrate):
    with pytest.raises(ParameterError, match="at least one numeric key"):
        calchoice.calibrate_categories(
            _rec(tmp_path),
            outdir=tmp_path / "cal",
            vary=[f"{PROFILE}=rectangular,trapezoid"],
            mill=PAPER,
            bank=tmp_path / "bank.h5",
            filling=0.3,
        )


def test_another_setup_in_the_same_folder_is_refused_unless_forced(tmp_path, fake_calibrate):
    _, misfits = fake_calibrate
    misfits |= {"rectangular": 40.0, "trapezoid": 12.0}
    assert _cli(tmp_path).exit_code == 0
    r = _cli(tmp_path, "--set", "contact.normal_damping_ratio=0.25")
    assert r.exit_code != 0 and "calibration.json" in r.output and "Traceback" not in r.output
    assert _cli(tmp_path, "--set", "contact.normal_damping_ratio=0.25", "--force").exit_code == 0


def test_the_reports_section_gives_the_choice_then_the_chosen_calibration(tmp_path, fake_calibrate):
    """``millac report --calibrate OUTDIR`` of a calibration over categories: the table of
    the categories, then the handed-on category's own section, its links into its folder."""
    from millacoustic.inverse.calibrate import report_section

    _, misfits = fake_calibrate
    misfits |= {"rectangular": 40.0, "trapezoid": 12.0}
    assert _cli(tmp_path).exit_code == 0
    cal = tmp_path / "cal"
    md = "\n".join(report_section(cal))
    assert md.index("a choice among categories") < md.index("## The DEM calibrated by the sound (")
    assert f"]({PROFILE}-trapezoid/comparison.png)" in md
    assert "| rectangular | 40.0 | posterior |" in md and "| trapezoid | 12.0 | posterior |" in md


def test_a_key_whose_value_follows_an_undetermined_profile_is_not_handed_on(
    tmp_path, fake_calibrate, monkeypatch
):
    """The sound does not tell the profiles apart, and the damping each calibrates lies
    outside the other's interval: the damping is not determined either, and calibrated.yaml
    keeps the configuration's 0.3, not the kept profile's 0.55."""
    _, misfits = fake_calibrate
    misfits |= {"rectangular": 14.0, "trapezoid": 12.0}
    monkeypatch.setitem(
        DAMPING, "rectangular", DAMPING["*"] | {"value": 0.55, "interval": [0.5, 0.6]}
    )
    assert _cli(tmp_path).exit_code == 0
    doc = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    d = doc["keys"]["contact.normal_damping_ratio"]
    assert d["determined"] is False and "trapezoid 0.33 (0.25..0.4)" in d["category_dependent"]
    assert doc["keys"]["contact.friction"].get("determined") is None  # the same in both
    cfg = load_config(tmp_path / "cal" / "calibrated.yaml")
    assert cfg.contact.normal_damping_ratio == 0.3 and cfg.mill.lifters.profile == "rectangular"
    # alike in both profiles: handed on as calibrated
    monkeypatch.setitem(DAMPING, "rectangular", DAMPING["*"])
    assert _cli(tmp_path).exit_code == 0
    doc = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    assert "category_dependent" not in doc["keys"]["contact.normal_damping_ratio"]
