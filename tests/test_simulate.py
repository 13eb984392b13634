"""The simulate stage: sim.h5 layout, conventions, bad input, interruption, the paper mill."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from numpy.testing import assert_allclose

from millacoustic import schema
from millacoustic.cli import main
from millacoustic.config import load_config
from millacoustic.dem.engine import Engine
from millacoustic.dem.stage import run, run_in_memory, simulate
from millacoustic.errors import ConfigError, OutputExistsError, SimulationError

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
TINY = [
    "charge.count=40",
    "simulation.settle_s=0.2",
    "simulation.duration_s=0.3",
    "output.snapshot_rate_hz=10",
]


def cfg_with(*overrides):
    return load_config(CONFIG, list(overrides))


def test_sim_h5_has_the_contract_and_validates(tmp_path):
    out = tmp_path / "sim.h5"
    cfg = cfg_with(*TINY)
    summary = simulate(cfg, out, progress=False)
    meta = schema.read_sim_meta(out, required=schema.SIM_ALL)
    assert meta.complete
    assert meta.sample_rate_hz == 2560.0 and meta.t0_s == 0.2
    assert meta.n_samples == round(0.3 * 2560)
    assert_allclose(meta.bin_deg, (np.arange(72) + 0.5) * 5.0)
    assert_allclose(meta.mic_theta_deg, [7.5])
    with h5py.File(out) as f:
        a = f.attrs
        assert a["stage"] == "simulate" and a["dimensions"] == 2 and a["lifter_count"] == 12
        assert a["n_steps"] == summary["n_steps"] > 0 and a["wall_time_s"] > 0
        assert_allclose(a["dt_s"], summary["dt_s"])
        assert_allclose(a["critical_speed_rpm"], 42.3 / math.sqrt(1.524 - 0.0506), rtol=1e-3)
        assert_allclose(a["fraction_critical"], 24 / a["critical_speed_rpm"])
        assert a["slice_scale"] == 1.0 and "config" in a  # a count scene is not scaled
        n_ev = f["events/t_s"].shape[0]
        for k in (
            "theta_deg",
            "impulse_n_s",
            "peak_force_n",
            "duration_s",
            "normal_speed_m_s",
            "kind",
            "ball",
        ):
            assert f[f"events/{k}"].shape == (n_ev,)
        assert n_ev > 0 and set(np.unique(f["events/kind"][:])) <= {1, 2}
        assert f["events/ball"].dtype == np.int32
        assert f["mill/power_w"].shape == f["mill/power_arm_w"].shape == (meta.n_samples,)
        assert f["snapshots/position_m"].shape == (3, 40, 2)
        assert f["shell/load"].dtype == np.float32 and f["shell/load"].attrs["unit"] == "N"
        t_ev = f["events/t_s"][:]
        assert t_ev.min() >= 0.2 and t_ev.max() <= 0.5 + 1e-9


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "sim.h5"
    out.write_bytes(b"old")
    with pytest.raises(OutputExistsError, match="--force"):
        simulate(cfg_with(*TINY), out, progress=False)
    assert out.read_bytes() == b"old"
    simulate(cfg_with(*TINY), out, progress=False, force=True)
    assert schema.read_sim_meta(out).complete


def test_interrupted_run_leaves_a_readable_incomplete_file(tmp_path, monkeypatch):
    calls = {"n": 0}
    orig = Engine.record

    def record(self, rows, n_rows, exact=None):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return orig(self, rows, n_rows, exact)

    monkeypatch.setattr(Engine, "record", record)
    out = tmp_path / "sim.h5"
    with pytest.raises(KeyboardInterrupt):
        simulate(cfg_with(*TINY), out, progress=False)
    assert not out.exists()  # never a partial file under the output's name
    part = tmp_path / "sim.partial.h5"
    meta = schema.read_sim_meta(part)
    assert not meta.complete
    assert meta.n_samples == 2 * 256  # two chunks of 2560 / 10 Hz samples made it
    with h5py.File(part) as f:
        assert f.attrs["n_steps"] > 0 and f.attrs["wall_time_s"] > 0
        assert f["mill/power_w"].shape[0] == meta.n_samples
        assert f["shell/orders_n"].shape[0] == meta.n_samples  # the exact load keeps step
    assert schema.read_sim_exact(part, meta) is not None
    assert not list(tmp_path.glob(".*part"))


def test_trajectories_add_velocities(tmp_path):
    out = tmp_path / "sim.h5"
    simulate(cfg_with(*TINY), out, progress=False, trajectories=True)
    with h5py.File(out) as f:
        assert f["snapshots/velocity_m_s"].shape == (3, 40, 2)
        assert f["snapshots/angular_velocity_rad_s"].shape == (3, 40, 3)


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["charge.positions_m=[[0.3, -0.5], [0.32, -0.5]]"], r"positions_m\[0\] and \[1\] overlap"),
        (["charge.positions_m=[[0, -0.75]]"], r"positions_m\[0\] .* outside the drum"),
        (["charge.positions_m=[[0.0, -0.70]]"], r"positions_m\[0\] .* overlaps a lifter"),
        (["charge.count=5000"], "do not fit"),
        (["mill.lifters.height_m=0.8"], "leaves no room for a ball"),
        (["contact.normal_stiffness_n_m=-5"], "normal_stiffness_n_m = -5.0 is out of range"),
    ],
)
def test_bad_input_is_refused_with_a_clear_message(overrides, match):
    with pytest.raises(ConfigError, match=match):
        run_in_memory(cfg_with(*TINY[1:], *overrides))


def test_unstable_dt_is_refused():
    with pytest.raises(Exception, match="explicit limit is"):
        run_in_memory(cfg_with("simulation.dt_s=0.01", *TINY))


def test_blow_up_names_the_step_and_the_ball():
    cfg = cfg_with(
        "charge.positions_m=[[0.3, -0.3], [-0.3, 0.0]]",
        "charge.velocities_m_s=[[0, 0], [-300, 0]]",
        "simulation.settle_s=0",
        "simulation.duration_s=0.1",
    )
    with pytest.raises(SimulationError, match=r"step \d+ .*ball 1"):
        run_in_memory(cfg)


def test_load_field_follows_the_mill_frame_convention():
    # one frictionless ball resting at the bottom (lab angle 0) of a smooth shell: its
    # load sits at mill-frame theta = (0 - omega t) mod 360 and sums to m g slice_scale
    r = 0.0253
    cfg = cfg_with(
        f"charge.positions_m=[[0.0, {-(0.762 - r) + 1e-6}]]",
        "contact.friction=0",
        "mill.lifters.count=0",
        "simulation.settle_s=0.5",
        "simulation.duration_s=2.0",
        "output.snapshot_rate_hz=0",
    )
    s, a = run_in_memory(cfg)
    load = a["load"]
    fs, t0, omega = s["load_rate_hz"], 0.5, 24 * 2 * math.pi / 60
    t_mid = t0 + (np.arange(load.shape[0]) + 0.5) / fs
    expect = np.degrees(-omega * t_mid) % 360
    got = (np.argmax(load, axis=1) + 0.5) * 5.0
    diff = (got - expect + 180) % 360 - 180
    assert np.all(np.abs(diff) <= 5.0)
    m = 490 * 4 / 3 * math.pi * r**3
    assert_allclose(load.sum(axis=1), m * 9.81 * s["slice_scale"], rtol=1e-3)


def test_torque_balance_identity():
    # d L / dt = contact torque - torque arm: the mean difference of the two power
    # estimates is the change of the charge's angular momentum over the window
    cfg = cfg_with(
        "simulation.settle_s=0.5", "simulation.duration_s=0.5", "output.snapshot_rate_hz=2"
    )
    s, a = run_in_memory(cfg, trajectories=True)
    eng = run.last_engine
    m, inertia = eng.scene.mass, eng.inertia

    def ang_mom(x, v, w):
        return np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])) + np.sum(inertia * w[:, 2])

    dL = ang_mom(eng.pos, eng.vel, eng.angvel) - ang_mom(
        a["snap_pos"][0], a["snap_vel"][0], a["snap_angvel"][0]
    )
    omega = eng.scene.omega
    diff = np.mean(a["power"] - a["power_arm"]) / omega
    assert_allclose(
        diff, s["slice_scale"] * dL / 0.5, rtol=0.01, atol=1e-3 * np.mean(a["power"]) / omega
    )


# The 2D paper mill's power: tests/test_paper_mill_ci.py (within 10 % of its documented
# long-run value, where a 150-600 W band stood here).


@pytest.mark.slow  # CI runs the auto-dt twin, tests/test_paper_mill_ci.py
def test_paper_mill_3d_short_at_the_benchmark_dt():
    # dt = 1e-4 s (stable, 0.7 % restitution error) keeps this in CI: 3 s settling + 2 s
    cfg = cfg_with(
        "simulation.dimensions=3",
        "simulation.dt_s=0.0001",
        "simulation.settle_s=3",
        "simulation.duration_s=2",
        "output.snapshot_rate_hz=1",
    )
    s, _ = run_in_memory(cfg)
    pos = run.last_engine.pos
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) < 0.762)
    assert np.all((pos[:, 2] > 0) & (pos[:, 2] < 0.3048))
    assert_allclose(s["mean_power_w"], s["mean_power_arm_w"], rtol=0.01)
    assert 340 < s["mean_power_w"] < 540


@pytest.mark.slow
def test_paper_mill_3d_power_in_the_empirical_band():
    cfg = cfg_with(
        "simulation.dimensions=3",
        "simulation.settle_s=4",
        "simulation.duration_s=4",
        "output.snapshot_rate_hz=1",
    )
    s, _ = run_in_memory(cfg)
    assert s["balls"] == 1475
    pos = run.last_engine.pos
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) < 0.762)
    assert np.all((pos[:, 2] > 0) & (pos[:, 2] < 0.3048))
    assert_allclose(s["mean_power_w"], s["mean_power_arm_w"], rtol=0.01)
    assert 340 < s["mean_power_w"] < 540


def test_cli_simulate(tmp_path):
    out = tmp_path / "sim.h5"
    sets = [x for o in TINY for x in ("--set", o)]
    res = CliRunner().invoke(main, ["simulate", str(CONFIG), "-o", str(out), *sets])
    assert res.exit_code == 0, res.output
    assert "particle_steps_per_s" in res.output
    res = CliRunner().invoke(main, ["simulate", str(CONFIG), "-o", str(out), *sets])
    assert res.exit_code != 0 and "--force" in res.output
    res = CliRunner().invoke(
        main, ["simulate", str(CONFIG), "-o", str(out), "--force", "--set", "charge.count=5000"]
    )
    assert res.exit_code != 0 and len(res.output.strip().splitlines()) == 1


def test_a_dropped_ball_makes_one_shell_event_with_the_right_impulse():
    from millacoustic.dem.analytic import contact_time, restitution

    r, R, g = 0.0253, 0.762, 9.81
    y0 = -0.5
    h = (R - r) + y0  # fall height to first touch
    cfg = cfg_with(
        f"charge.positions_m=[[0.0, {y0}]]",
        "mill.lifters.count=0",
        "simulation.settle_s=0",
        "simulation.duration_s=0.3",
        "output.snapshot_rate_hz=0",
    )
    s, a = run_in_memory(cfg)
    ev = a["events"]
    assert ev["kind"][0] == 1 and ev["ball"][0] == 0
    v = math.sqrt(2 * g * h)
    assert_allclose(ev["normal_speed_m_s"][0], v, rtol=2e-3)
    m = 490 * 4 / 3 * math.pi * r**3
    w0 = math.sqrt(1e4 / m)
    t_c = contact_time(0.3, w0, True)
    impulse = m * v * (1 + restitution(0.3, True)) + m * g * t_c
    assert_allclose(ev["impulse_n_s"][0], impulse * s["slice_scale"], rtol=0.01)
    omega = 24 * 2 * math.pi / 60
    theta = math.degrees(-omega * ev["t_s"][0]) % 360
    assert abs((ev["theta_deg"][0] - theta + 180) % 360 - 180) < 0.5
    t_touch = math.sqrt(2 * h / g)
    assert t_touch < ev["t_s"][0] < t_touch + t_c
    assert t_c <= ev["duration_s"][0] <= 1.05 * math.pi / (w0 * math.sqrt(1 - 0.09))


def test_near_critical_charge_stays_stable():
    # 95 % of critical: the charge cataracts onto the far shell; nothing leaves the drum,
    # nothing blows up, and the two power estimates still agree
    cfg = cfg_with(
        "mill.speed_fraction_critical=0.95",
        "simulation.settle_s=3",
        "simulation.duration_s=2",
        "output.snapshot_rate_hz=1",
    )
    s, _ = run_in_memory(cfg)
    pos = run.last_engine.pos
    assert np.all(np.isfinite(pos))
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) < 0.762)
    assert_allclose(s["mean_power_w"], s["mean_power_arm_w"], rtol=0.02)
    assert 150 < s["mean_power_w"] < 600


def test_super_critical_charge_centrifuges_and_draws_no_power():
    # twice the critical speed: the whole charge is held against the shell as an annulus
    # turning with it; its centre of mass is on the axis, so it draws (almost) no power
    cfg = cfg_with(
        "mill.speed_fraction_critical=2.0",
        "simulation.settle_s=5",
        "simulation.duration_s=2",
        "output.snapshot_rate_hz=1",
    )
    s, _ = run_in_memory(cfg)
    pos = run.last_engine.pos
    r = np.hypot(pos[:, 0], pos[:, 1])
    assert r.max() < 0.762
    assert r.min() > 0.5  # an annulus: no ball tumbling in the middle
    # the tumbling charge draws ~300 W; the centrifuged one a few tens of W at most, of
    # either sign (balls settling in the lifter pockets; the exact value follows the
    # chaotic settling, -9 to -37 W under last-digit changes of the arithmetic)
    assert abs(s["mean_power_w"]) < 0.2 * 300.0
