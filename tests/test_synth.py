"""Eq. 17 on arrays: the fast block-wise synthesis against its direct-sum twin and oracles."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st
from naive_synth import naive_bank_response, naive_synth
from numpy.testing import assert_allclose, assert_array_equal

from millacoustic.errors import ParameterError
from millacoustic.synthesis.blocks import synthesize
from millacoustic.synthesis.convolve import OverlapAdd, highpass_kernels, lowpass_fir
from millacoustic.synthesis.project import bank_weights
from millacoustic.synthesis.resample import BlockResampler, rational_ratio


def _case(rng, n=700, n_bins=7, n_angles=5, n_taps=90, fs=1000.0):
    load = rng.standard_normal((n, n_bins))
    bins = np.sort(rng.uniform(-30.0, 400.0, n_bins))  # some below 0 and above 360
    phi = np.sort(rng.choice(np.arange(0.0, 360.0, 7.5), n_angles, replace=False))
    ir = rng.standard_normal((n_angles, n_taps)) * np.exp(-np.arange(n_taps) / 30.0)
    return load, bins, phi, ir, fs


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_twin_random_several_mics(seed):
    rng = np.random.default_rng(seed)
    load, bins, phi, ir, fs = _case(rng)
    mics = [0.0, 123.4, 359.9]
    # n_fft = 256 forces many overlap-add blocks
    fast = synthesize(load, bins, fs, ir, phi, fs, mics, n_fft=256)
    slow = naive_synth(load, bins, ir, phi, fs, mics)
    assert fast.shape == slow.shape == (3, load.shape[0])
    assert_allclose(fast, slow, rtol=1e-6, atol=1e-6 * np.abs(slow).max())


def test_twin_bins_on_bank_angles_and_wrapping(rng):
    phi = np.array([0.0, 30.0, 95.0, 180.0, 300.0])
    mic = 7.5
    # bins exactly on bank angles (relative to the mic), through 0/360 and beyond
    bins = np.array([7.5, 37.5, 102.5, 187.5, 307.5, 307.5 + 360.0, -352.5, 350.0, 2.0, 367.0])
    load = rng.standard_normal((400, bins.size))
    ir = rng.standard_normal((phi.size, 60))
    fs = 500.0
    fast = synthesize(load, bins, fs, ir, phi, fs, [mic, 200.0], n_fft=128)
    slow = naive_synth(load, bins, ir, phi, fs, [mic, 200.0])
    assert_allclose(fast, slow, rtol=1e-6, atol=1e-9 * np.abs(slow).max())


def test_unit_impulse_gives_the_bank_response(rng):
    phi = np.array([0.0, 90.0, 180.0, 270.0])
    ir = rng.standard_normal((4, 50))
    fs = 2000.0
    bins = np.array([100.0, 190.0, 280.0, 10.0])  # mic at 10: phi = 90, 180, 270, 0
    n0 = 17
    for j, a in enumerate([1, 2, 3, 0]):
        load = np.zeros((200, 4))
        load[n0, j] = fs  # impulse of 1 N s
        p = synthesize(load, bins, fs, ir, phi, fs, 10.0)[0]
        expect = np.zeros(200)
        expect[n0 : n0 + 50] = ir[a]
        assert_allclose(p, expect, atol=1e-12)
    # between two angles: linear interpolation (phi = 45 + 22.5)
    load = np.zeros((100, 1))
    load[0, 0] = fs
    p = synthesize(load, np.array([77.5]), fs, ir, phi, fs, 10.0)[0]
    assert_allclose(p[:50], 0.25 * ir[0] + 0.75 * ir[1], atol=1e-12)
    assert_allclose(p[:50], naive_bank_response(ir, phi, 67.5), atol=1e-12)


def test_linearity_and_time_shift(rng):
    load, bins, phi, ir, fs = _case(rng, n=600)
    other = rng.standard_normal(load.shape)
    s = lambda x: synthesize(x, bins, fs, ir, phi, fs, [20.0, 250.0], n_fft=512)  # noqa: E731
    assert_allclose(s(2.5 * load - 0.7 * other), 2.5 * s(load) - 0.7 * s(other), atol=1e-10)
    shift = 37
    shifted = np.zeros_like(load)
    shifted[shift:] = load[:-shift]
    assert_allclose(s(shifted)[:, shift:], s(load)[:, :-shift], atol=1e-10)
    assert_allclose(s(shifted)[:, :shift], 0.0, atol=1e-12)


def test_zero_and_empty_loads(rng):
    _, bins, phi, ir, fs = _case(rng)
    p = synthesize(np.zeros((300, bins.size)), bins, fs, ir, phi, fs, [0.0, 5.0])
    assert p.shape == (2, 300) and np.all(p == 0.0)
    p = synthesize(np.zeros((0, bins.size)), bins, fs, ir, phi, fs, 0.0)
    assert p.shape == (1, 0)


def test_block_length_does_not_matter(rng):
    load, bins, phi, ir, fs = _case(rng, n=1500)
    ref = synthesize(load, bins, fs, ir, phi, fs, 33.0)
    for n_fft in (91, 128, 1000, 4096):
        assert_allclose(synthesize(load, bins, fs, ir, phi, fs, 33.0, n_fft=n_fft), ref, atol=1e-10)


def test_overlap_add_equals_full_convolution(rng):
    k = rng.standard_normal((3, 40))
    x = rng.standard_normal((2, 3, 333))  # (n_mics, n_angles, n)
    oa = OverlapAdd(k, 2, n_fft=64)
    y = np.concatenate(
        [oa.push(x[:, :, i : i + oa.block_len]) for i in range(0, 333, oa.block_len)]
        + [oa.flush()],
        axis=1,
    )
    ref = np.stack([sum(np.convolve(x[m, a], k[a]) for a in range(3)) for m in range(2)])
    assert_allclose(y, ref, atol=1e-12)


# ------------------------------------------------------------------------- bank weights
@settings(max_examples=60, deadline=None)
@given(
    phi=st.lists(st.integers(0, 3599), min_size=1, max_size=12, unique=True),
    bins=st.lists(st.floats(-720.0, 720.0), min_size=1, max_size=10),
    mic=st.floats(-400.0, 400.0),
)
def test_weights_postconditions(phi, bins, mic):
    """Rows sum to 1, weights in [0, 1], at most two neighbours; equal the naive twin's."""
    phi = np.unique(np.asarray(phi)) / 10.0  # bank angles on a 0.1 degree grid
    W = bank_weights(np.asarray(bins), phi, mic)[0]
    assert_allclose(W.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(W >= -1e-12) and np.all(W <= 1 + 1e-12)
    assert np.all(np.count_nonzero(W > 1e-12, axis=1) <= 2)
    ir = np.eye(phi.size)  # h_a = e_a: h(phi) is the weight vector itself
    for j, b in enumerate(bins):
        assert_allclose(W[j], naive_bank_response(ir, phi, (b - mic) % 360.0), atol=1e-9)


def test_nearest_interpolation_takes_the_nearest_angle(rng):
    """interp="nearest": one-hot weights on the nearest bank angle (wrapping through 360),
    and a pressure equal to the direct sum with each bin given that angle's response."""
    phi = np.array([0.0, 15.0, 30.0, 200.0, 340.0])
    bins = np.array([7.0, 8.0, 16.0, 100.0, 349.0, 351.0, 355.0])
    W = bank_weights(bins, phi, 0.0, interp="nearest")[0]
    assert_allclose(W.sum(axis=1), 1.0)
    assert np.all(np.isin(W, [0.0, 1.0]))
    assert_array_equal(np.argmax(W, axis=1), [0, 1, 1, 2, 4, 0, 0])
    ir = rng.standard_normal((phi.size, 16))
    load = rng.standard_normal((64, bins.size))
    fast = synthesize(load, bins, 1000.0, ir, phi, 1000.0, 0.0, interp="nearest")
    # the twin with an explicit bank holding, for every bin, its nearest angle's response
    per_bin = ir[np.argmax(W, axis=1)]
    slow = naive_synth(
        load, np.arange(bins.size) * 1.0, per_bin, np.arange(bins.size) * 1.0, 1000.0, 0.0
    )
    assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)
    with pytest.raises(ParameterError, match="interp='cubic'"):
        bank_weights(bins, phi, 0.0, interp="cubic")


