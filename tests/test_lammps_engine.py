"""``millac simulate --engine lammps``: the same sim.h5 as millac's own run, and the same
physics on the reference scene. Skipped where the lammps package is not installed."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from dem_helpers import PAPER_CONTACT

from millacoustic.cli import main
from millacoustic.config import load_config
from millacoustic.dem.stage import run_in_memory
from millacoustic.engines.lammps import available, run_lammps
from millacoustic.schema import read_sim_events, read_sim_meta

pytestmark = pytest.mark.skipif(
    not available(), reason="LAMMPS is not installed: pip install 'millacoustic[lammps]'"
)

SMALL = {
    "mill": {
        "diameter_m": 0.6,
        "length_m": 0.1,
        "speed_rpm": 40,
        "lifters": {"count": 8, "height_m": 0.04, "thickness_m": 0.012, "angle_deg": 90},
    },
    "charge": {"count": 40, "ball_diameter_m": 0.0506, "ball_density_kg_m3": 490},
    "contact": PAPER_CONTACT,
    "simulation": {"dimensions": 3, "duration_s": 0.3, "settle_s": 0.5, "dt_s": 1e-4},
    "output": {"snapshot_rate_hz": 20},
}


def test_lammps_writes_a_sim_file_that_synth_reads(tmp_path):
    cfg = tmp_path / "small.yaml"
    cfg.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "sim.h5"
    res = CliRunner().invoke(
        main, ["simulate", str(cfg), "-o", str(out), "--engine", "lammps", "--no-progress"]
    )
    assert res.exit_code == 0, res.output
    meta = read_sim_meta(out)
    assert meta.lifter_count == 8 and meta.mill_speed_rpm == 40
    ev = read_sim_events(out)
    assert ev.fields["t_s"].shape == (0,)
    import h5py

    with h5py.File(out) as f:
        load = f["shell/load"][...]
        assert load.shape == (768, 72) and f.attrs["engine"] == "lammps"
        assert f["snapshots/position_m"].shape[1:] == (40, 3)
        p, pa = f["mill/power_w"][...].mean(), f["mill/power_arm_w"][...].mean()
    # the balls press on the lower shell, outwards; the two power estimates agree
    assert load.sum(axis=1).mean() > 0.5 * 40 * 0.0332 * 9.81
    assert abs(p - pa) < 0.25 * abs(pa)
    # it has no collision events: the pulse models are refused (they wrote a silent signal
    # and exited 0), the load field is heard
    from io_helpers import decay_bank

    bank = decay_bank(tmp_path / "bank.h5", 8000.0, band_hz=(10.0, 3000.0))
    for pulse in ("hertz", "impulse"):
        sig = tmp_path / f"sig_{pulse}.h5"
        res = CliRunner().invoke(
            main, ["synth", str(out), str(bank), "-o", str(sig), "--pulse", pulse]
        )
        assert res.exit_code != 0 and not sig.exists()
        assert "engine = lammps" in res.output and "use --pulse load" in res.output
    sig = tmp_path / "sig_load.h5"
    res = CliRunner().invoke(main, ["synth", str(out), str(bank), "-o", str(sig)])
    assert res.exit_code == 0, res.output
    with h5py.File(sig) as f:
        assert np.abs(f["signal/pressure_pa"][...]).max() > 0


def test_mpi_without_lammps_engine_is_refused(tmp_path):
    cfg = tmp_path / "small.yaml"
    cfg.write_text(yaml.safe_dump(SMALL))
    res = CliRunner().invoke(
        main, ["simulate", str(cfg), "-o", str(tmp_path / "x.h5"), "--mpi", "2"]
    )
    assert res.exit_code != 0 and "--mpi needs --engine lammps" in res.output


def _com_deg(pos):
    c = pos.mean(axis=1)[:, :2]
    return float(np.degrees(np.arctan2(c[:, 0], -c[:, 1])).mean())


@pytest.mark.slow
def test_reference_scene_same_power_and_charge_in_both_engines():
    # the 3D paper mill (1475 balls, 12 lifters, dt = 1e-4 s), 2 s settling + 3 s
    cfg = load_config(
        "configs/hosseini2011.yaml",
        [
            "simulation.dimensions=3",
            "simulation.dt_s=1e-4",
            "simulation.settle_s=2",
            "simulation.duration_s=3",
        ],
    )
    s, arr = run_in_memory(cfg)
    lmp = run_lammps(cfg)
    om = cfg.omega_rad_s
    p_m, p_l = s["mean_power_arm_w"], float(np.mean(lmp["arm"]) * om)
    assert abs(p_l / p_m - 1) < 0.03, (p_m, p_l)
    assert abs(_com_deg(lmp["snap_pos"]) - _com_deg(arr["snap_pos"])) < 3.0


def test_round_bar_holds_a_ball_at_its_static_overlap_in_lammps(tmp_path):
    """A ball laid on top of the round bar at the bottom of a still mill settles there with
    the static overlap m g / k_n in LAMMPS (the bar is a cylinder of diameter height_m
    touching the shell); without the bar it would fall 40 mm onto the shell."""
    d = yaml.safe_load(yaml.safe_dump(SMALL))
    d["mill"]["speed_rpm"] = 0.0
    d["mill"]["lifters"]["profile"] = "round"
    r, h, R = 0.0253, 0.04, 0.3
    m = 490 * 4 / 3 * np.pi * r**3
    delta = m * 9.81 / 1e4
    d["charge"] = {
        "positions_m": [[0.0, -R + h + r + 1e-6, 0.05]],  # just clear of the bar
        "ball_diameter_m": 2 * r,
        "ball_density_kg_m3": 490,
    }
    d["simulation"].update({"settle_s": 0.1, "duration_s": 0.2})
    cfg = tmp_path / "round.yaml"
    cfg.write_text(yaml.safe_dump(d))
    lmp = run_lammps(load_config(cfg))
    y = lmp["snap_pos"][:, 0, 1]
    np.testing.assert_allclose(y, -R + h + r - delta, atol=2e-6)
    np.testing.assert_allclose(lmp["snap_pos"][:, 0, 0], 0.0, atol=1e-9)
