"""Pulse models: Hertz contact time against closed forms and an ODE, impulses preserved."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.special
from naive_synth import naive_pulse_train
from numpy.testing import assert_allclose

from millacoustic.synthesis.pulses import (
    Collisions,
    PulseSource,
    default_max_contact_s,
    effective_modulus_pa,
    hertz_contact_time_s,
    hertz_integral,
    hertz_shape_cdf,
    nearest_bin,
)

BIRCH_ON_STEEL = effective_modulus_pa(12e9, 0.3, 200e9, 0.29)


def test_hertz_integral_closed_form():
    # int_0^1 (1 - u^a)^(-1/2) du = B(1/a, 1/2) / a, a = 5/2
    a = 2.5
    expect = scipy.special.beta(1 / a, 0.5) / a
    assert_allclose(hertz_integral(), expect, rtol=1e-7)
    assert_allclose(expect, 1.47165, rtol=1e-5)


@pytest.mark.parametrize("v", [0.05, 0.5, 3.0])
def test_hertz_contact_time_against_the_equation_of_motion(v):
    """Integrate m x'' = -(4/3) E* sqrt(R) x^(3/2) in physical units; time the contact."""
    r, rho = 0.0253, 490.0
    m = rho * 4.0 / 3.0 * np.pi * r**3
    k = 4.0 / 3.0 * BIRCH_ON_STEEL * np.sqrt(r)

    def end(_t, y):
        return y[0]

    end.terminal, end.direction = True, -1
    sol = scipy.integrate.solve_ivp(
        lambda t, y: [y[1], -k / m * max(y[0], 0.0) ** 1.5],
        (0, 1.0),
        [0.0, v],
        events=end,
        rtol=1e-11,
        atol=1e-16,
    )
    t_ode = sol.t_events[0][0]
    tc = hertz_contact_time_s(m, r, v, BIRCH_ON_STEEL)
    assert_allclose(tc, t_ode, rtol=1e-6)
    # the textbook form t_c = 2.868 (m^2 / (R E*^2 v))^(1/5)
    assert_allclose(tc, 2.868 * (m**2 / (r * BIRCH_ON_STEEL**2 * v)) ** 0.2, rtol=2e-4)


def test_birch_ball_contact_is_about_a_tenth_of_a_millisecond():
    r = 0.0253
    m = 490.0 * 4.0 / 3.0 * np.pi * r**3
    tc = hertz_contact_time_s(m, r, 1.0, BIRCH_ON_STEEL)
    assert 0.1e-3 < tc < 0.2e-3


def test_hertz_shape_cdf_is_symmetric_and_normalised():
    u = np.linspace(0, 1, 101)
    g = hertz_shape_cdf(u)
    assert g[0] == 0.0 and g[-1] == 1.0 and np.all(np.diff(g) >= 0)
    assert_allclose(g + hertz_shape_cdf(1 - u), 1.0, atol=1e-9)  # elastic: symmetric pulse
    assert hertz_shape_cdf(np.array([-1.0]))[0] == 0 and hertz_shape_cdf(np.array([2.0]))[0] == 1


def _collisions(rng, n_ev=40, n_bins=6, dur=0.05, contact=True):
    t = np.sort(rng.uniform(-0.001, dur + 0.001, n_ev))  # some cut at the record's ends
    return Collisions(
        t_s=t,
        bin_index=rng.integers(0, n_bins, n_ev),
        impulse_n_s=rng.uniform(0.01, 0.2, n_ev),
        contact_s=rng.uniform(0.05e-3, 1.0e-3, n_ev) if contact else None,
    )


@pytest.mark.parametrize("contact", [True, False], ids=["hertz", "impulse"])
def test_pulse_blocks_equal_the_naive_train(rng, contact):
    fs, t0, n, n_bins = 25600.0, 0.0, 1280, 6
    col = _collisions(rng, contact=contact)
    src = PulseSource(col, n_bins, fs, t0, n)
    edges = np.concatenate([[0], np.sort(rng.choice(np.arange(1, n), 9, replace=False)), [n]])
    got = np.concatenate([src.block(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)])
    ref = naive_pulse_train(
        col.t_s,
        col.bin_index,
        col.impulse_n_s,
        n,
        n_bins,
        fs,
        t0,
        hertz_shape_cdf if contact else None,
        col.contact_s,
    )
    assert_allclose(got, ref, atol=1e-9 * np.abs(ref).max())


def test_each_pulse_carries_its_event_impulse(rng):
    fs = 25600.0
    t = np.arange(1, 11) * 0.01 + rng.uniform(-1e-4, 1e-4, 10)  # separated, inside the record
    J = rng.uniform(0.01, 0.3, 10)
    tc = rng.uniform(0.03e-3, 2e-3, 10)  # from under one sample to 51 samples
    col = Collisions(t, np.arange(10), J, tc)
    f = PulseSource(col, 10, fs, 0.0, int(0.12 * fs)).block(0, int(0.12 * fs))
    assert_allclose(f.sum(axis=0) / fs, J, rtol=1e-12)
    # centred on the time of the peak force: the force-weighted mean time is t_i
    tk = np.arange(f.shape[0]) / fs
    assert_allclose((f * tk[:, None]).sum(axis=0) / f.sum(axis=0), t, atol=0.5 / fs)
    imp = PulseSource(Collisions(t, np.arange(10), J), 10, fs, 0.0, int(0.12 * fs))
    g = imp.block(0, int(0.12 * fs))
    assert_allclose(g.sum(axis=0) / fs, J, rtol=1e-12)
    assert np.all(np.count_nonzero(g, axis=0) == 1)
    assert_allclose(np.argmax(g, axis=0), np.floor(t * fs + 0.5))


def test_nearest_bin_wraps():
    bins = np.arange(72) * 5.0 + 2.5
    assert_allclose(
        nearest_bin(np.array([0.1, 359.9, 2.4, 7.6, -2.0, 722.5]), bins), [0, 71, 0, 1, 71, 0]
    )


def test_default_max_contact():
    assert_allclose(default_max_contact_s(np.array([1.0, 2.0, 3.0, 100.0])), 4.0 * 2.5)
    assert default_max_contact_s(np.array([])) == np.inf
