"""millac calibrate: the inference core against a synthetic forward model of known truth,
and a tiny calibration on a LocalCluster."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from millacoustic.cli import main
from millacoustic.errors import ParameterError
from millacoustic.inverse.calibrate import parse_vary
from millacoustic.inverse.emulator import Space, calibrate_core

#: the run-to-run scatter of the synthetic features
NOISE = np.array([0.05, 0.05, 0.03, 1.0])
SPACE = Space(("a", "b"), np.array([0.2, 0.1]), np.array([0.8, 0.6]))


def _g(theta):
    """Four features of two parameters: two follow a and b, one their product, one neither."""
    a, b = theta[:, 0], theta[:, 1]
    return np.column_stack([2 * a + 0.5 * b, 3 * b + 0.3 * a**2, a * b, np.zeros_like(a)])


def _calibrate(seed, g=_g, space=SPACE, noise=NOISE, **kw):
    rng = np.random.default_rng(seed)
    truth = space.from_unit(rng.uniform(0.1, 0.9, space.dim))[None]
    y = g(truth)[0] + noise * rng.standard_normal(noise.size)

    def sim(theta, _round):
        return g(theta) + noise * rng.standard_normal((theta.shape[0], noise.size))

    opts = dict(n_initial=16, rounds=1, batch=4, seed=seed) | kw
    return truth[0], calibrate_core(sim, y, space, **opts)


def test_both_parameters_are_recovered_within_their_intervals():
    truth, res = _calibrate(3)
    for i, k in enumerate(SPACE.names):
        s = res.summary[k]
        assert s["identifiable"], s
        assert s["interval"][0] <= truth[i] <= s["interval"][1], (k, truth[i], s)
        # the scatter allows about 0.05 / 2 in a and 0.05 / 3 in b (sd)
        assert s["sd"] < 0.05
    assert res.theta.shape == (23, 2) and np.sum(res.rounds == 1) == 4  # 3 replicates


@pytest.mark.slow  # 20 calibrations: about a minute on a loaded 2-core machine
def test_the_intervals_cover_the_truth_at_their_nominal_rate():
    """90 % intervals over 20 truths: 18 expected in each; fewer than 15 (P < 0.05 for an
    honest interval) means too narrow, and a mean width over a third of the range too wide."""
    hits, width = np.zeros(2), np.zeros(2)
    for seed in range(20):
        truth, res = _calibrate(100 + seed)
        for i, k in enumerate(SPACE.names):
            lo, hi = res.summary[k]["interval"]
            hits[i] += lo <= truth[i] <= hi
            width[i] += res.summary[k]["interval_fraction_of_range"] / 20
    assert np.all(hits >= 15), hits
    assert np.all(width < 0.33), width


def test_a_parameter_the_features_do_not_depend_on_is_not_identifiable():
    space = Space(("a", "b", "c"), np.array([0.2, 0.1, 0.0]), np.array([0.8, 0.6, 1.0]))
    truth, res = _calibrate(5, space=space, n_initial=24, rounds=0)
    c = res.summary["c"]
    assert not c["identifiable"], c
    assert c["interval_fraction_of_range"] > 0.7 and c["contraction"] < 0.5
    assert res.summary["a"]["identifiable"] and res.summary["b"]["identifiable"]


def test_a_recording_no_parameter_explains_widens_the_intervals_and_names_the_features():
    """A feature of the recording that no parameter moves is off by 20 of its sigma: the
    best misfit far exceeds its expectation, the likelihood is tempered and the feature is
    named."""
    rng = np.random.default_rng(9)
    truth = np.array([[0.5, 0.35]])
    y = _g(truth)[0] + NOISE * rng.standard_normal(4)
    honest = calibrate_core(
        lambda t, r: _g(t) + NOISE * rng.standard_normal((t.shape[0], 4)),
        y,
        SPACE,
        seed=1,
        rounds=0,
    )
    y_off = y.copy()
    y_off[3] += 20 * NOISE[3]
    off = calibrate_core(
        lambda t, r: _g(t) + NOISE * rng.standard_normal((t.shape[0], 4)),
        y_off,
        SPACE,
        seed=1,
        rounds=0,
        feature_names=["f0", "f1", "f2", "f3"],
    )
    assert off.posterior.temper > 5 and honest.posterior.temper < 3
    assert off.posterior.misfit_features[0][0] == "f3"
    assert off.summary["b"]["sd"] > 1.5 * honest.summary["b"]["sd"]


def _underestimated(replicates):
    """A feature whose scatter (0.5) the design's runs underestimate: by chance their draws
    of it scatter 0.02 (as a band's level can over a few runs), the replicate runs (the same
    points, another seed) scatter as the recording does; the recording's draw is +1 sigma."""
    rng = np.random.default_rng(3)
    truth = np.array([[0.5, 0.35]])
    sd = np.array([0.05, 0.05, 0.5])

    def g(t):
        return np.column_stack([2 * t[:, 0] + 0.5 * t[:, 1], 3 * t[:, 1], t[:, 0]])

    y = g(truth)[0] + np.array([0.0, 0.0, sd[2]])
    seen = set()

    def sim(theta, _round):
        out = g(theta)
        for i, th in enumerate(theta):
            key = tuple(th)
            s = sd if key in seen else np.array([0.05, 0.05, 0.02])
            seen.add(key)
            out[i] += s * rng.standard_normal(3)
        return out

    res = calibrate_core(sim, y, SPACE, n_initial=16, rounds=0, seed=4, replicates=replicates)
    return truth[0], res


