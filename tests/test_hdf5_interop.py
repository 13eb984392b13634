"""The stage files open in other tools: xarray (h5netcdf engine) with named dimensions,
coordinates and CF units; compression and checksums on the big datasets (docs/schema.md)."""

from __future__ import annotations

import re
from pathlib import Path

import h5py
import numpy as np
import pytest
from io_helpers import tiny_bank, tiny_hammer, tiny_signal
from numpy.testing import assert_allclose, assert_array_equal

from millacoustic import schema
from millacoustic.config import load_config
from millacoustic.dem.stage import simulate

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "charge.count=40",
    "simulation.settle_s=0.2",
    "simulation.duration_s=0.3",
    "output.snapshot_rate_hz=10",
]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    out = tmp_path_factory.mktemp("interop") / "sim.h5"
    simulate(load_config(ROOT / "configs" / "hosseini2011.yaml", TINY), out, progress=False)
    return out


def test_sim_groups_open_in_xarray_with_dimensions_and_units(sim):
    with xr.open_dataset(sim, group="shell", engine="h5netcdf") as ds:
        assert ds["load"].dims == ("time", "bin_deg")
        assert ds["load"].attrs["units"] == "N"
        assert_allclose(ds["bin_deg"].values, (np.arange(72) + 0.5) * 5.0)
        with h5py.File(sim) as f:
            assert_array_equal(ds["load"].values, f["shell/load"][()])
    with xr.open_dataset(sim, group="mill", engine="h5netcdf") as ds:
        assert ds["power_w"].dims == ("time",) and ds["power_w"].attrs["units"] == "W"
    with xr.open_dataset(sim, group="events", engine="h5netcdf") as ds:
        assert set(ds["t_s"].dims) == {"event"} and ds["impulse_n_s"].attrs["units"] == "N s"
    with xr.open_dataset(sim, group="snapshots", engine="h5netcdf") as ds:
        assert ds["position_m"].dims == ("t_s", "ball", "axis")
        assert ds.sizes["t_s"] == 3
    with xr.open_dataset(sim, engine="h5netcdf") as ds:
        assert ds.attrs["stage"] == "simulate" and ds.attrs["mill_speed_rpm"] == pytest.approx(24.0)


def test_every_array_has_a_dimension_scale(sim, tmp_path):
    for p in (
        sim,
        tiny_bank(tmp_path / "b.h5"),
        tiny_hammer(tmp_path / "h.h5"),
        tiny_signal(tmp_path / "s.h5"),
    ):
        with h5py.File(p) as f:
            for name, (shape, _dt, _u, dims) in schema.describe(f).items():
                if f[name].attrs.get("CLASS") == b"DIMENSION_SCALE":
                    continue
                assert all(dims) and len(dims) == len(shape), (p.name, name, dims)


def test_bank_hammer_and_signal_open_in_xarray(tmp_path):
    with xr.open_dataset(tiny_bank(tmp_path / "b.h5"), group="bank", engine="h5netcdf") as ds:
        assert ds["ir"].dims == ("phi_deg", "tap") and ds["ir"].attrs["units"] == "Pa/(N s)"
        assert_allclose(ds["phi_deg"], [0, 90, 180, 270])
    with xr.open_dataset(tiny_hammer(tmp_path / "h.h5"), group="hits", engine="h5netcdf") as ds:
        assert ds["force_n"].dims == ("hit", "sample") and ds["phi_deg"].dims == ("hit",)


def test_the_docs_example_runs(tmp_path, monkeypatch):
    """The xarray example of docs/schema.md, run as it is written there."""
    text = (ROOT / "docs" / "schema.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    tiny_signal(tmp_path / "signal.h5")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "docs/schema.md", "exec"), ns, ns)  # noqa: S102 (our own docs)
    p = ns["p"]
    assert p.dims == ("mic_theta_deg", "time") and p.attrs["units"] == "Pa"
    assert_allclose(np.diff(p["time"].values[:3]), 1e-3)
    assert float(ns["rms"].sel(mic_theta_deg=7.5)) > 0


def test_big_datasets_are_compressed_and_checksummed(sim):
    with h5py.File(sim) as f:
        for name in ("shell/load", "snapshots/position_m", "events/t_s", "mill/power_w"):
            assert f[name].fletcher32, name
            assert f[name].compression == schema.COMPRESSION["compression"], name
