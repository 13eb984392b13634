"""The inverse: the inversion through the bank, toe and shoulder, the library on dask, infer."""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import true_bank_file

from millacoustic import bankmodels, schema
from millacoustic.analysis.charge import smooth_circular, toe_and_shoulder, wrap_deg
from millacoustic.cli import main
from millacoustic.inverse import invert as I
from millacoustic.inverse.library import (
    build_library,
    load_runs,
    parse_range,
    reusable_sim,
    run_is_complete,
    run_name,
)
from millacoustic.inverse.observe import envelope_features, features, observe, profile_features
from millacoustic.lab.shellmodel import ShellModel
from millacoustic.synthesis.blocks import synthesize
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


def test_profile_quantiles_follow_the_heard_power_and_ignore_level_and_floor():
    """Power heard evenly from -60 to +90 degrees: the cumulative quantiles lie at
    -60 + q 150 degrees, whatever the level and a uniform background floor."""
    lab = (np.arange(72) + 0.5) * 5.0
    a = wrap_deg(lab)
    y = np.where((a > -60) & (a < 90), 1.0, 0.0)
    obs = np.stack([y, 0.5 * y])[None]  # one microphone, two bands
    bands = np.array([[200.0, 400.0], [400.0, 800.0]])
    f = profile_features(lab, obs, bands)
    for q in (10, 25, 50, 75, 90):
        assert f[f"power_q{q:02d}_deg"] == pytest.approx(-60 + 1.5 * q, abs=0.5), q
    assert f["band_200_db"] == pytest.approx(10 * np.log10(2 / 3), abs=1e-9)
    g = profile_features(lab, 1e3 * obs + 7.0, bands)  # louder, and a noise floor
    for k, v in f.items():
        assert g[k] == pytest.approx(v, abs=1e-6), k
    # the first circular order points at the middle of the loaded span (15 degrees)
    assert math.degrees(math.atan2(f["modulation_sin"], f["modulation_cos"])) == pytest.approx(
        15.0, abs=0.5
    )


def test_envelope_phase_points_at_the_loud_span_whatever_level_and_floor():
    lab = (np.arange(72) + 0.5) * 5.0
    y = np.where((wrap_deg(lab) > -60) & (wrap_deg(lab) < 90), 1.0, 0.0)
    env = np.stack([np.roll(y, 6), y])[None]  # the top band loud from -60 to 90 degrees
    f = envelope_features(lab, env)
    assert f["envelope_phase_top_deg"] == pytest.approx(15.0, abs=0.5)
    assert f["envelope_phase_second_deg"] == pytest.approx(45.0, abs=0.5)
    g = envelope_features(lab, 30.0 * env + 4.0)
    for k, v in f.items():
        assert g[k] == pytest.approx(v, abs=1e-9), k
    assert set(envelope_features(lab, env[:, 1:])) == {"envelope_phase_top_deg"}


def test_the_compressed_envelope_weighs_every_impact_nearly_alike(tmp_path, rng):
    """Twenty soft clicks a turn heard from -57 to -33 degrees, one click with ten times
    their energy at 45: the band power points at the hard click, the compressed envelope to
    the side of the many soft ones. With the power's weighting (exponent 1) the envelope
    would point where the power does."""
    rpm, secs, mic = 60.0, 12.0, 7.5
    n = int(secs * FS)
    p = 0.03 * rng.standard_normal(n)  # a background 30 dB under the soft clicks
    burst_t = np.arange(int(0.005 * FS)) / FS
    burst = np.sin(2 * np.pi * 2200.0 * burst_t) * np.exp(-burst_t / 0.0012)

    def click(at_lab_deg, amp):
        for rev in range(int(secs) - 1):
            t_hit = (rev * 360.0 + (at_lab_deg - mic) % 360.0) / (rpm * 6.0)
            k = int(t_hit * FS)
            p[k : k + burst.size] += amp * burst

    for a in np.linspace(-57.0, -33.0, 20):
        click(a, 1.0)
    click(45.0, math.sqrt(10.0 * 20.0))  # ten times the soft clicks' energy
    rec = tmp_path / "clicks.h5"
    schema.write_signal(rec, p, [mic], FS, t0_s=0.0, mill_speed_rpm=rpm, lifter_count=12)
    obs = observe(rec, _bank(0.10), known_speed_rpm=rpm)
    f = features(obs, critical_speed_rpm=rpm / 0.7)
    top = obs.inversion.observed_pa2[0, -1]
    power_phase = math.degrees(
        np.angle(np.sum(top * np.exp(1j * np.radians(obs.inversion.lab_deg))))
    )
    assert power_phase > 20.0  # the power follows the hard click
    assert -45.0 < f["envelope_phase_top_deg"] < -10.0  # the envelope the soft ones
    assert obs.envelope.shape == (1, obs.inversion.bands_hz.shape[0], 72)


