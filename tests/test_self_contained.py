"""Stage files must hold their own data: external links, external storage and virtual
datasets are refused by every reader (they would read other files' bytes unhashed)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from millacoustic.errors import SchemaError
from millacoustic.schema import read_hammer, write_hammer

FS = 1000.0


@pytest.fixture
def hammer(tmp_path):
    p = tmp_path / "hammer.h5"
    rng = np.random.default_rng(0)
    write_hammer(p, rng.normal(size=(2, 300)), rng.normal(size=(2, 300)), [0.0, 90.0], FS)
    read_hammer(p)  # valid as written
    return p


def _replace(p, name, make):
    """Replace dataset ``name`` of ``p`` by ``make(f, name, data)``, keeping its attributes."""
    with h5py.File(p, "a") as f:
        data = f[name][()]
        attrs = {k: v for k, v in f[name].attrs.items() if k not in ("DIMENSION_LIST",)}
        del f[name]
        make(f, name, data)
        if isinstance(f.get(name, getlink=True), h5py.HardLink):
            for k, v in attrs.items():
                f[name].attrs[k] = v


def test_external_storage_is_refused(hammer, tmp_path):
    secret = tmp_path / "secret.bin"
    secret.write_bytes(np.arange(600, dtype="<f8").tobytes())

    def make(f, name, data):
        f.create_dataset(name, shape=data.shape, dtype="<f8", external=[(str(secret), 0, 4800)])

    _replace(hammer, "hits/force_n", make)
    with pytest.raises(SchemaError, match=r"hits/force_n keeps its data in other files.*secret"):
        read_hammer(hammer)


def test_external_link_is_refused(hammer, tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as g:
        g["x"] = np.zeros((2, 300))

    def make(f, name, data):
        f[name] = h5py.ExternalLink(str(other), "x")

    _replace(hammer, "hits/pressure_pa", make)
    with pytest.raises(SchemaError, match=r"hits/pressure_pa is an external link to .*other"):
        read_hammer(hammer)


def test_virtual_dataset_is_refused(hammer, tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as g:
        g["x"] = np.ones((2, 300))

    def make(f, name, data):
        layout = h5py.VirtualLayout(shape=data.shape, dtype="f8")
        layout[:] = h5py.VirtualSource(str(other), "x", shape=data.shape)
        f.create_virtual_dataset(name, layout)

    _replace(hammer, "hits/force_n", make)
    with pytest.raises(SchemaError, match=r"hits/force_n is a virtual dataset mapped from"):
        read_hammer(hammer)


def test_soft_link_loop_does_not_hang(hammer):
    with h5py.File(hammer, "a") as f:
        f["loop"] = h5py.SoftLink("/loop")
        f["extra/again"] = h5py.SoftLink("/extra")
    assert read_hammer(hammer).force_n.shape == (2, 300)