def test_replicate_runs_floor_a_scatter_the_design_underestimates():
    """Without replicates the emulator takes the noisy feature's scatter from the design
    (about 0.02), trusts the recording's 1-sigma draw of it as a 10-sigma miss, moves a
    toward it and tempers the likelihood by two orders; with three replicate runs that
    feature's scatter is the between-seed one, it is no longer named, and a is closer."""
    truth, bare = _underestimated(0)
    _, fixed = _underestimated(3)
    assert fixed.theta.shape[0] == bare.theta.shape[0] + 3
    assert np.sqrt(bare.emulator.noise[2]) < 0.05  # the design alone underestimates it
    assert np.sqrt(fixed.emulator.noise[2]) > 0.1
    assert bare.posterior.misfit_features[0][0] == "f2" and bare.posterior.temper > 50
    assert "f2" not in dict(fixed.posterior.misfit_features)
    assert fixed.posterior.temper < bare.posterior.temper / 10
    err = {k: abs(r.summary["a"]["value"] - truth[0]) for k, r in (("b", bare), ("f", fixed))}
    assert err["f"] < 0.5 * err["b"]


def test_check_improved_compares_the_check_runs_feature_misfits():
    from millacoustic.inverse.calcheck import improved as _check_improved

    num = {"calibrated": {"feature_misfit": 99.8}, "uncalibrated": {"feature_misfit": 46.9}}
    assert _check_improved(num) is False
    num["calibrated"]["feature_misfit"] = 3.0
    assert _check_improved(num) is True
    num["calibrated"]["feature_misfit"] = float("nan")
    assert _check_improved(num) is None


@pytest.mark.parametrize(
    "items, msg",
    [
        (["contact.friction=0.8:0.2"], "must be below"),
        (["contact.friction=0.2"], "expected section.key=LO:HI"),
        (["charge.filling=0.2:0.4"], "set by calibrate itself"),
        (["contact.friction=0.2:0.4", "contact.friction=0.3:0.5"], "varied twice"),
        ([], "nothing to calibrate"),
    ],
)
def test_ill_formed_ranges_are_refused_naming_the_value(items, msg):
    with pytest.raises(ParameterError, match=msg):
        parse_vary(items)


@pytest.fixture(scope="module")
def tiny_calibration(tmp_path_factory):
    """A 0.6 m version of the paper's mill (2D, 0.3 s settling, 1 s recorded) heard at
    friction 0.4; calibrated over friction and normal damping from 5 + 1 runs and the two
    check runs, on a 2-worker LocalCluster, through the command line."""
    from io_helpers import true_bank_file
    from test_infer import FS, PAPER

    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.synthesis.stage import synth

    d = tmp_path_factory.mktemp("cal")
    bank = true_bank_file(d / "bank.h5", 0.10, fs=FS)
    over = ["mill.diameter_m=0.6", "simulation.duration_s=1.0", "simulation.settle_s=0.3"]
    truth = ["contact.friction=0.4", "charge.filling=0.3", "mill.speed_fraction_critical=0.7"]
    cfg = load_config(PAPER, [*over, *truth, "simulation.seed=77"])
    simulate(cfg, d / "sim.h5", progress=False)
    synth(d / "sim.h5", bank, d / "rec.h5", pulse="hertz", quasi_static="remove")
    mill = d / "mill.yaml"
    mill.write_text(PAPER.read_text())
    args = [
        "calibrate",
        str(d / "rec.h5"),
        "--bank",
        str(bank),
        "--mill",
        str(mill),
        "-o",
        str(d / "out"),
        "--filling",
        "0.3",
        "--vary",
        "contact.friction=0.2:0.8",
        "--vary",
        "contact.normal_damping_ratio=0.1:0.6",
        *[x for o in over for x in ("--set", o)],
        "--initial",
        "5",
        "--rounds",
        "1",
        "--batch",
        "1",
        "--workers",
        "2",
    ]
    r = CliRunner().invoke(main, args)
    return d, args, r


@pytest.mark.slow  # 11 short DEM runs on a LocalCluster: about a minute
def test_a_tiny_calibration_writes_a_config_that_simulates(tiny_calibration, tmp_path):
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate

    d, _, r = tiny_calibration
    assert r.exit_code == 0, r.output
    out = d / "out"
    doc = json.loads((out / "calibration.json").read_text())
    assert doc["simulations"]["total"] == 9 and doc["simulations"]["built"] == 9  # 3 replicates
    assert isinstance(doc["check_improved"], bool) and doc["replicate_runs"] == 3
    for k in ("contact.friction", "contact.normal_damping_ratio"):
        v = doc["keys"][k]
        assert v["interval"][0] <= v["value"] <= v["interval"][1]
        assert isinstance(v["identifiable"], bool)
        assert (out / doc["figures"]["posterior"][k]).stat().st_size > 5000
    assert doc["inputs"]["recording"]["sha256"] and doc["millac_version"]
    assert set(doc["comparison"]) == {"calibrated", "uncalibrated"}
    md = (out / "calibration.md").read_text()
    assert "calibrated" in md and "uncalibrated" in md and "comparison.png" in md
    assert [r["feature"] for r in doc["check_features"]] == doc["features"]
    assert doc["calibrated_from"] in ("posterior", "configuration", "best simulated run")
    cfg = load_config(out / "calibrated.yaml")
    for k, v in doc["keys"].items():
        sec, key = k.split(".")
        if doc["calibrated_from"] == "posterior" and not v["identifiable"]:
            assert v["calibrated_value"] == v["configuration_value"]
        assert getattr(getattr(cfg, sec), key) == pytest.approx(v["calibrated_value"])
    s = simulate(cfg, tmp_path / "sim.h5", progress=False)
    assert s["mean_power_w"] > 0