def _run_file(path, *, bank_sha="aa", obs=None, features=None, envelope=True):
    lab = (np.arange(72) + 0.5) * 5.0
    data = {
        schema.LAB_ANGLE.path: lab,
        schema.LAB_LOAD.path: np.ones(72),
        schema.LAB_DYNAMIC.path: np.ones(72),
    }
    if obs is not None:
        data[schema.OBS_POWER.path] = obs
        data[schema.OBS_BANDS.path] = np.array([[200.0, 400.0]])
    if envelope is True:  # a flat envelope (its phase is undefined)
        data[schema.OBS_ENVELOPE.path] = np.ones((1, 1, 72))
    elif envelope is not False:
        data[schema.OBS_ENVELOPE.path] = envelope
    # the state its name says (a run whose attributes disagree with its name is left out)
    m = re.search(r"filling([0-9.]+)_speed([0-9.]+)_", Path(path).name)
    filling, speed = (float(m[1]), float(m[2])) if m else (0.3, 0.7)
    attrs = {
        "filling": filling,
        "speed_fraction_critical": speed,
        "speed_rpm": 24.0,
        "seed": 0,
        "power_w": 300.0,
        "toe_deg": -60.0,
        "shoulder_deg": 100.0,
        "features": json.dumps(features or {"speed_fraction": 0.7, "dyn_end_deg": 3.0}),
        "bank_sha256": bank_sha,
    }
    schema.write_lab(path, schema.STAGE_LIBRARY, data, attrs=attrs)


def test_a_run_heard_through_another_bank_is_not_finished(tmp_path):
    p = tmp_path / run_name(0.3, 0.7, 0)
    _run_file(p, bank_sha="aa")
    assert run_is_complete(p) and run_is_complete(p, "aa")
    assert not run_is_complete(p, "bb")


def test_a_run_without_the_compressed_envelope_is_not_finished(tmp_path):
    """A run of an earlier millac lacks /observation/envelope: a rerun of the library
    redoes it (from the kept simulation) rather than training on fewer features."""
    p = tmp_path / run_name(0.3, 0.7, 0)
    _run_file(p, envelope=False)
    assert schema.read_lab(p).envelope is None
    assert not run_is_complete(p) and not run_is_complete(p, "aa")


def test_features_are_recomputed_from_a_runs_stored_observation(tmp_path):
    lab = (np.arange(72) + 0.5) * 5.0
    y = np.where((wrap_deg(lab) > -60) & (wrap_deg(lab) < 90), 1.0, 0.0)
    for k in range(3):
        env = np.stack([0.5 + 0 * y, 2.0 + y])[None]  # two bands: the top one loud at 15 deg
        _run_file(tmp_path / run_name(0.3, 0.6 + 0.1 * k, 0), obs=y[None, None, :], envelope=env)
    _run_file(tmp_path / run_name(0.4, 0.7, 0))  # an old run without its observation
    runs = load_runs(tmp_path)
    new = [r for r in runs if r.observed_pa2 is not None]
    assert len(new) == 3
    for r in new:  # today's features, the stale threshold feature gone, speed as stored
        assert r.features["power_q50_deg"] == pytest.approx(15.0, abs=0.5)
        assert r.features["envelope_phase_top_deg"] == pytest.approx(15.0, abs=0.5)
        assert "dyn_end_deg" not in r.features and r.features["speed_fraction"] == 0.7
    old = [r for r in runs if r.observed_pa2 is None][0]
    assert old.features == {"speed_fraction": 0.7, "dyn_end_deg": 3.0}


