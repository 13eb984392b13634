"""The library's bank identity (its content, not its file), the bank model infer inverts
through, and the nuisance parameters of ``millac library --vary``."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import library_run_file

from millacoustic import bankmodels, schema
from millacoustic.cli import main
from millacoustic.errors import ParameterError
from millacoustic.inverse import observe as O
from millacoustic.inverse.library import bank_identity, parse_vary, run_is_complete, run_name

FS = 8000.0
PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


def _write_bank(path, ir_scale=1.0):
    phi = np.arange(0.0, 360.0, 30.0)
    t = np.arange(200) / FS
    ir = ir_scale * np.exp(-t / 0.01)[None, :] * np.cos(np.radians(phi))[:, None]
    n = phi.size
    q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
    q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
    schema.write_bank(path, ir, phi, np.array([20.0, 3000.0]), FS, quality=q)


def test_a_bank_written_again_keeps_its_identity_and_another_does_not(tmp_path):
    a, b, c = tmp_path / "a.h5", tmp_path / "b.h5", tmp_path / "c.h5"
    _write_bank(a)
    _write_bank(b)
    with h5py.File(b, "a") as f:  # fitted again a day later from the same hammer test
        f.attrs["created"] = "2031-01-01T00:00:00+00:00"
    _write_bank(c, ir_scale=1.001)
    assert schema.sha256_file(a) != schema.sha256_file(b)
    ida, idb, idc = (bank_identity(schema.read_bank(p)) for p in (a, b, c))
    assert ida == idb and ida != idc


def test_a_run_of_the_same_banks_content_is_finished_whatever_its_files_hash(tmp_path):
    p = library_run_file(tmp_path / run_name(0.3, 0.7, 0))
    assert run_is_complete(p, "file-b", "content-a")  # the same bank, written again
    assert not run_is_complete(p, "file-a", "content-b")  # another bank's content
    assert run_is_complete(p, "file-a") and not run_is_complete(p, "file-b")


def test_infer_inverts_through_the_banks_own_model(monkeypatch):
    """The library was heard through the bank's modal model (synth's default): the
    inversion of a recording must use the same response, not linear interpolation."""
    asked = []

    class Stop(Exception):
        pass

    def get(bank, method="linear"):
        asked.append(method)
        raise Stop

    monkeypatch.setattr(bankmodels, "get", get)
    phi = np.arange(0.0, 360.0, 30.0)
    bank = schema.BankData(np.zeros((12, 8)), phi, np.array([20.0, 3000.0]), FS)
    with_model = schema.BankData(
        np.zeros((12, 8)), phi, np.array([20.0, 3000.0]), FS, model=object()
    )
    for b in (bank, with_model):
        with pytest.raises(Stop):
            O.observe("rec.h5", b)
    assert asked == ["linear", "modal"]


def test_vary_parses_ranges_and_lists_and_names_the_runs():
    assert parse_vary("contact.friction=0.3:0.7:3") == (
        "contact.friction",
        pytest.approx([0.3, 0.5, 0.7]),
    )
    assert parse_vary("contact.model_x=1,2.5") == ("contact.model_x", [1.0, 2.5])
    assert parse_vary("contact.model=linear, hertz_mindlin") == (
        "contact.model",
        ["linear", "hertz_mindlin"],
    )
    for bad in ("contact.friction", "contact.friction=0.3", "k=0.3,b", "=0.3:0.5:2", "k=a,a"):
        with pytest.raises(ParameterError, match="--vary"):
            parse_vary(bad)
    name = run_name(0.3, 0.7, 1, {"contact.friction": 0.5})
    assert name == "run_filling0.3000_speed0.7000_contact.friction0.5_seed1.h5"
    assert run_name(0.3, 0.7, 1) == "run_filling0.3000_speed0.7000_seed1.h5"
    name = run_name(0.3, 0.7, 0, {"contact.model": "hertz_mindlin", "contact.friction": 0.5})
    assert name == (
        "run_filling0.3000_speed0.7000_contact.friction0.5_contact.modelhertz_mindlin_seed0.h5"
    )


def test_library_refuses_a_vary_of_an_unknown_key(tmp_path):
    bank = tmp_path / "bank.h5"
    _write_bank(bank)
    r = CliRunner().invoke(
        main,
        [
            "library",
            str(PAPER),
            "-o",
            str(tmp_path / "lib"),
            "--bank",
            str(bank),
            "--vary",
            "contact.frictoin=0.3:0.7:2",
            "--workers",
            "0",
        ],
    )
    assert r.exit_code != 0 and "frictoin" in r.output and "Traceback" not in r.output
