"""``millac library CONFIG -o LIB --bank BANK`` with the example config's defaults plans
the runs docs/infer.md measured sound (3D, dt 1e-4 s, 8 s after 3 s), not the config's own
30 s 2D slice; --set wins over the profile, and --profile config keeps the config's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from io_helpers import decay_bank

import millacoustic.inverse.library as library
from millacoustic.cli import main
from millacoustic.config import load_config
from millacoustic.errors import ParameterError

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


@pytest.fixture
def planned(monkeypatch, tmp_path):
    """Run ``millac library`` with the task runner replaced: return the planned configs."""
    bank = decay_bank(tmp_path / "bank.h5", 4000.0, band_hz=(10.0, 1000.0))
    seen = []

    def fake_run_tasks(tasks, **_kw):
        seen.extend(tasks)
        return []

    monkeypatch.setattr(library, "run_tasks", fake_run_tasks)

    def run(*extra):
        seen.clear()
        lib = tmp_path / "lib"
        r = CliRunner().invoke(
            main,
            ["library", str(PAPER), "-o", str(lib), "--bank", str(bank), "--filling",
             "0.3:0.3:1", "--speed-fraction", "0.7:0.7:1", "--seeds", "1", *extra],
        )  # fmt: skip
        assert r.exit_code == 0, r.output
        (task,) = seen
        config, overrides = task.args[0], task.args[1]
        return load_config(config, overrides), json.loads((lib / "library.json").read_text())

    return run


def test_the_default_library_is_3d_short_runs(planned):
    cfg, index = planned()
    assert load_config(PAPER).simulation.dimensions == 2  # the config's own run
    s = cfg.simulation
    assert (s.dimensions, s.dt_s, s.duration_s, s.settle_s) == (3, 1e-4, 8.0, 3.0)
    assert index["profile"] == "inverse" and index["overrides"] == []


def test_set_wins_over_the_profile(planned):
    cfg, index = planned("--set", "simulation.duration_s=12")
    assert cfg.simulation.duration_s == 12.0 and cfg.simulation.dimensions == 3
    assert index["overrides"] == ["simulation.duration_s=12"]


def test_profile_config_keeps_the_configs_settings(planned):
    cfg, index = planned("--profile", "config")
    base = load_config(PAPER).simulation
    assert (cfg.simulation.dimensions, cfg.simulation.duration_s) == (
        base.dimensions,
        base.duration_s,
    )
    assert index["profile"] == "config"


def test_an_unknown_profile_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="profile='fast' is not one of"):
        library.build_library(PAPER, tmp_path / "l", bank=tmp_path / "b.h5", profile="fast")


def test_a_library_over_the_contact_model_plans_each_category(monkeypatch, tmp_path):
    """``--vary contact.model=linear,hertz_mindlin``: one run a category (the text kept in
    the run's nuisance and name), each config valid; a category the config does not know
    is refused before any run, naming the key and the value."""
    bank = decay_bank(tmp_path / "bank.h5", 4000.0, band_hz=(10.0, 1000.0))
    seen = []
    monkeypatch.setattr(library, "run_tasks", lambda tasks, **_kw: seen.extend(tasks) or [])
    hm = ["--set", "contact.youngs_modulus_pa=1.5e7", "--set", "contact.poisson_ratio=0.3",
          "--set", "contact.restitution=0.5", "--set", "simulation.dt_s=5e-5"]  # fmt: skip
    base = ["library", str(PAPER), "-o", str(tmp_path / "lib"), "--bank", str(bank),
            "--filling", "0.3:0.3:1", "--speed-fraction", "0.7:0.7:1", "--seeds", "1", *hm]  # fmt: skip
    r = CliRunner().invoke(main, [*base, "--vary", "contact.model=linear,hertz_mindlin"])
    assert r.exit_code == 0, r.output
    nus = [t.args[9] for t in seen]
    assert nus == [{"contact.model": "linear"}, {"contact.model": "hertz_mindlin"}]
    models = {load_config(t.args[0], [*t.args[1], f"contact.model={n['contact.model']}"])
              .contact.model for t, n in zip(seen, nus, strict=True)}  # fmt: skip
    assert models == {"linear", "hertz_mindlin"}
    index = json.loads((tmp_path / "lib" / "library.json").read_text())
    assert [p["contact.model"] for p in index["runs"]] == ["linear", "hertz_mindlin"]
    assert "contact.modelhertz_mindlin" in index["runs"][1]["file"]
    seen.clear()
    r = CliRunner().invoke(main, [*base, "--vary", "contact.model=linear,hertz"])
    assert r.exit_code != 0 and not seen
    assert "contact.model" in r.output and "hertz" in r.output and "Traceback" not in r.output


def test_runs_that_record_before_the_sound_is_steady_are_warned_of():
    """1 s of settling at 24 rpm is 0.4 turn: the sound's angle features still drift; the
    fix names a settling of at least SETTLE_TURNS_MIN turns. The inverse profile's 3 s at
    the paper's 70 % of critical is steady, and so is a faster mill's shorter settling."""
    msg = library.settle_warning(1.0, 24.0)
    assert "0.40 turns at 24 rpm" in msg and "simulation.settle_s=3 or more" in msg
    cfg = load_config(PAPER, list(library.LIBRARY_PROFILES["inverse"]))
    assert library.settle_warning(cfg.simulation.settle_s, cfg.speed_rpm) is None
    assert library.settle_warning(1.0, 80.0) is None  # 1.33 turns
    assert library.settle_warning(0.3, 38.0) is not None  # the 2D benchmarks' 0.6 m mill
