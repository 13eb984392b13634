"""compare: the tracking buzzer (generator, detection of passes, notch)."""

from __future__ import annotations

import numpy as np
import pytest
from naive_compare import naive_buzzer
from numpy.testing import assert_allclose
from synthetic import mill_like_pressure

from millacoustic.analysis import add_buzzer, analyse, detect_buzzer, notch_buzzer
from millacoustic.errors import ParameterError

FS = 4000.0
PASSES = 0.4 + 2.5 * np.arange(12)  # the mill turns in 2.5 s; the power repeats in 2.44 s


def test_add_buzzer_matches_the_naive_generator():
    n = int(3.0 * FS)
    got = add_buzzer(
        np.zeros(n),
        FS,
        pass_times_s=[0.1003, 1.7],
        freq_hz=700.0,
        duration_s=0.08,
        amplitude_pa=2.0,
        ramp_s=0.01,
    )
    want = naive_buzzer(n, FS, [0.1003, 1.7], 700.0, 0.08, 2.0, 0.01)
    assert_allclose(got, want, atol=1e-9)


def test_add_buzzer_keeps_the_input_and_float32():
    p = np.zeros(1000, dtype=np.float32)
    out = add_buzzer(p, FS, pass_times_s=[0.01], freq_hz=500.0, duration_s=0.05, amplitude_pa=1.0)
    assert out.dtype == np.float32
    assert not p.any()
    assert out.any()


@pytest.mark.parametrize("known_duration", [True, False])
def test_passes_found_at_the_right_times(rng, known_duration):
    p = mill_like_pressure(rng, duration_s=30, sample_rate_hz=FS, period_s=2.44)
    pb = add_buzzer(p, FS, pass_times_s=PASSES, freq_hz=1500.0, duration_s=0.1, amplitude_pa=3.0)
    bz = detect_buzzer(pb, FS, freq_hz=1500.0, duration_s=0.1 if known_duration else None)
    assert bz.n_passes == PASSES.size
    # without the duration, the onset comes about half a ramp (2.5 ms) late
    shift, tol = (0.0, 1e-3) if known_duration else (0.0025, 3e-3)
    assert_allclose(bz.pass_times_s, PASSES + shift, atol=tol)
    # the spacing is exact either way
    assert_allclose(np.diff(bz.pass_times_s), np.diff(PASSES), atol=2e-3)
    assert_allclose(bz.period_s, 2.5, rtol=1e-4)
    assert bz.period_uncertainty_s < 1e-3
    assert bz.contrast > 10


def test_no_tone_gives_no_passes(rng):
    p = mill_like_pressure(rng, duration_s=10, sample_rate_hz=FS, period_s=2.44)
    bz = detect_buzzer(p, FS, freq_hz=1500.0, duration_s=0.1)
    assert bz.n_passes == 0
    assert np.isnan(bz.period_s)


def test_notch_removes_the_tone():
    n = int(10 * FS)
    tone = add_buzzer(
        np.zeros(n), FS, pass_times_s=PASSES[:4], freq_hz=1500.0, duration_s=0.1, amplitude_pa=3.0
    )
    left = notch_buzzer(tone, FS, freq_hz=1500.0, duration_s=0.1)
    assert np.sum(left**2) < 1e-3 * np.sum(tone**2)


def test_notch_leaves_other_frequencies():
    t = np.arange(int(4 * FS)) / FS
    s = np.sin(2 * np.pi * 400.0 * t)
    assert_allclose(notch_buzzer(s, FS, freq_hz=1500.0, duration_s=0.1), s, atol=1e-6)


def test_notch_keeps_the_period_and_without_it_the_buzzer_takes_over(rng):
    p = mill_like_pressure(rng, duration_s=30, sample_rate_hz=FS, period_s=2.44)
    pb = add_buzzer(p, FS, pass_times_s=PASSES, freq_hz=1500.0, duration_s=0.1, amplitude_pa=3.0)
    clean = analyse(p, FS, mill_speed_rpm=24, lifter_count=12)
    raw = analyse(pb, FS, mill_speed_rpm=24, lifter_count=12)
    notched = analyse(
        pb, FS, mill_speed_rpm=24, lifter_count=12, buzzer_hz=1500.0, buzzer_duration_s=0.1
    )
    assert abs(raw.period_s - 2.44) > 0.02  # the un-notched buzzer pulls it to 2.5 s
    assert abs(notched.period_s - clean.period_s) < 0.5 * clean.period_uncertainty_s
    assert_allclose(notched.period_s, 2.44, rtol=1e-3)
    assert notched.angle_reference == "buzzer"
    assert_allclose(notched.buzzer.period_s, 2.5, rtol=1e-4)


@pytest.mark.parametrize("f", [0.0, -5.0, 2000.0, 3000.0])
def test_bad_buzzer_frequency(f):
    with pytest.raises(ParameterError, match="Nyquist"):
        detect_buzzer(np.ones(100), FS, freq_hz=f)
