"""The LAMMPS input writer (millacoustic.engines.lammps.writer): the text, without LAMMPS."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from millacoustic.config import load_config
from millacoustic.dem.scene import build
from millacoustic.engines.lammps import schedule
from millacoustic.engines.lammps.writer import _wall_material, data_text, input_text
from millacoustic.errors import ConfigError

PAPER = "configs/hosseini2011.yaml"
SET3D = ["simulation.dimensions=3", "simulation.dt_s=1e-4"]
HERTZ = [
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=12e9",
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.5",
    "contact.wall_youngs_modulus_pa=200e9",
    "contact.wall_poisson_ratio=0.29",
    "simulation.dt_s=auto",
]


def _setup(extra=()):
    keys = {e.split("=", 1)[0] for e in extra}  # extra items replace SET3D's (one --set a key)
    cfg = load_config(PAPER, [*(s for s in SET3D if s.split("=", 1)[0] not in keys), *extra])
    return cfg, build(cfg, np.random.default_rng(0))


def test_linear_input_has_the_paper_contacts_and_turning_walls():
    cfg, st = _setup()
    txt = input_text(st, cfg)
    e = math.exp(-math.pi * 0.3 / math.sqrt(1 - 0.09))  # zeta_n = 0.3
    m = re.search(
        r"^pair_coeff \* \* hooke (\S+) (\S+) damping coeff_restitution "
        r"tangential linear_history (\S+) (\S+) (\S+) limit_damping$",
        txt,
        re.M,
    )
    assert m, txt
    k_n, e_l, k_t, x_gt, mu = map(float, m.groups())
    assert (k_n, k_t, mu) == (1e4, 2e4, 0.5)
    assert_allclose(e_l, e, rtol=1e-9)
    assert_allclose(x_gt, 0.4 / 0.3 * math.sqrt(2.0), rtol=1e-9)  # c_t / c_n
    assert "timestep 0.0001\n" in txt
    assert re.search(r"^variable phi equal 2\.5132741\d*\*time$", txt, re.M)  # 24 rpm
    assert "region shell cylinder z 0 0 0.762 0 0.3048 side in open 1 open 2" in txt
    assert "region ends cylinder z 0 0 0.762 0 0.3048 side in open 3" in txt
    # twelve bars, one wall fix each, turning with the mill from their offsets
    assert len(re.findall(r"^fix l\d+ all wall/gran/region granular hooke", txt, re.M)) == 12
    assert re.search(r"^variable ph3 equal 1\.5707963\d*\+2\.5132741\d*\*time$", txt, re.M)
    assert "region l0 block -0.006 0.006 -0.774 -0.712" in txt  # foot below, top at h
    assert "fix grav all gravity 9.81 vector 0 -1 0" in txt
    assert "variable torque equal c_tq[1]+c_tq[2]+" in txt


def test_hertz_input_gives_millac_moduli_for_pairs_and_walls():
    cfg, st = _setup(HERTZ)
    txt = input_text(st, cfg)
    pair = re.search(r"^pair_coeff \* \* hertz/material (\S+) (\S+) (\S+) ", txt, re.M)
    assert pair and float(pair.group(1)) == 12e9 and float(pair.group(3)) == 0.3
    wall = re.search(
        r"^fix shell all wall/gran/region granular hertz/material (\S+) (\S+) (\S+)", txt, re.M
    )
    youngs, nu = float(wall.group(1)), float(wall.group(3))
    e_star, g_star = st.scene.coeffs_wall[:2]
    # what LAMMPS computes for a wall from (E, nu) is millac's mixed ball-steel E*, G*
    assert_allclose(youngs / (2 * (1 - nu**2)), e_star, rtol=1e-9)
    assert_allclose(youngs / (4 * (2 - nu) * (1 + nu)), g_star, rtol=1e-9)
    assert _wall_material(e_star, g_star) == pytest.approx((youngs, nu), rel=1e-9)


def test_data_file_has_every_ball_with_its_mass():
    cfg, st = _setup()
    lines = data_text(st).splitlines()
    assert f"{st.scene.n} atoms" in lines
    start = lines.index("Atoms # sphere") + 2
    rows = np.array([list(map(float, ln.split())) for ln in lines[start : start + st.scene.n]])
    assert rows.shape == (st.scene.n, 7)
    mass = rows[:, 3] * math.pi / 6 * rows[:, 2] ** 3
    assert_allclose(mass, st.scene.mass, rtol=1e-10)
    assert_allclose(rows[:, 4:7], st.pos, atol=1e-11)


def test_schedule_has_millac_steps():
    cfg, st = _setup(["simulation.settle_s=0.5", "simulation.duration_s=0.1"])
    g_settle, steps = schedule(cfg, st)
    assert abs(g_settle - 5000) <= 1
    assert steps.shape == (256,)  # 0.1 s at 2560 Hz
    assert abs(g_settle + steps.sum() - 6000) <= 1
    assert set(np.unique(steps)) <= {3, 4}  # 2560 Hz at dt = 1e-4 s: 3.9 steps a sample


@pytest.mark.parametrize(
    "extra, match",
    [
        (["simulation.dimensions=2"], "simulation.dimensions = 3"),
        (["mill.lifters.angle_deg=75", "simulation.dimensions=3"], "radial lifters only"),
    ],
)
def test_unsupported_scenes_are_refused(extra, match):
    cfg = load_config(PAPER, ["simulation.dt_s=1e-4", *extra])
    st = build(cfg, np.random.default_rng(0))
    with pytest.raises(ConfigError, match=match):
        input_text(st, cfg)


def test_round_bars_are_turning_cylinders_touching_the_shell():
    cfg, st = _setup(["mill.lifters.profile=round"])
    txt = input_text(st, cfg)
    assert len(re.findall(r"^region l\d+ cylinder z 0 ", txt, re.M)) == 12
    # diameter 0.05 m, its centre 0.025 m inside the shell of radius 0.762 m
    assert "region l0 cylinder z 0 -0.737 0.025 -0.03048 0.33528 side out" in txt
    assert "block" not in txt


@pytest.mark.parametrize(
    "extra",
    [
        ["mill.lifters.profile=trapezoid", "mill.lifters.angle_deg=70"],
        ["mill.lifters.top_radius_m=0.004"],
    ],
)
def test_trapezoids_and_rounded_tops_are_refused_for_lammps(extra):
    cfg, st = _setup(extra)
    with pytest.raises(ConfigError, match="mill.lifters.profile = .*rectangular or round"):
        input_text(st, cfg)