@pytest.mark.slow  # on the tiny calibration's runs
def test_a_rerun_of_the_calibration_skips_its_finished_runs(tiny_calibration):
    d, args, first = tiny_calibration
    assert first.exit_code == 0, first.output
    runs = {p: p.stat().st_mtime_ns for p in (d / "out" / "runs").glob("run_*.h5")}
    assert len(runs) == 9  # 5 + 3 replicates + 1
    r = CliRunner().invoke(main, [*args[:-2], "--workers", "0"])
    assert r.exit_code == 0, r.output
    assert "built: 0" in r.output and "skipped: 9" in r.output
    assert {p: p.stat().st_mtime_ns for p in runs} == runs
    # another setup in the same folder is refused, naming the fix, and loses nothing
    other = [a if a != "0.3" else "0.32" for a in args]
    r = CliRunner().invoke(main, other)
    assert r.exit_code != 0 and "--force" in r.output
    assert {p: p.stat().st_mtime_ns for p in runs} == runs


PAPER_CFG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


@pytest.mark.parametrize(
    "extra, msg",
    [
        (["--vary", "contact.frction=0.2:0.8", "--filling", "0.3"], "did you mean 'friction'"),
        (["--vary", "contact.friction=0.2:0.8"], "--filling"),
        (["--vary", "contact.friction=0.8:0.2", "--filling", "0.3"], "must be below"),
        (["--vary", "contact.friction=0.2:0.8", "--filling", "0.3±-0.1"], "must be >= 0"),
        (["--vary", "contact.friction=0.2:0.8", "--filling", "1.3±0.1"], "must lie in (0, 1)"),
    ],
)
def test_the_command_refuses_bad_keys_and_a_missing_filling_before_any_run(tmp_path, extra, msg):
    r = CliRunner().invoke(
        main,
        [
            "calibrate",
            str(tmp_path / "rec.h5"),
            "--bank",
            str(tmp_path / "bank.h5"),
            "--mill",
            str(PAPER_CFG),
            "-o",
            str(tmp_path / "out"),
            *extra,
        ],
    )
    assert r.exit_code != 0 and msg in r.output, r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "out" / "runs").exists()


# --- the check: what calibrated.yaml carries when the calibrated check run sounds worse ---

STEP_SPACE = Space(
    ("contact.friction", "contact.normal_damping_ratio"), np.array([0.2, 0.1]), np.array([0.8, 0.6])
)
STEP_NOISE = np.array([0.05, 0.05, 2.0])


def _g_step(theta):
    """Two smooth features and an 'angle' that jumps by 60 where friction + 0.4 damping
    crosses 0.62 (as a quantile angle jumps when the profile's cut moves to another dip)."""
    a, b = theta[:, 0], theta[:, 1]
    angle = np.where(a + 0.4 * b > 0.62, -60.0, 0.0) + 10.0 * b
    return np.column_stack([2 * a + 0.5 * b, 3 * b, angle])


def _step_calibration():
    """The truth (0.525, 0.25) lies just above the jump; the smooth emulators put the
    posterior's median just below it, where the angle is 60 off."""
    rng = np.random.default_rng(4)
    y = _g_step(np.array([[0.525, 0.25]]))[0] + STEP_NOISE * rng.standard_normal(3)

    def sim(theta, _round):
        return _g_step(theta) + STEP_NOISE * rng.standard_normal((theta.shape[0], 3))

    res = calibrate_core(
        sim, y, STEP_SPACE, n_initial=12, rounds=1, batch=3, seed=4,
        feature_names=["f0", "f1", "angle"],
    )  # fmt: skip
    cal = {k: res.summary[k]["value"] for k in STEP_SPACE.names}
    x_cal = sim(np.array([list(cal.values())]), 9)[0]  # the calibrated check run
    return y, res, cal, x_cal


