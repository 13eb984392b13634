"""compare: the periodicity of the power (comb fit), lifter order, ill-formed input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from naive_compare import naive_comb_argmax, naive_dtft, naive_frame_power
from numpy.testing import assert_allclose
from scipy import signal as sps
from synthetic import mill_like_pressure

from millacoustic.analysis import analyse, mill_orders
from millacoustic.analysis.power import frame_power, normalise_max, normalise_robust
from millacoustic.errors import ParameterError

FS = 4000.0  # the envelope is what matters; a low rate keeps the tests fast


@pytest.mark.parametrize("period_s", [2.44, 2.50])
def test_period_and_lifter_order_from_30_s(rng, period_s):
    # The FFT bin of 30 s is wider than the difference between the two periods.
    assert 1 / 30 > abs(1 / 2.44 - 1 / 2.50)
    p = mill_like_pressure(rng, duration_s=30, sample_rate_hz=FS, period_s=period_s, phase_rad=1.0)
    a = analyse(p, FS, mill_speed_rpm=24, lifter_count=12)
    assert a.periodic
    assert a.confidence > 0.99
    assert_allclose(a.period_s, period_s, rtol=1e-3)
    assert_allclose(a.lifter.order, 12, atol=0.1)
    # the reported uncertainty is small and covers the error
    assert a.period_uncertainty_s / period_s < 1e-3
    assert abs(a.period_s - period_s) < 4 * a.period_uncertainty_s
    assert a.acf_agrees
    assert_allclose(a.acf.period_s, period_s, rtol=3e-3)


def test_periods_are_told_apart_and_not_the_nominal(rng):
    # 2.30 s is 8 % off the nominal 2.5 s: the search must find it, not return the nominal
    # (with a speed tolerance that admits it; the default 5 % does not: test_speed_check).
    p = mill_like_pressure(rng, duration_s=30, sample_rate_hz=FS, period_s=2.30)
    a = analyse(p, FS, mill_speed_rpm=24, lifter_count=12, speed_tolerance=0.1)
    assert_allclose(a.period_s, 2.30, rtol=1e-3)
    assert abs(a.period_s - 2.5) > 0.1
    assert a.speed_check.consistent


def test_uncertainty_is_calibrated():
    # Over independent records the errors divided by the reported uncertainties have an
    # RMS near 1 (not 0.2: too cautious; not 5: overconfident).
    z = []
    for seed in range(16):
        g = np.random.default_rng(1000 + seed)
        p = mill_like_pressure(
            g,
            duration_s=30,
            sample_rate_hz=2000.0,
            period_s=2.44,
            kappa=1.0,
            lift=0.2,
            phase_rad=g.uniform(0, 2 * np.pi),
        )
        a = analyse(p, 2000.0, mill_speed_rpm=24, lifter_count=12)
        z.append((a.period_s - 2.44) / a.period_uncertainty_s)
    rms = float(np.sqrt(np.mean(np.square(z))))
    assert 0.5 < rms < 1.6, rms


def test_smooth_shell_has_no_lifter_order(rng):
    p = mill_like_pressure(rng, duration_s=30, sample_rate_hz=FS, period_s=2.5, lifter_count=0)
    a = analyse(p, FS, mill_speed_rpm=24, lifter_count=0)
    assert_allclose(a.period_s, 2.5, rtol=1e-3)
    assert np.isnan(a.lifter.order)


def test_white_noise_is_not_periodic(rng):
    a = analyse(rng.standard_normal(int(30 * FS)), FS, mill_speed_rpm=24, lifter_count=12)
    assert not a.periodic
    assert np.isnan(a.period_s) and np.isnan(a.period_uncertainty_s)
    assert np.isnan(a.lifter.order)
    assert any("no periodicity" in n for n in a.notes)
    # the note names the threshold that was missed, so a confidence of, say, 0.855 does
    # not read as a contradiction
    note = next(n for n in a.notes if "no periodicity" in n)
    assert "below the 0.999 needed" in note and "false-alarm probability" in note


def test_confidence_of_noise_is_spread_not_high():
    # Under noise alone the confidence is 1 - FAP, so about uniform: of 12 noise records
    # none is called periodic and most have a confidence well below 0.9.
    conf = []
    for seed in range(12):
        g = np.random.default_rng(500 + seed)
        a = analyse(g.standard_normal(int(30 * 1000.0)), 1000.0, mill_speed_rpm=24, lifter_count=12)
        assert not a.periodic
        conf.append(a.confidence)
    assert np.median(conf) < 0.8
    assert np.mean(np.array(conf) > 0.9) <= 0.25


def test_randomly_modulated_noise_is_not_periodic(rng):
    # slow random (red) fluctuations of the power, like a mill without a steady cycle
    n = int(30 * FS)
    sos = sps.butter(2, 2.0, fs=FS, output="sos")
    m = sps.sosfiltfilt(sos, rng.standard_normal(n))
    p = rng.standard_normal(n) * np.exp(m / m.std())
    a = analyse(p, FS, mill_speed_rpm=24, lifter_count=12)
    assert not a.periodic
    assert np.isnan(a.period_s)


def test_shorter_than_two_revolutions_is_an_error(rng):
    p = rng.standard_normal(int(4.0 * FS))  # 1.6 revolutions at 24 rpm
    with pytest.raises(ParameterError, match=r"1\.6 revolutions.*at least 2"):
        analyse(p, FS, mill_speed_rpm=24, lifter_count=12)


@pytest.mark.parametrize(
    "bad, match",
    [
        ("nan", "NaN or infinite"),
        ("inf", "NaN or infinite"),
        ("const", "constant"),
        ("2d", "shape"),
    ],
)
def test_ill_formed_records(rng, bad, match):
    p = rng.standard_normal(int(10 * FS))
    if bad == "nan":
        p[123] = np.nan
    elif bad == "inf":
        p[5] = np.inf
    elif bad == "const":
        p[:] = 0.25
    else:
        p = p.reshape(2, -1)
    with pytest.raises(ParameterError, match=match):
        analyse(p, FS, mill_speed_rpm=24, lifter_count=12)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"mill_speed_rpm": 0.0}, "mill_speed_rpm"),
        ({"lifter_count": -1}, "lifter_count"),
        ({"n_orders": 5000}, "n_orders"),
        ({"search_window": 0.7}, "search_window"),
    ],
)
def test_bad_parameters(rng, kw, match):
    args = {"mill_speed_rpm": 24, "lifter_count": 12, **kw}
    with pytest.raises(ParameterError, match=match):
        analyse(rng.standard_normal(int(10 * FS)), FS, **args)


def test_float32_input(rng):
    p = mill_like_pressure(rng, duration_s=20, sample_rate_hz=FS, period_s=2.5)
    a64 = analyse(p, FS, mill_speed_rpm=24, lifter_count=12)
    a32 = analyse(p.astype(np.float32), FS, mill_speed_rpm=24, lifter_count=12)
    assert_allclose(a32.period_s, a64.period_s, rtol=1e-6)


def test_harmonic_table_amplitudes_of_a_known_envelope():
    # envelope 2 + 0.6 cos(order 1) + 0.2 cos(order 3): relative amplitudes 0.3 and 0.1
    rate, f = 100.0, 1 / 2.44
    t = np.arange(int(30 * rate)) / rate
    e = 2 + 0.6 * np.cos(2 * np.pi * f * t + 0.3) + 0.2 * np.cos(2 * np.pi * 3 * f * t)
    spec = mill_orders.envelope_spectrum(e, rate, floor_width_hz=3 * f)
    tab = mill_orders.harmonic_table(spec, f, 4)
    assert_allclose(tab.amplitude[[0, 2]], [0.3, 0.1], rtol=0.02)
    assert np.all(tab.amplitude[[1, 3]] < 0.01)


def test_dtft_matches_the_naive_sum(rng):
    x = rng.standard_normal(300)
    f = np.array([0.0, 0.37, 3.3, 12.01])
    got = mill_orders.dtft(x, f, 100.0)
    want = [naive_dtft(x, v, 100.0) for v in f]
    assert_allclose(got, want, rtol=1e-10, atol=1e-9)


def test_comb_maximiser_matches_a_brute_force_search(rng):
    # Same orders and weights as the fast fit's last stage; a dense grid in its bracket.
    rate = 50.0
    t = np.arange(int(24 * rate)) / rate
    f0 = 0.4123
    e = (
        3
        + np.cos(2 * np.pi * f0 * t)
        + 0.5 * np.cos(2 * np.pi * 2 * f0 * t + 1)
        + 0.1 * rng.standard_normal(t.size)
    )
    spec = mill_orders.envelope_spectrum(e, rate, floor_width_hz=1.2)
    fit = mill_orders.comb_fit(spec, nominal_hz=0.4, n_orders=4)
    k = fit.used_orders.astype(float)
    wts = 1.0 / spec.floor_at(k * fit.frequency_hz)
    half = 1.0 / (2 * k.max() * spec.duration_s)
    f_naive = naive_comb_argmax(
        spec.xw, rate, k, wts, fit.frequency_hz - half, fit.frequency_hz + half, n_grid=801
    )
    assert_allclose(fit.frequency_hz, f_naive, atol=2 * half / 800)
    assert_allclose(fit.frequency_hz, f0, rtol=2e-3)


def test_frame_power_and_normalisations(rng):
    p = rng.standard_normal(1003)
    assert_allclose(frame_power(p, 10), naive_frame_power(p, 10), rtol=1e-12)
    e = np.array([1.0, 4.0, 2.0, 8.0])
    assert_allclose(normalise_max(e), e / 8)
    assert_allclose(normalise_robust(e), e / 3)


@settings(max_examples=12, deadline=None)
@given(period_s=st.floats(2.2, 2.85), phase=st.floats(0, 2 * np.pi), seed=st.integers(0, 2**31 - 1))
# a weak 4th harmonic whose noise peak stood 0.77 bins off once narrowed the ladder's
# bracket before the strong lifter line was looked for (estimate 0.5 % off)
@example(period_s=2.25, phase=5.625, seed=219)
def test_any_period_in_the_window_is_found(period_s, phase, seed):
    # postcondition: a mill-like power of any period within +-12 % of the nominal and any
    # phase is found within 0.1 %, and the reported uncertainty covers the error (the speed
    # check's tolerance widened to the window: test_speed_check tests the check)
    g = np.random.default_rng(seed)
    p = mill_like_pressure(
        g, duration_s=30, sample_rate_hz=2000.0, period_s=period_s, phase_rad=phase
    )
    a = analyse(p, 2000.0, mill_speed_rpm=24, lifter_count=12, speed_tolerance=0.15)
    assert a.periodic
    assert_allclose(a.period_s, period_s, rtol=1e-3)
    assert abs(a.period_s - period_s) < 5 * a.period_uncertainty_s
