"""Every dataset of every stage file has named dimensions and units in xarray.

The files are made by the stages themselves (simulate with lifters and exact shell orders,
fit-tf with its modal model and quality tables, synth, compare, a state and a library
run), so a dataset added to any of them without its axes or units fails here.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from io_helpers import tiny_hammer, tiny_signal

from millacoustic import schema
from millacoustic.analysis.stage import compare
from millacoustic.config import load_config
from millacoustic.dem.stage import simulate
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.synthesis.stage import synth
from millacoustic.tf.stage import fit_tf

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")

ROOT = Path(__file__).resolve().parents[1]
TINY = ["charge.count=40", "simulation.settle_s=0.2", "simulation.duration_s=0.6"]
BAD_DIM = re.compile(r"^(phony_dim_\d+|dim\d+_\d+)$")


@pytest.fixture(scope="module")
def stage_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("dims")
    simulate(
        load_config(ROOT / "configs" / "hosseini2011.yaml", [*TINY, "output.snapshot_rate_hz=10"]),
        d / "sim.h5",
        progress=False,
    )
    h = simulate_hammer_test(
        ShellModel(), [0, 30, 60, 90, 120, 150, 180], 3, duration_s=0.25,
        rng=np.random.default_rng(1),
    )  # fmt: skip
    schema.write_hammer(d / "hammer.h5", h.force_n, h.pressure_pa, h.phi_deg, h.sample_rate_hz)
    fit_tf(d / "hammer.h5", d / "bank.h5", ir_length_s=0.05)
    synth(d / "sim.h5", d / "bank.h5", d / "signal.h5")
    tiny_signal(d / "rec.h5")
    compare(d / "rec.h5", d / "rec.h5", d / "cmp")
    n, mics, bands = 36, 1, 3
    lab = {
        schema.LAB_ANGLE.path: np.arange(n) * 10.0 + 5.0,
        schema.LAB_LOAD.path: np.ones(n),
        schema.LAB_DYNAMIC.path: np.ones(n),
        schema.LAB_DYNAMIC_UNC.path: np.ones(n),
        schema.OBS_POWER.path: np.ones((mics, bands, n)),
        schema.OBS_BANDS.path: np.array([[100.0, 200.0], [200.0, 400.0], [400.0, 800.0]]),
        schema.OBS_ENVELOPE.path: np.ones((mics, bands, n)),
    }
    schema.write_lab(d / "run.h5", schema.STAGE_LIBRARY, lab, attrs={"filling": 0.3})
    return [
        d / "sim.h5",
        tiny_hammer(d / "tiny_hammer.h5"),
        d / "hammer.h5",
        d / "bank.h5",
        d / "signal.h5",
        d / "cmp" / "compare.h5",
        d / "run.h5",
    ]


def _groups_and_arrays(path):
    groups, arrays = set(), {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            groups.add(obj.parent.name)
            is_dim_only = obj.attrs.get("CLASS") == b"DIMENSION_SCALE" and b"not a netCDF" in bytes(
                obj.attrs.get("NAME", b"")
            )
            if not is_dim_only:
                arrays[name] = obj.dtype.kind

    with h5py.File(path) as f:
        f.visititems(visit)
    return groups, arrays


def test_the_fixture_holds_the_extension_datasets(stage_files):
    names = {p.name: set(_groups_and_arrays(p)[1]) for p in stage_files}
    assert {"shell/orders_n", "lifters/face_n", "lifters/theta_deg"} <= names["sim.h5"]
    assert {"model/order_ir", "quality/coherence", "quality/snr_db"} <= names["bank.h5"]
    assert {"a/orders/amplitude", "pair/order"} <= names["compare.h5"]
    assert {"observation/power_pa2", "lab/load_n"} <= names["run.h5"]


def test_every_numeric_dataset_has_units(stage_files):
    missing = []
    for p in stage_files:
        _, arrays = _groups_and_arrays(p)
        with h5py.File(p) as f:
            missing += [
                f"{p.name}:/{n}"
                for n, k in arrays.items()
                if k in "biuf" and "units" not in f[n].attrs
            ]
    assert missing == []


def test_xarray_names_every_dimension(stage_files):
    bad = []
    for p in stage_files:
        groups, _ = _groups_and_arrays(p)
        for g in sorted(groups):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with xr.open_dataset(p, group=g, engine="h5netcdf", phony_dims="access") as ds:
                    bad += [f"{p.name}:{g}:{k}{ds[k].dims}" for k in ds.variables
                            if any(BAD_DIM.match(str(x)) for x in ds[k].dims)]  # fmt: skip
    assert bad == []


def test_extension_axes_are_labelled_by_their_coordinates(stage_files):
    sim, bank = stage_files[0], stage_files[3]
    with xr.open_dataset(sim, group="lifters", engine="h5netcdf") as ds:
        assert ds["face_n"].dims == ("time", "theta_deg") and ds["face_n"].attrs["units"] == "N"
    with xr.open_dataset(sim, group="shell", engine="h5netcdf") as ds:
        assert ds["orders_n"].dims == ("time", "cos_sin", "order")
    with xr.open_dataset(bank, group="quality", engine="h5netcdf") as ds:
        assert ds["coherence"].dims == ("angle", "coherence_freq_hz")
        assert ds["coherence_freq_hz"].attrs["units"] == "Hz"
        assert ds["snr_db"].attrs["units"] == "dB"
