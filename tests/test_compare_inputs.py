"""compare on users' own data: per-input options, buzzer where asked, WAV calibration and
dBFS, truncated WAV, a wrong sample rate, and the output folder written as a whole."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from io_helpers import mill_signal
from numpy.testing import assert_allclose
from scipy.io import wavfile
from synthetic import mill_like_pressure

from millacoustic.analysis import add_buzzer, analyse
from millacoustic.analysis import stage as compare_mod
from millacoustic.analysis.calibration import pa_per_full_scale
from millacoustic.analysis.stage import FIGURES, InputOptions, compare
from millacoustic.errors import OutputExistsError, ParameterError, SchemaError

FS = 2000.0
PASSES = 0.3 + 2.5 * np.arange(8)


def _write(path, p, *, stage="synth", attrs=None, fs=FS, mics=(7.5,)):
    return mill_signal(path, p, fs, stage=stage, attrs=attrs, mics=mics)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    g = np.random.default_rng(11)
    sim = _write(
        d / "sim.h5", mill_like_pressure(g, duration_s=20, sample_rate_hz=FS, period_s=2.5)
    )
    meas = mill_like_pressure(g, duration_s=20, sample_rate_hz=FS, period_s=2.5)
    meas = add_buzzer(
        meas, FS, pass_times_s=PASSES, freq_hz=700.0, duration_s=0.1, amplitude_pa=3.0
    )
    lab = _write(d / "lab.h5", meas, stage="recording")  # no buzzer attribute
    return d, sim, lab


def _doc(out):
    return json.loads((out / "compare.json").read_text())


# ------------------------------------------------------------------ per-input options
def test_buzzer_only_on_the_input_where_it_is_asked(files, tmp_path):
    _, sim, lab = files
    compare(sim, lab, tmp_path / "o", options_b=InputOptions(buzzer_hz=700.0), figures=False)
    doc = _doc(tmp_path / "o")
    assert doc["a"]["buzzer"] is None and doc["a"]["angle_reference"] == "nominal"
    assert doc["b"]["buzzer"]["n_passes"] == PASSES.size
    assert doc["b"]["angle_reference"] == "buzzer"
    # the shared --buzzer-hz goes to the one recording, never to the simulation
    compare(sim, lab, tmp_path / "s", buzzer_hz=700.0, figures=False)
    doc = _doc(tmp_path / "s")
    assert doc["a"]["buzzer"] is None and doc["b"]["buzzer"]["n_passes"] == PASSES.size
    # two recordings: ambiguous, an error naming the per-input options
    with pytest.raises(ParameterError, match="--a-buzzer-hz 700 or --b-buzzer-hz 700"):
        compare(lab, lab, tmp_path / "x", buzzer_hz=700.0)


def test_buzzer_mark_angle_turns_the_angle_axis(files, tmp_path):
    _, sim, lab = files
    loud = []
    for mark in (0.0, 90.0):
        out = tmp_path / f"m{mark:g}"
        compare(
            sim,
            lab,
            out,
            options_b=InputOptions(buzzer_hz=700.0, buzzer_mark_deg=mark),
            figures=False,
        )
        loud.append(_doc(out)["b"]["loudest_lab_angle_deg"])
        assert _doc(out)["b"]["buzzer_mark_deg"] == mark
    assert_allclose((loud[1] - loud[0]) % 360.0, 90.0, atol=10.0)


def test_shared_speed_does_not_silently_override_a_file(files, tmp_path):
    _, sim, lab = files
    with pytest.raises(ParameterError, match="--a-speed-rpm 30"):
        compare(sim, lab, tmp_path / "o", mill_speed_rpm=30)
    with pytest.raises(ParameterError, match="--a-lifters 8"):
        compare(sim, lab, tmp_path / "o", lifter_count=8)
    # the same value as the file's is not ambiguous
    compare(sim, lab, tmp_path / "ok", mill_speed_rpm=24, lifter_count=12, figures=False)
    # a per-input override applies to that input only
    compare(sim, lab, tmp_path / "b", options_b=InputOptions(lifters=6), figures=False)
    doc = _doc(tmp_path / "b")
    assert doc["a"]["lifter_count"] == 12 and doc["b"]["lifter_count"] == 6


# ------------------------------------------------------------------ WAV: calibration, dBFS
def _wav(path, x, fs=FS):
    wavfile.write(path, int(fs), np.round(x * 32768).clip(-32768, 32767).astype(np.int16))
    return path


def test_wav_levels_are_dbfs_unless_calibrated(files, tmp_path):
    _, sim, _ = files
    g = np.random.default_rng(5)
    x = 0.05 * mill_like_pressure(g, duration_s=20, sample_rate_hz=FS, period_s=2.5)
    rec = _wav(tmp_path / "rec.wav", x)
    xr = wavfile.read(rec)[1] / 32768.0
    ob = InputOptions(speed_rpm=24, lifters=12)
    compare(sim, rec, tmp_path / "u", options_b=ob, figures=False)
    doc = _doc(tmp_path / "u")
    assert doc["b"]["level_unit"] == "dBFS" and doc["b"]["calibrated"] is False
    assert doc["a"]["level_unit"] == "dB re 20 uPa"
    assert_allclose(doc["b"]["overall_level_db"], 10 * np.log10(np.var(xr) / 0.5), atol=1e-6)
    with h5py.File(tmp_path / "u" / "compare.h5") as f:
        assert f["b/bands/third_octave_db"].attrs["unit"] == "dBFS"
        assert f["b/psd/psd_pa2_hz"].attrs["unit"] == "FS^2/Hz"
        assert f["a/bands/third_octave_db"].attrs["unit"] == "dB re 20 uPa"
    # Pa per full scale
    compare(
        sim, rec, tmp_path / "c", options_b=InputOptions(speed_rpm=24, lifters=12, pa_per_fs=2.0)
    )
    doc = _doc(tmp_path / "c")
    assert doc["b"]["level_unit"] == "dB re 20 uPa" and doc["b"]["calibrated"]
    assert_allclose(
        doc["b"]["overall_level_db"], 10 * np.log10(4 * np.var(xr) / 20e-6**2), atol=1e-6
    )
    # a calibrator tone: 94 dB (1.0024 Pa RMS) at 1 kHz recorded at 0.25 full scale peak
    t = np.arange(int(3 * 8000)) / 8000
    cal = _wav(tmp_path / "cal.wav", 0.25 * np.sin(2 * np.pi * 1000 * t), fs=8000)
    expected = 20e-6 * 10 ** (94 / 20) / (0.25 / np.sqrt(2))
    assert_allclose(pa_per_full_scale(cal), expected, rtol=2e-3)
    compare(
        sim,
        rec,
        tmp_path / "k",
        options_b=InputOptions(speed_rpm=24, lifters=12, calibrator=cal),
        figures=False,
    )
    assert_allclose(_doc(tmp_path / "k")["b"]["pa_per_full_scale"], expected, rtol=2e-3)
    # a record of noise is no calibrator; a signal file needs no calibration
    with pytest.raises(ParameterError, match="no clear calibrator tone"):
        pa_per_full_scale(rec, freq_hz=300.0)
    with pytest.raises(ParameterError, match="signal file, in Pa already"):
        compare(rec, sim, tmp_path / "z", options_a=ob, options_b=InputOptions(pa_per_fs=1.0))


def test_dbfs_levels_get_their_own_axes(tmp_path, monkeypatch):
    from millacoustic import plotting
    from millacoustic.plotting import plot_compare_psd_bands

    figs = []
    save = plotting._save_png

    def keep(fig, path, fmt="png"):
        figs.append([ax.get_ylabel() for ax in fig.axes])
        return save(fig, path, fmt)

    monkeypatch.setattr(plotting, "_save_png", keep)

    f = np.linspace(0, 1000, 257)
    bands = np.array([100.0, 125.0, 160.0])
    series = [
        ("a: Pa", f, np.full(f.size, 1e-4), bands, np.array([70.0, 71.0, 72.0]), "dB re 20 uPa"),
        ("b: FS", f, np.full(f.size, 1e-8), bands, np.array([-40.0, -41.0, -42.0]), "dBFS"),
    ]
    out = plot_compare_psd_bands(tmp_path / "p.png", series)
    assert out.read_bytes()[:4] == b"\x89PNG"
    labels = figs[-1]
    assert len(labels) == 4  # two panels, each with a right-hand dBFS axis of its own
    assert sum("dBFS" in x for x in labels) == 2 and sum("20 µPa" in x for x in labels) == 2
    plot_compare_psd_bands(tmp_path / "q.png", series[:1])
    assert len(figs[-1]) == 2 and not any("dBFS" in x for x in figs[-1])


def test_truncated_wav_is_an_error(files, tmp_path):
    _, sim, _ = files
    x = 0.05 * np.random.default_rng(2).standard_normal(int(20 * FS))
    full = _wav(tmp_path / "full.wav", x).read_bytes()
    cut = tmp_path / "cut.wav"
    cut.write_bytes(full[: len(full) // 2])
    with pytest.raises(SchemaError, match=r"truncated WAV.*50\.0 %"):
        compare(sim, cut, tmp_path / "o", options_b=InputOptions(speed_rpm=24, lifters=12))
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ a wrong sample rate
@pytest.mark.parametrize("factor", [0.5, 2.0, 1.1, 0.75])
def test_a_relabelled_rate_gives_no_confident_period(factor):
    p = mill_like_pressure(np.random.default_rng(1), duration_s=40, sample_rate_hz=FS, period_s=2.5)
    right = analyse(p, FS, mill_speed_rpm=24, lifter_count=12)
    assert right.periodic and right.speed_check.consistent
    wrong = analyse(p, FS * factor, mill_speed_rpm=24, lifter_count=12)
    assert not wrong.periodic and np.isnan(wrong.period_s)
    assert wrong.confidence <= 0.5
    assert not wrong.speed_check.consistent
    # the note says which sample rate would match
    note = next(n for n in wrong.notes if "would match" in n)
    assert f"{FS:g} Hz would match" in note or f"{FS * 1.0001:.5g}"[:4] in note


def test_speed_check_tolerance_is_stated_and_adjustable():
    p = mill_like_pressure(
        np.random.default_rng(4), duration_s=30, sample_rate_hz=FS, period_s=2.40
    )
    a = analyse(p, FS, mill_speed_rpm=24, lifter_count=12)  # 4.2 % off: within 5 %
    assert a.periodic
    assert_allclose(a.speed_check.deviation, 2.5 / 2.40 - 1, atol=2e-3)
    b = analyse(p, FS, mill_speed_rpm=24, lifter_count=12, speed_tolerance=0.02)
    assert not b.periodic and "beyond the tolerance +-2 %" in " ".join(b.notes)


# ------------------------------------------------------------------ the output folder
def test_existing_outputs_are_not_overwritten_without_force(files, tmp_path):
    _, sim, lab = files
    out = tmp_path / "o"
    out.mkdir()
    (out / "compare.h5").write_bytes(b"old")
    with pytest.raises(OutputExistsError, match="compare.h5.*--force"):
        compare(sim, lab, out, figures=False)
    assert (out / "compare.h5").read_bytes() == b"old"
    compare(sim, lab, out, figures=False, force=True)
    assert (out / "compare.h5").read_bytes()[:4] == b"\x89HDF"


def test_no_figures_removes_the_stale_figures_and_keeps_foreign_files(files, tmp_path):
    _, sim, lab = files
    out = tmp_path / "o"
    compare(sim, lab, out)
    assert all((out / n).exists() for n in FIGURES.values())
    (out / "sim.h5").write_bytes(b"mine")  # a file that is not compare's
    compare(sim, lab, out, figures=False, force=True)
    assert not any((out / n).exists() for n in FIGURES.values())
    assert _doc(out)["figures"] == {}
    assert (out / "sim.h5").read_bytes() == b"mine"
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_an_interrupted_run_leaves_the_earlier_folder_as_it_was(files, tmp_path, monkeypatch):
    _, sim, lab = files
    out = tmp_path / "o"
    compare(sim, lab, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(compare_mod, "_write_figures", interrupted)
    with pytest.raises(KeyboardInterrupt):
        compare(lab, sim, out, force=True)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # the same files, byte for byte; no staging folder left
