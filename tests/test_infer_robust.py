"""infer on recordings whose DEM or shell is not the library's: honest uncertainty, the
features outside named, nuisance parameters marginalised (millacoustic.inverse.model).

A synthetic library whose features are known functions of (filling, speed, friction) plus
noise: a recording "from another DEM" is one made at a friction the library does not span.
"""

import json

import numpy as np
import pytest

from millacoustic.inverse.model import LibraryModel, run_nuisance
from millacoustic.schema import LabData

LAB = np.arange(72) * 5.0 + 2.5
NOISE = np.array([0.01, 1.0, 2.0])
NAMES = ("modulation_sin", "power_q25_deg", "envelope_phase_top_deg")


def _g(f, s, mu, strong=False):
    """The features: each follows the filling; the friction ``mu`` shifts each its own way
    (so that no filling explains a recording at another friction); with ``strong`` the
    third follows the friction more than the filling."""
    d = mu - 0.5
    return np.array(
        [
            -0.2 - 0.5 * (f - 0.3) - 0.8 * (s - 0.7) + 1.0 * (f - 0.3) ** 2 + 0.1 * d,
            40.0 * f - 10.0 * d,
            100.0 * f + (120.0 if strong else 30.0) * d,
        ]
    )


def _run(f, s, mu, rng, *, nuisance=False, strong=False):
    x = _g(f, s, mu, strong) + NOISE * rng.standard_normal(3)
    feats = {"speed_fraction": s, **dict(zip(NAMES, x, strict=True))}
    attrs = {
        "filling": f,
        "speed_fraction_critical": s,
        "toe_deg": -60.0 - 100.0 * (s - 0.7) + 20.0 * (f - 0.3) + 10.0 * (mu - 0.5),
        "shoulder_deg": 100.0 + 40.0 * (f - 0.3),
        "power_w": 1000.0 * f * (1.0 + 0.2 * (mu - 0.5)),
    }
    if nuisance:
        attrs["nuisance"] = json.dumps({"contact.friction": mu})
    load = np.exp(-0.5 * ((LAB - 180.0) / 40.0) ** 2) * 100.0 * f
    return LabData(LAB, load, np.zeros(72), attrs=attrs, features=feats)


FILLINGS = np.linspace(0.2, 0.4, 5)
SPEEDS = np.linspace(0.6, 0.8, 3)


@pytest.fixture(scope="module")
def plain():
    """A library at the one friction 0.5."""
    rng = np.random.default_rng(7)
    return LibraryModel([_run(f, s, 0.5, rng) for f in FILLINGS for s in SPEEDS])


def _z(model, truths, rng, mu, **kw):
    out = []
    for f, s in truths:
        a = model.assess(_run(f, s, mu, rng, **kw).features)
        p = a.predictions["filling"]
        out.append(((p.value - f) / p.sigma, p.value - f, a))
    return out


def test_a_recording_from_another_friction_gets_a_sigma_that_covers_its_error(plain):
    rng = np.random.default_rng(1)
    truths = [(rng.uniform(0.22, 0.38), rng.uniform(0.62, 0.78)) for _ in range(16)]
    res = _z(plain, truths, rng, mu=0.9)
    z = np.array([r[0] for r in res])
    err = np.array([r[1] for r in res])
    assert np.sqrt(np.mean(err**2)) > 0.02  # the other DEM does bias the filling
    # without the tempered likelihood: RMS |error| / sigma 2.3, up to 3.6; with it, honest
    assert np.sqrt(np.mean(z**2)) < 1.5, z
    assert np.mean(np.abs(z) < 2.0) >= 0.8, z
    for _, _, a in res:  # and it says so, naming the features outside with their z-scores
        assert a.reasons and a.posterior.tau > 1.0
        assert any("envelope_phase_top_deg (z = " in w for w in a.reasons), a.reasons
    # toe, shoulder and power: never a sigma below the library's own cross-validated error
    for t in ("toe_deg", "shoulder_deg", "power_w"):
        assert all(r[2].predictions[t].sigma >= plain.rmse[t] for r in res)


def test_a_recording_at_the_librarys_own_friction_is_not_widened(plain):
    rng = np.random.default_rng(2)
    truths = [(rng.uniform(0.22, 0.38), rng.uniform(0.62, 0.78)) for _ in range(20)]
    res = _z(plain, truths, rng, mu=0.5)
    z = np.array([r[0] for r in res])
    assert 0.6 < np.sqrt(np.mean(z**2)) < 1.4
    # most are not tempered at all (a misfit below what the library's held-out runs show)
    assert np.median([r[2].posterior.tau for r in res]) < 1.05
    assert sum(bool(r[2].reasons) for r in res) <= 2  # 1 % of a chi-square's tail, and some