@pytest.mark.parametrize(
    "config, source",
    [((0.62, 0.30), "best simulated run"), ((0.56, 0.27), "configuration")],
)
def test_a_calibration_that_sounds_worse_hands_on_the_best_simulated_point(
    config, source, tmp_path, caplog
):
    """The emulators' point misses the jump: its check run is far worse than the
    configuration's. calibrated.yaml then holds the configuration, or the best of the
    calibration's runs where that beats the configuration by twice the misfits' scatter;
    never the calibrated point; a warning names the feature that jumped."""
    import logging

    from millacoustic.config import load_config
    from millacoustic.inverse import calcheck
    from millacoustic.inverse.calcheck import choice_warning as _choice_warning
    from millacoustic.inverse.calreport import calibrated_yaml as _calibrated_yaml

    y, res, cal, x_cal = _step_calibration()
    em = res.emulator
    C = calcheck.run_covariance(em.noise, em.corr)
    x_unc = _g_step(np.array([config]))[0]  # the configuration's check run (noise-free)
    q_cal, q_unc = (calcheck.feature_misfit(x, y, C)[0] for x in (x_cal, x_unc))
    assert q_cal > 50 > q_unc, (q_cal, q_unc)  # the case this test is about
    runs = [
        calcheck.Candidate(f"runs/run_{i}.h5", dict(zip(STEP_SPACE.names, th, strict=True)), q)
        for i, (th, q) in enumerate(
            (th, calcheck.feature_misfit(x, y, C)[0])
            for th, x in zip(res.theta, res.Y, strict=True)
        )
    ]
    best = min(runs, key=lambda c: c.misfit)
    choice = calcheck.choose_calibrated(
        calcheck.Candidate("calibrated", cal, q_cal),
        calcheck.Candidate("configuration", {}, q_unc),
        runs,
        3,
        check_improved=bool(q_cal <= q_unc),
    )
    assert choice.source == source
    rows = calcheck.check_features(
        ["f0", "f1", "angle"], y, {"calibrated": x_cal, "uncalibrated": x_unc}, em.noise
    )
    assert [r["feature"] for r in calcheck.jumped(rows)] == ["angle"]
    with caplog.at_level(logging.WARNING, logger="millac"):
        msg = _choice_warning("rec.h5", choice, rows)
    assert msg and "angle (z" in msg and msg in caplog.text
    # calibrated.yaml: the configuration, or that run's point; it loads
    mill = tmp_path / "mill.yaml"
    mill.write_text(PAPER_CFG.read_text())
    keys = {
        k: res.summary[k] | {"configuration_value": v}
        for k, v in zip(STEP_SPACE.names, (0.5, 0.3), strict=True)
    }
    text = _calibrated_yaml(mill, [], keys, choice, "rec.h5", 0.3, 0.7)
    assert f"calibrated_from: {source}" in text and "WARNING" in text
    (tmp_path / "calibrated.yaml").write_text(text)
    got = load_config(tmp_path / "calibrated.yaml").contact
    want = (
        best.values
        if source == "best simulated run"
        else {k: keys[k]["configuration_value"] for k in keys}
    )
    assert got.friction == pytest.approx(want["contact.friction"])
    assert got.normal_damping_ratio == pytest.approx(want["contact.normal_damping_ratio"])
    assert abs(got.friction - cal["contact.friction"]) > 1e-3  # not the calibrated point


def test_a_calibration_whose_check_run_is_better_hands_on_the_calibrated_values():
    from millacoustic.inverse import calcheck

    cal = calcheck.Candidate("calibrated", {"contact.friction": 0.4}, 12.0)
    conf = calcheck.Candidate("configuration", {}, 30.0)
    run = calcheck.Candidate("runs/run_r0_000.h5", {"contact.friction": 0.3}, 2.0)
    c = calcheck.choose_calibrated(cal, conf, [run], 14, check_improved=True)
    assert c.source == "posterior" and c.candidate is cal and c.warning is None
    # nothing identifiable: the calibrated values are the configuration's own
    none = calcheck.Candidate("calibrated", {}, 30.0)
    assert calcheck.choose_calibrated(none, conf, [run], 14, check_improved=None).source == (
        "configuration"
    )
    # not improved: a run beats the configuration by 28 > 2 x 2 sqrt(14) = 15.0
    c = calcheck.choose_calibrated(cal, conf, [run], 14, check_improved=False)
    assert c.source == "best simulated run" and c.candidate is run and "15.0" in c.warning
    c = calcheck.choose_calibrated(cal, conf, [run], 60, check_improved=False)  # margin 31
    assert c.source == "configuration" and c.candidate is conf
    # improved, but the emulators failed the check and a key handed on was overturned:
    # chosen as when not improved, the calibrated check run one of the runs (12 beats 30
    # by more than 15.0 with 14 features, not by 31 with 60)
    as_run = calcheck.Candidate("check/calibrated.h5", cal.values, cal.misfit)
    c = calcheck.choose_calibrated(
        cal, conf, [as_run], 14, check_improved=True, doubt="the emulators failed the check"
    )
    assert c.source == "best simulated run" and c.candidate is as_run
    assert c.warning.startswith("the emulators failed the check")
    c = calcheck.choose_calibrated(cal, conf, [as_run], 60, check_improved=True, doubt="failed")
    assert c.source == "configuration" and c.candidate is conf
    assert calcheck.choose_calibrated(cal, conf, [as_run], 60, check_improved=True).source == (
        "posterior"
    )


def test_check_features_gives_each_features_z_and_names_the_jump():
    from millacoustic.inverse import calcheck

    y = np.array([1.0, 10.0, -20.0])
    noise = np.array([0.01, 4.0, 25.0])  # sd 0.1, 2, 5
    runs = {"calibrated": np.array([1.1, 10.0, 80.0]), "uncalibrated": np.array([1.0, 14.0, -19.0])}
    rows = calcheck.check_features(["a", "b", "angle_deg"], y, runs, noise)
    z = [(r["z_calibrated"], r["z_uncalibrated"]) for r in rows]
    s2 = np.sqrt(2.0)
    np.testing.assert_allclose(z, [(1 / s2, 0), (0, 2 / s2), (20 / s2, 0.2 / s2)], atol=1e-12)
    assert rows[2]["recording"] == -20.0 and rows[2]["calibrated"] == 80.0
    assert rows[2]["scatter"] == pytest.approx(5.0)
    assert [r["feature"] for r in calcheck.jumped(rows)] == ["angle_deg"]
    # the misfit: twice the run covariance, so z^2 summed when uncorrelated
    C = calcheck.run_covariance(noise, np.eye(3))
    q, n = calcheck.feature_misfit(runs["calibrated"], y, C)
    assert n == 3 and q == pytest.approx(sum(a**2 for a, _ in z))


