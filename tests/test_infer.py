"""The inverse: the inversion through the bank, toe and shoulder, the library on dask, infer."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from millacoustic import bankmodels, schema
from millacoustic.analysis.charge import smooth_circular, toe_and_shoulder, wrap_deg
from millacoustic.cli import main
from millacoustic.inverse import invert as I
from millacoustic.inverse.library import build_library, parse_range, run_name
from millacoustic.shellmodel import ShellModel
from millacoustic.synthesis.engine import synthesize
from millacoustic.tasks import Task, run_tasks

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
FS = 8000.0


def _bank(damping: float = 0.10) -> schema.BankData:
    """The thin-ring shell's true response, band-limited to 3 kHz, at 8 kHz, 5-degree steps."""
    phi = np.arange(0.0, 360.0, 5.0)
    ir = ShellModel(lowpass_hz=3000.0, damping_ratio=damping).impulse_response(phi, FS, 800)
    return schema.BankData(ir, phi, np.array([20.0, 3000.0]), FS)


def _hand_made(a_deg):
    """A force power distribution: loaded from -40 to 70 degrees, 20-degree cosine edges."""
    a = wrap_deg(np.asarray(a_deg))
    toe, sh, edge = -40.0, 70.0, 20.0
    v = np.ones_like(a)
    v = np.where(a < toe + edge, 0.5 - 0.5 * np.cos(np.pi * np.clip((a - toe) / edge, 0, 1)), v)
    v = np.where(a > sh - edge, 0.5 - 0.5 * np.cos(np.pi * np.clip((sh - a) / edge, 0, 1)), v)
    return v * (1.0 + 0.5 * np.cos(np.radians(a)))


def _invert_hand_made(bank, rng, *, rpm=60.0, duration_s=16.0, mics=(7.5, 97.5, 187.5, 277.5)):
    """White forces with the hand-made power at each lab angle, heard through ``bank`` by
    microphones turning with the shell, inverted back."""
    n, nb = int(duration_s * FS), 72
    bin_deg = (np.arange(nb) + 0.5) * 5.0
    t = np.arange(n) / FS
    lab = (bin_deg[None, :] + rpm * 6.0 * t[:, None]) % 360.0
    load = np.sqrt(_hand_made(lab)) * rng.standard_normal((n, nb)) * 10.0
    p = synthesize(load, bin_deg, FS, bank.ir, bank.phi_deg, FS, list(mics))
    bands = I.octave_bands(bank.band_hz, FS)
    kernels = I.kernel_table(bankmodels.get(bank), bands, speed_rpm=rpm)
    L = int(round(2.5 / (rpm * 6.0) * FS))
    fr, an, rv = [], [], []
    for m, th in enumerate(mics):
        P = I.band_power_frames(p[m], FS, bands, L)
        tf = (np.arange(P.shape[1]) + 0.5) * L / FS
        fr.append(P)
        an.append(th + rpm * 6.0 * tf)
        rv.append(np.floor(tf * rpm / 60.0))
    return I.invert(fr, an, rv, kernels, bands)


def test_inversion_recovers_a_hand_made_force_distribution(rng):
    inv = _invert_hand_made(_bank(0.10), rng)
    truth = 100.0 * _hand_made(inv.lab_deg)  # the force variance per lab bin, N^2
    t_toe, t_sh = toe_and_shoulder(inv.lab_deg, truth)
    toe, sh = toe_and_shoulder(inv.lab_deg, inv.dynamic_n2)
    assert abs(toe - t_toe) <= 2.0 and abs(sh - t_sh) <= 2.0
    # the total power, and the shape where the charge is
    assert inv.dynamic_n2.sum() == pytest.approx(truth.sum(), rel=0.15)
    loaded = truth > 0.5 * truth.max()
    np.testing.assert_allclose(inv.dynamic_n2[loaded], truth[loaded], rtol=0.3)


def test_a_lightly_damped_shell_degrades_with_a_larger_uncertainty(rng):
    well = _invert_hand_made(_bank(0.10), rng, duration_s=4.0)
    light = _invert_hand_made(_bank(0.01), np.random.default_rng(7), duration_s=4.0)

    def rel_sigma(inv):
        return float(np.mean(inv.dynamic_sigma_n2) / np.mean(inv.dynamic_n2))

    assert rel_sigma(light) > 1.5 * rel_sigma(well)
    assert light.resolution_deg > 3 * well.resolution_deg  # the response rings all round


def test_toe_and_shoulder_are_the_10_percent_crossings_of_the_smoothed_profile():
    lab = (np.arange(72) + 0.5) * 5.0
    a = wrap_deg(lab)
    load = np.clip(1.0 - np.abs(a - 20.0) / 120.0, 0.0, None)  # a triangle, -100 to 140
    # the box of 10 degrees ([1/4, 1/2, 1/4] on 5-degree bins) leaves the straight flanks
    # as they are; the peak (bins at 17.5 and 22.5) becomes 1 - 3.75/120
    thr = 0.1 * (1.0 - 3.75 / 120.0)
    toe, sh = toe_and_shoulder(lab, load)
    assert toe == pytest.approx(20.0 - 120.0 * (1.0 - thr), abs=1e-9)
    assert sh == pytest.approx(20.0 + 120.0 * (1.0 - thr), abs=1e-9)
    s = smooth_circular(np.eye(72)[0], 5.0)
    np.testing.assert_allclose(s[[71, 0, 1]], [0.25, 0.5, 0.25])
    assert s.sum() == pytest.approx(1.0)


