"""The stage-file module: atomic writes, provenance, validation errors naming the file."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from millacoustic import schema
from millacoustic.errors import OutputExistsError, SchemaError


def _bank(tmp_path, **kw):
    p = tmp_path / "bank.h5"
    q = {k: np.zeros(2) for k in schema.QUALITY_FIELDS}
    schema.write_bank(p, np.ones((2, 8)), [0.0, 180.0], [10.0, 5000.0], 25600.0, quality=q, **kw)
    return p


def test_stage_writer_stamps_provenance(tmp_path):
    src = tmp_path / "in.txt"
    src.write_bytes(b"abc")
    out = tmp_path / "x.h5"
    with schema.stage_writer(out, "synth", inputs={"sim": src}, config_text="a: 1") as f:
        f["d"] = 1.0
    with h5py.File(out) as f:
        assert f.attrs["stage"] == "synth"
        assert f.attrs["schema"] == schema.SCHEMA_VERSION
        assert f.attrs["complete"]
        assert f.attrs["config"] == "a: 1"
        inputs = json.loads(f.attrs["inputs"])
        assert inputs == {
            "in.txt": "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        }
        assert json.loads(f.attrs["input_paths"]) == {"sim": str(src)}
        assert "numpy" in json.loads(f.attrs["versions"])
        assert f.attrs["created"].endswith("+00:00")
    assert list(tmp_path.glob("*.part")) == []
    assert out.stat().st_mode & 0o044 == 0o044  # readable by others, like any new file


def test_a_crash_leaves_no_file_and_keeps_the_old_one(tmp_path):
    out = tmp_path / "x.h5"
    out.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with schema.stage_writer(out, "synth", force=True) as f:
            f["d"] = 1.0
            raise RuntimeError("boom")
    assert out.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.h5"]


def test_keep_partial_leaves_a_readable_incomplete_file(tmp_path):
    out = tmp_path / "x.h5"
    out.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        with schema.stage_writer(out, "simulate", keep_partial=True, force=True) as f:
            f["d"] = np.arange(3)
            raise KeyboardInterrupt
    assert out.read_bytes() == b"old"  # the good output is never replaced by a partial one
    with h5py.File(tmp_path / "x.partial.h5") as f:
        assert not f.attrs["complete"]
        np.testing.assert_array_equal(f["d"][...], [0, 1, 2])


def test_existing_output_needs_force(tmp_path):
    p = _bank(tmp_path)
    with pytest.raises(OutputExistsError, match="pass --force"):
        _bank(tmp_path)
    _bank(tmp_path, force=True)
    with pytest.raises(OutputExistsError, match="does not exist"):
        schema.check_output(tmp_path / "no" / "x.h5", force=False)
    assert p.exists()


def test_bank_round_trip(tmp_path):
    p = _bank(tmp_path)
    b = schema.read_bank(p)
    assert b.ir.shape == (2, 8)
    assert b.sample_rate_hz == 25600.0
    np.testing.assert_array_equal(b.phi_deg, [0.0, 180.0])


def test_reader_errors_name_file_and_dataset(tmp_path):
    p = tmp_path / "h.h5"
    with h5py.File(p, "w") as f:
        f.attrs["stage"] = "recording"
        f.attrs["schema"] = 1
        f.attrs["sample_rate_hz"] = 1000.0
        f["hits/force_n"] = np.zeros((2, 10))
        f["hits/phi_deg"] = np.zeros(2)
    with pytest.raises(SchemaError, match=r"h\.h5: dataset /hits/pressure_pa is missing"):
        schema.read_hammer(p)


def test_unknown_schema_and_wrong_stage_are_refused(tmp_path):
    p = _bank(tmp_path)
    with h5py.File(p, "a") as f:
        f.attrs["schema"] = 7
    with pytest.raises(SchemaError, match="schema=7 is not known.*expected one of \\[1\\]"):
        schema.read_bank(p)
    with h5py.File(p, "a") as f:
        f.attrs["schema"] = 1
    with pytest.raises(
        SchemaError, match="stage='fit-tf'; expected one of \\['synth', 'recording'\\]"
    ):
        schema.read_signal(p)


def test_not_hdf5_and_missing(tmp_path):
    p = tmp_path / "x.h5"
    p.write_text("hello")
    with pytest.raises(SchemaError, match="is not an HDF5 file"):
        schema.read_bank(p)
    with pytest.raises(SchemaError, match="no such file"):
        schema.read_bank(tmp_path / "none.h5")


def test_hammer_validation(tmp_path):
    p = tmp_path / "h.h5"
    schema.write_hammer(p, np.zeros((2, 10)), np.zeros((2, 9)), [0.0, 10.0], 1000.0)
    with pytest.raises(SchemaError, match="must be equal"):
        schema.read_hammer(p)
    schema.write_hammer(p, np.zeros((2, 10)), np.zeros((2, 10)), [0.0, 360.0], 1000.0, force=True)
    with pytest.raises(SchemaError, match="in \\[0, 360\\)"):
        schema.read_hammer(p)
    schema.write_hammer(p, np.zeros((2, 10)), np.zeros((2, 10)), [0.0, 10.0], 1000.0, force=True)
    with h5py.File(p, "a") as f:  # the writer refuses NaN (tests/test_safety.py)
        f["hits/force_n"][0, 3] = np.nan
    with pytest.raises(SchemaError, match="/hits/force_n holds 1 NaN"):
        schema.read_hammer(p)


def test_signal_round_trip_keeps_float32(tmp_path):
    p = tmp_path / "s.h5"
    x = np.random.default_rng(0).standard_normal((2, 100)).astype(np.float32)
    schema.write_signal(p, x, [7.5, 90.0], 25600.0, t0_s=5.0, mill_speed_rpm=24.0, lifter_count=12)
    s = schema.read_signal(p)
    assert s.pressure_pa.dtype == np.float32
    np.testing.assert_array_equal(s.pressure_pa, x)
    assert (s.t0_s, s.mill_speed_rpm, s.lifter_count) == (5.0, 24.0, 12)


def test_sim_meta_of_a_hand_made_file(tmp_path):
    p = tmp_path / "sim.h5"
    with h5py.File(p, "w") as f:
        f.attrs.update(
            {"stage": "simulate", "schema": 1, "mill_speed_rpm": 24.0, "lifter_count": 12}
        )
        d = f.create_dataset("shell/load", data=np.zeros((50, 4), np.float32))
        d.attrs.update({"sample_rate_hz": 2560.0, "t0_s": 5.0})
        f["shell/bin_deg"] = [45.0, 135.0, 225.0, 315.0]
    m = schema.read_sim_meta(p)
    assert (m.n_samples, m.sample_rate_hz, m.t0_s, m.lifter_count) == (50, 2560.0, 5.0, 12)
    assert m.mic_theta_deg is None
    with h5py.File(p, "a") as f:
        del f["shell/bin_deg"]
        f["shell/bin_deg"] = [0.0, 1.0]
    with pytest.raises(SchemaError, match="/shell/bin_deg has 2 entries for 4 columns"):
        schema.read_sim_meta(p)