def test_a_kept_simulation_is_reused_only_for_the_same_configuration(tmp_path):
    import h5py

    sim = tmp_path / "a.sim.h5"
    assert reusable_sim(sim, "x: 1") is None  # missing
    with h5py.File(sim, "w") as f:
        f.attrs.update({"complete": True, "config": "x: 1", "mean_power_w": 12.5})
    assert reusable_sim(sim, "x: 1") == 12.5
    assert reusable_sim(sim, "# /elsewhere/mill.yaml with --set overrides:\nx: 1") == 12.5
    assert reusable_sim(sim, "x: 2") is None
    with h5py.File(sim, "a") as f:
        f.attrs["complete"] = False
    assert reusable_sim(sim, "x: 1") is None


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
    """4 states of a 0.6 m version of the paper's mill (it turns faster: half a turn at 60 %
    of critical in 0.9 s), 2D, 0.3 s settling and 1 s recorded, on a 2-worker LocalCluster
    (about 15 s, and 30 s for the tests on it: `make test-all`; CI runs the LocalCluster
    through the killed-task test)."""
    d = tmp_path_factory.mktemp("lib")
    bank = true_bank_file(d / "bank.h5", 0.10, fs=FS)
    over = ["mill.diameter_m=0.6", "simulation.duration_s=1.0", "simulation.settle_s=0.3"]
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
        sims=d / "sims",
        profile="config",
    )
    return d, bank, over, s


@pytest.mark.slow  # a LocalCluster's start-up: with the suite cold, CI's time
def test_a_tiny_library_builds_on_a_local_cluster(tiny_library):
    d, _, _, s = tiny_library
    assert s["runs"] == 4 and s["built"] == 4 and s["failed"] == 0
    idx = json.loads((d / "lib" / "library.json").read_text())
    assert len(idx["runs"]) == 4
    r = schema.read_lab(d / "lib" / run_name(0.35, 0.8, 0))
    assert r.attrs["filling"] == 0.35 and r.attrs["power_w"] > 0
    assert -180 < r.attrs["toe_deg"] < r.attrs["shoulder_deg"] <= 180
    assert r.dynamic_n2.sum() > 0 and "dyn_mean_deg" in r.features


@pytest.mark.slow  # a LocalCluster's start-up: with the suite cold, CI's time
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
        seeds=1,
        overrides=over,
        workers=0,
        progress=False,
        profile="config",
    )
    assert s["built"] == 2 and s["skipped"] == 2
    assert gone.exists() and schema.read_lab(broken).attrs["speed_fraction_critical"] == 0.8
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())


@pytest.mark.slow  # a LocalCluster's start-up: with the suite cold, CI's time
def test_another_bank_rebuilds_every_run_from_the_kept_simulations(tiny_library, tmp_path):
    d, bank, over, _ = tiny_library
    sims = {p: p.stat().st_mtime_ns for p in (d / "sims").glob("*.sim.h5")}
    assert len(sims) == 4
    bank2 = true_bank_file(tmp_path / "bank2.h5", 0.10, fs=FS, gain=2.0)  # twice the first
    lib2 = tmp_path / "lib2"
    for p in (d / "lib").glob("run_*.h5"):  # the first bank's runs, in the second's folder
        lib2.mkdir(exist_ok=True)
        (lib2 / p.name).write_bytes(p.read_bytes())
    kw = dict(fillings=[0.25, 0.35], speed_fractions=[0.6, 0.8], seeds=1, overrides=over, workers=0)
    kw |= {"profile": "config"}
    s = build_library(PAPER, lib2, bank=bank2, progress=False, sims=d / "sims", **kw)
    assert s["built"] == 4 and s["skipped"] == 0  # heard through another bank: rebuilt
    assert {p: p.stat().st_mtime_ns for p in (d / "sims").glob("*.sim.h5")} == sims
    sha = schema.sha256_file(bank2)
    for r in load_runs(lib2):
        assert r.attrs["bank_sha256"] == sha
    a = schema.read_lab(d / "lib" / run_name(0.35, 0.8, 0))
    b2 = schema.read_lab(lib2 / run_name(0.35, 0.8, 0))
    assert a.attrs["power_w"] == b2.attrs["power_w"]  # the same simulation
    # twice the response: four times the band power, the same shape features
    assert np.allclose(b2.observed_pa2, 4.0 * a.observed_pa2, rtol=1e-6)
    assert b2.features["power_q50_deg"] == pytest.approx(a.features["power_q50_deg"], abs=1e-6)


