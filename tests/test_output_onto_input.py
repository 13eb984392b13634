"""No output replaces one of the command's inputs, under any name, even with --force."""

from __future__ import annotations

import os

import numpy as np
import pytest
from click.testing import CliRunner

from millacoustic.cli import main
from millacoustic.errors import OutputExistsError
from millacoustic.schema import read_hammer, write_hammer


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture
def files(tmp_path):
    out = {}
    for name in ("sim.h5", "bank.h5", "hammer.h5", "cfg.yaml"):
        p = tmp_path / name
        p.write_bytes(b"original " + name.encode())
        out[name] = p
    return out


@pytest.mark.parametrize(
    "args, victim",
    [
        (("simulate", "{cfg.yaml}", "-o", "{cfg.yaml}", "--force"), "cfg.yaml"),
        (("synth", "{sim.h5}", "{bank.h5}", "-o", "{sim.h5}", "--force"), "sim.h5"),
        (("synth", "{sim.h5}", "{bank.h5}", "-o", "{bank.h5}", "--force"), "bank.h5"),
        (("synth", "{sim.h5}", "{bank.h5}", "-o", "s.h5", "--wav", "{sim.h5}"), "sim.h5"),
        (("fit-tf", "{hammer.h5}", "-o", "{hammer.h5}", "--force"), "hammer.h5"),
        (("fit-tf", "{hammer.h5}", "-o", "b.h5", "--plot", "{hammer.h5}"), "hammer.h5"),
        (("import", "mat-hammer", "{hammer.h5}", "-o", "{hammer.h5}", "--force"), "hammer.h5"),
    ],
)
def test_an_output_onto_an_input_is_refused(files, args, victim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = [str(files[a[1:-1]]) if a.startswith("{") else a for a in args]
    r = run(*argv)
    assert r.exit_code != 0
    assert "is the input" in r.output and "nothing was written" in r.output
    assert files[victim].read_bytes() == b"original " + victim.encode()


@pytest.mark.parametrize("how", ["hardlink", "symlink", "dotted"])
def test_the_same_file_under_another_name_is_refused(files, tmp_path, how):
    sim = files["sim.h5"]
    alias = tmp_path / "alias.h5"
    if how == "hardlink":
        os.link(sim, alias)
    elif how == "symlink":
        alias.symlink_to(sim)
    else:
        alias = tmp_path / "." / "sub" / ".." / "sim.h5"
        (tmp_path / "sub").mkdir()
    r = run("synth", sim, files["bank.h5"], "-o", alias, "--force")
    assert r.exit_code != 0 and "is the input" in r.output
    assert sim.read_bytes() == b"original sim.h5"


def test_two_outputs_onto_one_file_are_refused(files, tmp_path):
    r = run("synth", files["sim.h5"], files["bank.h5"], "-o", tmp_path / "s.h5", "--wav",
            tmp_path / "s.h5")  # fmt: skip
    assert r.exit_code != 0 and "name the same file" in r.output


def test_the_stage_writer_refuses_to_write_onto_an_input(tmp_path):
    src = tmp_path / "hammer.h5"
    rng = np.random.default_rng(0)
    write_hammer(src, rng.normal(size=(1, 300)), rng.normal(size=(1, 300)), [0.0], 1e3)
    before = src.read_bytes()
    from millacoustic.schema import STAGE_RECORDING, stage_writer

    with pytest.raises(OutputExistsError, match="is the input"):
        with stage_writer(src, STAGE_RECORDING, force=True, inputs={"hammer": src}):
            pass
    assert src.read_bytes() == before
    read_hammer(src)


@pytest.mark.parametrize("command", ["simulate", "fit-tf"])
def test_an_output_file_given_as_a_folder_is_refused(files, tmp_path, command):
    src = files["cfg.yaml"] if command == "simulate" else files["hammer.h5"]
    r = run(command, src, "-o", f"{tmp_path}/newdir/")
    assert r.exit_code == 2 and "names a folder" in r.output
    assert not (tmp_path / "newdir").exists()
