"""A library heard the way a recording was made (``millac library --pulse``): a LAMMPS
simulation has no collision events, so it can be heard only through its load field; the
library must then be heard so too, and infer says when the two hearings differ."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import h5py
import pytest
from click.testing import CliRunner
from io_helpers import decay_bank, library_run_file

import millacoustic.inverse.library as library
from millacoustic import schema
from millacoustic.cli import main
from millacoustic.errors import ParameterError
from millacoustic.inverse.infer import pulse_mismatch
from millacoustic.inverse.library import run_is_complete, run_name, run_pulse

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


def test_a_run_heard_with_another_pulse_is_not_finished(tmp_path):
    load = library_run_file(tmp_path / run_name(0.3, 0.7, 0), pulse="load")
    assert run_pulse(schema.read_lab(load)) == "load"
    assert run_is_complete(load, "file-a", "content-a", "load")
    assert not run_is_complete(load, "file-a", "content-a", "hertz")
    assert run_is_complete(load, "file-a", "content-a")  # no pulse asked: not checked
    # a run of a millac before the attribute was heard with Hertz pulses, the only way then
    old = library_run_file(tmp_path / run_name(0.3, 0.7, 1))
    assert run_pulse(schema.read_lab(old)) == "hertz"
    assert run_is_complete(old, "file-a", "content-a", "hertz")
    assert not run_is_complete(old, "file-a", "content-a", "load")


def _runs(*pulses):
    return [SimpleNamespace(attrs={} if p is None else {"pulse": p}) for p in pulses]


def test_infer_warns_when_the_recording_was_heard_otherwise_than_the_library(tmp_path):
    rec = tmp_path / "signal.h5"
    with h5py.File(rec, "w") as f:
        f.attrs["pulse"] = "load"
    msg = pulse_mismatch(rec, "lib", _runs("hertz", None))
    assert msg is not None
    assert "pulse=load" in msg and "pulse=hertz" in msg and "--pulse load" in msg
    assert pulse_mismatch(rec, "lib", _runs("load", "load")) is None
    assert "hertz/load" in pulse_mismatch(rec, "lib", _runs("hertz", "load"))


def test_a_measured_recording_is_not_checked(tmp_path):
    rec = tmp_path / "measured.h5"
    with h5py.File(rec, "w") as f:
        f.attrs["creator"] = "a data logger"
    assert pulse_mismatch(rec, "lib", _runs("hertz")) is None
    wav = tmp_path / "rec.wav"
    wav.write_bytes(b"RIFF0000WAVE")
    assert pulse_mismatch(wav, "lib", _runs("hertz")) is None


def test_library_pulse_reaches_the_runs_and_the_index(monkeypatch, tmp_path):
    bank = decay_bank(tmp_path / "bank.h5", 4000.0, band_hz=(10.0, 1000.0))
    seen = []
    monkeypatch.setattr(library, "run_tasks", lambda tasks, **_kw: seen.extend(tasks) or [])
    lib = tmp_path / "lib"
    args = ["library", str(PAPER), "-o", str(lib), "--bank", str(bank), "--filling",
            "0.3:0.3:1", "--speed-fraction", "0.7:0.7:1", "--seeds", "1"]  # fmt: skip
    r = CliRunner().invoke(main, [*args, "--pulse", "load"])
    assert r.exit_code == 0, r.output
    (task,) = seen
    assert task.args[-1] == "load"
    assert json.loads((lib / "library.json").read_text())["pulse"] == "load"
    seen.clear()
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    assert seen[0].args[-1] == "hertz"
    r = CliRunner().invoke(main, [*args, "--pulse", "impulse"])
    assert r.exit_code != 0 and "impulse" in r.output


def test_an_unknown_pulse_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="pulse='impulse' is not one of"):
        library.build_library(PAPER, tmp_path / "l", bank=tmp_path / "b.h5", pulse="impulse")
