"""fit-tf against known truth from the shell model, conventions and bad input.

Error measure: relative L2 error of the frequency response inside the valid band
(:func:`millacoustic.tf.quality.band_error`), the bank and the true response (taken over
the whole record) zero-padded to 2 x 12800 taps.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from millacoustic.errors import ParameterError
from millacoustic.lab.shellmodel import (
    ShellModel,
    convolve_response,
    half_sine_pulse,
    simulate_hammer_test,
)
from millacoustic.schema import HammerData
from millacoustic.tf.quality import band_error
from millacoustic.tf.stage import fit_bank

FS = 25600.0
N = 12800
MODEL = ShellModel()


def truth(phi):
    return MODEL.impulse_response(phi, FS, N)


def errors(fit):
    return band_error(fit.ir, truth(fit.phi_deg), FS, fit.band_hz, n_fft=2 * N)


@pytest.mark.parametrize(("snr_db", "tol"), [(50.0, 0.01), (20.0, 0.03)])
def test_recovers_the_true_bank(snr_db, tol, rng):
    phi = np.arange(0.0, 360.0, 15.0)
    d = simulate_hammer_test(MODEL, phi, 5, snr_db=snr_db, rng=rng)
    fit = fit_bank(d)
    assert_allclose(fit.phi_deg, phi)
    assert fit.band_hz[1] > 1000.0  # the soft tip's band
    assert np.max(errors(fit)) < tol
    expect = np.where(np.isin(phi, [0.0, 180.0]), 5, 10)  # pooled with the mirror angle
    assert_allclose(fit.quality["n_hits_used"], expect)
    assert np.all(fit.quality["n_hits_rejected"] == 0)
    # the noise is the same at every angle, the response is not (loudest where the hit is
    # at the microphone): the SNR estimate is right on average and follows the level
    snr = fit.quality["snr_db"]
    assert abs(np.median(snr) - snr_db) < 2.5
    assert np.all(np.abs(snr - snr_db) < 6.0)
    assert snr[0] == snr.max()
    assert np.all(np.isfinite(fit.ir))
    # the noise model (pre-trigger, tail) agrees with the scatter of the hits
    assert 0.8 < fit.attrs["noise_scatter_ratio"] < 1.5  # force noise adds to the scatter
    # both halves measured: mirrored pairs agree to the noise
    asym = fit.quality["mirror_asymmetry"]
    assert np.all(np.isnan(asym[[0, 12]]))  # 0 and 180 are their own mirrors
    assert np.nanmax(asym) < 4 * tol


def test_half_circle_is_mirrored(rng):
    phi = np.arange(0.0, 181.0, 15.0)
    d = simulate_hammer_test(MODEL, phi, 5, snr_db=50.0, rng=rng)
    fit = fit_bank(d)
    assert_allclose(fit.phi_deg, np.arange(0.0, 360.0, 15.0))
    assert np.max(errors(fit)) < 0.01
    i, j = list(fit.phi_deg).index(30.0), list(fit.phi_deg).index(330.0)
    assert_allclose(fit.ir[i], fit.ir[j], rtol=0, atol=0)
    assert np.all(np.isnan(fit.quality["mirror_asymmetry"]))


def test_bad_hits_are_rejected_with_reasons(rng):
    phi = np.arange(0.0, 360.0, 30.0)
    d = simulate_hammer_test(
        MODEL, phi, 5, snr_db=40.0, double_hit=[2, 31], clipped=[13], dc_offset=[7, 44], rng=rng
    )
    fit = fit_bank(d)
    reasons = fit.quality["hit_reason"]
    used = fit.quality["hit_used"]
    assert reasons[2].startswith("double hit") and reasons[31].startswith("double hit")
    assert reasons[13].startswith("clipped force")
    assert used[7] and used[44]  # DC offsets are removed, the hits kept
    assert int(np.sum(~used)) == 3
    assert np.max(errors(fit)) < 0.015
    # counted at the bank angle of the hit and at its mirror (they share the estimate)
    i2 = list(fit.phi_deg).index(d.phi_deg[2])
    assert fit.quality["n_hits_rejected"][i2] == 1
    assert "2 double hit" in fit.summary()["hits rejected"]


def test_outlier_is_rejected(rng):
    phi = np.array([0.0, 90.0, 180.0])
    d = simulate_hammer_test(MODEL, phi, 5, snr_db=40.0, rng=rng)
    p = d.pressure_pa.copy()
    p[6] *= 1.5  # a loose microphone: wrong response at one hit
    fit = fit_bank(HammerData(d.force_n, p, d.phi_deg, FS))
    assert fit.quality["hit_reason"][6].startswith("outlier")
    assert int(np.sum(~fit.quality["hit_used"])) == 1


def test_steep_hammer_roll_off_keeps_the_bank_bounded(rng):
    """A 3 ms pulse: the force spectrum is > 60 dB down above ~7 kHz."""
    phi = np.array([0.0, 60.0, 120.0, 180.0])
    h = truth(phi)
    k = 4
    force = np.stack(
        [
            half_sine_pulse(
                N, FS, start_s=0.02 + 1e-4 * i, duration_s=3e-3 * (1 + 0.03 * i), peak_n=300.0
            )
            for i in range(k * phi.size)
        ]
    )
    F = np.abs(np.fft.rfft(force[0]))
    f = np.fft.rfftfreq(N, 1 / FS)
    assert F[f > 7000].max() < 1e-3 * F[0]
    p = convolve_response(force, np.repeat(h, k, axis=0), FS)
    p += rng.normal(0, 1e-3 * np.std(p), p.shape)
    force += rng.normal(0, 1e-4 * 300, force.shape)
    d = HammerData(force, p, np.repeat(phi, k), FS)
    for reg in ("auto", "fixed"):
        fit = fit_bank(d, regularisation=reg)
        assert np.all(np.isfinite(fit.ir))
        assert fit.band_hz[1] < 1000.0  # the band says where the force has energy
        Hb = np.abs(np.fft.rfft(fit.ir, 2 * N, axis=1))
        Ht = np.abs(np.fft.rfft(h, 2 * N, axis=1))
        fb = np.fft.rfftfreq(2 * N, 1 / FS)
        assert Hb[:, fb > fit.band_hz[1]].max() < 2 * Ht.max()
        if reg == "auto":  # fades to zero well above the band
            assert Hb[:, fb > 3 * fit.band_hz[1]].max() < 0.1 * Ht.max()  # -20 dB
            assert Hb[:, fb > 10 * fit.band_hz[1]].max() < 0.01 * Ht.max()  # -40 dB
            assert np.max(errors(fit)) < 0.03  # a 0.6 kHz band, hit at the microphone


def _single_mode(n_taps, f0=500.0, sigma=60.0, onset=2e-3):
    t = np.arange(n_taps) / FS
    return (1 - np.exp(-t / onset * 3)) ** 2 * np.exp(-sigma * t) * np.sin(2 * np.pi * f0 * t)


def test_known_causal_system_comes_back_causal_and_in_phase(rng):
    h1 = 50.0 * _single_mode(N)
    phi = np.array([0.0, 180.0])
    force = np.stack(
        [
            half_sine_pulse(
                N, FS, start_s=0.01 + 3e-4 * i, duration_s=2e-4 * (1 + 0.05 * i), peak_n=500.0
            )
            for i in range(6)
        ]
    )
    p = convolve_response(force, np.tile(h1, (6, 1)), FS)
    p += rng.normal(0, 1e-4 * np.std(p), p.shape)
    fit = fit_bank(HammerData(force, p, np.repeat(phi, 3), FS))
    ir = fit.ir[0]
    n = min(ir.size, N)
    assert np.max(fit.quality["acausal_energy_fraction"]) < 1e-3
    assert_allclose(ir[:n], h1[:n], rtol=0, atol=0.01 * np.abs(h1).max())
    # the phase: the resonance's phase is that of the truth (a conjugated FRF flips it)
    H = np.fft.rfft(ir, 2 * N)
    Ht = np.fft.rfft(h1, 2 * N)
    i0 = int(np.argmax(np.abs(Ht)))
    assert abs(np.angle(H[i0] / Ht[i0])) < 0.01
    assert abs(np.angle(Ht[i0])) > 0.5  # the test can tell a conjugate


def test_unit_impulse_force_returns_the_response():
    phi = np.array([0.0, 45.0, 90.0, 180.0])
    h = truth(phi)
    start = 300
    force = np.zeros((4, N))
    force[:, start] = FS  # 1 N s in one sample
    p = np.zeros((4, N))
    p[:, start:] = h[:, : N - start]
    for reg in ("none", "auto"):
        fit = fit_bank(
            HammerData(force, p, phi, FS), regularisation=reg, symmetric=False, ir_length_s=0.2
        )
        n = fit.ir.shape[1]
        tol = 1e-9 if reg == "none" else 1e-2
        assert_allclose(fit.ir, h[:, :n] * _fade(n), rtol=0, atol=tol * np.abs(h).max())
    # twice the impulse, same response (Pa per N s, not per N)
    fit2 = fit_bank(
        HammerData(2 * force, 2 * p, phi, FS),
        regularisation="none",
        symmetric=False,
        ir_length_s=0.2,
    )
    fit1 = fit_bank(
        HammerData(force, p, phi, FS), regularisation="none", symmetric=False, ir_length_s=0.2
    )
    assert_allclose(fit2.ir, fit1.ir, rtol=1e-9, atol=1e-9 * np.abs(h).max())


def _fade(n):
    from millacoustic.tf.bank import fade_out
    from millacoustic.tf.stage import FADE_FRACTION, FADE_MIN_S

    return fade_out(n, max(int(FADE_FRACTION * n), int(FADE_MIN_S * FS)))[None, :]


def test_single_hit_marks_coherence_unavailable(rng):
    d = simulate_hammer_test(MODEL, [0.0, 90.0, 180.0], 1, snr_db=40.0, rng=rng)
    fit = fit_bank(d, symmetric=False)
    q = fit.quality
    assert not np.any(q["coherence_available"])
    assert np.all(np.isnan(q["coherence"]))
    assert np.all(np.isnan(q["validation_error"]))
    assert np.all(np.isfinite(fit.ir))
    d5 = simulate_hammer_test(MODEL, [0.0, 90.0, 180.0], 5, snr_db=40.0, rng=rng)
    q5 = fit_bank(d5).quality
    assert np.all(q5["coherence_available"])
    coh = q5["coherence"]
    assert np.nanmedian(coh) > 0.95 and np.nanmax(coh) <= 1.0 + 1e-6 and np.nanmin(coh) >= 0


def test_ir_length_follows_the_noise_floor(rng):
    phi = np.array([0.0, 90.0, 180.0])
    lengths = []
    for snr in (50.0, 20.0):
        d = simulate_hammer_test(MODEL, phi, 5, snr_db=snr, rng=rng)
        lengths.append(fit_bank(d).ir.shape[1])
    assert lengths[0] > lengths[1]  # more noise, shorter response
    assert lengths[0] < N
    d = simulate_hammer_test(MODEL, phi, 2, snr_db=40.0, rng=rng)
    assert fit_bank(d, ir_length_s=0.1).ir.shape[1] == 2560


# ------------------------------------------------------------------- bad input
def _ok(rng, **kw):
    return simulate_hammer_test(MODEL, [0.0, 90.0], 2, snr_db=40.0, rng=rng, **kw)


def test_bad_input_is_a_clear_error(rng):
    d = _ok(rng)
    cases = {
        "they must be equal": HammerData(d.force_n, d.pressure_pa[:, :-5], d.phi_deg, FS),
        "NaN": HammerData(
            np.where(np.arange(N) == 7, np.nan, d.force_n), d.pressure_pa, d.phi_deg, FS
        ),
        "no usable hit.*missing pulse": HammerData(
            np.zeros_like(d.force_n), d.pressure_pa, d.phi_deg, FS
        ),
        "at least two": HammerData(d.force_n, d.pressure_pa, np.zeros(4), FS),
        r"outside \[0, 360\)": HammerData(
            d.force_n, d.pressure_pa, np.array([0, 0, 360, 360.0]), FS
        ),
        "sample_rate_hz": HammerData(d.force_n, d.pressure_pa, d.phi_deg, 0.0),
        "phi_deg has shape": HammerData(d.force_n, d.pressure_pa, d.phi_deg[:3], FS),
    }
    for msg, bad in cases.items():
        with pytest.raises(ParameterError, match=msg):
            fit_bank(bad)
    with pytest.raises(ParameterError, match="regularisation"):
        fit_bank(d, regularisation="tikhonov")
    with pytest.raises(ParameterError, match="ir_length_s"):
        fit_bank(d, ir_length_s=2.0)


def test_one_dead_angle_is_left_out(rng, caplog):
    d = simulate_hammer_test(MODEL, [0.0, 90.0, 180.0], 2, snr_db=40.0, rng=rng)
    f = d.force_n.copy()
    f[2:4] = 0.0
    fit = fit_bank(HammerData(f, d.pressure_pa, d.phi_deg, FS))
    assert_allclose(fit.phi_deg, [0.0, 180.0])
    assert "missing pulse" in fit.quality["hit_reason"][2]
    assert "no usable hit at phi_deg=[90.0]" in caplog.text


def test_gate_median_is_numpys():
    """The gate's median (tf/gating.py, without numpy's overhead) gives np.median's value
    bit for bit, on odd and even lengths, ties and a constant record."""
    from millacoustic.tf.gating import _median

    rng = np.random.default_rng(5)
    cases = [rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3) for n in (1, 2, 3, 4, 7, 12800)]
    cases += [np.array([1.0, 1.0, 2.0, 2.0]), np.full(9, 0.3), np.round(rng.standard_normal(101))]
    for x in cases:
        assert _median(x) == float(np.median(x)), x.size


def test_one_blas_thread_limits_and_restores():
    """fit_bank runs with one BLAS thread (millacoustic/_blas.py) and restores the limit."""
    from threadpoolctl import threadpool_info

    from millacoustic._blas import one_blas_thread

    def blas_threads():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    before = blas_threads()
    with one_blas_thread():
        assert all(n == 1 for n in blas_threads())
    assert blas_threads() == before
