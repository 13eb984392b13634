"""Ctrl-C stops ``millac library`` within seconds, keeps the finished runs, and a rerun
continues from them.

The build runs in a subprocess of its own session; SIGINT goes to its whole process group,
as a terminal's Ctrl-C does (the command and any workers). No pass reads the clock: that
the command stopped is told by the runs it left unfinished; the 120 s limit is a guard
against a hang only (it stops in about 1 s).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from millacoustic import schema
from millacoustic.lab.shellmodel import ShellModel

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
FS = 8000.0
TINY = ["mill.diameter_m=0.6", "simulation.duration_s=1.0", "simulation.settle_s=0.3"]
#: a hang guard only, never a speed test: that the command stopped on the interrupt is told
#: by the runs it did not finish (fewer kept than planned), whatever the machine's load
HANG_GUARD_S = 120.0


def _bank(path):
    phi = np.arange(0.0, 360.0, 5.0)
    ir = ShellModel(lowpass_hz=3000.0, damping_ratio=0.1).impulse_response(phi, FS, 800)
    n = phi.size
    q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
    q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
    schema.write_bank(path, ir, phi, np.array([20.0, 3000.0]), FS, quality=q)


def _default_sigint():
    """In the child before exec: SIGINT at its default, as in a terminal (a suite started
    as a shell's background job has it ignored, and the child would inherit that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _ctrl_c_once(cmd, started, what: str, *, poll_s: float = 0.1) -> tuple[int, str]:
    """Run ``cmd`` in a session of its own and, as soon as ``started()`` is true, send
    SIGINT to its process group (a terminal's Ctrl-C); its exit status and output.

    The wait for ``started()`` has no time limit (the command is finite: it ends when
    ``started()`` holds or the command exits, which fails the test); after the interrupt,
    :data:`HANG_GUARD_S` guards against a hang."""
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        preexec_fn=_default_sigint,
    )
    try:
        while not started() and proc.poll() is None:
            time.sleep(poll_s)
        assert proc.poll() is None, proc.communicate()[0].decode()
        os.killpg(proc.pid, signal.SIGINT)
        try:
            out = proc.communicate(timeout=HANG_GUARD_S)[0]
        except subprocess.TimeoutExpired:
            pytest.fail(f"{what} still running {HANG_GUARD_S:g} s after SIGINT")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    return proc.returncode, out.decode()


def _command(lib, bank, workers, runs=2):
    args = ["library", str(PAPER), "-o", str(lib), "--bank", str(bank)]
    args += ["--filling", f"0.25:0.35:{runs}", "--speed-fraction", "0.7:0.7:1", "--seeds", "1"]
    for s in TINY:
        args += ["--set", s]
    args += ["--profile", "config", "--workers", str(workers), "--no-progress"]
    return [sys.executable, "-c", "from millacoustic.cli import main; main()", *args]


def _interrupt_after_first_run(tmp_path, workers, runs=2):
    """Interrupt a build of ``runs`` runs as soon as its first run is kept. With ``w``
    parallel workers up to ``w`` runs may finish together, so ``runs`` must exceed the
    workers: the runs started after the first ones are the unfinished ones."""
    bank = tmp_path / "bank.h5"
    _bank(bank)
    lib = tmp_path / "lib"
    # the build is finite: the wait ends when a run is kept or the command exits
    code, text = _ctrl_c_once(
        _command(lib, bank, workers, runs), lambda: list(lib.glob("run_*.h5")), "millac library"
    )
    assert code == 130, text
    assert "Traceback" not in text
    kept = sorted(p.name for p in lib.glob("run_*.h5"))
    assert 1 <= len(kept) <= max(workers, 1) < runs
    for name in kept:
        schema.read_lab(lib / name, stage=schema.STAGE_LIBRARY)  # complete, readable
    assert f"{len(kept)} of {runs} runs are complete and kept" in text
    # no scratch folder, staging folder or temporary file is left behind
    assert [p.name for p in lib.iterdir() if p.name.startswith(".")] == []
    assert ".partial.h5" not in text
    return lib, bank, kept


def test_ctrl_c_stops_an_in_process_library_build_and_a_rerun_continues(tmp_path):
    lib, bank, kept = _interrupt_after_first_run(tmp_path, workers=0)
    mtimes = {n: (lib / n).stat().st_mtime_ns for n in kept}
    r = subprocess.run(_command(lib, bank, 0), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"skipped: {len(kept)}" in r.stdout and f"built: {2 - len(kept)}" in r.stdout
    assert {n: (lib / n).stat().st_mtime_ns for n in kept} == mtimes
    assert len(json.loads((lib / "library.json").read_text())["runs"]) == 2


@pytest.mark.slow  # a LocalCluster's start-up takes 30-50 s on a loaded machine
def test_ctrl_c_stops_a_local_cluster_library_build(tmp_path):
    # two workers run two runs at once: four runs, so that the second pair is unfinished
    _interrupt_after_first_run(tmp_path, workers=2, runs=4)


def test_a_damaged_kept_simulation_is_simulated_again(tmp_path, caplog):
    """A kept simulation whose bytes were damaged on disk is simulated again, said, instead
    of failing the run on every rerun."""
    import logging

    from io_helpers import chunk_offset

    from millacoustic.inverse.library import library_run

    bank = tmp_path / "bank.h5"
    _bank(bank)
    sims = tmp_path / "sims"
    out = tmp_path / "run.h5"
    args = (str(PAPER), TINY, str(bank), str(out), 0.3, 0.7, 0, str(sims))
    first = library_run(*args)
    (sim,) = sims.glob("*.sim.h5")
    off, size = chunk_offset(sim, "shell/load")
    with open(sim, "r+b") as fh:  # flip bytes inside the first chunk of the load
        fh.seek(off + size // 2)
        fh.write(b"\xff\x00\xff\x00")
    out.unlink()
    with caplog.at_level(logging.WARNING, logger="millac"):
        again = library_run(*args)
    assert "simulated again" in caplog.text and sim.name in caplog.text
    assert again["power_w"] == pytest.approx(first["power_w"])
    schema.read_lab(out)


def _finished_rows(out):
    """The series' kept rows: not the hidden temporary file a row is written through
    (pathlib's glob matches names that begin with a dot)."""
    return sorted(
        p.name for p in (out / "series-runs").glob("*.json") if not p.name.startswith(".")
    )


def test_ctrl_c_stops_a_series_and_a_rerun_runs_only_the_rest(tmp_path):
    series = tmp_path / "s.yaml"
    series.write_text(
        f"base: {PAPER}\n"
        "overrides: [mill.diameter_m=0.6, simulation.duration_s=0.5, simulation.settle_s=0.3]\n"
        "series:\n  speed: {key: mill.speed_fraction_critical, values: [0.6, 0.7, 0.8]}\n"
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "from millacoustic.cli import main; main()", "series",
           str(series), "-o", str(out), "--workers", "0"]  # fmt: skip
    code, text = _ctrl_c_once(cmd, lambda: _finished_rows(out), "millac series", poll_s=0.05)
    assert code == 130 and "Traceback" not in text, text
    kept = _finished_rows(out)
    assert 1 <= len(kept) < 3 and not (out / "series.json").exists()
    assert "kept in" in text
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} finished run(s) of an earlier, stopped series reused" in r.stderr
    rows = json.loads((out / "series.json").read_text())["runs"]
    assert [row["value"] for row in rows] == [0.6, 0.7, 0.8]
