"""compare: Welch PSD, band levels and the revolution-synchronous average."""

from __future__ import annotations

import numpy as np
import pytest
from naive_compare import naive_band_power, naive_sync_average
from numpy.testing import assert_allclose

from millacoustic.analysis import acoustics
from millacoustic.errors import ParameterError

FS = 25600.0


def test_welch_psd_integrates_to_the_variance(rng):
    p = 0.3 * rng.standard_normal(int(5 * FS))
    f, psd = acoustics.welch_psd(p, FS)
    assert_allclose(np.sum(psd) * (f[1] - f[0]), np.var(p), rtol=0.02)


def test_sine_in_its_third_octave_band(rng):
    # 1 kHz sine of amplitude 2 Pa: band level 20 log10(2 / sqrt(2) / 20e-6) = 97.0 dB
    t = np.arange(int(4 * FS)) / FS
    p = 2.0 * np.sin(2 * np.pi * 1000.0 * t) + 1e-4 * rng.standard_normal(t.size)
    c, lev = acoustics.band_levels(*acoustics.welch_psd(p, FS), fraction=3)
    j = int(np.argmin(np.abs(c - 1000.0)))
    assert_allclose(c[j], 1000.0)
    assert_allclose(lev[j], 20 * np.log10(np.sqrt(2) / 20e-6), atol=0.05)
    assert np.all(np.delete(lev, j) < lev[j] - 40)


def test_white_noise_band_levels_follow_their_width(rng):
    # white noise of variance s2 over 0..fs/2: a band of width B holds s2 * B / (fs / 2)
    s2 = 0.5
    p = np.sqrt(s2) * rng.standard_normal(int(20 * FS))
    f, psd = acoustics.welch_psd(p, FS)
    for fraction, b in ((3, 1), (1, 3)):
        c, lev = acoustics.band_levels(f, psd, fraction=fraction)
        width = c * (10 ** (b / 20) - 10 ** (-b / 20))
        want = 10 * np.log10(s2 * width / (FS / 2) / 20e-6**2)
        assert_allclose(lev, want, atol=0.35)


def test_band_levels_match_the_naive_integral(rng):
    f = np.arange(0, 5000, 3.125)
    psd = rng.uniform(0.1, 1.0, f.size)
    c, lev = acoustics.band_levels(f, psd, fraction=3)
    for cj, lj in zip(c, lev, strict=True):
        want = naive_band_power(f, psd, cj / 10**0.05, cj * 10**0.05)
        assert_allclose(lj, 10 * np.log10(want / 20e-6**2), rtol=1e-12)


def test_band_centres_are_the_base_10_series():
    c = acoustics.band_centres(1, 20.0, 20000.0)
    # 31.5 .. 8k Hz: the 16 kHz band reaches 22.4 kHz, beyond the upper limit
    assert_allclose(c, 1000 * 10 ** (np.arange(-15, 10, 3) / 10))
    with pytest.raises(ParameterError, match="fraction"):
        acoustics.band_centres(2, 20.0, 2000.0)


def test_sync_average_recovers_a_lab_fixed_pattern():
    # the power depends on the lab angle only: 1 + 0.5 cos(theta - 60 deg), the microphone
    # turning at 24 rpm from mill-frame theta 7.5 deg; the average must give the pattern back
    fr, period = 1000.0, 2.5
    t = np.arange(int(30 * fr)) / fr
    ang = acoustics.lab_angle_deg(t, theta0_deg=7.5, t_ref_s=0.0, period_s=period)
    power = 1 + 0.5 * np.cos(np.deg2rad(ang - 60.0))
    s = acoustics.sync_average(power, ang, n_bins=72)
    want = (1 + 0.5 * np.cos(np.deg2rad(s.angle_deg - 60.0))) / np.mean(power)
    assert_allclose(s.power, want, atol=2e-3)
    assert_allclose(s.loudest_deg, 62.5)  # the bin 60..65 deg
    assert_allclose(s.power, naive_sync_average(power, ang, 72), rtol=1e-10)


def test_lab_angle_turns_counter_clockwise():
    a = acoustics.lab_angle_deg(
        np.array([0.0, 0.625, 2.5]), theta0_deg=10.0, t_ref_s=0.0, period_s=2.5
    )
    assert_allclose(a, [10.0, 100.0, 10.0])


def _lab_loud_at(rng, theta_loud_deg, *, t0_s, mic_deg, fs=2000.0, dur=30.0, period=2.5):
    """Noise whose power follows the microphone's lab angle: 1 + 0.8 cos(theta - loud)."""
    t = t0_s + np.arange(int(dur * fs)) / fs
    lab = acoustics.lab_angle_deg(t, theta0_deg=mic_deg, t_ref_s=0.0, period_s=period)
    m = 1 + 0.8 * np.cos(np.deg2rad(lab - theta_loud_deg))
    return rng.standard_normal(t.size) * np.sqrt(m), t, lab


def test_analyse_puts_the_loud_zone_at_its_lab_angle(rng):
    from millacoustic.analysis import analyse

    p, _, _ = _lab_loud_at(rng, 45.0, t0_s=5.0, mic_deg=7.5)
    a = analyse(p, 2000.0, mill_speed_rpm=24, lifter_count=0, t0_s=5.0, mic_theta_deg=7.5)
    assert a.angle_reference == "nominal"
    assert abs(a.sync.loudest_deg - 45.0) <= 7.5
    cos_fit = np.sum(a.sync.power * np.exp(1j * np.deg2rad(a.sync.angle_deg)))
    assert_allclose(np.rad2deg(np.angle(cos_fit)), 45.0, atol=3.0)


def test_analyse_with_a_buzzer_takes_the_angle_from_the_passes(rng):
    from millacoustic.analysis import add_buzzer, analyse

    p, t, lab = _lab_loud_at(rng, 300.0, t0_s=0.0, mic_deg=0.0)
    # the mark is at lab angle 90: the microphone passes it at t = (90 / 360 + n) * 2.5 s
    passes = (0.25 + np.arange(12)) * 2.5
    pb = add_buzzer(p, 2000.0, pass_times_s=passes, freq_hz=700.0, duration_s=0.1, amplitude_pa=3.0)
    # wrong mic angle on purpose: with the buzzer it must not matter
    a = analyse(
        pb,
        2000.0,
        mill_speed_rpm=24,
        lifter_count=0,
        buzzer_hz=700.0,
        buzzer_duration_s=0.1,
        buzzer_mark_deg=90.0,
        mic_theta_deg=123.0,
    )
    assert a.angle_reference == "buzzer"
    cos_fit = np.sum(a.sync.power * np.exp(1j * np.deg2rad(a.sync.angle_deg)))
    assert_allclose(np.mod(np.rad2deg(np.angle(cos_fit)), 360), 300.0, atol=3.0)