def test_one_cut_keeps_the_quantile_angles_continuous_where_the_quietest_dip_switches():
    """A profile with two dips of nearly equal depth (at 90 and 270 degrees): a small change
    that makes the other dip the deeper moves every quantile angle cut at the profile's own
    quietest angle by 25-30 degrees, and by under 1 cut at one fixed angle."""
    from millacoustic.inverse.observe import profile_features, quiet_angle_deg

    lab = np.arange(2.5, 360.0, 5.0)
    bands = np.array([[100.0, 200.0], [200.0, 400.0]])

    def prof(depth_90, depth_270):
        p = 1.0 + 0.5 * np.cos(np.radians(lab))
        p = p - depth_90 * np.exp(-0.5 * ((lab - 90) / 15) ** 2)
        p = p - depth_270 * np.exp(-0.5 * ((lab - 270) / 15) ** 2)
        return np.stack([p, 0.5 * p])[None] + 0.2  # (1 mic, 2 bands, n), with a floor

    a, b = prof(0.60, 0.59), prof(0.59, 0.60)
    assert quiet_angle_deg(lab, a) == pytest.approx(92.5, abs=5)
    assert quiet_angle_deg(lab, b) == pytest.approx(267.5, abs=5)
    own = [profile_features(lab, p, bands) for p in (a, b)]
    cut = quiet_angle_deg(lab, a)
    fixed = [profile_features(lab, p, bands, cut_deg=cut) for p in (a, b)]
    assert own[0] == fixed[0]  # the default cut is the quietest angle
    for q in ("power_q25_deg", "power_q50_deg", "power_q75_deg"):
        jump = abs((own[1][q] - own[0][q] + 180) % 360 - 180)
        step = abs((fixed[1][q] - fixed[0][q] + 180) % 360 - 180)
        assert jump > 20 and step < 1, (q, jump, step)


def _ridge_posterior():
    """A posterior on a ridge: damping = 0.3 + 0.2 (friction - 0.2) / 0.6 (sd 0.01), the
    friction uniform along it (the sound fixes a combination, not the friction)."""
    from millacoustic.inverse.emulator import Posterior, _grid

    axes = _grid(2)
    fu, du = np.meshgrid(*axes, indexing="ij")
    f, d = STEP_SPACE.from_unit(np.stack([fu, du], axis=-1)).transpose(2, 0, 1)
    w = np.exp(-0.5 * ((d - 0.3 - 0.2 * (f - 0.2) / 0.6) / 0.01) ** 2)
    post = Posterior(axes, w / w.sum(), 2.0, 2.0, 1.0, best_unit=np.array([0.5, 0.5]))
    return post


def test_the_posterior_given_a_kept_key_follows_the_ridge():
    """On the ridge the damping's marginal median (0.40) is the damping for the middle
    friction; given friction 0.29 (between two grid nodes) it is 0.33, given 0.7 0.467, each
    with the ridge's own sd (0.01), not the marginal's (0.058)."""
    from millacoustic.inverse.emulator import conditional_summary, summarize

    post = _ridge_posterior()
    marg = summarize(post, STEP_SPACE)
    assert not marg["contact.friction"]["identifiable"]
    assert marg["contact.normal_damping_ratio"]["identifiable"]
    assert marg["contact.normal_damping_ratio"]["sd"] > 0.05
    for f in (0.5, 0.29, 0.7):
        c = conditional_summary(post, STEP_SPACE, {"contact.friction": f})
        assert set(c) == {"contact.normal_damping_ratio"}
        c = c["contact.normal_damping_ratio"]
        want = 0.3 + 0.2 * (f - 0.2) / 0.6
        assert c["value"] == pytest.approx(want, abs=0.002), f
        assert c["sd"] == pytest.approx(0.01, rel=0.25)
        lo, hi = c["interval"]
        assert lo < want < hi and hi - lo == pytest.approx(2 * 1.645 * 0.01, rel=0.25)
        assert c["given"] == {"contact.friction": f}
    with pytest.raises(ParameterError, match="outside its range"):
        conditional_summary(post, STEP_SPACE, {"contact.friction": 0.9})


def test_calibrate_hands_on_the_identifiable_key_given_the_kept_keys_configuration_value():
    """calibrate's keys: the friction is not identifiable and keeps the configuration's;
    the damping handed on is the ridge's at the configuration's friction 0.32 (0.34), not
    the marginal median (0.40), and is recorded as conditional."""
    from millacoustic.config import load_config
    from millacoustic.inverse.calibrate import _condition_on_kept
    from millacoustic.inverse.emulator import summarize

    post = _ridge_posterior()
    cfg = load_config(PAPER_CFG, ["contact.friction=0.32"])
    keys = summarize(post, STEP_SPACE)
    for v in keys.values():
        v["calibrated_value"] = v["value"] if v["identifiable"] else 0.32
    warnings_: list[str] = []
    _condition_on_kept(keys, post, STEP_SPACE, cfg, warnings_)
    d = keys["contact.normal_damping_ratio"]
    assert d["calibrated_value"] == pytest.approx(0.34, abs=0.002)
    assert d["conditional"]["given"] == {"contact.friction": 0.32}
    assert abs(d["value"] - 0.40) < 0.01  # the marginal median is reported as it was
    assert not warnings_
    # a kept value outside the varied range: the marginal median stays, with a warning
    keys = summarize(post, STEP_SPACE)
    for v in keys.values():
        v["calibrated_value"] = v["value"]
    _condition_on_kept(
        keys, post, STEP_SPACE, load_config(PAPER_CFG, ["contact.friction=0.9"]), warnings_
    )
    assert "conditional" not in keys["contact.normal_damping_ratio"]
    assert warnings_ and "outside the varied range" in warnings_[0]


