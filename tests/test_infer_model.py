"""The library's statistical model (millacoustic.inverse.model) against known truth: a
synthetic library whose features are known functions of the state plus noise."""

import numpy as np
import pytest

from millacoustic.inverse.model import LibraryModel, _folds
from millacoustic.schema import LabData

LAB = np.arange(72) * 5.0 + 2.5


def _g(f, s):
    """Two features that follow the state (the second only weakly), and one that does not."""
    return np.array(
        [-0.2 - 0.5 * (f - 0.3) - 0.8 * (s - 0.7) + 1.0 * (f - 0.3) ** 2, 40.0 * f, 1.0]
    )


NOISE = np.array([0.01, 1.0, 0.5])


def _run(f, s, rng, noise=NOISE):
    x = _g(f, s) + noise * rng.standard_normal(3)
    feats = {"speed_fraction": s, "modulation_sin": x[0], "power_q25_deg": x[1]}
    feats["dyn_spread_deg"] = x[2]
    attrs = {
        "filling": f,
        "speed_fraction_critical": s,
        "toe_deg": -60.0 - 100.0 * (s - 0.7) + 20.0 * (f - 0.3),
        "shoulder_deg": 100.0 + 40.0 * (f - 0.3),
        "power_w": 1000.0 * f,
    }
    load = np.exp(-0.5 * ((LAB - 180.0) / 40.0) ** 2) * 100.0 * f
    return LabData(LAB, load, np.zeros(72), attrs=attrs, features=feats)


FILLINGS = np.linspace(0.2, 0.4, 5)
SPEEDS = np.linspace(0.6, 0.8, 5)


def _library(rng, fillings=FILLINGS, speeds=SPEEDS):
    return [_run(f, s, rng) for f in fillings for s in speeds]


def test_the_filling_is_found_without_a_pull_toward_the_librarys_middle():
    rng = np.random.default_rng(7)
    model = LibraryModel(_library(rng))
    truth, est, z = [], [], []
    for _ in range(60):
        f, s = rng.uniform(0.21, 0.39), rng.uniform(0.61, 0.79)
        p = model.predict(_run(f, s, rng).features)["filling"]
        truth.append(f)
        est.append(p.value)
        z.append((p.value - f) / p.sigma)
    truth, est = np.array(truth), np.array(est)
    slope = np.polyfit(truth, est, 1)[0]
    # the first feature alone gives the filling to 0.01 / 0.5 = 0.02; with the second, less
    assert np.sqrt(np.mean((est - truth) ** 2)) < 0.02
    # inverse regression on these noisy features reads a slope of about 0.7; this one: 1
    assert 0.85 < slope < 1.15, slope
    assert 0.7 < np.sqrt(np.mean(np.square(z))) < 1.4  # honest uncertainties


def test_features_that_do_not_follow_the_state_leave_the_filling_uncertain():
    rng = np.random.default_rng(3)
    runs = _library(rng)
    for r in runs:  # the first two features made uninformative: noise about a constant
        r.features["modulation_sin"] = -0.3 + 0.01 * rng.standard_normal()
        r.features["power_q25_deg"] = 12.0 + rng.standard_normal()
    model = LibraryModel(runs)
    p = model.predict(
        {
            "speed_fraction": 0.7,
            "modulation_sin": -0.3,
            "power_q25_deg": 12.0,
            "dyn_spread_deg": 1.0,
        }
    )["filling"]
    # a flat likelihood: about the prior over the library's 0.2..0.4 widened by a quarter
    assert 0.25 < p.value < 0.35
    assert p.sigma > 0.06


def test_a_tiny_library_gets_planes_and_still_answers():
    rng = np.random.default_rng(1)
    model = LibraryModel(_library(rng, fillings=[0.25, 0.35], speeds=[0.6, 0.8]))
    assert model.chain.filling.terms == ("1", "f", "s")
    p = model.predict(_run(0.3, 0.7, np.random.default_rng(2)).features)
    for k in ("filling", "toe_deg", "shoulder_deg", "power_w"):
        assert np.isfinite(p[k].value) and p[k].sigma > 0
    assert 0.2 < p["filling"].value < 0.4


@pytest.mark.parametrize("f", [0.2, 0.4])
def test_an_edge_state_is_not_pulled_inward(f):
    rng = np.random.default_rng(11)
    model = LibraryModel(_library(rng, fillings=np.linspace(0.2, 0.4, 9)))
    ps = [model.predict(_run(f, 0.7, rng).features)["filling"] for _ in range(20)]
    bias = np.mean([p.value for p in ps]) - f
    # the prior reaches a quarter of the range beyond the library, so the edges are not
    # read as inner states (a slope of 0.7 would read 0.03 inward); what remains is the
    # response surfaces' own error at the edge, within the reported uncertainty
    assert abs(bias) < min(0.02, np.mean([p.sigma for p in ps]))


def test_the_calibration_folds_hold_out_every_seed_of_a_state_together():
    """With several seeds per state, a fold that held out one seed and trained on its twin
    would judge the model on a state it has seen; the folds split states, not runs."""
    rng = np.random.default_rng(5)
    runs = [_run(f, s, rng) for f in FILLINGS for s in SPEEDS for _ in range(2)]
    F = np.array([r.attrs["filling"] for r in runs])
    S = np.array([r.attrs["speed_fraction_critical"] for r in runs])
    folds = _folds(F, S, 5)
    assert sorted(np.concatenate(folds)) == list(range(len(runs)))
    for test in folds:
        train = np.setdiff1d(np.arange(len(runs)), test)
        seen = set(zip(F[train], S[train], strict=True))
        assert not any((F[j], S[j]) in seen for j in test)
    assert 9 <= min(map(len, folds)) and max(map(len, folds)) <= 11
