"""The thin-ring shell model: modes, the true response, hammer pulses and example data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from naive_tf import convolve, modal_velocity_response
from numpy.testing import assert_allclose

from millacoustic.errors import ParameterError
from millacoustic.lab.shellmodel import (
    TIPS,
    ShellModel,
    convolve_response,
    half_sine_pulse,
    simulate_hammer_test,
    write_example_hammer,
)
from millacoustic.schema import read_hammer

FS = 25600.0


def test_ring_frequencies_follow_the_thin_ring_formula():
    m = ShellModel()
    n, omega, sigma, mass = m.modes()
    R = (1.524 + 0.0127) / 2
    c = math.sqrt(200e9 * 0.0127**2 / (12 * 7850 * R**4))
    i2 = int(np.flatnonzero(n == 2)[0])
    assert_allclose(omega[i2], c * 2 * 3 / math.sqrt(5), rtol=1e-12)
    assert_allclose(omega[n == 0][0], math.sqrt(200e9 / 7850) / R, rtol=1e-12)
    assert_allclose(omega[i2] / (2 * math.pi), 13.39, atol=0.01)
    ring = 7850 * 0.0127 * 0.3048 * R * math.pi
    assert_allclose(mass[i2], ring * 1.25, rtol=1e-12)
    assert np.all(sigma >= 40.0) and np.all(sigma < omega)
    assert np.all(omega / (2 * math.pi) < m.max_mode_hz)


def test_unfiltered_response_equals_the_direct_modal_sum():
    m = ShellModel(lowpass_order=0, max_mode_hz=3000.0)
    for phi in (0.0, 37.5, 180.0):
        h = m.impulse_response([phi], FS, 300)[0]
        assert_allclose(h, modal_velocity_response(m, phi, FS, 300), rtol=1e-10, atol=1e-10)


def test_response_is_symmetric_causal_and_band_limited():
    m = ShellModel()
    phi = np.array([15.0, 345.0, 100.0, 260.0])
    h = m.impulse_response(phi, FS, 12800)
    assert_allclose(h[0], h[1], rtol=0, atol=1e-12 * np.abs(h).max())
    assert_allclose(h[2], h[3], rtol=0, atol=1e-12 * np.abs(h).max())
    # causal and continuous at the impulse: tap 0 is tiny next to the peak
    assert np.all(np.abs(h[:, 0]) < 1e-3 * np.abs(h).max(axis=1))
    H = np.abs(np.fft.rfft(h, axis=1))
    f = np.fft.rfftfreq(12800, 1 / FS)
    assert np.all(H[:, f > 0.45 * FS].max(axis=1) < 1e-2 * H.max(axis=1))  # -40 dB
    assert np.all(np.isfinite(h))
    # at a lower rate the band limit follows (0.3 fs), so nothing aliases there either
    h10 = m.impulse_response([0.0], 10000.0, 5000)[0]
    H10 = np.abs(np.fft.rfft(h10))
    assert H10[-250:].max() < 1e-2 * H10.max()


def test_half_sine_pulse_has_the_right_impulse_and_spectrum():
    T, A = 1e-3, 400.0
    fs = 1e6
    f = half_sine_pulse(4000, fs, start_s=1e-3, duration_s=T, peak_n=A)
    assert_allclose(np.sum(f) / fs, 2 * A * T / math.pi, rtol=1e-5)
    F = np.abs(np.fft.rfft(f, 400000))
    fr = np.fft.rfftfreq(400000, 1 / fs)
    i_null = int(np.argmin(np.abs(fr - 1.5 / T)))
    assert F[i_null] < 1e-3 * F[0]
    assert set(TIPS) == {"soft", "medium", "hard"}


def test_convolution_matches_the_direct_sum(rng):
    f = rng.normal(size=200)
    h = rng.normal(size=(1, 80))
    assert_allclose(convolve_response(f[None], h, FS)[0], convolve(f, h[0], FS), atol=1e-12)


def test_simulated_test_has_the_requested_snr_and_corruptions(rng):
    m = ShellModel()
    d = simulate_hammer_test(m, [0.0, 90.0], 3, snr_db=30.0, double_hit=[1], clipped=[4], rng=rng)
    assert d.force_n.shape == d.pressure_pa.shape == (6, 12800)
    assert_allclose(d.phi_deg, [0, 0, 0, 90, 90, 90])
    pre = d.pressure_pa[:, :400]
    assert_allclose(np.std(pre), d.attrs["pressure_noise_pa"], rtol=0.1)
    peak4 = np.max(d.force_n[4])
    assert np.sum(d.force_n[4] == peak4) >= 5  # flat top
    with pytest.raises(ParameterError, match="phi_deg"):
        simulate_hammer_test(m, [360.0], 1, rng=rng)
    with pytest.raises(ParameterError, match="tip"):
        simulate_hammer_test(m, [0.0], 1, tip="rubber", rng=rng)


def test_example_hammer_file_is_deterministic_and_small(tmp_path):
    a = write_example_hammer(tmp_path / "a.h5")
    b = write_example_hammer(tmp_path / "b.h5")
    da, db = read_hammer(a), read_hammer(b)
    assert_allclose(da.force_n, db.force_n, rtol=0, atol=0)
    assert_allclose(da.pressure_pa, db.pressure_pa, rtol=0, atol=0)
    assert da.force_n.shape == (120, 12800) and da.sample_rate_hz == 25600
    assert_allclose(np.unique(da.phi_deg), np.arange(0, 360, 15.0))  # the paper's grid
    assert a.stat().st_size < 6e6
    with pytest.raises(Exception, match="exists"):
        write_example_hammer(a)
    # the stored samples are within a small fraction of the noise of the exact ones
    m = ShellModel()
    ref = simulate_hammer_test(
        m,
        np.arange(0.0, 360.0, 15.0),
        5,
        tip="soft",
        snr_db=40.0,
        double_hit=[17],
        clipped=[41],
        dc_offset=[93],
        rng=np.random.default_rng(0),
    )
    assert np.max(np.abs(da.pressure_pa - ref.pressure_pa)) < 0.1 * ref.attrs["pressure_noise_pa"]
    assert np.max(np.abs(da.force_n - ref.force_n)) < 0.1 * ref.attrs["force_noise_n"]


def test_response_is_local_around_the_hit():
    """The loaded shell is damped enough that the microphone hears nearby impacts loudest:
    above 300 Hz the energy falls by more than 10 dB from phi = 0 to phi = 180 degrees,
    monotonically over the first 150 degrees (the periodicity of the mill's sound needs it)."""
    import scipy.signal

    from millacoustic.lab.shellmodel import ShellModel

    fs = 25600.0
    phi = np.arange(0.0, 181.0, 30.0)
    h = ShellModel().impulse_response(phi, fs, 6400)
    sos = scipy.signal.butter(4, 300.0, "highpass", fs=fs, output="sos")
    e = np.sum(scipy.signal.sosfilt(sos, h, axis=1) ** 2, axis=1)
    level = 10 * np.log10(e / e[0])
    assert level[-1] < -10.0
    assert np.all(np.diff(level[:-1]) < 0)


def test_split_pairs_make_the_shell_asymmetric_and_light_shell_rings_longer():
    """pair_split = 0 is the symmetric ring; a split makes G(phi) != G(360 - phi); the light
    example shell decays slower than the damped one."""
    from millacoustic.lab.shellmodel import EXAMPLE_SHELLS

    fs = 25600.0
    phi = np.array([40.0, 320.0])
    sym = ShellModel().impulse_response(phi, fs, 3000)
    assert_allclose(sym[0], sym[1], rtol=0, atol=1e-12 * np.abs(sym).max())
    zero = ShellModel(pair_split=0.0, split_angle_deg=20.0).impulse_response(phi, fs, 3000)
    assert_allclose(zero, sym, rtol=0, atol=0)
    asym = ShellModel(pair_split=0.06, split_angle_deg=20.0).impulse_response(phi, fs, 3000)
    assert np.linalg.norm(asym[0] - asym[1]) > 0.1 * np.linalg.norm(asym[0])
    # at the split axis the pair's shapes are cos and sin about it: symmetric about alpha
    a = ShellModel(pair_split=0.06, split_angle_deg=0.0).impulse_response(phi, fs, 3000)
    assert_allclose(a[0], a[1], rtol=0, atol=1e-12 * np.abs(a).max())
    with pytest.raises(ParameterError, match="pair_split"):
        ShellModel(pair_split=0.7)
    n = 12800
    tail = slice(n // 2, n)
    e = {k: m.impulse_response([0.0], fs, n)[0] for k, m in EXAMPLE_SHELLS.items()}
    ratio = {k: np.sum(v[tail] ** 2) / np.sum(v**2) for k, v in e.items()}
    assert ratio["light"] > 10 * ratio["damped"]
