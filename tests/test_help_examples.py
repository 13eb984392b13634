"""Every ``--help`` example of every command parses; compare's examples run on tiny inputs."""

from __future__ import annotations

import re
import shlex

import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import mill_signal
from scipy.io import wavfile
from synthetic import mill_like_pressure

from millacoustic.analysis import add_buzzer
from millacoustic.cli import main


def examples(name: str) -> list[list[str]]:
    """The example command lines of ``millac NAME --help`` (continuation lines joined)."""
    text = CliRunner().invoke(main, [name, "--help"], terminal_width=200).output
    body = text.split("Examples:", 1)[1].split("\n\n", 1)[0]
    lines, cur = [], ""
    for raw in body.splitlines():
        line = raw.strip()
        if not line:
            continue
        cur = f"{cur} {line}" if cur else line
        if cur.endswith("\\"):
            cur = cur[:-1].rstrip()
            continue
        lines.append(cur)
        cur = ""
    out = [shlex.split(x) for x in lines]
    assert out and all(x[:2] == ["millac", name] for x in out), lines
    return [x[2:] for x in out]


@pytest.mark.parametrize("name", sorted(main.commands))
def test_every_help_example_parses(name):
    cmd = main.commands[name]
    for args in examples(name):
        # parses every option and argument (types, choices, required) without running
        ctx = cmd.make_context(name, list(args), obj={})
        assert ctx.params is not None


def test_compare_examples_run(tmp_path, monkeypatch):
    fs = 8000.0
    g = np.random.default_rng(0)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    (tmp_path / "out").mkdir()

    def sig(path, p, stage, mics=(7.5,), attrs=None):
        mill_signal(path, p, fs, stage=stage, attrs=attrs, mics=mics)

    def mill(seconds=12.0):
        return mill_like_pressure(g, duration_s=seconds, sample_rate_hz=fs, period_s=2.5)

    sig("signal.h5", mill(), "synth")
    sig("data/measured.h5", mill(), "recording")
    lab = add_buzzer(
        mill(),
        fs,
        pass_times_s=0.2 + 2.5 * np.arange(5),
        freq_hz=3000.0,
        duration_s=0.1,
        amplitude_pa=3.0,
    )
    sig("lab.h5", np.vstack([mill(), lab]), "recording", mics=(7.5, 97.5))
    wavfile.write("recording.wav", int(fs), (0.05 * mill() * 32767).astype(np.int16))
    t = np.arange(int(2 * fs)) / fs
    wavfile.write(
        "calibrator.wav", int(fs), (0.3 * np.sin(2e3 * np.pi * t) * 32767).astype(np.int16)
    )
    for args in examples("compare"):
        r = CliRunner().invoke(main, ["-q", "compare", *args, "--no-figures"])
        assert r.exit_code == 0, (args, r.output)


@pytest.mark.parametrize("name", sorted(main.commands))
def test_help_examples_keep_their_lines(name):
    """An example continued with a single backslash in the docstring (a Python line
    continuation, not a shown one) runs into the next line with a gap of spaces."""
    text = CliRunner().invoke(main, [name, "--help"], terminal_width=200).output
    body = text.split("Examples:", 1)[1].split("\n\n", 1)[0]
    for line in body.splitlines():
        assert not re.search(r"\S {4,}\S", line), line
