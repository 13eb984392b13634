"""Recordings, hammer files and libraries that cannot give a sound answer: one test per
class, each refused or warned with the file named (never a confident number)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import decay_bank, tiny_signal

from millacoustic import schema
from millacoustic.analysis.sanity import check_recording
from millacoustic.cli import main
from millacoustic.errors import ParameterError, SchemaError
from millacoustic.inverse.library import load_runs, run_name
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.tf.gating import gate_hits

FS = 8000.0
rng = np.random.default_rng(0)


def noise(n=80000):
    return np.random.default_rng(1).standard_normal(n)


# ------------------------------------------------------------------ the record itself
@pytest.mark.parametrize(
    "x, match",
    [
        (np.zeros(8000), "silent"),
        (np.full(8000, 0.25), "constant"),
        (np.r_[noise(100), np.nan], "NaN or infinite"),
    ],
)
def test_a_record_without_sound_is_refused(x, match):
    with pytest.raises(ParameterError, match=f"rec.h5 \\(mic 0\\).*{match}"):
        check_recording(x, FS, where="rec.h5 (mic 0)")


def test_a_clipped_record_is_warned(caplog):
    x = 3.0 * noise()
    x = np.clip(x, -3.6, 3.6)  # about 23 % of the samples at the rails
    with caplog.at_level(logging.WARNING, logger="millac"):
        notes = check_recording(x, FS, where="rec.h5 (mic 0)")
    assert len(notes) == 1 and "clipped" in notes[0] and "rec.h5" in caplog.text
    frac = float(notes[0].split("%")[0].split(":")[-1])
    assert 15 < frac < 30


def test_a_clean_or_coarsely_quantised_record_is_not_warned():
    assert check_recording(noise(), FS, where="r") == []
    assert check_recording(np.round(noise() * 2), FS, where="r") == []  # 16 levels


def test_an_implausible_sample_rate_is_warned():
    (note,) = check_recording(noise(), 100.0, where="rec.h5 (mic 0)")
    assert "100 Hz" in note and "sample rate right" in note


def test_compare_refuses_a_constant_recording(tmp_path):
    good = tiny_signal(tmp_path / "good.h5")
    flat = tmp_path / "flat.h5"
    schema.write_signal(flat, np.full((1, 8000), 0.5), [7.5], 1000.0, t0_s=0.0,
                        mill_speed_rpm=24.0, lifter_count=12, stage="recording")  # fmt: skip
    r = CliRunner().invoke(main, ["compare", str(good), str(flat), "-o", str(tmp_path / "o")])
    assert r.exit_code != 0 and "Traceback" not in r.output
    assert "flat.h5 (mic 0): the record is constant" in r.output
    assert not (tmp_path / "o" / "compare.json").exists()


def test_infer_refuses_a_silent_recording(tmp_path):
    from millacoustic.inverse.infer import infer

    bank = decay_bank(tmp_path / "bank.h5", FS)
    rec = tmp_path / "rec.h5"
    schema.write_signal(rec, np.zeros((1, int(30 * FS))), [0.0], FS, t0_s=0.0,
                        mill_speed_rpm=24.0, lifter_count=12, stage="recording")  # fmt: skip
    cfg = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
    with pytest.raises(ParameterError, match="rec.h5 \\(mic 0\\): the record is silent"):
        infer(rec, bank=bank, mill=cfg, outdir=tmp_path / "out")
    assert not (tmp_path / "out" / "state.json").exists()


# ------------------------------------------------------------------ a hammer file
def test_a_hammer_file_relabelled_to_1_hz_is_rejected_by_the_gate():
    h = simulate_hammer_test(ShellModel(), [0.0, 90.0], 2, duration_s=0.25,
                             rng=np.random.default_rng(2))  # fmt: skip
    ok = gate_hits(h.force_n, h.pressure_pa, h.sample_rate_hz)
    assert ok.used.all()
    bad = gate_hits(h.force_n, h.pressure_pa, 1.0)
    assert not bad.used.any()
    assert all(r.startswith("implausible pulse") and "sample rate" in r for r in bad.reasons)


# ------------------------------------------------------------------ a library
def _run(lib, name_f, name_s, *, filling=None, sha="a" * 64, seed=0):
    n = 12
    lab = {
        schema.LAB_ANGLE.path: np.arange(n) * 30.0 + 15.0,
        schema.LAB_LOAD.path: np.ones(n),
        schema.LAB_DYNAMIC.path: np.ones(n),
    }
    attrs = {
        "filling": name_f if filling is None else filling,
        "speed_fraction_critical": name_s,
        "speed_rpm": 24.0,
        "seed": seed,
        "power_w": 300.0,
        "toe_deg": -60.0,
        "shoulder_deg": 100.0,
        "features": json.dumps({"x": 1.0}),
        "bank_sha256": sha,
    }
    schema.write_lab(lib / run_name(name_f, name_s, seed), schema.STAGE_LIBRARY, lab, attrs=attrs)


def test_runs_whose_state_disagrees_with_their_name_are_left_out(tmp_path, caplog):
    lib = tmp_path / "lib"
    lib.mkdir()
    for f in (0.2, 0.3, 0.4):
        for s in (0.6, 0.8):
            _run(lib, f, s, filling=0.3)  # every run claims filling 0.3
    with caplog.at_level(logging.WARNING, logger="millac"):
        with pytest.raises(SchemaError, match="2 complete run"):
            load_runs(lib)
    assert "claims filling = 0.3 but its name says 0.2" in caplog.text


def test_a_library_of_one_filling_is_refused(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    for s in (0.6, 0.7, 0.8):
        _run(lib, 0.3, s)
    with pytest.raises(SchemaError, match="every run has filling = 0.3"):
        load_runs(lib)


def test_a_library_heard_through_several_banks_is_warned(tmp_path, caplog):
    lib = tmp_path / "lib"
    lib.mkdir()
    for k, (f, s) in enumerate([(0.2, 0.6), (0.3, 0.7), (0.4, 0.8)]):
        _run(lib, f, s, sha=("a" if k else "b") * 64)
    with caplog.at_level(logging.WARNING, logger="millac"):
        assert len(load_runs(lib)) == 3
    assert "heard through 2 different banks" in caplog.text


def test_infer_names_its_own_options_for_a_wav(tmp_path):
    import scipy.io.wavfile

    from millacoustic.inverse.infer import infer

    bank = decay_bank(tmp_path / "bank.h5", FS)
    wav = tmp_path / "rec.wav"
    scipy.io.wavfile.write(wav, int(FS), (0.1 * noise(int(FS))).astype(np.float32))
    cfg = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
    with pytest.raises(ParameterError) as err:
        infer(wav, bank=bank, mill=cfg, outdir=tmp_path / "out")
    assert "--mill-speed-rpm" in str(err.value) and "--lifters" in str(err.value)
    assert "--a-" not in str(err.value)
