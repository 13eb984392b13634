"""The paper's mill, short enough for CI: full 3D at the automatic time step, and 2D power
against its documented long-run value (docs/dem.md, "Measured")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from millacoustic.config import load_config
from millacoustic.dem.stage import run, run_in_memory

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
#: long-run mean power, docs/dem.md: 3D 5 s settling + 30 s (358.6 W); 2D 5 s + 30 s,
#: seed 0 (294.0 W)
POWER_3D_W = 358.6
POWER_2D_W = 294.0


def _centre_of_mass_angle_deg(eng) -> float:
    """Lab angle of the charge's centre of mass from the bottom, counter-clockwise (the
    mill turns counter-clockwise, so the charge leans to positive angles)."""
    m = eng.scene.mass
    x = np.sum(m * eng.pos[:, 0]) / m.sum()
    y = np.sum(m * eng.pos[:, 1]) / m.sum()
    return float(np.degrees(np.arctan2(x, -y)))


def test_paper_mill_3d_short_at_the_auto_dt():
    # 1.5 s settling + 2 s recorded at dt auto (3.06e-5 s, the default users get): about
    # 50 s of one core. Measured: 360.0 W, centre of mass at 54 degrees.
    cfg = load_config(
        PAPER,
        [
            "simulation.dimensions=3",
            "simulation.settle_s=1.5",
            "simulation.duration_s=2",
            "output.snapshot_rate_hz=0",
        ],
    )
    assert cfg.simulation.dt_s == "auto"
    s, _ = run_in_memory(cfg)
    eng = run.last_engine
    assert s["balls"] == 1475 and s["dt_s"] < 5e-5
    assert np.all(np.hypot(eng.pos[:, 0], eng.pos[:, 1]) < 0.762)
    assert np.all((eng.pos[:, 2] > 0) & (eng.pos[:, 2] < 0.3048))
    # within 10 % of the long-run power (a short window of a chaotic charge; the empirical
    # band of this mill, 340-540 W, is wider)
    assert_allclose(s["mean_power_w"], POWER_3D_W, rtol=0.10)
    assert_allclose(s["mean_power_w"], s["mean_power_arm_w"], rtol=0.02)
    # the charge is lifted on the rising side, as far as its power says: a centre of mass
    # at the bottom (a charge that does not turn) or beyond 90 degrees fails
    assert 40.0 < _centre_of_mass_angle_deg(eng) < 70.0


def test_paper_mill_2d_power_within_10_percent_of_its_documented_value():
    # 3 s settling + 3 s recorded, seed 0: 299.2 W (seeds 1, 2: 297.9, 290.5 W)
    cfg = load_config(
        PAPER, ["simulation.settle_s=3", "simulation.duration_s=3", "output.snapshot_rate_hz=0"]
    )
    s, _ = run_in_memory(cfg)
    assert s["balls"] == 223
    assert_allclose(s["slice_scale"], 6.62, atol=0.01)
    assert_allclose(s["mean_power_w"], POWER_2D_W, rtol=0.10)
    assert_allclose(s["mean_power_w"], s["mean_power_arm_w"], rtol=0.02)
    assert 30.0 < _centre_of_mass_angle_deg(run.last_engine) < 55.0
