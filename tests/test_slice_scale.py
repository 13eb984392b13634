"""2D slice scaling: only a slice of a filled mill is scaled, and the slices' fluctuating
forces combine like independent impacts (power ~ s, not s^2) while the mean scales as s."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_synth_files import make_bank, make_sim

from millacoustic import schema
from millacoustic.config import load_config, slice_scale
from millacoustic.errors import ConfigError
from millacoustic.synthesis.slices import OrderSliceCombiner, SliceCombiner
from millacoustic.synthesis.stage import synth

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
BALL_V = 4.0 / 3.0 * math.pi * 0.0253**3


def test_only_a_filled_mill_is_scaled():
    cfg = load_config(PAPER, [])
    s = slice_scale(cfg, cfg.ball_count, BALL_V)
    assert_allclose(s, 6.62, atol=0.01)  # docs/dem.md
    one = load_config(PAPER, ["charge.filling=null", "charge.count=1"])
    assert slice_scale(one, 1, BALL_V) == 1.0  # one dropped ball is one ball
    pos = load_config(
        PAPER, ["charge.filling=null", "charge.positions_m=[[0.0, -0.5], [0.1, -0.5]]"]
    )
    assert slice_scale(pos, 2, BALL_V) == 1.0
    given = load_config(
        PAPER, ["charge.filling=null", "charge.count=5", "simulation.slice_scale=3"]
    )
    assert slice_scale(given, 5, BALL_V) == 3.0
    with pytest.raises(ConfigError, match="slice_scale"):
        load_config(PAPER, ["simulation.slice_scale=-1"])


def _rotating_load(rng, n, fs, bins, rpm, static, noise):
    """static(lab angle) per bin plus independent noise, (n, n_bins)."""
    t = 5.0 + np.arange(n) / fs
    lab = np.radians(bins[None, :] + 6.0 * rpm * t[:, None])
    return static * (1.0 + np.cos(lab)) + noise * rng.standard_normal((n, bins.size))


def test_combiner_keeps_the_mean_and_scales_the_fluctuation_by_sqrt_s(rng):
    fs, n, rpm, s = 800.0, 16000, 24.0, 16.0  # 20 s: 8 revolutions
    bins = np.arange(12) * 30.0 + 15.0
    slice_load = _rotating_load(rng, n, fs, bins, rpm, static=10.0, noise=1.0)
    stored = s * slice_load  # what simulate writes
    comb = SliceCombiner(stored, bins, fs, 5.0, rpm, s)
    out = comb(stored, 0)
    q_true = s * _rotating_load(rng, n, fs, bins, rpm, static=10.0, noise=0.0)
    # the mean (quasi-static load) is s times the slice's
    assert_allclose(comb.quasi_static(0, n).mean(axis=0), q_true.mean(axis=0), rtol=0.02)
    # the fluctuation is sqrt(s) times the slice's, not s times
    assert_allclose(np.std(out - q_true), math.sqrt(s) * 1.0, rtol=0.05)


def _orders(load, bins, n_max):
    """``[C_0 .. C_N, S_0 .. S_N]`` per row of a binned load (contacts at the bin centres)."""
    a = np.radians(bins)[:, None] * np.arange(n_max + 1)[None, :]
    return np.concatenate([load @ np.cos(a), load @ np.sin(a)], axis=1)


def test_order_combiner_keeps_the_mean_and_scales_the_fluctuation_by_sqrt_s(rng):
    # the exact-angle twin of the test above: the same load as circumferential orders
    fs, n, rpm, s, n_max = 800.0, 16000, 24.0, 16.0, 4  # below the 12 bins Nyquist order
    bins = np.arange(12) * 30.0 + 15.0
    rng_noise = np.random.default_rng(7)
    slice_load = _rotating_load(rng_noise, n, fs, bins, rpm, static=10.0, noise=1.0)
    x = _orders(s * slice_load, bins, n_max)
    comb = OrderSliceCombiner(lambda lo, hi: x[lo:hi], n, n_max, fs, 5.0, rpm, s)
    out = comb(x, 0)
    q_true = _orders(s * _rotating_load(rng, n, fs, bins, rpm, 10.0, 0.0), bins, n_max)
    noise = _orders(slice_load, bins, n_max) - q_true / s  # the slice's fluctuation
    assert_allclose(comb.quasi_static(0, n), q_true, atol=0.05 * s)  # the mean: s x slice
    fluct = out - q_true
    keep = np.std(noise, axis=0) > 1e-9  # S_0 is zero
    assert_allclose(
        np.std(fluct, axis=0)[keep], math.sqrt(s) * np.std(noise, axis=0)[keep], rtol=0.05
    )
    assert_allclose(
        OrderSliceCombiner(lambda lo, hi: x[lo:hi], n, n_max, fs, 5.0, rpm, 1.0)(x, 0), x
    )


def _slice_files(path: Path, seed: int, s: float, mutate) -> tuple[Path, Path]:
    """A sim.h5 at ``path`` (:func:`make_sim` of ``seed``, ``mutate``) marked as a 2D slice
    standing for ``s`` slices (root attribute ``slice_scale``), and the bank beside it
    (written once per folder)."""
    sim, _, _ = make_sim(path, np.random.default_rng(seed), mutate=mutate)
    with h5py.File(sim, "a") as f:
        f.attrs["slice_scale"] = s
    bank = path.parent / "bank.h5"
    if not bank.exists():
        make_bank(bank, np.random.default_rng(2))
    return sim, bank


def _power_of_synth(tmp_path, rng, s):
    def mutate(d):
        d["shell/load"] = (s * d["shell/load"]).astype(np.float32)

    sim, bank = _slice_files(tmp_path / f"sim{s:g}.h5", 1, s, mutate)
    out = tmp_path / f"sig{s:g}.h5"
    synth(sim, bank, out, force=True)
    with h5py.File(out) as f:
        assert f.attrs["slice_fluctuation_gain"] == pytest.approx(1 / math.sqrt(s))
    p = schema.read_signal(out).pressure_pa
    return float(np.mean(p.astype(np.float64) ** 2))


def test_acoustic_power_grows_like_the_number_of_slices_not_its_square(tmp_path, rng):
    # the same slice (the same zero-mean fluctuating load) stands for s = 4 and s = 16
    # slices: the power must grow 4x (independent slices), not 16x (identical copies)
    p4 = _power_of_synth(tmp_path, rng, 4.0)
    p16 = _power_of_synth(tmp_path, rng, 16.0)
    assert_allclose(p16 / p4, 4.0, rtol=0.1)
    p1 = _power_of_synth(tmp_path, rng, 1.0)
    assert_allclose(p4 / p1, 4.0, rtol=0.1)


def test_pulse_impulses_are_scaled_like_independent_impacts(tmp_path):
    powers = {}
    for s in (1.0, 9.0):

        def mutate(d, s=s):
            d["events/impulse_n_s"] = s * d["events/impulse_n_s"]

        sim, bank = _slice_files(tmp_path / f"e{s:g}.h5", 3, s, mutate)
        out = tmp_path / f"es{s:g}.h5"
        synth(sim, bank, out, pulse="impulse", force=True)
        p = schema.read_signal(out).pressure_pa.astype(np.float64)
        powers[s] = float(np.mean(p**2))
    assert_allclose(powers[9.0] / powers[1.0], 9.0, rtol=1e-4)  # not 81