# --- the filling's uncertainty carried into the calibration ---


@pytest.mark.parametrize(
    "text, want",
    [
        ("0.3", (0.3, None)),
        ("0.30±0.02", (0.3, 0.02)),
        ("0.30+-0.02", (0.3, 0.02)),
        (" 0.3 ± 0 ", (0.3, None)),
        (0.25, (0.25, None)),
    ],
)
def test_the_filling_is_read_with_its_sigma(text, want):
    from millacoustic.inverse.calibrate import parse_filling

    assert parse_filling(text) == pytest.approx(want) if want[1] else parse_filling(text) == want


def test_the_filling_is_read_from_infers_state_json_and_bad_text_is_refused(tmp_path):
    from millacoustic.inverse.calibrate import parse_filling

    p = tmp_path / "state.json"
    p.write_text(json.dumps({"filling": 0.31, "filling_uncertainty": 0.017}))
    assert parse_filling(str(p)) == (0.31, 0.017)
    p.write_text(json.dumps({"toe_deg": -60.0}))
    with pytest.raises(ParameterError, match="state.json"):
        parse_filling(str(p))
    for bad, msg in (("0.3±-0.1", "must be >= 0"), ("three", "expected a number")):
        with pytest.raises(ParameterError, match=msg):
            parse_filling(bad)


def test_a_filling_known_to_its_sigma_is_marginalised_and_the_interval_covers_the_truth():
    """The features confound a with the filling (f0 = 2 a + 3 filling, tight); f2 = a + b/2
    tells a loosely. The recording's filling is 0.33, the stated one 0.30 ± 0.03. Taken as
    exact, the filling pulls a up by about 0.045 with an sd under 0.01: its interval misses
    a. Carried as a nuisance (a Gaussian prior, marginalised), a's interval covers it, and
    the filling's posterior moves up from 0.30 (toward 0.33) and narrows."""
    from millacoustic.inverse.emulator import Space

    noise = np.array([0.01, 0.02, 0.05])

    def g(a, b, phi):
        return np.column_stack([2 * a + 3 * phi, 3 * b, a + 0.5 * b])

    truth = (0.5, 0.35, 0.33)
    rng = np.random.default_rng(11)
    y = g(*(np.array([t]) for t in truth))[0] + noise * rng.standard_normal(3)

    def fixed(theta, _round):
        return g(theta[:, 0], theta[:, 1], 0.30) + noise * rng.standard_normal((len(theta), 3))

    def carried(theta, _round):
        return g(*theta.T) + noise * rng.standard_normal((len(theta), 3))

    opts = dict(n_initial=24, rounds=1, batch=4, seed=2)
    bare = calibrate_core(fixed, y, SPACE, **opts)
    space = Space(
        ("a", "b", "charge.filling"), np.array([0.2, 0.1, 0.21]), np.array([0.8, 0.6, 0.39])
    )
    nuis = calibrate_core(carried, y, space, prior={"charge.filling": (0.30, 0.03)}, **opts)
    lo, hi = bare.summary["a"]["interval"]
    assert not lo <= truth[0] <= hi and bare.summary["a"]["value"] > truth[0] + 0.03
    lo, hi = nuis.summary["a"]["interval"]
    assert lo <= truth[0] <= hi, (lo, hi)
    assert nuis.summary["a"]["sd"] > 3 * bare.summary["a"]["sd"]
    f = nuis.summary["charge.filling"]
    assert 0.30 < f["value"] < 0.33 + 0.02 and f["sd"] < 0.03


def test_a_carried_filling_spans_three_sigma_with_a_gaussian_prior(tmp_path):
    from millacoustic.errors import ConfigError
    from millacoustic.inverse.calibrate import _with_filling, parse_vary

    space = parse_vary(["contact.friction=0.2:0.8"])
    assert _with_filling(PAPER_CFG, [], space, 0.3, None) == (space, None)
    full, prior = _with_filling(PAPER_CFG, [], space, 0.3, 0.02)
    assert full.names == ("contact.friction", "charge.filling")
    np.testing.assert_allclose([full.lo[1], full.hi[1]], [0.24, 0.36])
    assert prior == {"charge.filling": (0.3, 0.02)}
    # a range beyond the configuration's bounds (filling <= 0.6) is refused naming them
    with pytest.raises(ConfigError, match="charge.filling"):
        _with_filling(PAPER_CFG, [], space, 0.55, 0.05)


