"""The DEM's exact-angle recording: orders at exact angles, the lifter channel, and the
split of each wall contact into its collision and the sustained contact that follows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from dem_probe import scene as probe_scene
from numpy.testing import assert_allclose

from millacoustic import schema
from millacoustic.config import load_config
from millacoustic.dem import step as K
from millacoustic.dem.engine import Engine
from millacoustic.dem.stage import run_in_memory, simulate

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
R_BALL, RHO = 0.02, 490.0
M_BALL = RHO * 4.0 / 3.0 * math.pi * R_BALL**3


def scene(*, lifters=(0, 0.05, 0.012, 90.0, 0.0), gravity=(0.0, 0.0, 0.0), orders=8, mu=0.0):
    return probe_scene(
        dt=2e-5,
        mu=mu,
        gravity=gravity,
        R=0.5,
        lifters=lifters,
        radius=R_BALL,
        mass=M_BALL,
        shell_orders=orders,
    )


def record_each_step(eng: Engine, n_steps: int) -> tuple[dict, np.ndarray]:
    """Advance ``n_steps``, each step its own row: the exact channels and the binned load."""
    ex: dict = {}
    load, _, _, cnt = eng.record(np.arange(n_steps), n_steps, ex)
    assert np.all(cnt == 1)
    return ex, load


def test_a_single_lifter_hit_goes_to_the_lifter_channel_with_its_impulse():
    # one radial lifter at the bottom (theta = 0); the ball flies at its leading face
    # (+theta side, face at x = +6 mm), clear of the shell, no gravity, no friction
    sc = scene(lifters=(1, 0.05, 0.012, 90.0, 0.0))
    y = -0.475  # 25 mm above the shell, 5 mm gap under the ball, within the bar's height
    eng = Engine(sc, np.array([[0.006 + R_BALL + 0.002, y]]), np.array([[-0.5, 0.0]]))
    ex, load = record_each_step(eng, 4000)
    f, i = eng.take_events()
    assert f.shape[0] == 1 and i[0, 1] == 2  # one event, a lifter event
    J = f[0, K.EV_IMPULSE]
    dt = sc.dt
    lift = ex["lifters"]  # (n, phase, lifter, channel)
    face = lift[:, :, 0, K.LF_FACE].sum() * dt
    assert_allclose(face, J, rtol=1e-12)  # the face-normal force carries the whole impulse
    assert abs(lift[:, :, 0, K.LF_RADIAL].sum() * dt) < 1e-9 * J
    assert_allclose(lift[:, :, 0, K.LF_MOMENT].sum() * dt, (y + 0.5) * J, rtol=1e-9)
    # nothing on the shell channel; the event's collision is the whole event
    assert np.abs(ex["orders"]).max() == 0.0
    assert_allclose(f[0, K.EV_C_IMP], J, rtol=1e-12)
    assert_allclose(f[0, K.EV_C_JF], J, rtol=1e-12)
    assert f[0, K.EV_LIFTER] == 0
    # the ball rebounds: it left the lifter at e * 0.5 m/s
    assert eng.vel[0, 0] > 0.1


def test_a_ball_coming_to_rest_has_one_collision_then_only_slow_load():
    # a ball landing slowly on the shell at the bottom stays in contact: one collision
    # (approach, rebound) and then the sustained contact, which carries the weight
    g = 9.81
    sc = scene(gravity=(0.0, -g, 0.0))
    y0 = -(0.5 - R_BALL) + 1e-6
    eng = Engine(sc, np.array([[0.0, y0]]), np.array([[0.0, -0.03]]))
    n = 15000  # 0.3 s
    ex, load = record_each_step(eng, n)
    assert eng.take_events()[0].shape[0] == 0  # still in contact: no finished event
    coll = ex["orders"][:, 0, 0, 0]  # radial force, collision phase, order 0
    sust = ex["orders"][:, 1, 0, 0]
    on = np.flatnonzero(coll)
    assert on.size > 10 and np.all(np.diff(on) == 1)  # one contiguous collision
    assert np.all(sust[: on[-1] + 1] == 0)  # nothing sustained before it ends
    assert np.all(coll[on[-1] + 1 :] == 0)  # only slow load after it
    assert on[-1] * sc.dt < 2 * math.pi / math.sqrt(1e4 / M_BALL)  # within one period
    assert_allclose(sust[-1000:].mean(), M_BALL * g, rtol=1e-3)  # the weight, at rest
    # the binned load is the sum of both phases
    assert_allclose(load.sum(axis=1), coll + sust, rtol=1e-12, atol=1e-15)
    # lift the ball off: the event is written with its collision part
    eng.vel[0, 1] = 1.0
    eng.step(200)
    f, _ = eng.take_events()
    assert f.shape[0] == 1
    J, Jc = f[0, K.EV_IMPULSE], f[0, K.EV_C_IMP]
    assert_allclose(Jc, coll.sum() * sc.dt, rtol=1e-9)
    assert 0 < Jc < 0.2 * J  # the sustained contact carries most of this event's impulse
    assert f[0, K.EV_PHASE] == K.PH_SUSTAINED


def test_orders_are_the_sums_over_contacts_at_their_exact_angles():
    # a rotating 2D charge: C_n, S_n of the kernel equal sum f cos / sin of the binned
    # load at the bins for n = 0, and match the binned field's low orders closely
    cfg = load_config(
        CONFIG,
        [
            "charge.count=40",
            "mill.lifters.count=0",
            "simulation.settle_s=0.3",
            "simulation.duration_s=0.2",
            "output.snapshot_rate_hz=0",
            "output.shell_bins=720",
            "output.shell_orders=4",
        ],
    )
    _, a = run_in_memory(cfg)
    o = a["exact"]["shell/orders_n"].astype(np.float64)
    load = a["load"].astype(np.float64)
    th = np.radians((np.arange(720) + 0.5) * 0.5)
    assert o.shape == (load.shape[0], 2, 5)
    assert_allclose(o[:, 0, 0], load.sum(axis=1), rtol=1e-5, atol=1e-3)  # no lifters: all shell
    for n in (1, 2, 4):  # a 0.5 degree bin moves cos(n theta) by at most n 0.0044
        ref = load @ np.cos(n * th)
        assert np.abs(o[:, 0, n] - ref).max() < 0.01 * n * np.abs(load).sum(axis=1).max()
    assert_allclose(
        a["exact"]["shell/orders_sustained_n"][:, 0, 0] <= o[:, 0, 0] + 1e-3, True
    )  # the sustained part is a part


def test_sim_h5_holds_the_exact_datasets(tmp_path):
    out = tmp_path / "sim.h5"
    cfg = load_config(
        CONFIG,
        [
            "charge.count=40",
            "simulation.dimensions=3",
            "simulation.settle_s=0.2",
            "simulation.duration_s=0.1",
            "output.snapshot_rate_hz=0",
        ],
    )
    simulate(cfg, out, progress=False)
    meta = schema.read_sim_meta(out)
    ex = schema.read_sim_exact(out, meta)
    assert ex is not None and ex.n_orders == 36 and ex.has_end and ex.has_collisions
    assert_allclose(ex.lifter_theta_deg, np.arange(12) * 30.0)
    ev = schema.read_sim_collisions(out)
    assert np.all(ev["collision_impulse_n_s"] <= ev["impulse_n_s"] * (1 + 1e-9))
    assert np.all(ev["lifter"][ev["kind"] == 2] >= 0) and np.all(
        ev["lifter"][ev["kind"] != 2] == -1
    )
