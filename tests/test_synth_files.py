"""``millac synth`` on files: hand-made docs/schema.md inputs, malformed ones, the CLI, the WAV."""

from __future__ import annotations

import json
import wave

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from naive_synth import naive_synth
from numpy.testing import assert_allclose

from millacoustic import schema
from millacoustic.cli import main
from millacoustic.errors import MillacError, OutputExistsError, ParameterError, SchemaError
from millacoustic.synthesis.pulses import effective_modulus_pa, hertz_contact_time_s
from millacoustic.synthesis.stage import synth

FS_BANK = 8000.0
FS_LOAD = 800.0
N_BINS = 12
N_LOAD = 400  # 0.5 s


def make_sim(path, rng, *, n=N_LOAD, fs=FS_LOAD, n_events=30, extras=True, drop=(), mutate=None):
    """A sim.h5 written by hand with h5py, holding what docs/schema.md lists (``extras``: also
    the /microphones, /events/ball and config extensions)."""
    bins = np.arange(N_BINS) * 30.0 + 15.0
    load = rng.standard_normal((n, N_BINS)).astype(np.float32)
    t = 5.0 + np.sort(rng.uniform(0.0, n / fs, n_events))  # t0_s = 5 s (after settling)
    data = {
        "shell/load": load,
        "shell/bin_deg": bins,
        "events/t_s": t,
        "events/theta_deg": rng.uniform(0, 360, n_events),
        "events/impulse_n_s": rng.uniform(0.01, 0.1, n_events),
        "events/peak_force_n": rng.uniform(1, 10, n_events),
        "events/duration_s": rng.uniform(4e-3, 7e-3, n_events),
        "events/normal_speed_m_s": rng.uniform(0.1, 2.0, n_events),
        "events/kind": np.ones(n_events, np.uint8),
        "mill/torque_n_m": rng.standard_normal(50),
        "mill/power_w": rng.standard_normal(50),
        "balls/radius_m": np.full(5, 0.0253),
        "balls/mass_kg": np.full(5, 0.0333),
        "snapshots/t_s": np.arange(3) * 0.05,
        "snapshots/position_m": np.zeros((3, 5, 2)),
    }
    if extras:
        data["microphones/theta_deg"] = np.array([7.5, 100.0])
        data["events/ball"] = rng.integers(0, 5, n_events).astype(np.int32)
    if mutate:
        mutate(data)
    with h5py.File(path, "w") as f:
        f.attrs.update(
            stage="simulate",
            schema=1,
            millac_version="0",
            mill_speed_rpm=24.0,
            lifter_count=12,
            dimensions=2,
            dt_s=1e-5,
            n_steps=10,
            wall_time_s=1.0,
            complete=True,
        )
        if extras:
            f.attrs["config"] = yaml.safe_dump({"materials": {"ball_youngs_modulus_pa": 12e9}})
        for k, v in data.items():
            if k not in drop:
                f[k] = v
        if "shell/load" in f:
            f["shell/load"].attrs.update(sample_rate_hz=fs, t0_s=5.0)
        f["mill/power_w"].attrs["sample_rate_hz"] = 100.0
    return path, load.astype(np.float64), bins


def make_bank(path, rng, *, fs=FS_BANK, n_angles=8, n_taps=120, band=(0.0, 3000.0)):
    taps = np.arange(n_taps) / fs
    freqs = rng.uniform(200, 2000, (n_angles, 1))
    ir = (
        np.exp(-taps / 4e-3) * np.sin(2 * np.pi * freqs * taps) * rng.uniform(0.5, 2, (n_angles, 1))
    )
    phi = np.arange(n_angles) * 360.0 / n_angles
    q = {k: np.zeros(n_angles) for k in schema.QUALITY_FIELDS}
    schema.write_bank(path, ir, phi, band, fs, quality=q)
    return path, ir, phi


@pytest.fixture
def files(tmp_path, rng):
    sim, load, bins = make_sim(tmp_path / "sim.h5", rng)
    bank, ir, phi = make_bank(tmp_path / "bank.h5", rng)
    return tmp_path, sim, load, bins, bank, ir, phi