def test_a_key_whose_truth_lies_beyond_its_range_is_flagged_at_the_range_edge():
    """a's truth (0.9) lies above its range (0.2..0.8): its posterior piles against the
    high end, and the key is flagged so; b, inside, is not."""
    from millacoustic.inverse.calibrate import _range_edge

    rng = np.random.default_rng(21)
    y = _g(np.array([[0.9, 0.35]]))[0] + NOISE * rng.standard_normal(4)
    res = calibrate_core(
        lambda t, r: _g(t) + NOISE * rng.standard_normal((t.shape[0], 4)),
        y, SPACE, n_initial=16, rounds=1, batch=4, seed=21,
    )  # fmt: skip
    assert _range_edge(res.summary["a"]) == "high", res.summary["a"]
    assert _range_edge(res.summary["b"]) is None, res.summary["b"]
    assert _range_edge({"interval": [0.2, 0.79], "range": [0.2, 0.8]}) is None  # both: wide


def test_the_report_section_shows_what_calibrated_yaml_holds_and_the_features_that_jumped(
    tmp_path,
):
    from millacoustic.inverse.calibrate import report_section

    key = {"value": 0.155, "interval": [0.106, 0.207], "identifiable": True}
    doc = {
        "inputs": {"recording": {"path": "rec.h5"}},
        "state": {"filling": 0.3, "filling_source": "given", "speed_rpm": 40.0},
        "simulations": {"total": 13, "built": 13, "skipped": 0},
        "method": {"credible_level": 0.9},
        "keys": {
            "contact.normal_damping_ratio": key
            | {"configuration_value": 0.3, "calibrated_value": 0.3}
        },
        "calibrated_from": "configuration",
        "check_features": [
            {
                "feature": "band_200_db",
                "recording": -4.06,
                "calibrated": -3.5,
                "uncalibrated": -3.82,
                "z_calibrated": 2.2,
                "z_uncalibrated": 0.9,
                "jump": False,
            },
            {
                "feature": "power_q50_deg",
                "recording": -25.4,
                "calibrated": 84.8,
                "uncalibrated": -7.7,
                "z_calibrated": 12.6,
                "z_uncalibrated": 2.0,
                "jump": True,
            },
        ],  # fmt: skip
        "warnings": ["the check run at the calibrated values is not closer"],
        "figures": {"comparison": "comparison.png", "posterior": {}},
    }
    doc["state"]["speed_fraction_critical"] = 0.7
    (tmp_path / "calibration.json").write_text(json.dumps(doc))
    md = "\n".join(report_section(tmp_path))
    assert "| `contact.normal_damping_ratio` | 0.3 | 0.155 | 0.106..0.207 | yes | 0.3 |" in md
    assert "calibrated.yaml's values: configuration" in md
    first = md.index("power_q50_deg")
    assert first < md.index("band_200_db") and "+12.6 (jump)" in md


def test_calibration_md_links_its_figures_from_its_own_folder(tmp_path, monkeypatch):
    """calibrate writes calibration.md into its output folder: its figure links must
    resolve from there, whatever the folder was called on the command line (``-o cal``
    once gave ``cal/comparison.png``, a broken link inside ``cal/``)."""
    import re

    from millacoustic.inverse.calibrate import report_section

    doc = {
        "inputs": {"recording": {"path": "rec.h5"}},
        "state": {
            "filling": 0.3,
            "filling_source": "given",
            "speed_rpm": 24.0,
            "speed_fraction_critical": 0.69,
        },
        "simulations": {"total": 31, "built": 31, "skipped": 0},
        "method": {"credible_level": 0.9},
        "keys": {},
        "figures": {
            "comparison": "comparison.png",
            "posterior": {"contact.friction": "posterior_contact_friction.png"},
        },
    }
    out = tmp_path / "cal"
    out.mkdir()
    (out / "calibration.json").write_text(json.dumps(doc))
    for f in ("comparison.png", "posterior_contact_friction.png"):
        (out / f).write_bytes(b"png")
    monkeypatch.chdir(tmp_path)
    md = "\n".join(report_section(Path("cal")))  # as `-o cal` passes it
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) == 2 and all((out / x).is_file() for x in links), links
    # the report's own links (another folder) still come from its ``rel``
    md = "\n".join(report_section(Path("cal"), rel=lambda p: f"../{p}"))
    assert "](../cal/comparison.png)" in md


# --- the check runs as a posterior predictive test of the emulators (calpredict) ---

#: the scatter of the valley model's features
VALLEY_NOISE = np.array([0.05, 0.05, 0.03])


def _g_valley(theta, depth=0.5):
    """friction sets f0 = 2 friction, except in a valley 0.008 wide at 0.5 (the truth and
    the configuration's value) whose bottom sounds like friction 0.25: a design of 18 runs
    misses it, so the emulators see 2 friction and place the friction near 0.25."""
    a, b = theta[:, 0], theta[:, 1]
    f0 = 2 * a - depth * np.exp(-(((a - 0.5) / 0.008) ** 2))
    return np.column_stack([f0, 3 * b + 0.3 * a**2, a * b])


