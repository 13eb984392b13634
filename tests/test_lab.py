"""The virtual lab's package: its config is package data, and a failed ``example-data``
leaves no half-made folder and no file of its own behind."""

from __future__ import annotations

from pathlib import Path

import pytest

import millacoustic
from millacoustic.lab import experiment
from millacoustic.lab.experiment import PAPER_CONFIG, make_example_data


def test_the_paper_config_is_package_data():
    assert Path(millacoustic.__file__).parent / "configs" == PAPER_CONFIG.parent
    assert "diameter_m: 1.524" in PAPER_CONFIG.read_text()


@pytest.fixture
def failing_measured(monkeypatch):
    def fail(path, **kw):
        Path(path).write_bytes(b"half")  # a partial file, as an interrupted writer might leave
        raise RuntimeError("the simulation failed")

    monkeypatch.setattr(experiment, "make_measured_recording", fail)


def test_a_failed_run_removes_the_folder_it_made(tmp_path, failing_measured):
    folder = tmp_path / "new" / "ex"
    with pytest.raises(RuntimeError, match="simulation failed"):
        make_example_data(folder)
    assert not (tmp_path / "new").exists()  # the outermost folder it made is gone too


def test_a_failed_run_in_an_existing_folder_keeps_the_folder_and_other_files(
    tmp_path, failing_measured
):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(RuntimeError):
        make_example_data(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_a_failed_measured_run_keeps_an_earlier_hammer_file(tmp_path, failing_measured):
    (tmp_path / "hammer.h5").write_bytes(b"earlier")
    with pytest.raises(RuntimeError):
        make_example_data(tmp_path)  # hammer.h5 exists and is kept (no --force)
    assert (tmp_path / "hammer.h5").read_bytes() == b"earlier"
    assert not (tmp_path / "measured.h5").exists()


def test_an_override_of_a_key_the_experiment_sets_replaces_it():
    """A Hertz-Mindlin charge's ``simulation.dt_s=auto`` replaces the experiment's 1e-4 s
    instead of clashing with it (load_config refuses one key set twice)."""
    from millacoustic.config import load_config

    vx = experiment.VirtualExperiment(duration_s=2.0, settle_s=0.5)
    over = experiment.experiment_overrides(vx, ["simulation.dt_s=auto", "charge.filling=0.25"])
    assert [o for o in over if o.startswith("simulation.dt_s")] == ["simulation.dt_s=auto"]
    cfg = load_config(PAPER_CONFIG, over)
    assert cfg.simulation.dt_s == "auto"
    assert cfg.simulation.duration_s == 2.0 and cfg.charge.filling == 0.25
    plain = load_config(PAPER_CONFIG, experiment.experiment_overrides(vx))
    assert plain.simulation.dt_s == pytest.approx(vx.dt_s)
