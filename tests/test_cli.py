"""The command line: version, help with examples, one-line errors without tracebacks."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from millacoustic import __version__
from millacoustic.cli import main

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def test_version(runner):
    r = runner.invoke(main, ["--version"])
    assert r.exit_code == 0
    assert __version__ in r.output


@pytest.mark.parametrize("cmd", ["simulate", "fit-tf", "synth", "compare"])
def test_every_command_has_help_with_examples(runner, cmd):
    r = runner.invoke(main, [cmd, "--help"])
    assert r.exit_code == 0
    assert "Examples:" in r.output
    assert f"millac {cmd}" in r.output


def test_bad_config_value_is_one_line_without_traceback(runner, tmp_path):
    r = runner.invoke(
        main,
        [
            "simulate",
            str(PAPER),
            "-o",
            str(tmp_path / "s.h5"),
            "--set",
            "contact.normal_stiffness_n_m=-5",
        ],
    )
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines() if r.stderr else r.output.strip().splitlines()
    assert len(lines) == 1
    assert "contact.normal_stiffness_n_m = -5.0 is out of range; allowed (0, 1e+12]" in lines[0]
    assert "Traceback" not in r.output
    assert not (tmp_path / "s.h5").exists()


def test_unknown_override_key_suggests(runner, tmp_path):
    r = runner.invoke(
        main, ["simulate", str(PAPER), "-o", str(tmp_path / "s.h5"), "--set", "mill.sped_rpm=20"]
    )
    assert r.exit_code == 2
    assert "did you mean 'speed_rpm'" in r.output


def test_missing_input_files_are_named(runner, tmp_path):
    r = runner.invoke(main, ["simulate", str(tmp_path / "none.yaml"), "-o", str(tmp_path / "s.h5")])
    assert r.exit_code == 2
    assert "none.yaml: cannot read the configuration" in r.output
    r = runner.invoke(main, ["fit-tf", str(tmp_path / "none.h5"), "-o", str(tmp_path / "b.h5")])
    assert r.exit_code != 0
    assert "none.h5" in r.output
    assert "Traceback" not in r.output
