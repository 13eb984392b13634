"""Hertz-Mindlin configs through ``millac simulate``: no linear keys needed, the up-front
estimate uses the model's own time step, and the automatic impact speed sees the scene's
initial velocities."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from millacoustic import limits
from millacoustic.cli import main
from millacoustic.config import from_dict
from millacoustic.dem.scene import build, hertz_coefficients, max_impact_speed
from millacoustic.dem.stage import estimate
from millacoustic.dem.timestep import choose_dt, hertz_scales

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
MATERIAL = {"youngs_modulus_pa": 1.2e10, "poisson_ratio": 0.3, "restitution": 0.5}


def _hertz_dict(**sim):
    d = yaml.safe_load(CONFIG.read_text())
    d["contact"] = {"model": "hertz_mindlin", "friction": 0.5, **MATERIAL}
    d["charge"].pop("filling")
    d["charge"]["count"] = 12
    d["simulation"].update({"settle_s": 0.02, "duration_s": 0.03, **sim})
    d["output"]["snapshot_rate_hz"] = 0
    return d


@pytest.mark.parametrize("flags", [[], ["--no-limits"]])
def test_a_hertz_config_with_only_material_keys_simulates(tmp_path, flags):
    cfg_file = tmp_path / "hm.yaml"
    cfg_file.write_text(yaml.safe_dump(_hertz_dict()))
    out = tmp_path / "sim.h5"
    res = CliRunner().invoke(main, ["simulate", str(cfg_file), "-o", str(out), *flags])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        n_steps = int(f.attrs["n_steps"])
        balls = int(f.attrs["balls"]) if "balls" in f.attrs else 12
    cfg = from_dict(_hertz_dict(), source=str(cfg_file))
    est = estimate(cfg)
    est_steps = est.time_s * limits.PARTICLE_STEPS_PER_S / balls
    # the linear springs' step would be 36x longer: 2x is far from that and from exact
    assert 0.5 * n_steps < est_steps < 2.0 * n_steps, (est_steps, n_steps, est.detail)


def _drop(v_y):
    """One ball dropped towards the bottom of a still mill at ``v_y`` m/s (downwards)."""
    d = _hertz_dict(settle_s=0.0)
    d["mill"]["speed_rpm"] = 0.0
    d["mill"]["lifters"]["count"] = 0
    d["charge"].pop("count")
    d["charge"]["positions_m"] = [[0.0, -0.5]]
    d["charge"]["velocities_m_s"] = [[0.0, -v_y]]
    return from_dict(d, source="drop.yaml")


def test_the_auto_impact_speed_includes_the_initial_velocities():
    slow, fast = _drop(0.0), _drop(8.0)
    v_fall = math.sqrt(2 * 9.81 * 1.524)  # falling across the diameter of a still mill
    np.testing.assert_allclose(max_impact_speed(slow), v_fall)
    np.testing.assert_allclose(max_impact_speed(fast), math.sqrt(64.0 + v_fall**2))
    # the drop's time step is no longer than the one of an 8 m/s impact
    setup = build(fast, np.random.default_rng(0))
    pair, wall = hertz_coefficients(fast)
    r, m = float(setup.scene.radius[0]), float(setup.scene.mass[0])
    dt_8 = choose_dt(hertz_scales(pair, wall, m, r, 8.0, 0.5), "auto", fast.simulation.dt_fraction)
    assert setup.scene.dt <= dt_8
    assert setup.scene.dt < build(slow, np.random.default_rng(0)).scene.dt


def test_a_head_on_pair_gets_the_closing_speed():
    d = _hertz_dict(settle_s=0.0)
    d["mill"]["speed_rpm"] = 0.0
    d["mill"]["lifters"]["count"] = 0
    d["charge"].pop("count")
    d["charge"]["positions_m"] = [[-0.2, -0.3], [0.2, -0.3]]
    d["charge"]["velocities_m_s"] = [[5.0, 0.0], [-5.0, 0.0]]
    cfg = from_dict(d, source="pair.yaml")
    assert max_impact_speed(cfg) >= 10.0