BAD_ARRAYS = [
    ("phi not ascending", dict(phi_deg=np.array([10.0, 5.0]))),
    ("phi out of range", dict(phi_deg=np.array([0.0, 360.0]))),
    ("load 1-D", dict(load=np.zeros(10))),
    ("load NaN", dict(load=np.full((10, 2), np.nan))),
    ("bins mismatch", dict(bin_deg=np.array([0.0, 1.0, 2.0]))),
    ("no mic", dict(mic_theta_deg=[])),
    ("irrational rate", dict(load_rate_hz=1000.0 * np.sqrt(2))),
]


@pytest.mark.parametrize("name,bad", BAD_ARRAYS, ids=[b[0] for b in BAD_ARRAYS])
def test_ill_formed_arrays(name, bad):
    args = dict(
        load=np.zeros((10, 2)),
        bin_deg=np.array([0.0, 180.0]),
        load_rate_hz=1000.0,
        ir=np.ones((2, 4)),
        phi_deg=np.array([0.0, 90.0]),
        bank_rate_hz=1000.0,
        mic_theta_deg=[0.0],
    )
    args.update(bad)
    with pytest.raises(ParameterError):
        synthesize(**args)


# ------------------------------------------------------------------------- resampling
@pytest.mark.parametrize("fs_in,fs_out", [(2560.0, 25600.0), (2000.0, 25600.0), (3000.0, 2560.0)])
def test_block_resampler_equals_resample_poly(rng, fs_in, fs_out):
    up, down = rational_ratio(fs_in, fs_out)
    x = rng.standard_normal((4001, 3))
    full = scipy.signal.resample_poly(x, up, down, axis=0)
    br = BlockResampler(x, up, down)
    assert br.n_out == full.shape[0]
    y = np.concatenate([br.block(k, k + 777) for k in range(0, br.n_out, 777)])
    assert_allclose(y, full, atol=1e-13)


