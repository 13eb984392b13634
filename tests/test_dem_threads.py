"""The parallel time-step kernel (dem/step_par.py) against the serial one, and --threads."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from dem_helpers import R_BALL, scene, turning_drum
from numpy.testing import assert_array_equal

from millacoustic.cli import main
from millacoustic.dem import step_layout as L
from millacoustic.dem import step_par as KP
from millacoustic.dem import threads as TH
from millacoustic.dem.engine import Engine
from millacoustic.dem.placement import random_positions
from millacoustic.errors import ParameterError

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
TWO = min(2, TH.available())


@pytest.fixture
def small_ok(monkeypatch):
    """Threads for any scene size (the kernel's results do not depend on it)."""
    monkeypatch.setattr(TH, "MIN_BALLS_PER_THREAD", 1)


def _run(sc, pos, vel, threads):
    eng = Engine(sc, pos, vel=vel, threads=threads)
    eng.step(600)
    exact: dict = {}
    rows = np.repeat(np.arange(10), 25)
    acc = eng.record(rows, 10, exact)
    f, i = eng.take_events()
    pairs = eng.hp_id.T[np.arange(eng.hp_id.shape[0])[None, :] < eng.hp_n[:, None]]
    walls = eng.hw_id.T[np.arange(eng.hw_id.shape[0])[None, :] < eng.hw_n[:, None]]
    hist = np.concatenate([pairs, walls])
    return eng, [eng.pos, eng.vel, eng.angvel, eng.frc, eng.trq, *acc, f, i, eng.C], exact, hist


@pytest.mark.parametrize("dims", [2, 3])
def test_threads_are_bit_identical_to_the_serial_kernel(rng, small_ok, dims):
    n = 40
    sc = turning_drum(n, dims=dims)
    sc = replace(sc, mu_roll=0.05, shell_orders=6)
    pos = random_positions(sc.radius, sc.R, sc.length, dims, sc.R - 0.04 - 0.03, rng)
    vel = rng.normal(0, 1.0, (n, 3))
    if dims == 2:
        vel[:, 2] = 0
    e1, a1, x1, h1 = _run(sc, pos, vel, 1)
    e2, a2, x2, h2 = _run(sc, pos, vel, TWO)
    assert e1.threads == 1 and e2.threads == TWO
    assert e1.C[1] > 2  # neighbour lists rebuilt in the kernel
    # pair, shell and lifter contacts, events and exact-angle channels are all exercised
    assert np.any(h1 >= 0) and np.any(h1 < 0)
    assert 2 in set(a1[-2][:, 1].tolist())  # lifter events (shell contacts: the orders)
    assert np.any(x1["orders"] != 0) and np.any(x1["lifters"] != 0)
    for u, v in zip(a1, a2, strict=True):
        assert_array_equal(u, v)
    for k in x1:
        assert_array_equal(x1[k], x2[k])
    assert_array_equal(h1, h2)


def test_more_chunks_than_balls(small_ok):
    # two balls, two chunks, one of them empty after balancing: a head-on collision
    sc = scene(2, dt=5e-5, dims=2)
    x = R_BALL + 1e-4
    pos, vel = [[-x, 0.0], [x, 0.0]], [[0.5, 0.0], [-0.5, 0.0]]
    a = Engine(sc, pos, vel=vel, threads=1)
    b = Engine(sc, pos, vel=vel, threads=TWO)
    a.step(400)
    b.step(400)
    assert a.vel[0, 0] < 0  # they have bounced
    assert_array_equal(a.vel, b.vel)


def test_threads_option_reaches_the_kernel_and_the_file(tmp_path, small_ok, monkeypatch):
    import millacoustic.dem.engine as E

    calls = []
    orig = E._compiled

    def compiled(kernel, model, args):
        fn = orig(kernel, model, args)
        if kernel is not KP.advance_par:
            return fn

        def counting(*a):
            calls.append(a[-6].shape[0] - 1)  # the ranges (bounds; the model comes last)
            return fn(*a)

        return counting

    monkeypatch.setattr(E, "_compiled", compiled)
    sets = [
        "charge.count=40",
        "simulation.settle_s=0.01",
        "simulation.duration_s=0.01",
        "simulation.dt_s=1e-4",
    ]
    args = [x for o in sets for x in ("--set", o)]
    out = tmp_path / "sim.h5"
    res = CliRunner().invoke(
        main, ["simulate", str(CONFIG), "-o", str(out), "--threads", str(TWO), *args]
    )
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert f.attrs["threads"] == TWO
        layer = f.attrs["threading_layer"]
    if TWO > 1:
        assert calls and set(calls) == {TWO}
        assert layer in ("omp", "tbb", "workqueue")
    calls.clear()
    res = CliRunner().invoke(
        main, ["simulate", str(CONFIG), "-o", str(out), "--force", "--threads", "1", *args]
    )
    assert res.exit_code == 0, res.output
    assert not calls
    with h5py.File(out) as f:
        assert f.attrs["threads"] == 1 and f.attrs["threading_layer"] == "serial"
    res = CliRunner().invoke(main, ["simulate", "--help"])
    assert "--threads" in res.output and "--threads 2" in res.output


def test_idle_threads_wait_passively_unless_the_user_chose():
    # spinning idle threads took the cores their partners needed on a busy machine (issue:
    # two threads 14x slower than one); the package asks every OpenMP runtime to sleep
    import os
    import subprocess
    import sys

    from millacoustic import _numba

    # set by importing the kernels, before numba loads the runtime
    env = {k: v for k, v in os.environ.items() if k not in _numba.PASSIVE_WAIT}
    code = "import os, millacoustic.dem.step_par; print(os.environ.get('OMP_WAIT_POLICY'))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "PASSIVE", out.stderr
    env = {}
    assert _numba.wait_passively(env) == {"OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "0"}
    assert env == _numba.PASSIVE_WAIT
    env = {"OMP_WAIT_POLICY": "ACTIVE"}  # the user's choice is kept
    assert _numba.wait_passively(env)["OMP_WAIT_POLICY"] == "ACTIVE"
    assert env["KMP_BLOCKTIME"] == "0"


def test_thread_counts_out_of_range_are_refused():
    with pytest.raises(ParameterError, match="NUMBA_NUM_THREADS"):
        TH.resolve(TH.available() + 1)
    assert TH.resolve(0) == TH.available()
    assert TH.for_balls(0, 10) == 1  # a small scene runs serially


@pytest.mark.parametrize("chunks, cap", [(1, 48), (2, 48), (3, 48), (3, 2)])
def test_parallel_neighbour_build_gives_the_serial_list(rng, chunks, cap):
    from millacoustic.dem.cells import build_neighbours
    from millacoustic.dem.cells_par import build_neighbours_par

    n = 300
    radius = rng.uniform(0.004, 0.006, n)
    pos = np.stack(
        [rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n), rng.uniform(0, 0.05, n)], 1
    )
    out = []
    for par in (False, True):
        start, lst = np.zeros(n + 1, np.int64), np.zeros(cap * n, np.int64)
        args = (pos, radius, 0.15, 0.1, 3, 0.013, 0.001, start, lst)
        bounds = np.array([n * c // chunks for c in range(chunks + 1)], np.int64)
        m = build_neighbours_par(*args, bounds) if par else build_neighbours(*args)
        out.append((m, start, lst[: max(m, 0)]))
    assert out[0][0] > n  # neighbours found
    assert out[0][0] == out[1][0]
    assert_array_equal(out[0][1], out[1][1])
    assert_array_equal(out[0][2], out[1][2])


def test_adaptive_runs_switch_kernels_and_stay_identical(rng, small_ok, monkeypatch):
    # calls alternate between the serial and the parallel kernel (each rebuilds the
    # neighbour list the other then uses): the same results as one kernel throughout
    monkeypatch.setattr(TH, "PROBE_EVERY", 2)
    monkeypatch.setattr(Engine, "_adapt", lambda self, done, wall: None)
    n = 40
    sc = scene(n, dt=1e-4, mu=0.5, dims=3, gravity=(0.0, -9.81, 0.0), R=0.3, length=0.15)
    pos = random_positions(sc.radius, sc.R, sc.length, 3, sc.R - 0.07, rng)
    vel = rng.normal(0, 0.3, (n, 3))
    out = []
    for threads, adaptive in ((1, False), (TWO, True)):
        # a scripted clock: every kernel call takes 0.5 s, whatever the machine's load,
        # so the kernels' measured speeds, and so the choice, are the same on every run
        clock = itertools.count(0.0, 0.5).__next__
        eng = Engine(sc, pos, vel=vel, threads=threads, adaptive=adaptive, clock=clock)
        eng.steps_per_call = 37
        eng.step(800)
        out.append((eng, eng.take_events()))
    (a, (fa, ia)), (b, (fb, ib)) = out
    if TWO > 1:
        # both kernels ran (the serial one on its probes), a share fixed by the script
        assert b._par.steps[True] > 0 and b._par.steps[False] > 0
        assert 0.0 < b.thread_steps_fraction() < 1.0
    assert a.C[1] > 4 and fa.shape[0] > 0
    for u, v in ((a.pos, b.pos), (a.vel, b.vel), (a.angvel, b.angvel), (fa, fb), (ia, ib)):
        assert_array_equal(u, v)


@pytest.mark.parametrize("dims", [2, 3])
def test_neighbour_list_is_the_brute_force_pair_set(rng, dims):
    # the naive twin: every pair j > i whose surfaces are closer than the skin, from all
    # n^2 distances; and a list too small reports how much it needs
    from millacoustic.dem.cells import build_neighbours

    n, skin, R, length = 400, 0.001, 0.15, 0.1
    radius = rng.uniform(0.004, 0.006, n)
    z = rng.uniform(0, length, n) if dims == 3 else np.zeros(n)
    h = 0.1 if dims == 2 else 0.05  # a few neighbours per ball either way
    pos = np.stack([rng.uniform(-h, h, n), rng.uniform(-h, h, n), z], 1)
    start, lst = np.zeros(n + 1, np.int64), np.zeros(64 * n, np.int64)
    m = build_neighbours(pos, radius, R, length, dims, 0.013, skin, start, lst)
    got = {(i, int(j)) for i in range(n) for j in lst[start[i] : start[i + 1]]}
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    near = d < radius[:, None] + radius[None, :] + skin
    want = {(i, j) for i, j in zip(*np.nonzero(np.triu(near, 1)), strict=True)}
    assert m == len(want) == len(got) and got == want
    assert m > n // 2  # a test with pairs in it
    assert build_neighbours(pos, radius, R, length, dims, 0.013, skin, start, lst[:10]) == -m


@pytest.mark.parametrize("threads_faster", [True, False])
def test_adaptive_choice_follows_the_faster_kernel_with_a_fake_clock(threads_faster):
    # the choice as designed, from injected timings: each kernel is tried once, then the
    # faster one runs and the other every PROBE_EVERY-th call; a change of speed switches
    # the choice at the next call
    P = TH.PROBE_EVERY
    pb = TH.ParallelBuffers(300, 2, np.zeros(64, np.int64), adaptive=True)
    C = np.zeros(L.C_REBUILDS + 1, np.int64)
    fast, slow = 1000.0, 250.0  # steps per (fake) second
    speed = {True: fast if threads_faster else slow, False: slow if threads_faster else fast}
    chosen = []
    for _ in range(4 * P):
        on = pb.choose()
        chosen.append(on)
        pb.measured(on, 100, 100 / speed[on], C, 10)
    assert set(chosen[:2]) == {True, False}
    want = [threads_faster != ((i + 1) % P == 0) for i in range(2, len(chosen))]
    assert chosen[2:] == want
    assert pb.steps[not threads_faster] == 100 * (1 + sum(w != threads_faster for w in want))
    # the slower kernel becomes ten times the faster: the next call switches to it
    pb.measured(not threads_faster, 100, 100 / (10 * fast), C, 10)
    nxt = pb.choose()
    assert nxt == ((not threads_faster) != (pb.calls % P == 0))
    assert pb.calls % P != 0  # the switch seen was a choice, not a probe