def test_stages_only_file_is_accepted_and_matches_the_twin(tmp_path, rng):
    sim, load, bins = make_sim(tmp_path / "sim.h5", rng, fs=FS_BANK, extras=False)
    bank, ir, phi = make_bank(tmp_path / "bank.h5", rng)
    out = tmp_path / "signal.h5"
    summary = synth(sim, bank, out, mic_theta_deg=[0.0, 45.0], quasi_static="keep")
    sig = schema.read_signal(out)
    ref = naive_synth(load, bins, ir, phi, FS_BANK, [0.0, 45.0])
    assert sig.pressure_pa.dtype == np.float32 and sig.pressure_pa.shape == ref.shape
    assert_allclose(sig.pressure_pa, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())
    assert sig.sample_rate_hz == FS_BANK and sig.t0_s == 5.0 + 0.5 / FS_BANK  # interval centre
    assert sig.mill_speed_rpm == 24.0 and sig.lifter_count == 12
    assert_allclose(sig.mic_theta_deg, [0.0, 45.0])
    assert set(json.loads(sig.attrs["input_paths"])) == {"sim", "bank"}
    assert json.loads(sig.attrs["inputs"])["sim.h5"] == schema.sha256_file(sim)
    assert summary["samples"] == N_LOAD and summary["quasi_static"] == "kept"


def test_defaults_resample_and_take_the_file_microphones(files):
    tmp, sim, load, bins, bank, ir, phi = files
    out = tmp / "signal.h5"
    s = synth(sim, bank, out, quasi_static="keep")
    sig = schema.read_signal(out)
    assert_allclose(sig.mic_theta_deg, [7.5, 100.0])
    assert sig.pressure_pa.shape == (2, N_LOAD * 10) and s["resampling"].startswith("x 10/1")
    assert np.all(np.isfinite(sig.pressure_pa)) and np.abs(sig.pressure_pa).max() > 0


def test_quasi_static_kept_by_default_and_removed_on_request(tmp_path, rng):
    """A constant load (the charge's weight) gives nothing once removed, and h * load if kept
    (the default: exactly the docs/schema.md formula)."""
    sim, _, _ = make_sim(
        tmp_path / "sim.h5",
        rng,
        fs=FS_BANK,
        n=4000,
        mutate=lambda d: d["shell/load"].__setitem__(slice(None), 50.0),
    )
    bank, ir, phi = make_bank(tmp_path / "bank.h5", rng, band=(100.0, 3000.0))
    s = synth(sim, bank, tmp_path / "rm.h5", quasi_static="remove")
    s_keep = synth(sim, bank, tmp_path / "keep.h5")
    assert s_keep["quasi_static"] == "kept"
    rm = schema.read_signal(tmp_path / "rm.h5").pressure_pa
    keep = schema.read_signal(tmp_path / "keep.h5").pressure_pa
    mid = slice(1000, 3000)  # away from the record's ends
    assert np.abs(rm[:, mid]).max() < 1e-3 * np.abs(keep[:, mid]).max()
    assert s["quasi_static"] == "removed below 100 Hz"


def test_pulse_models_from_events(files):
    tmp, sim, load, bins, bank, ir, phi = files
    s_imp = synth(sim, bank, tmp / "imp.h5", pulse="impulse", mic_theta_deg=[0.0])
    s_hz = synth(sim, bank, tmp / "hz.h5", pulse="hertz", mic_theta_deg=[0.0])
    a = schema.read_signal(tmp / "imp.h5").pressure_pa[0]
    b = schema.read_signal(tmp / "hz.h5").pressure_pa[0]
    assert s_imp["events_used"] == s_hz["events_used"] == 30
    # contacts of ~0.1 ms at 8 kHz: nearly an impulse, so the two signals are close
    assert np.corrcoef(a, b)[0, 1] > 0.9 and not np.allclose(a, b)