def _checked(seed, truth, g):
    """calibrate's steps on a synthetic model: the core, the keys, the two check runs (at
    the calibrated values and at the configuration's 0.5 / 0.3), the predictive test and
    the revised keys (calibrate._predictive, calibrate._revise_keys)."""
    from millacoustic.config import load_config
    from millacoustic.inverse.calibrate import _predictive, _range_edge, _revise_keys

    rng = np.random.default_rng(seed)
    y = g(np.array([truth]))[0] + VALLEY_NOISE * rng.standard_normal(3)

    def sim(theta, _round):
        return g(theta) + VALLEY_NOISE * rng.standard_normal((theta.shape[0], 3))

    res = calibrate_core(sim, y, STEP_SPACE, n_initial=12, rounds=1, batch=3, seed=seed)
    keys = {k: dict(res.summary[k]) for k in STEP_SPACE.names}
    for v in keys.values():
        v["at_range_edge"] = _range_edge(v)
    before = {k: dict(v) for k, v in keys.items()}
    cal = {k: v["value"] for k, v in keys.items()}
    vectors = {
        "calibrated": sim(np.array([list(cal.values())]), 9)[0],
        "uncalibrated": sim(np.array([[0.5, 0.3]]), 9)[0],
    }
    cfg = load_config(PAPER_CFG)
    pc, shown = _predictive(
        res, STEP_SPACE, STEP_SPACE, keys, cfg, cal, 0.3, {"vectors": vectors}, y,
        ["f0", "f1", "f2"], None,
    )  # fmt: skip
    msgs = _revise_keys(keys, shown, pc, cfg)
    return res, before, keys, pc, shown, msgs


def test_a_check_run_the_emulators_did_not_predict_makes_the_misled_key_not_determined():
    """The design misses the valley at the truth: the emulators put the friction at
    0.23..0.32, a narrow interval without the truth 0.5 (the friction 0.65 benchmark's
    shape). The configuration's check run (at the truth) sounds far better than the
    emulators predicted: the check fails, the check runs are added, and the friction is
    reported not identifiable (not determined, with the reason), never as that interval."""
    res, before, keys, pc, shown, msgs = _checked(2, (0.5, 0.3), _g_valley)
    fr, before_fr = keys["contact.friction"], before["contact.friction"]
    a, b = before_fr["interval"]
    # the case this test is about: without the check, a narrow interval without the truth
    assert before_fr["identifiable"] and b < 0.45 and b - a < 0.2, before_fr
    assert not pc.passed and "the emulators predicted" in pc.reason, pc
    assert pc.expected["uncalibrated"] > pc.misfit["uncalibrated"] + 20.0, pc
    assert shown is not res and shown.theta.shape[0] == res.theta.shape[0] + 2
    assert not fr["identifiable"] and fr["determined"] is False, fr
    assert "0.5" in fr["determined_reason"] and fr["before_check"]["interval"] == [a, b]
    assert any(m.startswith("contact.friction: not determined") for m in msgs), msgs
    # the damping, which the valley does not touch, stays determined around its truth
    dm = keys["contact.normal_damping_ratio"]
    assert dm["identifiable"] and dm["determined"], dm
    assert dm["interval"][0] <= 0.3 <= dm["interval"][1], dm


def test_a_check_the_emulators_predicted_leaves_the_intervals_as_they_were():
    """The same model without the valley: the check passes, nothing is refitted, and each
    key keeps its interval exactly (no widening when the check passes)."""
    res, before, keys, pc, shown, msgs = _checked(2, (0.5, 0.3), lambda t: _g_valley(t, 0.0))
    assert pc.passed and pc.reason is None and pc.tau < 2.0, pc
    assert shown is res and msgs == []
    for (k, v), t in zip(keys.items(), (0.5, 0.3), strict=True):
        assert v["interval"] == before[k]["interval"] and v["identifiable"], v
        assert v["determined"] and "before_check" not in v
        assert v["interval"][0] <= t <= v["interval"][1], v
        assert v["interval_fraction_of_range"] < 0.3, v


@pytest.mark.slow  # 20 calibrations: about 25 s on a loaded 2-core machine
def test_the_check_of_a_well_behaved_model_passes_at_its_nominal_rate():
    """Over 20 truths of the smooth model the one-sided 2-sd test should fail about once
    (5 %); three or more failures (P < 0.08 at 5 %) would widen good calibrations."""
    passed = 0
    for seed in range(20):
        truth = STEP_SPACE.from_unit(np.random.default_rng(100 + seed).uniform(0.1, 0.9, 2))
        pc = _checked(100 + seed, tuple(truth), lambda t: _g_valley(t, 0.0))[3]
        passed += pc.passed
    assert passed >= 18, passed


def test_the_predicted_misfit_is_the_mean_and_sd_of_the_check_runs_misfit():
    """predicted_misfit's closed form against the misfits of 20 000 drawn check runs."""
    from millacoustic.inverse import calcheck
    from millacoustic.inverse.calpredict import predicted_misfit

    res = _checked(2, (0.5, 0.3), lambda t: _g_valley(t, 0.0))[0]
    em = res.emulator
    y = np.array([1.3, 0.8, 0.12])  # off the emulators' mean: the r' A r term counts
    C = calcheck.run_covariance(em.noise, em.corr)
    u = np.array([0.4, 0.6])
    mean, sd = predicted_misfit(em, u, y, C)
    m, v = em.predict(u[None])
    x = np.random.default_rng(0).multivariate_normal(m[0], em.cov(v)[0], 20_000)
    q = np.array([calcheck.feature_misfit(xi, y, C)[0] for xi in x])
    np.testing.assert_allclose([mean, sd], [q.mean(), q.std()], rtol=0.05)
    assert mean > 3.0  # the residual term is exercised, not only the trace