def test_resampled_load_matches_load_at_bank_rate(rng):
    """A band-limited load at 2560 Hz gives the signal of the same load made at 25.6 kHz.

    Tolerance: 2e-3 of the peak, away from the first and last 20 ms (the zero padding of
    the polyphase filter at the ends). The load's content lies below 0.4 x the load's
    Nyquist frequency, inside the filter's pass band.
    """
    fs_lo, fs_hi, dur = 2560.0, 25600.0, 1.0
    n_bins = 4
    freqs = rng.uniform(5.0, 500.0, (n_bins, 6))
    amps = rng.standard_normal((n_bins, 6))
    phases = rng.uniform(0, 2 * np.pi, (n_bins, 6))

    def load_at(fs):
        t = np.arange(int(round(dur * fs)))[:, None, None] / fs
        return (amps * np.sin(2 * np.pi * freqs * t + phases)).sum(axis=2)

    bins = np.array([0.0, 90.0, 180.0, 270.0])
    phi = np.array([0.0, 120.0, 240.0])
    taps = np.arange(400)
    ir = (
        rng.standard_normal((3, 1))
        * np.exp(-taps / 80.0)
        * np.sin(2 * np.pi * 800.0 * taps / fs_hi)
    )
    p_hi = synthesize(load_at(fs_hi), bins, fs_hi, ir, phi, fs_hi, 15.0)
    p_lo = synthesize(load_at(fs_lo), bins, fs_lo, ir, phi, fs_hi, 15.0)
    assert p_lo.shape == p_hi.shape
    edge = int(0.02 * fs_hi)
    err = np.abs(p_lo - p_hi)[:, edge:-edge].max() / np.abs(p_hi).max()
    print(f"resampling error {err:.2e}")
    assert err < 2e-3, err


# ------------------------------------------------------------------------- quasi-static
def test_highpass_removes_slow_load_and_keeps_band(rng):
    fs, fc = 2000.0, 20.0
    n = 8000
    t = np.arange(n) / fs
    slow = 100.0 + 30.0 * np.sin(2 * np.pi * 0.4 * t) + 10 * np.sin(2 * np.pi * 4.8 * t)
    fast = np.sin(2 * np.pi * 3 * fc * t) + 0.5 * np.sin(2 * np.pi * 200.0 * t)
    ir = np.zeros((1, 1))
    ir[0, 0] = fs  # a unit pass-through: p = load
    p = synthesize(
        (slow + fast)[:, None], np.array([0.0]), fs, ir, np.array([0.0]), fs, 0.0, highpass_hz=fc
    )[0]
    mid = slice(n // 4, 3 * n // 4)  # away from the ends of the finite record
    assert_allclose(p[mid], fast[mid], atol=2e-3 * np.abs(slow).max())


def test_highpass_on_kernels_equals_highpass_on_load(rng):
    """Filtering the bank once equals filtering every bin of the load (LTI)."""
    load, bins, phi, ir, fs = _case(rng, n=900)
    fc = 40.0
    lp = lowpass_fir(fc, fs)
    d = (lp.size - 1) // 2
    # the centred filter also spreads the load d samples before t = 0: keep that part
    padded = np.concatenate([np.zeros((d, load.shape[1])), load])
    hp_load = padded - np.stack(
        [np.convolve(padded[:, j], lp)[d : d + len(padded)] for j in range(load.shape[1])], 1
    )
    ref = naive_synth(hp_load, bins, ir, phi, fs, [3.0])[:, d:]
    got = synthesize(load, bins, fs, ir, phi, fs, [3.0], highpass_hz=fc, n_fft=512)
    assert_allclose(got, ref, atol=1e-9 * np.abs(ref).max())
    k, delay = highpass_kernels(ir, fc, fs)
    assert delay == d and k.shape == (ir.shape[0], ir.shape[1] + 2 * d)


def test_highpass_frequency_response():
    """Documented: -6 dB at the cut-off, <= -70 dB below half of it, flat above 1.5 times."""
    fs, fc = 25600.0, 20.0
    delta = np.zeros((1, 1))
    delta[0, 0] = 1.0
    k, delay = highpass_kernels(delta, fc, fs)
    f = np.array([0.0, 0.25, 0.5, 1.0, 1.5, 3.0, 100.0]) * fc
    H = np.abs(np.exp(-2j * np.pi * np.outer(f, np.arange(k.shape[1]) - delay) / fs) @ k[0])
    assert H[0] < 1e-9 and np.all(H[1:3] < 10 ** (-70 / 20))
    assert_allclose(H[3], 0.5, atol=1e-3)
    assert_allclose(H[4:], 1.0, atol=2e-3)
