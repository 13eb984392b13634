"""Exports: VTK for ParaView, float32 WAV in pascals, CSV tables, vector figures; init-config."""

from __future__ import annotations

import csv
import filecmp
import io
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io.wavfile
from click.testing import CliRunner
from numpy.testing import assert_allclose
from synthetic import mill_like_pressure

from millacoustic import schema
from millacoustic.cli import main
from millacoustic.configs import example_names, example_text
from millacoustic.formats.table import compare_records, csv_text, flatten
from millacoustic.formats.wavfloat import write_wav_float32

ROOT = Path(__file__).resolve().parents[1]
DUMP = ROOT / "tests" / "data" / "lammps" / "drum.dump.gz"


def run(*args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


@pytest.fixture(scope="module")
def lammps_sim(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "sim.h5"
    run("import", "lammps", DUMP, "-o", out, "--mill-speed-rpm", 30, "--mill-diameter-m", 0.2,
        "--axis", "-z", "--dt-s", 1e-5)  # fmt: skip
    return out


def test_vtk_time_series_for_paraview(lammps_sim, tmp_path):
    out = tmp_path / "vtk"
    r = run("export-vtk", lammps_sim, "-o", out, "--every", 10)
    assert "snapshots: 11" in r.output
    for series, n_points in (("charge", 12), ("shell", 72)):
        pvd = ET.parse(out / f"{series}.pvd").getroot()
        ds = pvd.findall(".//DataSet")
        assert len(ds) == 11
        times = [float(d.get("timestep")) for d in ds]
        assert np.all(np.diff(times) > 0)
        first = out / ds[0].get("file")
        head = first.read_bytes()[:4000].decode("latin-1")
        assert re.search(rf'NumberOfPoints="{n_points}"', head)
    head = (out / "charge_00000.vtu").read_bytes()[:4000].decode("latin-1")
    assert 'Name="radius_m"' in head
    # shell points lie on the shell (R = 0.1 m): the coordinates are the appended raw data
    with h5py.File(lammps_sim) as f:
        assert f["shell/load"].shape == (101, 72)
    r = CliRunner().invoke(main, ["export-vtk", str(lammps_sim), "-o", str(out)])
    assert r.exit_code != 0 and "--force" in r.output


def test_float32_wav_holds_pascals(tmp_path):
    x = np.random.default_rng(0).normal(scale=3.0, size=100_001)
    write_wav_float32(tmp_path / "p.wav", lambda a, b: x[a:b], x.size, 25600.0, block=4096)
    fs, y = scipy.io.wavfile.read(tmp_path / "p.wav")
    assert fs == 25600 and y.dtype == np.float32
    assert_allclose(y, x.astype(np.float32))


def test_synth_wav_format_float32(tmp_path):
    # a tiny sim.h5 and bank: a unit impulse of load through a unit bank
    fs = 8000.0
    load = np.zeros((4000, 4), np.float32)
    load[100, 0] = fs  # 1 N s
    with schema.stage_writer(
        tmp_path / "sim.h5",
        schema.STAGE_SIMULATE,
        attrs={"mill_speed_rpm": 24.0, "lifter_count": 0},
    ) as f:
        schema.write_dataset(f, schema.SHELL_LOAD, load, attrs={"sample_rate_hz": fs, "t0_s": 0.0})
        schema.write_dataset(f, schema.SHELL_BIN_DEG, np.array([45.0, 135.0, 225.0, 315.0]))
    ir = np.zeros((4, 64))
    ir[:, 3] = 2.0
    schema.write_bank(
        tmp_path / "bank.h5", ir, [45.0, 135.0, 225.0, 315.0], [10.0, 3000.0], fs,
        quality={k: np.zeros(4) for k in schema.QUALITY_FIELDS},
    )  # fmt: skip
    run("synth", tmp_path / "sim.h5", tmp_path / "bank.h5", "-o", tmp_path / "s.h5",
        "--mic-theta-deg", 45, "--wav", tmp_path / "s.wav", "--wav-format", "float32")  # fmt: skip
    rate, y = scipy.io.wavfile.read(tmp_path / "s.wav")
    sig = schema.read_signal(tmp_path / "s.h5")
    assert y.dtype == np.float32 and rate == 8000
    assert_allclose(y, sig.pressure_pa[0], rtol=1e-6)
    assert y[103] == pytest.approx(2.0, rel=1e-5)  # Pa, not normalised


def test_csv_is_generic_and_compare_writes_one(tmp_path):
    text = csv_text([flatten({"a": {"x_s": 1.5, "h": [1, 2]}, "n": None}), {"b": "z"}])
    rows = list(csv.DictReader(io.StringIO(text)))
    assert rows[0] == {"a.x_s": "1.5", "a.h.0": "1", "a.h.1": "2", "n": "", "b": ""}
    assert rows[1]["b"] == "z"
    g = np.random.default_rng(3)
    for name in ("a", "b"):
        p = mill_like_pressure(g, duration_s=12, sample_rate_hz=2000.0, period_s=2.5)
        schema.write_signal(tmp_path / f"{name}.h5", p[None], [7.5], 2000.0, t0_s=0.0,
                            mill_speed_rpm=24, lifter_count=12)  # fmt: skip
    run("compare", tmp_path / "a.h5", tmp_path / "b.h5", "-o", tmp_path / "out",
        "--figure-format", "svg")  # fmt: skip
    rows = list(csv.DictReader(open(tmp_path / "out" / "compare.csv")))
    assert [r["input"] for r in rows] == ["a", "b", "pair"]
    import json

    doc = json.loads((tmp_path / "out" / "compare.json").read_text())
    assert float(rows[0]["period_s"]) == pytest.approx(doc["a"]["period_s"])
    assert float(rows[2]["spectral_correlation"]) == pytest.approx(doc["spectral_correlation"])
    assert compare_records(doc)[2]["input"] == "pair"
    # vector figures, named in compare.json
    for name in doc["figures"].values():
        assert name.endswith(".svg")
        assert (tmp_path / "out" / name).read_text().lstrip().startswith("<?xml")
    assert not list((tmp_path / "out").glob("*.png"))


def test_packaged_configs_are_the_repository_copies():
    names = example_names()
    assert "hosseini2011" in names
    repo = sorted(p.stem for p in (ROOT / "configs").glob("*.yaml"))
    assert names == repo
    for n in names:
        assert filecmp.cmp(ROOT / "configs" / f"{n}.yaml", ROOT / "millacoustic" / "configs" / f"{n}.yaml", shallow=False), n  # fmt: skip


def test_init_config_writes_an_example_that_loads(tmp_path):
    from millacoustic.config import load_config

    run("init-config", tmp_path / "m.yaml")
    assert (tmp_path / "m.yaml").read_text() == example_text("hosseini2011")
    assert load_config(tmp_path / "m.yaml").speed_rpm == 24
    r = CliRunner().invoke(main, ["init-config", str(tmp_path / "m.yaml")])
    assert r.exit_code != 0 and "--force" in r.output
    r = CliRunner().invoke(main, ["init-config", str(tmp_path / "n.yaml"), "--example", "nope"])
    assert r.exit_code != 0 and "hosseini2011" in r.output
    assert "series" in run("init-config", "x", "--list").output


def test_new_commands_have_help_with_examples():
    for cmd in ("import", "init-config", "export-vtk"):
        r = CliRunner().invoke(main, [cmd, "--help"])
        assert r.exit_code == 0 and "Examples:" in r.output and f"millac {cmd}" in r.output
    out = CliRunner().invoke(main, ["import", "--help"]).output
    for kind in ("lammps", "uff-frf", "tdms-hammer", "mat-recording"):
        assert kind in out
    out = CliRunner().invoke(main, ["synth", "--help"]).output
    assert "--wav-format" in out and "float32" in out
    assert "--figure-format" in CliRunner().invoke(main, ["compare", "--help"]).output


def test_bank_figure_as_pdf_and_as_a_figure(tmp_path):
    from matplotlib.figure import Figure

    from millacoustic import plotting

    ir = np.zeros((3, 256))
    ir[:, 2] = 1.0
    args = (ir, [0.0, 120.0, 240.0], [10.0, 1000.0], 4000.0)
    kw = {"snr_db": np.ones(3), "validation_error": np.zeros(3)}
    assert isinstance(plotting.plot_bank(None, *args, **kw), Figure)
    plotting.plot_bank(tmp_path / "b.pdf", *args, **kw)
    assert (tmp_path / "b.pdf").read_bytes()[:5] == b"%PDF-"