def test_ranges_parse_as_n_values_inclusive():
    assert parse_range("0.2:0.4:3", "--filling") == pytest.approx([0.2, 0.3, 0.4])
    assert parse_range("0.3", "--filling") == [0.3]
    with pytest.raises(Exception, match="expected A:B:N"):
        parse_range("0.2:0.4", "--filling")


def test_a_killed_task_is_rerun_and_a_failed_one_reported(tmp_path):
    marker = tmp_path / "killed-once"

    def die_once(x):
        if not marker.exists():
            marker.write_text("x")
            os._exit(1)  # the worker process dies, as under the OOM killer
        return 2 * x

    def fail(x):
        raise ValueError(f"bad value {x}")

    res = run_tasks(
        [Task("a", die_once, (3,), {"x": 3}), Task("b", fail, (4,), {"x": 4})],
        workers=2,
        progress=False,
    )
    assert marker.exists()
    assert res[0].ok and res[0].value == 6  # rerun on a fresh worker
    assert not res[1].ok and "bad value 4" in res[1].error and res[1].params == {"x": 4}


@pytest.fixture(scope="module")
def tiny_library(tmp_path_factory):
    """4 states of the paper's mill, 2D, 1.6 s recorded (half a turn at 60 % of critical),
    on a 2-worker LocalCluster (minutes on a loaded 2-core machine: the tests are slow)."""
    d = tmp_path_factory.mktemp("lib")
    bank = d / "bank.h5"
    b = _bank(0.10)
    n = b.phi_deg.size
    q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
    q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
    schema.write_bank(bank, b.ir, b.phi_deg, b.band_hz, FS, quality=q)
    over = ["simulation.duration_s=1.6", "simulation.settle_s=0.5"]
    s = build_library(
        PAPER,
        d / "lib",
        bank=bank,
        fillings=[0.25, 0.35],
        speed_fractions=[0.6, 0.8],
        seeds=1,
        overrides=over,
        workers=2,
        progress=False,
    )
    return d, bank, over, s


@pytest.mark.slow
def test_a_tiny_library_builds_on_a_local_cluster(tiny_library):
    d, _, _, s = tiny_library
    assert s["runs"] == 4 and s["built"] == 4 and s["failed"] == 0
    idx = json.loads((d / "lib" / "library.json").read_text())
    assert len(idx["runs"]) == 4
    r = schema.read_lab(d / "lib" / run_name(0.35, 0.8, 0))
    assert r.attrs["filling"] == 0.35 and r.attrs["power_w"] > 0
    assert -180 < r.attrs["toe_deg"] < r.attrs["shoulder_deg"] <= 180
    assert r.dynamic_n2.sum() > 0 and "dyn_mean_deg" in r.features


@pytest.mark.slow
def test_a_deleted_or_broken_run_is_rebuilt_and_the_others_are_not(tiny_library):
    d, bank, over, _ = tiny_library
    lib = d / "lib"
    gone, broken = lib / run_name(0.25, 0.6, 0), lib / run_name(0.25, 0.8, 0)
    gone.unlink()
    broken.write_bytes(b"not hdf5")  # a run cut off half-way
    kept = {p: p.stat().st_mtime_ns for p in lib.glob("run_*.h5") if p not in (gone, broken)}
    s = build_library(
        PAPER,
        lib,
        bank=bank,
        fillings=[0.25, 0.35],
        speed_fractions=[0.6, 0.8],
        overrides=over,
        workers=0,
        progress=False,
    )
    assert s["built"] == 2 and s["skipped"] == 2
    assert gone.exists() and schema.read_lab(broken).attrs["speed_fraction_critical"] == 0.8
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())


@pytest.mark.slow
def test_a_recording_outside_the_library_says_so(tiny_library, tmp_path):
    d, bank, over, _ = tiny_library
    from millacoustic.config import load_config
    from millacoustic.simulate import simulate
    from millacoustic.synth import synth

    cfg = load_config(PAPER, [*over, "mill.speed_fraction_critical=0.95", "charge.filling=0.3"])
    simulate(cfg, tmp_path / "sim.h5", progress=False)
    synth(tmp_path / "sim.h5", bank, tmp_path / "rec.h5", pulse="hertz", quasi_static="remove")
    mill = tmp_path / "mill.yaml"
    mill.write_text(PAPER.read_text())
    r = CliRunner().invoke(
        main,
        [
            "infer",
            str(tmp_path / "rec.h5"),
            "--bank",
            str(bank),
            "--mill",
            str(mill),
            "-o",
            str(tmp_path / "inf"),
            "--library",
            str(d / "lib"),
        ],
    )
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "inf" / "state.json").read_text())
    assert doc["in_library"] is False
    assert any("speed_fraction" in w and "outside the library" in w for w in doc["warnings"])
    assert "in_library: false" in r.output and "warning:" in r.output
    for k in ("speed_rpm", "filling", "toe_deg", "shoulder_deg", "power_w"):
        assert k in doc and f"{k}_uncertainty" in doc
    lab = schema.read_lab(tmp_path / "inf" / "state.h5", stage=schema.STAGE_INFER)
    assert lab.angle_deg.size == 72 and np.all(np.isfinite(lab.dynamic_n2))
    assert math.isclose(doc["speed_rpm"], cfg.speed_rpm, rel_tol=0.05)
    assert (tmp_path / "inf" / "state.png").stat().st_size > 5000