def test_an_estimate_pinned_at_the_librarys_edge_is_flagged_and_widened(plain):
    rng = np.random.default_rng(3)
    feats = _run(0.3, 0.7, 0.5, rng).features
    feats["modulation_sin"] -= 0.3  # what a filling far above the library's would sound like
    feats["power_q25_deg"] += 2.0
    a = plain.assess(feats)
    assert a.reasons and a.at_edge == "high"
    p = a.predictions["filling"]
    grid = plain.chain.filling.grid
    assert p.sigma >= np.ptp(grid) / np.sqrt(12.0) - 1e-12  # the prior's, at least
    assert a.filling_interval[1] == pytest.approx(grid[-1])
    assert abs(p.value - 0.3) < 2.0 * p.sigma


def test_a_library_that_varies_the_friction_marginalises_it(plain):
    """The friction of the recordings (0.62) lies inside the library's 0.3..0.7: with the
    friction as a dimension of the library the filling comes back without its bias, and
    the feature that follows the friction more than the filling is measured as such."""
    rng = np.random.default_rng(4)
    mus = [0.3, 0.5, 0.7]
    runs = [
        _run(f, s, mu, rng, nuisance=True, strong=True)
        for f in FILLINGS
        for s in SPEEDS
        for mu in mus
    ]
    assert run_nuisance(runs[0]) == {"contact.friction": 0.3}
    wide = LibraryModel(runs)
    assert wide.nuisance_names == ["contact.friction"]
    sens = wide.sensitivity()
    assert sens["envelope_phase_top_deg"] > 1.0 > sens["power_q25_deg"]
    narrow = LibraryModel([_run(f, s, 0.5, rng, strong=True) for f in FILLINGS for s in SPEEDS])
    truths = [(rng.uniform(0.22, 0.38), rng.uniform(0.62, 0.78)) for _ in range(16)]
    seed = rng.integers(1 << 30)
    w = _z(wide, truths, np.random.default_rng(seed), mu=0.62, strong=True)
    n = _z(narrow, truths, np.random.default_rng(seed), mu=0.62, strong=True)
    rms_w = np.sqrt(np.mean([r[1] ** 2 for r in w]))
    rms_n = np.sqrt(np.mean([r[1] ** 2 for r in n]))
    assert rms_w < 0.6 * rms_n, (rms_w, rms_n)
    assert rms_w < 0.03  # two unknowns from three features: less sharp, not biased
    zw = np.array([r[0] for r in w])
    assert 0.5 < np.sqrt(np.mean(zw**2)) < 1.5, zw
    mu_hat = [r[2].nuisance["contact.friction"] for r in w]
    assert all(0.3 <= m <= 0.7 and s > 0 for m, s in mu_hat)


def _model_run(f, s, model, rng):
    """A run of contact model ``model``: the "hertz_mindlin" charge sounds, in every
    feature, like a "linear" charge fuller by MIMIC (a difference of the DEM that no
    feature tells apart from the filling), and draws 4 % more power."""
    r = _run(f + (MIMIC if model == "hertz_mindlin" else 0.0), s, 0.5, rng)
    r.attrs["filling"] = f
    r.attrs["power_w"] = 1000.0 * f * (1.04 if model == "hertz_mindlin" else 1.0)
    r.attrs["nuisance"] = json.dumps({"contact.model": model})
    return r


MIMIC = 0.04


def test_a_library_over_two_contact_models_marginalises_the_model():
    """A categorical nuisance (``--vary contact.model=linear,hertz_mindlin``): its two
    categories are the posterior's only nodes, each recording gets their probabilities,
    and a charge of the other model, which the linear library alone reads 0.04 too full
    with a sigma of a third of that and inside the library, gets a sigma that covers its
    error."""
    rng = np.random.default_rng(21)
    cats = ("hertz_mindlin", "linear")
    runs = [_model_run(f, s, m, rng) for f in FILLINGS for s in SPEEDS for m in cats]
    assert run_nuisance(runs[0]) == {"contact.model": "hertz_mindlin"}
    both = LibraryModel(runs)
    assert both.nuisance_names == ["contact.model"]
    assert both.nuisance_categories == {"contact.model": list(cats)}
    np.testing.assert_array_equal(both.chain.filling.nu_nodes[:, 0], [0.0, 1.0])
    linear = LibraryModel([r for r in runs if run_nuisance(r)["contact.model"] == "linear"])
    truths = [(rng.uniform(0.24, 0.34), rng.uniform(0.62, 0.78)) for _ in range(16)]
    z_both, z_lin, err_lin, inside = [], [], [], 0
    for f, s in truths:
        feats = _model_run(f, s, "hertz_mindlin", rng).features
        a, b = both.assess(feats), linear.assess(feats)
        prob = a.nuisance["contact.model"]
        assert set(prob) == set(cats) and sum(prob.values()) == pytest.approx(1.0)
        z_both.append((a.predictions["filling"].value - f) / a.predictions["filling"].sigma)
        err_lin.append(b.predictions["filling"].value - f)
        z_lin.append(err_lin[-1] / b.predictions["filling"].sigma)
        inside += not b.reasons
    assert np.mean(err_lin) == pytest.approx(MIMIC, abs=0.01)  # the mimicry, unseen:
    assert inside >= 12 and np.sqrt(np.mean(np.square(z_lin))) > 2.0  # confidently wrong
    assert 0.4 < np.sqrt(np.mean(np.square(z_both))) < 1.4, z_both  # and now honest


