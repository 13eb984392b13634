"""Files of the user's are never replaced without --force, nor by a broken or half write."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from io_helpers import tiny_hammer

from millacoustic.errors import OutputExistsError
from millacoustic.series import run_series

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


@pytest.mark.parametrize("name", ["series.md", "series.png", "series.json"])
def test_series_refuses_a_folder_holding_one_of_its_files(tmp_path, name):
    s = tmp_path / "s.yaml"
    s.write_text(
        f"base: {PAPER}\nseries:\n  speed: {{key: mill.speed_fraction_critical, values: [0.6]}}\n"
    )
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("the user's")
    with pytest.raises(OutputExistsError, match=f"holds {name}.*--force"):
        run_series(s, out)
    assert (out / name).read_text() == "the user's"
    assert [p.name for p in out.iterdir()] == [name]


@pytest.mark.parametrize("name", ["state.png", "state.h5", "state.json"])
def test_infer_refuses_a_folder_holding_one_of_its_files(tmp_path, name):
    from millacoustic.inverse.infer import infer

    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("the user's")
    with pytest.raises(OutputExistsError, match=f"holds {name}.*--force"):
        infer(tmp_path / "rec.h5", bank=tmp_path / "b.h5", mill=PAPER, outdir=out)
    assert (out / name).read_text() == "the user's"


DUMP = Path(__file__).resolve().parent / "data" / "lammps" / "drum.dump.gz"


@pytest.fixture(scope="module")
def snapshots_sim(tmp_path_factory):
    from click.testing import CliRunner

    from millacoustic.cli import main

    out = tmp_path_factory.mktemp("sim") / "sim.h5"
    r = CliRunner().invoke(main, ["import", "lammps", str(DUMP), "-o", str(out),
                                  "--mill-speed-rpm", "30", "--mill-diameter-m", "0.2",
                                  "--axis", "-z", "--dt-s", "1e-5"])  # fmt: skip
    assert r.exit_code == 0, r.output
    return out


@pytest.mark.parametrize("name", ["shell.pvd", "charge_00003.vtu", "shell_00000.vtu"])
def test_export_vtk_replaces_none_of_an_earlier_exports_files_without_force(
    snapshots_sim, tmp_path, name
):
    from millacoustic.formats.vtk import export_vtk

    out = tmp_path / "vtk"
    out.mkdir()
    (out / name).write_text("the user's")
    with pytest.raises(OutputExistsError, match=f"holds {name}.*--force"):
        export_vtk(snapshots_sim, out, every=10)
    assert (out / name).read_text() == "the user's"


def test_export_vtk_with_force_leaves_no_stale_snapshot(snapshots_sim, tmp_path):
    from millacoustic.formats.vtk import export_vtk

    out = tmp_path / "vtk"
    export_vtk(snapshots_sim, out, every=1)
    n_all = len(list(out.glob("charge_*.vtu")))
    export_vtk(snapshots_sim, out, every=10, force=True)
    names = sorted(p.name for p in out.iterdir())
    assert len([n for n in names if n.startswith("charge_")]) < n_all
    assert not [n for n in names if n.startswith(".")]
    pvd = (out / "charge.pvd").read_text()
    assert all(f"charge_{i:05d}.vtu" in pvd for i in range(len(list(out.glob("charge_*")))))


def test_fit_tf_interrupted_while_plotting_keeps_the_old_bank(tmp_path, monkeypatch):
    import millacoustic.plotting as plotting
    from millacoustic.tf.stage import fit_tf

    hammer = tiny_hammer(tmp_path / "hammer.h5")
    bank, png = tmp_path / "bank.h5", tmp_path / "bank.png"
    fit_tf(hammer, bank, plot=png, ir_length_s=0.05)
    before = bank.read_bytes(), png.read_bytes()

    def interrupted(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plotting, "plot_bank", interrupted)
    with pytest.raises(KeyboardInterrupt):
        fit_tf(hammer, bank, plot=png, ir_length_s=0.04, force=True)
    assert (bank.read_bytes(), png.read_bytes()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bank.h5", "bank.png", "hammer.h5"]


def test_export_vtk_refuses_nan_or_incomplete_snapshots(snapshots_sim, tmp_path):
    import shutil

    import h5py
    from io_helpers import mark_incomplete

    from millacoustic.errors import ParameterError, SchemaError
    from millacoustic.formats.vtk import export_vtk

    nan = tmp_path / "nan.h5"
    shutil.copy(snapshots_sim, nan)
    with h5py.File(nan, "a") as f:
        f["snapshots/position_m"][1, 0, 0] = np.nan
    with pytest.raises(ParameterError, match="nan.h5: /snapshots/position_m holds NaN"):
        export_vtk(nan, tmp_path / "v1")
    assert not (tmp_path / "v1").exists()
    part = mark_incomplete(shutil.copy(snapshots_sim, tmp_path / "part.h5"))
    with pytest.raises(SchemaError, match="part.h5: is marked incomplete"):
        export_vtk(part, tmp_path / "v2")
