"""The lifter's profile in the sound: round bars release their balls early, onto the charge,
and keep the lifter order (12) in the shell force's acoustic power; tall square bars throw
them onto the bare shell half a lifter period away from the toe's own swing, which
cancels order 12 and adds order 24 (issue 26; benchmarks/bench_lifters.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from millacoustic.analysis.lifter_orders import order_shares
from millacoustic.config import load_config
from millacoustic.dem.stage import run_in_memory

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
PROFILE = {
    "square": ["mill.lifters.thickness_m=0.05"],
    "round": ["mill.lifters.profile=round"],
}


def _shares(profile: str, seed: int) -> dict:
    cfg = load_config(
        CONFIG,
        [
            *PROFILE[profile],
            "simulation.settle_s=1.0",
            "simulation.duration_s=6.0",
            f"simulation.seed={seed}",
            "output.snapshot_rate_hz=0",
        ],
    )
    s, a = run_in_memory(cfg, threads=1)
    force = a["load"].sum(axis=1)  # radial force on the shell and the lifters
    return order_shares(force, float(s["load_rate_hz"]), cfg.omega_rad_s / (2 * np.pi))["share"]


def test_order_shares_of_a_known_envelope():
    """A noise carrier whose power swings 12 times a turn puts its envelope power at
    order 12, none at 24."""
    rng = np.random.default_rng(3)
    fs, f_mill, dur = 2560.0, 0.4, 10.0
    t = np.arange(int(fs * dur)) / fs
    x = rng.standard_normal(t.size) * np.sqrt(1.0 + 0.9 * np.cos(2 * np.pi * 12 * f_mill * t))
    sh = order_shares(x, fs, f_mill)["share"]
    assert sh[12] > 0.5 and sh[24] < 0.05 and sh[36] < 0.05


@pytest.mark.slow
def test_round_bars_keep_more_of_order_12_than_square_bars():
    """2D paper mill at 24 rpm, 50 mm round bars against 50 x 50 mm square bars, two seeds
    each: every round-bar run has a larger order-12 share than every square-bar run, and
    the square bars' order 24 outweighs their order 12."""
    sq = [_shares("square", seed) for seed in (0, 1)]
    rd = [_shares("round", seed) for seed in (0, 1)]
    assert min(r[12] for r in rd) > max(s[12] for s in sq), (rd, sq)
    assert np.mean([s[24] for s in sq]) > np.mean([s[12] for s in sq]), sq
