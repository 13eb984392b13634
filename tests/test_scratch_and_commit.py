"""Folder commits hold every signal, on every thread; scratch folders of stopped runs are
cleaned by the next run."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time

import pytest

from millacoustic.outfolder import _signals_held, clean_stale_scratch, staged_folder

HOST = socket.gethostname()
DEAD_PID = 2**22 + 12345  # above the usual pid_max: never a live process


@pytest.fixture(autouse=True)
def _sigint_raises():
    """SIGINT raises KeyboardInterrupt here even where the suite was started with it
    ignored (a shell's background job inherits SIGINT ignored)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


class _Sender:
    """A thread started before the commit (as dask's or a progress bar's are: a thread
    made inside the commit would inherit its blocked signal mask) that sends ``sig`` to
    the process when asked."""

    def __init__(self, sig):
        self.go = threading.Event()
        self.sent = threading.Event()
        self.sig = sig
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        self.go.wait(10)
        os.kill(os.getpid(), self.sig)
        self.sent.set()

    def send(self):
        self.go.set()
        self.sent.wait(10)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_sent_from_another_thread_waits_for_the_commit(sig):
    sender = _Sender(sig)
    reached_end = False
    old = signal.signal(signal.SIGTERM, lambda s, f: (_ for _ in ()).throw(KeyboardInterrupt()))
    try:
        with pytest.raises(KeyboardInterrupt):
            with _signals_held():
                sender.send()
                for _ in range(200):  # bytecodes, and sleeps: the handler has had its chance
                    time.sleep(0.001)
                reached_end = True
    finally:
        signal.signal(signal.SIGTERM, old)
    assert reached_end


def test_an_interrupted_commit_is_whole(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a")
    (out / "done.json").write_text("old")
    sender = _Sender(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with staged_folder(
            out, ["a.txt", "b.txt", "done.json"], marker="done.json", force=True
        ) as st:
            (st / "a.txt").write_text("new a")
            (st / "b.txt").write_text("new b")
            (st / "done.json").write_text("new")
            sender.send()  # from another thread, just before the commit
    # either the commit ran as a whole (then the interrupt) or not at all
    names = {p.name: p.read_text() for p in out.iterdir()}
    assert names in (
        {"a.txt": "new a", "b.txt": "new b", "done.json": "new"},
        {"a.txt": "old a", "done.json": "old"},
    )


def test_stale_scratch_folders_are_removed_and_live_ones_kept(tmp_path):
    dead = tmp_path / f".run-{DEAD_PID}@{HOST}.abc123"
    live = tmp_path / f".run-{os.getpid()}@{HOST}.def456"
    other_host = tmp_path / f".run-{DEAD_PID}@elsewhere.example.ghi789"
    old_unnamed = tmp_path / ".run-k2j4l5"
    new_unnamed = tmp_path / ".run-p9q8r7"
    for d in (dead, live, other_host, old_unnamed, new_unnamed):
        d.mkdir()
        (d / "sim.h5").write_bytes(b"x")
    two_days = time.time() - 2 * 86400
    os.utime(old_unnamed, (two_days, two_days))
    removed = clean_stale_scratch(tmp_path, ".run-")
    assert sorted(p.name for p in removed) == sorted([dead.name, old_unnamed.name])
    assert live.exists() and other_host.exists() and new_unnamed.exists()
    assert not dead.exists() and not old_unnamed.exists()


def test_a_staging_folder_of_a_killed_run_is_removed_by_the_next(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    left = out / f".millac-staging.{DEAD_PID}@{HOST}.x1y2z3"
    left.mkdir()
    (left / "compare.h5").write_bytes(b"half")
    with staged_folder(out, ["r.json"], marker="r.json") as st:
        (st / "r.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == ["r.json"]


@pytest.fixture
def other_process():
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    yield p.pid
    p.kill()
    p.wait()


def test_an_output_another_millac_is_writing_is_refused_even_with_force(tmp_path, other_process):
    from millacoustic.errors import OutputExistsError
    from millacoustic.schema import check_output

    out = tmp_path / "sim.h5"
    out.write_bytes(b"old")
    (tmp_path / f".sim.h5.{other_process}-0123abcd.part").write_bytes(b"being written")
    with pytest.raises(OutputExistsError, match=f"another millac \\(process {other_process}\\)"):
        check_output(out, force=True)
    # once that writer is gone its temporary file is stale: removed, and the output free
    (tmp_path / f".sim.h5.{other_process}-0123abcd.part").rename(
        tmp_path / f".sim.h5.{DEAD_PID}-0123abcd.part"
    )
    assert check_output(out, force=True) == out
    assert not (tmp_path / f".sim.h5.{DEAD_PID}-0123abcd.part").exists()


def test_a_folder_another_millac_is_committing_is_refused(tmp_path, other_process):
    from millacoustic.errors import OutputExistsError

    out = tmp_path / "out"
    (out / f".millac-staging.{other_process}@{HOST}.q1w2e3").mkdir(parents=True)
    with pytest.raises(OutputExistsError, match="is writing this folder now"):
        with staged_folder(out, ["r.json"], marker="r.json") as st:
            (st / "r.json").write_text("{}")
    assert not (out / "r.json").exists()