def test_long_and_end_wall_contacts_are_left_out_of_pulse_models(tmp_path, rng):
    def mutate(d):
        d["events/duration_s"][0] = 2.0  # a ball riding the shell for 2 s
        d["events/kind"][1:3] = 3  # two end-wall contacts

    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, mutate=mutate)
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    s = synth(sim, bank, tmp_path / "s.h5", pulse="impulse", mic_theta_deg=[0.0])
    assert s["events_used"] == 27 and s["events_skipped_long_contacts"] == 1
    assert s["events_skipped_end_wall"] == 2
    # the signal is that of the 27 others alone
    with h5py.File(sim, "a") as f:
        f["events/impulse_n_s"][:3] = 0.0
        f["events/kind"][1:3] = 1
    s2 = synth(sim, bank, tmp_path / "s2.h5", pulse="impulse", mic_theta_deg=[0.0])
    assert s2["events_used"] == 29
    assert_allclose(
        schema.read_signal(tmp_path / "s2.h5").pressure_pa,
        schema.read_signal(tmp_path / "s.h5").pressure_pa,
        atol=1e-9,
    )


def test_hertz_without_ball_index_uses_the_mean_ball(tmp_path, rng):
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, drop=("events/ball",))
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    synth(sim, bank, tmp_path / "s.h5", pulse="hertz")
    sim2, _, _ = make_sim(
        tmp_path / "sim2.h5", rng, drop=("balls/radius_m", "balls/mass_kg", "events/ball")
    )
    with pytest.raises(SchemaError, match="/balls/radius_m"):
        synth(sim2, bank, tmp_path / "s2.h5", pulse="hertz")


def test_hertz_uses_the_config_materials(tmp_path, rng):
    """A stiffer ball in the config gives shorter pulses: less energy lost at high frequency."""
    mat = effective_modulus_pa(12e9, 0.3, 200e9, 0.29)
    assert hertz_contact_time_s(0.0333, 0.0253, 1.0, mat) > hertz_contact_time_s(
        0.0333, 0.0253, 1.0, effective_modulus_pa(200e9, 0.3, 200e9, 0.29)
    )
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng)
    with h5py.File(sim, "a") as f:
        f.attrs["config"] = yaml.safe_dump({"materials": {"ball_poisson_ratio": 0.7}})
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    with pytest.raises(MillacError, match="ball_poisson_ratio"):
        synth(sim, bank, tmp_path / "s.h5", pulse="hertz")


MALFORMED = [
    ("no load", dict(drop=("shell/load",)), "/shell/load"),
    ("no bins", dict(drop=("shell/bin_deg",)), "/shell/bin_deg"),
    (
        "1-D load",
        dict(mutate=lambda d: d.update({"shell/load": np.zeros(10, np.float32)})),
        "/shell/load",
    ),
    (
        "bins mismatch",
        dict(mutate=lambda d: d.update({"shell/bin_deg": np.zeros(3)})),
        "/shell/bin_deg",
    ),
    ("NaN load", dict(mutate=lambda d: d["shell/load"].__setitem__((7, 2), np.nan)), "/shell/load"),
]
MALFORMED_EVENTS = [
    ("no events", dict(drop=("events/impulse_n_s",)), "/events/impulse_n_s"),
    (
        "ragged events",
        dict(mutate=lambda d: d.update({"events/t_s": d["events/t_s"][:-1]})),
        "/events",
    ),
    ("bad ball", dict(mutate=lambda d: d["events/ball"].__setitem__(0, 99)), "/events/ball"),
]


@pytest.mark.parametrize("name,kw,what", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_sim_names_the_dataset(tmp_path, rng, name, kw, what):
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, **kw)
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    with pytest.raises(SchemaError, match=what) as exc:
        synth(sim, bank, tmp_path / "s.h5")
    assert str(sim) in str(exc.value) and "\n" not in str(exc.value)
    assert not (tmp_path / "s.h5").exists()


@pytest.mark.parametrize("name,kw,what", MALFORMED_EVENTS, ids=[m[0] for m in MALFORMED_EVENTS])
def test_malformed_events_name_the_dataset(tmp_path, rng, name, kw, what):
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, **kw)
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    with pytest.raises(SchemaError, match=what):
        synth(sim, bank, tmp_path / "s.h5", pulse="hertz")