@pytest.mark.slow  # a LocalCluster's start-up: with the suite cold, CI's time
def test_a_recording_outside_the_library_says_so(tiny_library, tmp_path):
    d, bank, over, _ = tiny_library
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.synthesis.stage import synth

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
    for k in ("toe_deg", "shoulder_deg", "power_w"):  # never surer than the runs' scatter
        assert doc[f"{k}_uncertainty"] >= doc["library"]["run_spread"][k] >= 0.0
    lab = schema.read_lab(tmp_path / "inf" / "state.h5", stage=schema.STAGE_INFER)
    assert lab.angle_deg.size == 72 and np.all(np.isfinite(lab.dynamic_n2))
    assert math.isclose(doc["speed_rpm"], cfg.speed_rpm, rel_tol=0.05)
    assert (tmp_path / "inf" / "state.png").stat().st_size > 5000


@pytest.mark.slow  # on the tiny library's LocalCluster
def test_a_library_of_runs_without_the_envelope_is_said_to_be_stale(tiny_library, tmp_path):
    import shutil

    import h5py

    from millacoustic.inverse.infer import infer
    from millacoustic.synthesis.stage import synth

    d, bank, _, _ = tiny_library
    lib = tmp_path / "lib"
    shutil.copytree(d / "lib", lib)
    for run in lib.glob("run_*.h5"):  # as an earlier millac wrote them
        with h5py.File(run, "r+") as f:
            del f[schema.OBS_ENVELOPE.path]
    sim = sorted((d / "sims").glob("*.sim.h5"))[0]
    synth(sim, bank, tmp_path / "rec.h5", pulse="hertz", quasi_static="remove")
    mill = tmp_path / "mill.yaml"
    mill.write_text(PAPER.read_text())
    doc = infer(tmp_path / "rec.h5", bank=bank, mill=mill, outdir=tmp_path / "inf", library=lib)
    assert any("lack the compressed envelope" in w for w in doc["warnings"])
    assert np.isfinite(doc["filling"])
    fresh = infer(
        tmp_path / "rec.h5", bank=bank, mill=mill, outdir=tmp_path / "inf2", library=d / "lib"
    )
    assert not any("lack the compressed envelope" in w for w in fresh["warnings"])


def test_the_stated_speed_stands_unless_the_periodicity_contradicts_it():
    from millacoustic.inverse.observe import choose_rotation

    nominal = 60.0 / 22.65
    # a periodicity 2 % off but with a 2 % uncertainty: the stated speed is kept
    p, u, ref, note = choose_rotation(22.65, None, (nominal * 0.98, 0.02 * nominal))
    assert ref == "nominal" and p == pytest.approx(nominal) and "agrees" in note
    # a precise periodicity 2 % off contradicts it: the periodicity is taken
    p, u, ref, note = choose_rotation(22.65, None, (nominal * 0.98, 0.001 * nominal))
    assert ref == "periodicity" and p == pytest.approx(0.98 * nominal) and "contradicts" in note
    # a buzzer wins over both; no periodicity at all: the stated speed, said so
    assert choose_rotation(22.65, (2.5, 1e-5), (nominal, 0.001))[:3] == (2.5, 1e-5, "buzzer")
    p, u, ref, note = choose_rotation(22.65, None, None)
    assert ref == "nominal" and np.isnan(u) and "no periodicity" in note


def test_a_recording_of_few_turns_is_said_to_be_less_certain():
    from millacoustic.inverse.infer import MIN_REVOLUTIONS, short_recording_note

    msg = short_recording_note("rec.h5", 4.0)
    assert msg and "rec.h5" in msg and "4.0 turns" in msg and "record longer" in msg
    assert short_recording_note("rec.h5", MIN_REVOLUTIONS) is None
    assert short_recording_note("rec.h5", 12.0) is None
    assert short_recording_note("rec.h5", float("nan"))  # unknown: said, not hidden