def _one_speed_library(rng, seeds=2, noise_deg=0.0):
    """Fillings 0.25/0.30/0.35 at the one speed 0.7 (as ``--speed-fraction 0.7``), ``seeds``
    runs each; with ``noise_deg`` the runs' toe and shoulder scatter by it (one more DEM
    realisation of the same state)."""
    runs = []
    for f in (0.25, 0.30, 0.35):
        for _ in range(seeds):
            r = _run(f, 0.7, 0.5, rng)
            r.attrs["toe_deg"] += noise_deg * rng.standard_normal()
            r.attrs["shoulder_deg"] += noise_deg * rng.standard_normal()
            r.attrs["power_w"] *= 1.0 + 0.01 * noise_deg * rng.standard_normal()
            runs.append(r)
    return runs


def test_a_library_at_one_speed_reads_a_recording_one_ulp_off_its_speed_alike():
    """The library's runs hold the speed asked for (0.7), a recording the one measured
    (0.7000000000000001 from rpm / critical rpm). Standardised by their standard deviation
    of 1e-16 the two lay one unit of the emulators' inputs apart, and the toe's sigma came
    back 6 times too large (the 3D benchmark's library of one speed)."""
    runs = _one_speed_library(np.random.default_rng(5))
    assert np.std([r.attrs["speed_fraction_critical"] for r in runs]) > 0  # 1e-16: the trap
    model = LibraryModel(runs)
    feats = _run(0.29, 0.7, 0.5, np.random.default_rng(6)).features
    a = model.assess(feats).predictions
    b = model.assess({**feats, "speed_fraction": np.nextafter(0.7, 1.0)}).predictions
    for t in ("filling", "toe_deg", "shoulder_deg", "power_w"):
        np.testing.assert_allclose(b[t].value, a[t].value, rtol=1e-9, err_msg=t)
        np.testing.assert_allclose(b[t].sigma, a[t].sigma, rtol=1e-6, err_msg=t)


def test_toe_shoulder_and_power_are_never_surer_than_the_scatter_of_the_librarys_runs():
    """Three runs, one a filling: a Gaussian process may pass through them (its white noise
    at its bound), and its sigma at a run's state is then nearly 0 although another run of
    that state would differ by the runs' scatter. The floor: that scatter about the
    library's least-squares surface (here a line in the filling, one residual degree of
    freedom), computed here by hand."""
    rng = np.random.default_rng(11)
    runs = _one_speed_library(rng, seeds=1, noise_deg=1.0)
    model = LibraryModel(runs)
    f = np.array([r.attrs["filling"] for r in runs])
    for t in ("toe_deg", "shoulder_deg", "power_w"):
        y = np.array([r.attrs[t] for r in runs])
        res = y - np.polyval(np.polyfit(f, y, 1), f)
        np.testing.assert_allclose(model.spread[t], np.sqrt(res @ res / 1.0), rtol=1e-9)
    bound = 0
    for k in range(8):
        feats = _run(0.30, 0.7, 0.5, np.random.default_rng(100 + k)).features
        raw, _ = model.chain.predict(model.vector(feats))
        a = model.assess(feats)
        for t in ("toe_deg", "shoulder_deg", "power_w"):
            assert a.predictions[t].sigma >= model.spread[t] * (1 - 1e-12), t
            bound += raw[t][1] * model.scale[t] < model.spread[t]
    assert bound > 0  # the floor is what decides some of them


def test_periodicity_notes_are_dropped_where_a_buzzer_gave_the_period():
    """A buzzer's period makes the analysis's "no periodicity found" moot: it is not
    repeated (it was, in calibrate's and infer's warnings); other notes are kept, and
    without a buzzer every note is."""
    from millacoustic.inverse.observe import analysis_notes

    notes = [
        "no periodicity found within +-10 % of 24 rpm: confidence 0.9985 is below the 0.999",
        "autocorrelation inconclusive (weak or no peak); the comb alone decides",
        "clipped: 3 samples at full scale",
    ]
    assert analysis_notes(notes, "buzzer") == ["clipped: 3 samples at full scale"]
    assert analysis_notes(notes, "nominal") == notes
    assert analysis_notes(notes, "periodicity") == notes