def test_bad_options_and_existing_output(files):
    tmp, sim, load, bins, bank, ir, phi = files
    with pytest.raises(ParameterError, match="pulse"):
        synth(sim, bank, tmp / "s.h5", pulse="gauss")
    with pytest.raises(ParameterError, match="quasi_static"):
        synth(sim, bank, tmp / "s.h5", quasi_static="maybe")
    (tmp / "s.h5").write_bytes(b"precious")
    with pytest.raises(OutputExistsError):
        synth(sim, bank, tmp / "s.h5")
    assert (tmp / "s.h5").read_bytes() == b"precious"


def test_wav_is_normalised_16_bit(files):
    tmp, sim, load, bins, bank, ir, phi = files
    synth(sim, bank, tmp / "s.h5", wav=tmp / "s.wav")
    sig = schema.read_signal(tmp / "s.h5").pressure_pa[0]
    with wave.open(str(tmp / "s.wav")) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, int(FS_BANK))
        x = np.frombuffer(w.readframes(w.getnframes()), "<i2").astype(np.float64)
    assert x.size == sig.size
    assert abs(np.abs(x).max() - 0.98 * 32767) <= 1
    assert_allclose(x, sig / np.abs(sig).max() * 0.98 * 32767, atol=0.51)


def test_silent_wav(tmp_path, rng):
    sim, _, _ = make_sim(
        tmp_path / "sim.h5", rng, mutate=lambda d: d["shell/load"].__setitem__(slice(None), 0.0)
    )
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    s = synth(sim, bank, tmp_path / "s.h5", wav=tmp_path / "s.wav")
    with wave.open(str(tmp_path / "s.wav")) as w:
        assert not np.any(np.frombuffer(w.readframes(w.getnframes()), "<i2"))
    assert s["peak_pa"] == 0.0


def test_cli(files):
    tmp, sim, load, bins, bank, ir, phi = files
    r = CliRunner().invoke(
        main,
        [
            "synth",
            str(sim),
            str(bank),
            "-o",
            str(tmp / "s.h5"),
            "--mic-theta-deg",
            "0",
            "--mic-theta-deg",
            "90",
            "--quasi-static",
            "keep",
        ],
    )
    assert r.exit_code == 0, r.output
    assert_allclose(schema.read_signal(tmp / "s.h5").mic_theta_deg, [0.0, 90.0])
    r = CliRunner().invoke(main, ["synth", str(sim), str(bank), "-o", str(tmp / "s.h5")])
    assert r.exit_code != 0 and "exists" in r.output and r.output.count("\n") == 1
    r = CliRunner().invoke(
        main, ["synth", str(tmp / "nope.h5"), str(bank), "-o", str(tmp / "t.h5")]
    )
    assert r.exit_code != 0 and "nope.h5" in r.output


def test_empty_record_and_incomplete_file(tmp_path, rng, caplog):
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, n=0, n_events=0)
    with h5py.File(sim, "a") as f:
        f.attrs["complete"] = False
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    with pytest.raises(SchemaError, match="allow-incomplete"):
        synth(sim, bank, tmp_path / "s.h5")
    with caplog.at_level("WARNING", logger="millac"):
        s = synth(sim, bank, tmp_path / "s.h5", wav=tmp_path / "s.wav", allow_incomplete=True)
    assert "incomplete" in caplog.text
    with h5py.File(tmp_path / "s.h5") as f:
        assert json.loads(f.attrs["incomplete_inputs"]) == ["sim.h5"]
    sig = schema.read_signal(tmp_path / "s.h5")
    assert sig.pressure_pa.shape == (2, 0) and s["samples"] == 0 and s["rms_pa_mic0"] == 0.0


def test_unrelated_sample_rates_are_refused(tmp_path, rng):
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, fs=FS_BANK / np.sqrt(2))
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    with pytest.raises(ParameterError, match="load_rate_hz"):
        synth(sim, bank, tmp_path / "s.h5")
