"""Faults at the edges: interrupted runs, killed runs, full disks, odd output paths, damaged
and incomplete inputs, non-finite outputs, runs too large to start (docs/stability.md)."""

from __future__ import annotations

import errno
import inspect
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import chunk_offset, mark_incomplete, tiny_bank, tiny_hammer, tiny_signal, tiny_sim
from numpy.testing import assert_array_equal

from millacoustic import schema
from millacoustic.cli import main
from millacoustic.dem import engine as E
from millacoustic.errors import (
    InvalidOutputError,
    OutputExistsError,
    OutputWriteError,
    ResourceLimitError,
    SchemaError,
)

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "hosseini2011.yaml"
TINY = [
    "charge.count=40",
    "simulation.settle_s=0.2",
    "simulation.duration_s=0.3",
    "output.snapshot_rate_hz=10",
]


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _no_temporaries(folder: Path) -> bool:
    return not [p for p in Path(folder).iterdir() if p.name.startswith(".") and ".part" in p.name]


# --------------------------------------------------------------------- interrupted runs
def test_interrupted_force_run_keeps_the_good_output_and_writes_the_partial_beside(
    tmp_path, monkeypatch, caplog
):
    out = tmp_path / "G.h5"
    sets = [x for o in TINY for x in ("--set", o)]
    r = _run("simulate", CONFIG, "-o", out, *sets)
    assert r.exit_code == 0, r.output
    good = out.read_bytes()
    calls = {"n": 0}
    orig = E.Engine.record

    def record(self, rows, n_rows, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return orig(self, rows, n_rows, *args, **kwargs)

    monkeypatch.setattr(E.Engine, "record", record)
    with caplog.at_level("WARNING", logger="millac"):
        r = _run("simulate", CONFIG, "-o", out, *sets, "--force")
    assert r.exit_code == 130 and "interrupted" in r.output
    assert out.read_bytes() == good  # never replaced by the partial run
    part = tmp_path / "G.partial.h5"
    assert "G.partial.h5" in caplog.text and "left as it was" in caplog.text
    assert not schema.read_sim_meta(part).complete
    assert _no_temporaries(tmp_path)


def test_stage_writer_removes_its_temporary_on_any_exception(tmp_path):
    out = tmp_path / "x.h5"
    for exc in (RuntimeError("boom"), KeyboardInterrupt(), SystemExit(3)):
        with pytest.raises(type(exc)):
            with schema.stage_writer(out, "synth") as f:
                f["d"] = np.arange(3.0)
                raise exc
        assert not out.exists() and _no_temporaries(tmp_path)


_WRITER = """
import sys, time
import numpy as np
from millacoustic import schema
from millacoustic.cli.common import _terminate_as_interrupt
with _terminate_as_interrupt():
    try:
        with schema.stage_writer(sys.argv[1], "simulate", keep_partial={keep}) as f:
            f["d"] = np.arange(10.0)
            print("ready", flush=True)
            time.sleep(60)
    except KeyboardInterrupt:
        sys.exit(143)
"""


def _writer(tmp_path, keep: bool):
    out = tmp_path / "w.h5"
    proc = subprocess.Popen(
        [sys.executable, "-c", _WRITER.format(keep=keep), str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "ready"
    return proc, out


def test_sigterm_cleans_up_like_ctrl_c(tmp_path):
    proc, out = _writer(tmp_path, keep=True)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 143
    assert not out.exists() and _no_temporaries(tmp_path)
    with h5py.File(tmp_path / "w.partial.h5") as f:
        assert not f.attrs["complete"] and f.attrs["interrupted_by"] == "Terminated"


def test_sigkill_leaves_a_temporary_that_the_next_run_removes(tmp_path, caplog):
    proc, out = _writer(tmp_path, keep=False)
    proc.kill()
    proc.wait(timeout=30)
    left = [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert len(left) == 1 and str(proc.pid) in left[0].name
    with caplog.at_level("WARNING", logger="millac"):
        schema.check_output(out, force=False)
    assert _no_temporaries(tmp_path) and "killed" in caplog.text
    # a live writer's temporary is left alone
    live = tmp_path / f".w.h5.{os.getpid()}-abcd.part"
    live.write_bytes(b"x")
    schema.check_output(out, force=False)
    assert live.exists()


# --------------------------------------------------------------------- odd output paths
def test_non_regular_outputs_are_refused_even_with_force(tmp_path):
    fifo = tmp_path / "fifo.h5"
    os.mkfifo(fifo)
    with pytest.raises(OutputExistsError, match="not a regular file"):
        schema.check_output(fifo, force=True)
    sets = [x for o in TINY for x in ("--set", o)]
    r = _run("simulate", CONFIG, "-o", "/dev/null", *sets, "--force")
    assert r.exit_code == 2 and "not a regular file" in r.output
    assert Path("/dev/null").is_char_device()


# --------------------------------------------------------------------- full disk
def test_a_full_disk_is_a_one_line_error_naming_the_file(tmp_path, monkeypatch):
    sim, bank = tiny_sim(tmp_path / "sim.h5"), tiny_bank(tmp_path / "bank.h5")
    out = tmp_path / "s.h5"
    out.write_bytes(b"good")
    budget = {"left": 4000}
    orig = schema.GuardedFile.write

    def write(self, b):
        budget["left"] -= memoryview(b).nbytes
        if budget["left"] < 0 and self.error is None:
            self.error = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            raise self.error
        return orig(self, b)

    monkeypatch.setattr(schema.GuardedFile, "write", write)
    r = _run("synth", sim, bank, "-o", out, "--force", "--no-limits")
    assert r.exit_code == 1, r.output
    assert r.output.count("\n") == 1 and "s.h5" in r.output and "No space left" in r.output
    assert out.read_bytes() == b"good" and _no_temporaries(tmp_path)


_FSIZE = """
import resource, signal, sys
import numpy as np
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))
from millacoustic.cli import main
main(sys.argv[1:])
"""


def test_a_file_size_limit_is_an_error_not_a_segfault(tmp_path):
    """HDF5 crashes closing a file after a failed write; the guarded file prevents it."""
    sim = tiny_sim(tmp_path / "sim.h5", n=100_000)
    bank = tiny_bank(tmp_path / "bank.h5")
    out = tmp_path / "s.h5"
    args = ["synth", sim, bank, "-o", out, "--mic-theta-deg", "0", "--mic-theta-deg", "90"]
    r = subprocess.run(
        [sys.executable, "-c", _FSIZE, *map(str, args), "--no-limits"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 1, r.stderr
    assert "s.h5: cannot write the output (File too large)" in r.stderr
    assert not out.exists() and _no_temporaries(tmp_path)
    # without --no-limits the estimate refuses it before any work
    r = subprocess.run(
        [sys.executable, "-c", _FSIZE, *map(str, args)], capture_output=True, text=True
    )
    assert r.returncode == 2 and "free" in r.stderr


# --------------------------------------------------------------------- what is written
def test_non_finite_outputs_are_refused(tmp_path):
    with pytest.raises(InvalidOutputError, match=r"/signal/pressure_pa holds NaN or inf"):
        schema.write_signal(
            tmp_path / "s.h5", np.full(10, np.inf), [0.0], 100.0, t0_s=0, mill_speed_rpm=1,
            lifter_count=0,
        )  # fmt: skip
    assert not (tmp_path / "s.h5").exists() and _no_temporaries(tmp_path)
    # a load of 1e300 N is finite in float64 and infinite as the float32 signal
    sim = tiny_sim(tmp_path / "sim.h5", scale=1e300)
    r = _run("synth", sim, tiny_bank(tmp_path / "b.h5"), "-o", tmp_path / "s.h5")
    assert r.exit_code == 1 and "NaN or infinite" in r.output
    assert not (tmp_path / "s.h5").exists()


def test_units_are_written_cf_and_old_style(tmp_path):
    p = tiny_bank(tmp_path / "b.h5")
    with h5py.File(p) as f:
        assert f["bank/ir"].attrs["units"] == f["bank/ir"].attrs["unit"] == "Pa/(N s)"
        assert f["bank/ir"].fletcher32
    with h5py.File(p, "a") as f:  # a file with only the old attribute still reads
        del f["bank/ir"].attrs["units"]
        assert schema.dataset_unit(f["bank/ir"]) == "Pa/(N s)"
    assert schema.read_bank(p).ir.shape == (4, 32)


# --------------------------------------------------------------------- what is read
@pytest.mark.parametrize(
    "maker, name, reader",
    [
        (tiny_signal, "signal/pressure_pa", schema.read_signal),
        (tiny_bank, "bank/ir", schema.read_bank),
        (tiny_hammer, "hits/pressure_pa", schema.read_hammer),
    ],
)
def test_flipped_bytes_are_caught_naming_file_and_dataset(tmp_path, maker, name, reader):
    p = maker(tmp_path / "x.h5")
    off, size = chunk_offset(p, name)
    raw = bytearray(p.read_bytes())
    for k in range(off + size // 3, off + size // 3 + 4):
        raw[k] ^= 0xFF
    p.write_bytes(bytes(raw))
    with pytest.raises(SchemaError, match=rf"x\.h5: dataset /{name} cannot be read.*checksum"):
        reader(p)


def test_flipped_bytes_in_the_load_field_stop_synth(tmp_path):
    sim = tmp_path / "sim.h5"
    with schema.stage_writer(
        sim, "simulate", attrs={"mill_speed_rpm": 24.0, "lifter_count": 0}
    ) as f:
        schema.write_dataset(
            f, schema.SHELL_LOAD, np.ones((4096, 12)), attrs={"sample_rate_hz": 2560.0, "t0_s": 0.0}
        )
        schema.write_dataset(f, schema.SHELL_BIN_DEG, np.arange(12) * 30.0)
    off, size = chunk_offset(sim, "shell/load")
    raw = bytearray(sim.read_bytes())
    raw[off + size // 2] ^= 0x55
    sim.write_bytes(bytes(raw))
    r = _run("synth", sim, tiny_bank(tmp_path / "b.h5"), "-o", tmp_path / "s.h5")
    assert r.exit_code == 2 and "/shell/load cannot be read" in r.output, r.output


# --------------------------------------------------------------------- incomplete inputs
def test_every_stage_refuses_an_incomplete_input(tmp_path):
    sim = mark_incomplete(tiny_sim(tmp_path / "sim.h5"))
    bank = tiny_bank(tmp_path / "bank.h5")
    r = _run("synth", sim, bank, "-o", tmp_path / "s.h5")
    assert r.exit_code == 2 and "sim.h5: is marked incomplete" in r.output
    assert "--allow-incomplete" in r.output
    hammer = mark_incomplete(tiny_hammer(tmp_path / "hammer.h5"))
    r = _run("fit-tf", hammer, "-o", tmp_path / "b2.h5")
    assert r.exit_code == 2 and "hammer.h5: is marked incomplete" in r.output
    rec = mark_incomplete(tiny_signal(tmp_path / "rec.h5"))
    r = _run("compare", rec, rec, "-o", tmp_path / "cmp")
    assert r.exit_code == 2 and "rec.h5: is marked incomplete" in r.output
    assert not (tmp_path / "cmp").exists()
    r = _run(
        "report", tmp_path / "rep", "--sim", sim, "--bank", bank, "--signal", rec,
        "--measured", rec, "--compare-dir", tmp_path / "cmp",
    )  # fmt: skip
    assert r.exit_code == 2 and "is marked incomplete" in r.output
    r = _run("fit-tf", hammer, "-o", tmp_path / "b2.h5", "--allow-incomplete")
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "b2.h5") as f:
        assert json.loads(f.attrs["incomplete_inputs"]) == ["hammer.h5"]


def test_fit_tf_plot_is_not_overwritten_without_force(tmp_path):
    hammer = tiny_hammer(tmp_path / "hammer.h5")
    png = tmp_path / "bank.png"
    png.write_bytes(b"old plot")
    r = _run("fit-tf", hammer, "-o", tmp_path / "b.h5", "--plot", png)
    assert r.exit_code == 2 and "bank.png: output exists" in r.output
    assert png.read_bytes() == b"old plot" and not (tmp_path / "b.h5").exists()


# --------------------------------------------------------------------- limits
def test_a_run_too_large_is_refused_before_any_work(tmp_path, monkeypatch):
    # "before any work": the balls are never placed (placing millions takes minutes)
    from millacoustic.dem import scene as SC

    def _placed(*a, **k):
        raise AssertionError("balls placed before the run was refused")

    monkeypatch.setattr(SC, "random_positions", _placed)
    r = _run(
        "simulate", CONFIG, "-o", tmp_path / "s.h5", "--set", "charge.ball_diameter_m=1e-4",
        "--set", "simulation.dimensions=3",
    )  # fmt: skip
    assert r.exit_code == 2 and "GiB of memory" in r.output and "--no-limits" in r.output
    monkeypatch.undo()
    sets = [x for o in TINY for x in ("--set", o)]
    r = _run("simulate", CONFIG, "-o", tmp_path / "s.h5", *sets, "--max-hours", "1e-9")
    assert r.exit_code == 2 and "would run for about" in r.output
    sim, bank = tiny_sim(tmp_path / "sim.h5"), tiny_bank(tmp_path / "bank.h5")
    mics = [x for m in range(1000) for x in ("--mic-theta-deg", m * 0.36)]
    r = _run("synth", sim, bank, "-o", tmp_path / "x.h5", *mics, "--max-memory-gb", "0.01")
    assert r.exit_code == 2 and "1000 microphones" in r.output
    with pytest.raises(ResourceLimitError):
        from millacoustic import limits

        limits.check(limits.Estimate("x", 2e9), max_memory_gb=1.0)


def test_the_kernel_returns_to_python_in_short_calls(monkeypatch):
    """Ctrl-C is seen between kernel calls: no call may take the whole run."""
    from millacoustic.config import load_config
    from millacoustic.dem.scene import build

    setup = build(load_config(CONFIG, TINY), np.random.default_rng(0))
    eng = E.Engine(setup.scene, setup.pos, setup.vel)
    calls = []
    orig = E._compiled
    at = list(inspect.signature(E.K.advance.py_func).parameters).index("n_steps")

    def compiled(kernel, model, args):
        fn = orig(kernel, model, args)

        def call(*a):
            calls.append(a[at])
            return fn(*a)

        return call

    monkeypatch.setattr(E, "_compiled", compiled)
    eng.steps_per_call = 7
    monkeypatch.setattr(E, "CALL_BUDGET_S", 0.0)  # adapt to the minimum
    eng.step(30)
    assert eng.g == 30 and len(calls) >= 5 and max(calls) <= 7
    assert eng.steps_per_call == 1
    assert E.FIRST_CALL_PARTICLE_STEPS // 142_838 < 10  # a huge scene starts with a few steps


def test_write_errors_are_recognised():
    assert schema.is_write_error(OSError(errno.ENOSPC, "No space left on device"))
    assert schema.is_write_error(RuntimeError("Can't write data (file write failed: ...)"))
    assert not schema.is_write_error(OSError(errno.ENOENT, "No such file"))
    e = schema.write_error(Path("/x/out.h5"), OSError(errno.EFBIG, "File too large"))
    assert isinstance(e, OutputWriteError) and "/x/out.h5" in str(e)


# --------------------------------------------------------------------- configuration
def _cfg(tmp_path, text: str) -> Path:
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


PAPER = CONFIG.read_text()


@pytest.mark.parametrize(
    "text, match",
    [
        (PAPER.replace("  length_m: 0.3048", "  length_m: 0.3048\n  length_m: 0.5"), "'length_m' is given twice"),
        (PAPER + "\nmill:\n  diameter_m: 2.0\n", "key 'mill' is given twice"),
    ],
)  # fmt: skip
def test_duplicate_keys_and_sections_name_the_key_and_the_lines(tmp_path, text, match):
    r = _run("simulate", _cfg(tmp_path, text), "-o", tmp_path / "s.h5")
    assert r.exit_code == 2 and re.search(match, r.output) and "line" in r.output, r.output


def test_conflicting_set_items_are_errors(tmp_path):
    out = tmp_path / "s.h5"
    r = _run(
        "simulate", CONFIG, "-o", out, "--set", "mill.speed_rpm=20",
        "--set", "mill.speed_fraction_critical=0.8",
    )  # fmt: skip
    assert r.exit_code == 2 and "conflicts with" in r.output
    r = _run(
        "simulate", CONFIG, "-o", out, "--set", "mill.speed_rpm=20", "--set", "mill.speed_rpm=30"
    )
    assert r.exit_code == 2 and "already set" in r.output
    both = PAPER.replace("  speed_rpm: 24", "  speed_rpm: 24\n  speed_fraction_critical: 0.7")
    r = _run("simulate", _cfg(tmp_path, both), "-o", out)
    assert r.exit_code == 2 and "exactly one of 'mill.speed_rpm'" in r.output


def test_unusual_configs_are_warned_about(caplog):
    from millacoustic.config import load_config

    with caplog.at_level("WARNING", logger="millac"):
        load_config(CONFIG, ["mill.speed_fraction_critical=2.3"])
    assert "230 % of its critical speed" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="millac"):
        cfg = load_config(CONFIG, ["charge.filling=1e-9"])
    assert cfg.ball_count == 1 and "gives 1 ball" in caplog.text


@pytest.mark.parametrize(
    "sets, match",
    [
        (["output.shell_bins=.nan"], "shell_bins = nan; expected an integer"),
        (["simulation.seed=.inf"], "seed = inf; expected an integer"),
        (["mill.gravity_m_s2=0"], r"gravity_m_s2 = 0.0 is out of range; allowed \(0"),
        (["simulation.seed=1000000000000000000000000000000"], "seed = 1000000000000000000000000000000 is out of range"),
        (["microphones.theta_deg=[1e400]"], "need finite angles"),
    ],
)  # fmt: skip
def test_former_internal_errors_are_messages(tmp_path, sets, match):
    args = [x for s in sets for x in ("--set", s)]
    r = _run("simulate", CONFIG, "-o", tmp_path / "s.h5", *args)
    assert r.exit_code == 2 and re.search(match, r.output), r.output


def test_a_binary_file_as_config_is_a_message(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_bytes(b"\x7fELF\x02\x01\x01\x00" + bytes(range(256)))
    r = _run("simulate", p, "-o", tmp_path / "s.h5")
    assert r.exit_code == 2 and "binary file" in r.output
    p.write_bytes(b"mill: \xff\xfe")
    r = _run("simulate", p, "-o", tmp_path / "s.h5")
    assert r.exit_code == 2 and "not UTF-8" in r.output


def test_a_truncated_wav_and_text_angles_are_messages(tmp_path):
    w = tmp_path / "short.wav"
    w.write_bytes(b"RIFF\x16\x00\x00\x00WAVEfmt \x10\x00\x00\x00\x01\x00")  # 26 bytes
    r = _run("compare", w, w, "-o", tmp_path / "o", "--mill-speed-rpm", "24", "--lifters", "12")
    assert r.exit_code == 2 and "short.wav: cannot be read as a WAV file" in r.output
    h = tiny_hammer(tmp_path / "h.h5")
    with h5py.File(h, "a") as f:
        del f["hits/phi_deg"]
        f["hits/phi_deg"] = np.array([b"north"] * 6)
    r = _run("fit-tf", h, "-o", tmp_path / "b.h5")
    assert r.exit_code == 2 and "/hits/phi_deg has dtype" in r.output


def test_ctrl_c_inside_an_hdf5_write_is_held_back_until_the_write_is_done(tmp_path, monkeypatch):
    """An interrupt raised inside HDF5's file callbacks would reach HDF5 as a failed write."""
    from millacoustic.schema import _files

    real = os.pwrite
    hits = {"n": 0}

    def pwrite(fd, data, offset):
        hits["n"] += 1
        if hits["n"] == 3:
            raise KeyboardInterrupt
        return real(fd, data, offset)

    monkeypatch.setattr(_files.os, "pwrite", pwrite)
    out = tmp_path / "x.h5"
    with pytest.raises(KeyboardInterrupt):
        with schema.stage_writer(out, "simulate", keep_partial=True) as f:
            schema.write_array(f, "d", np.arange(100_000.0))
            f.flush()
            schema.check_writable(f)
    monkeypatch.undo()
    with h5py.File(tmp_path / "x.partial.h5") as f:  # intact: the interrupted write was redone
        assert_array_equal(f["d"][()], np.arange(100_000.0))
    assert _no_temporaries(tmp_path)
