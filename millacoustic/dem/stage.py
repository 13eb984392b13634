"""The ``simulate`` stage: DEM of the charge in the rotating mill -> ``sim.h5``.

:func:`simulate` is a wrapper around :func:`run`, which drives the DEM
(:mod:`millacoustic.dem`) through settling and recording and hands every chunk of output
to a recorder (:mod:`millacoustic.dem.recorder`): appended to the HDF5 file as the run
goes, or kept in memory for tests and benchmarks (:func:`run_in_memory`).

Outputs (see docs/dem.md and docs/schema.md): the shell load field (box average of the
radial force over each sample interval, per mill-frame bin, summed over the length); the
torque of the charge about the axis two ways (contact torque, and the torque arm
``M g x_cm``) and the power ``torque x omega`` of each; one event per ball-wall collision;
snapshots. In 2D every force is multiplied by ``slice_scale`` so that load, torque, power
and event forces are those of the whole mill length (their means; ``synth`` scales the
fluctuation back to ``sqrt(slice_scale)``, :mod:`millacoustic.synthesis.slices`); a scene
given by ``count`` or ``positions_m`` has ``slice_scale`` 1 unless the config gives one.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np

from .. import limits
from .. import schema as S
from ..config import Config
from ..defaults import THREADS
from . import step as K
from .engine import PAIR_SLOTS, WALL_SLOTS, Engine
from .recorder import H5Recorder, MemoryRecorder
from .scene import Setup, auto_load_rate, build, contact_setup
from .threads import layer as _layer
from .threads import resolve as resolve_threads
from .timestep import choose_dt

log = logging.getLogger("millac")

#: load samples per kernel call when no snapshot cadence sets it
CHUNK_SAMPLES = 256
#: settling steps per kernel call
SETTLE_CHUNK_S = 0.05


def _sample_of_step(g: np.ndarray, dt: float, t0: float, fs: float) -> np.ndarray:
    """Load-sample index of the steps ``g`` (step g ends at ``g dt``); negative before t0."""
    return np.floor((g * dt - t0) * fs + 1e-7).astype(np.int64)


def _steps_before(k: int, dt: float, t0: float, fs: float, g_from: int) -> int:
    """Largest step count g such that every step <= g belongs to a sample < k."""
    g_est = int(math.ceil((t0 + k / fs) / dt)) + 2
    g = np.arange(max(g_from, g_est - 8), g_est + 3)
    ks = _sample_of_step(g, dt, t0, fs)
    below = g[ks < k]
    return int(below.max()) if below.size else g_from


def run(
    cfg: Config,
    recorder,
    *,
    progress: bool = False,
    trajectories: bool = False,
    setup: Setup | None = None,
    status: dict | None = None,
    threads: int = THREADS,
) -> dict:
    """Simulate ``cfg``, passing outputs to ``recorder``; return the summary dict.

    Parameters
    ----------
    cfg : Config
        Validated configuration.
    recorder : H5Recorder or MemoryRecorder
        Receives the load field, torque and power, events and snapshots chunk by chunk.
    progress : bool
        Show a tqdm bar of simulated time.
    trajectories : bool
        Snapshots also hold velocities and angular velocities.
    setup : Setup, optional
        A prepared scene (default: :func:`millacoustic.dem.scene.build` with the config's
        seed).
    status : dict, optional
        Filled with the summary and the ``engine`` even when the run is interrupted.
    threads : int
        Threads of the time loop (:class:`~millacoustic.dem.engine.Engine`); 0: all
        cores, each kernel call on the threads or serially, whichever was faster when
        last measured (a machine shared with other jobs). The results do not depend on
        it (bit-identical).

    Returns
    -------
    dict
        ``balls, dimensions, dt_s, n_steps, wall_time_s, particle_steps_per_s,
        mean_power_w, mean_power_arm_w, ...``; also the attributes the file needs.
    """
    if setup is None:
        setup = build(cfg, np.random.default_rng(cfg.simulation.seed))
    sc = setup.scene
    eng = Engine(sc, setup.pos, setup.vel, threads=threads, adaptive=threads == 0)
    dt, fs = sc.dt, setup.load_rate_hz
    t0 = float(cfg.simulation.settle_s)
    n_samples = max(1, int(round(cfg.simulation.duration_s * fs)))
    scale = setup.force_scale
    omega = sc.omega
    snap_hz = cfg.output.snapshot_rate_hz
    chunk = CHUNK_SAMPLES
    if snap_hz > 0:
        chunk = max(1, int(round(fs / snap_hz)))
    info = {"summary": {}, "steps": 0}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=round(t0 + n_samples / fs, 3),
            unit="s sim",
            desc="simulate",
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]",
        )
    t_wall = time.perf_counter()
    n_events = 0
    sums = np.zeros(2)
    n_rec = 0
    try:
        # ---- settling: not recorded
        g_settle = _steps_before(0, dt, t0, fs, 0)
        per = max(1, int(round(SETTLE_CHUNK_S / dt)))
        while eng.g < g_settle:
            n = min(per, g_settle - eng.g)
            eng.step(n)
            eng.take_events()
            if bar is not None:
                bar.update(n * dt)
        # ---- recording
        k = 0
        while k < n_samples:
            if snap_hz > 0:
                recorder.append_snapshot(
                    eng.t,
                    eng.in_ball_order(eng.pos)[:, : sc.dims],
                    eng.in_ball_order(eng.vel)[:, : sc.dims] if trajectories else None,
                    eng.in_ball_order(eng.angvel) if trajectories else None,
                )
            k1 = min(n_samples, k + chunk)
            g_end = _steps_before(k1, dt, t0, fs, eng.g)
            g = np.arange(eng.g + 1, g_end + 1)
            rows = _sample_of_step(g, dt, t0, fs) - k
            exact: dict = {}
            load, tq, arm, cnt = eng.record(rows, k1 - k, exact)
            if np.any(cnt == 0):
                raise RuntimeError("a load sample without steps")  # guarded in scene.build
            c = cnt.astype(np.float64)
            load_m = load / c[:, None] * scale
            tq_m = tq / c * scale
            arm_m = arm / c * scale
            recorder.append_load(load_m, tq_m, tq_m * omega, arm_m * omega)
            if exact:
                recorder.append_exact(exact_rows(exact, c, scale, sc.dims))
            sums += (np.sum(tq_m * omega), np.sum(arm_m * omega))
            n_rec += k1 - k
            ev = _events(eng, t0, scale)
            n_events += ev["t_s"].shape[0]
            recorder.append_events(ev)
            if bar is not None:
                bar.update((g_end - g[0] + 1) * dt if g.size else 0.0)
            k = k1
    finally:
        wall = time.perf_counter() - t_wall
        if bar is not None:
            bar.close()
        info["steps"] = eng.g
        ps = eng.g * sc.n / wall if wall > 0 else float("nan")
        info["summary"] = {
            "balls": sc.n,
            "dimensions": sc.dims,
            "mill_speed_rpm": cfg.speed_rpm,
            "fraction_critical": cfg.fraction_critical,
            "dt_s": dt,
            "n_steps": eng.g,
            "simulated_s": eng.t,
            "wall_time_s": wall,
            "particle_steps_per_s": ps,
            "load_rate_hz": fs,
            "load_samples": n_rec,
            "events": n_events,
            "mean_power_w": sums[0] / n_rec if n_rec else float("nan"),
            "mean_power_arm_w": sums[1] / n_rec if n_rec else float("nan"),
            "slice_scale": scale,
            "neighbour_rebuilds": int(eng.C[K.C_REBUILDS]),
            "history_overflows": int(eng.C[K.C_OVERFLOW]),
            "threads": eng.threads,
            "threading_layer": threading_layer(eng.threads),
            "thread_steps_fraction": eng.thread_steps_fraction(),
        }
        run.last_engine = eng  # for tests that look at the final state
        if status is not None:
            status.update(info["summary"], engine=eng)
    return info["summary"]


def threading_layer(threads: int) -> str:
    """numba's threading layer of a run on ``threads`` (``serial`` for one thread)."""
    return _layer() if threads > 1 else "serial"


def exact_rows(exact: dict, count: np.ndarray, scale: float, dims: int) -> dict:
    """Box averages of the exact-angle accumulators (:meth:`Engine.record`) per dataset.

    Returns ``{dataset path: (m, ...) array}``: the total (collision + sustained) and the
    sustained part of the shell orders, of each lifter channel and (3D) of the end walls.
    """
    w = scale / count.astype(np.float64)
    orders = exact["orders"] * w[:, None, None, None]  # (m, phase, cos/sin, n)
    out = {
        S.SHELL_ORDERS.path: orders.sum(axis=1),
        S.SHELL_ORDERS_SUSTAINED.path: orders[:, 1],
    }
    lift = exact["lifters"] * w[:, None, None, None]  # (m, phase, k, channel)
    if lift.shape[2]:
        for c, name in enumerate(S.LIFTER_CHANNELS):
            out[f"lifters/{name}"] = lift[:, :, :, c].sum(axis=1)
            out[f"lifters/{S._sustained_name(name)}"] = lift[:, 1, :, c]
    if dims == 3:
        end = exact["end"] * w[:, None, None]
        out[S.END_LOAD.path] = end.sum(axis=1)
        out[S.END_LOAD_SUSTAINED.path] = end[:, 1]
    return out


def _events(eng: Engine, t0: float, scale: float) -> dict:
    f, i = eng.take_events()
    keep = f[:, K.EV_T_PEAK] >= t0 - 1e-12
    f, i = f[keep], i[keep]
    c_imp = f[:, K.EV_C_IMP]
    with np.errstate(invalid="ignore", divide="ignore"):
        c_t = np.where(c_imp > 0, f[:, K.EV_C_TMOM] / c_imp, f[:, K.EV_T_START])
    return {
        "t_s": f[:, K.EV_T_PEAK],
        "theta_deg": np.degrees(f[:, K.EV_THETA]) % 360.0,
        "impulse_n_s": f[:, K.EV_IMPULSE] * scale,
        "peak_force_n": f[:, K.EV_PEAK] * scale,
        "duration_s": f[:, K.EV_T_LAST],
        "normal_speed_m_s": f[:, K.EV_VN0],
        "kind": i[:, 1].astype(np.uint8),
        "ball": i[:, 0].astype(np.int32),
        "collision_t_s": c_t,
        "collision_theta_deg": np.degrees(f[:, K.EV_C_THETA]) % 360.0,
        "collision_impulse_n_s": c_imp * scale,
        "collision_duration_s": f[:, K.EV_C_END],
        "collision_peak_force_n": np.maximum(f[:, K.EV_C_PEAK], 0.0) * scale,
        "lifter": f[:, K.EV_LIFTER].astype(np.int32),
        "collision_radial_impulse_n_s": f[:, K.EV_C_JR] * scale,
        "collision_face_impulse_n_s": f[:, K.EV_C_JF] * scale,
    }


def run_in_memory(
    cfg: Config,
    *,
    trajectories: bool = False,
    setup: Setup | None = None,
    threads: int = THREADS,
) -> tuple[dict, dict]:
    """Run :func:`run` without a file; return ``(summary, arrays)`` (see
    :meth:`~millacoustic.dem.recorder.MemoryRecorder.arrays`)."""
    rec = MemoryRecorder()
    summary = run(cfg, rec, trajectories=trajectories, setup=setup, threads=threads)
    return summary, rec.arrays()


#: bytes of engine state per ball (history slots, neighbour list, event buffer, state)
_BYTES_PER_BALL = (
    PAIR_SLOTS * (8 + 3 * 8)
    + WALL_SLOTS * (8 + 3 * 8 + K.N_EV * 8)
    + 16
    + 48 * 8
    + 8 * (K.N_EV + 2) * 8
    + 20 * 24
)
#: bytes per ball of the parallel kernel's buffers as used (pair results of about 8
#: neighbour-list entries, the reverse list, wall-contact and event records) and of the
#: packed partner rows
_BYTES_PER_BALL_THREADS = 8 * (9 * 8 + 1 + 8) + 6 * (6 + 4 + 2 + K.N_EV) * 8 + 24
_BYTES_PER_BALL_PACKED = 12 * 8
#: bytes per candidate point of the random placement's lattice (coordinates, sort keys)
_BYTES_PER_LATTICE_POINT = 80


def estimate(cfg: Config, *, trajectories: bool = False, threads: int = THREADS) -> limits.Estimate:
    """Memory, time and output size of ``simulate(cfg)``, before anything is allocated.

    Memory: the engine's state per ball and, for a random start, the placement lattice;
    time: particle-steps (settling included) at :data:`limits.PARTICLE_STEPS_PER_S`;
    output: the load field, torque and power, snapshots (uncompressed, an upper bound).
    """
    ch, sim, m = cfg.charge, cfg.simulation, cfg.mill
    n = float(cfg.ball_count)
    r_min = 0.5 * ch.ball_diameter_m * max(1e-3, 1.0 - 3.0 * ch.ball_diameter_spread)
    r_max = 0.5 * ch.ball_diameter_m * (1.0 + 3.0 * ch.ball_diameter_spread)
    mass = ch.ball_density_kg_m3 * 4.0 / 3.0 * math.pi * r_min**3
    _, _, scales = contact_setup(cfg, r_min, mass)  # the run's own model and time step
    try:
        dt = choose_dt(scales, sim.dt_s, sim.dt_fraction)
    except Exception:  # an unstable explicit dt: build() says so, with the limit
        dt = float(sim.dt_s) if sim.dt_s != "auto" else 1e-4
    fs = cfg.output.load_rate_hz
    fs = auto_load_rate(scales.contact_time_s) if fs == "auto" else float(fs)
    steps = (sim.settle_s + sim.duration_s) / dt
    lattice = 0.0
    if ch.positions_m is None:
        pitch = 2.2 * r_max
        side = 2.0 * math.floor(m.radius_m / pitch) + 1.0
        lattice = side**2 * (max(1.0, m.length_m / pitch) if sim.dimensions == 3 else 1.0)
    n_samples = sim.duration_s * fs
    bins = cfg.output.shell_bins
    n_snap = sim.duration_s * cfg.output.snapshot_rate_hz
    chunk = max(1.0, fs / cfg.output.snapshot_rate_hz) if n_snap else 256.0
    memory = (
        n * (_BYTES_PER_BALL + _BYTES_PER_BALL_PACKED)
        + (n * _BYTES_PER_BALL_THREADS if threads != 1 else 0.0)
        + lattice * _BYTES_PER_LATTICE_POINT
        + chunk * (bins * 8 * 3 + 64)
        + 64e6  # the interpreter, numpy, numba and h5py
    )
    disk = (
        n_samples * (4 * bins + 3 * 8)
        + n_snap * n * sim.dimensions * 8 * (3 if trajectories else 1)
        + n * sim.duration_s * 2 * 8 * 8  # events: a few collisions per ball and second
    )
    return limits.Estimate(
        "simulate",
        memory,
        n * steps / limits.PARTICLE_STEPS_PER_S,
        disk,
        f"{n:.4g} balls, {steps:.4g} steps of {dt:.3g} s",
    )


def mill_attrs(cfg: Config, dims: int, dt_s: float) -> dict:
    """The root attributes of a sim.h5 that say which mill ran and how (docs/schema.md),
    written alike by millac's DEM engine and the others (:mod:`millacoustic.engines`)."""
    return {
        "mill_speed_rpm": float(cfg.speed_rpm),
        "lifter_count": int(cfg.mill.lifters.count),
        "dimensions": int(dims),
        "dt_s": float(dt_s),
        "critical_speed_rpm": float(cfg.critical_speed_rpm),
        "fraction_critical": float(cfg.fraction_critical),
        "mill_diameter_m": float(cfg.mill.diameter_m),
        "mill_length_m": float(cfg.mill.length_m),
    }


def simulate(
    cfg: Config,
    output: Path,
    *,
    force: bool = False,
    progress: bool = True,
    trajectories: bool = False,
    max_memory_gb: float | None = None,
    max_hours: float | None = None,
    no_limits: bool = False,
    threads: int = THREADS,
    keep_partial: bool = True,
) -> dict:
    """Run the DEM for ``cfg`` and write ``output`` (sim.h5, layout in docs/schema.md).

    A wrapper around :func:`run` with an :class:`~millacoustic.dem.recorder.H5Recorder`:
    the file is written under a temporary name, appended chunk by chunk, and renamed when
    the run ends. On Ctrl-C, SIGTERM or a blow-up ``output`` is left as it was and what
    was computed is kept, readable, with ``complete = False``, in ``OUTPUT.partial.h5``
    beside it (:func:`millacoustic.schema.partial_path`). Before anything is allocated,
    :func:`estimate` is checked against the limits of :mod:`millacoustic.limits`.

    Parameters
    ----------
    cfg : Config
        Validated configuration (:func:`millacoustic.config.load_config`).
    output : path
        sim.h5 to write.
    force : bool
        Overwrite an existing ``output``.
    progress : bool
        Show a progress bar of simulated time and ETA.
    trajectories : bool
        Snapshots also hold velocities and angular velocities.
    max_memory_gb, max_hours, no_limits
        Limits of the up-front estimate (:func:`millacoustic.limits.check`).
    threads : int
        Threads of the DEM time loop, 0 for all cores used while they pay (:func:`run`);
        bit-identical results. Recorded in the root attributes ``threads``,
        ``threading_layer`` and ``thread_steps_fraction``.
    keep_partial : bool
        Keep an interrupted run in ``OUTPUT.partial.h5`` (false for a caller that
        discards what it wrote, as a library run in its scratch folder).

    Returns
    -------
    dict
        Summary (balls, dt_s, n_steps, wall_time_s, particle_steps_per_s, mean power both
        ways, ...).
    """
    S.check_output(output, force)
    resolve_threads(threads)  # a count out of range is refused before anything runs
    limits.check(
        estimate(cfg, trajectories=trajectories, threads=threads),
        output=output,
        max_memory_gb=max_memory_gb,
        max_hours=max_hours,
        no_limits=no_limits,
    )
    setup = build(cfg, np.random.default_rng(cfg.simulation.seed))
    sc = setup.scene
    nb = cfg.output.shell_bins
    bin_deg = (np.arange(nb) + 0.5) * 360.0 / nb
    attrs = {**mill_attrs(cfg, sc.dims, sc.dt), "n_steps": 0, "wall_time_s": 0.0}
    if sc.dims == 2:
        attrs["slice_scale"] = float(setup.force_scale)
        attrs["slice_scale_from"] = (
            "simulation.slice_scale"
            if cfg.simulation.slice_scale != "auto"
            else "charge.filling"
            if cfg.charge.filling is not None
            else "none: a scene given by charge.count or positions_m is not scaled"
        )
    with S.stage_writer(
        output,
        S.STAGE_SIMULATE,
        force=force,
        config_text=cfg.text,
        attrs=attrs,
        keep_partial=keep_partial,
    ) as f:
        S.write_dataset(f, S.BALLS_RADIUS, sc.radius)
        S.write_dataset(f, S.BALLS_MASS, sc.mass)
        S.write_dataset(f, S.MIC_THETA, np.asarray(cfg.microphones.theta_deg, np.float64))
        count, _, _, _, off = sc.lifters
        if sc.shell_orders > 0 and count > 0:
            S.write_dataset(f, S.LIFTER_THETA, (off + 360.0 * np.arange(count) / count) % 360.0)
        rec = H5Recorder(
            f,
            n_bins=nb,
            bin_deg=bin_deg,
            load_rate_hz=setup.load_rate_hz,
            t0_s=cfg.simulation.settle_s,
            n_balls=sc.n,
            dims=sc.dims,
            trajectories=trajectories,
        )
        status: dict = {}
        try:
            run(
                cfg,
                rec,
                progress=progress,
                trajectories=trajectories,
                setup=setup,
                status=status,
                threads=threads,
            )
        finally:
            if status:
                f.attrs["n_steps"] = int(status["n_steps"])
                for k in (
                    "wall_time_s",
                    "mean_power_w",
                    "mean_power_arm_w",
                    "particle_steps_per_s",
                ):
                    f.attrs[k] = float(status[k])
                f.attrs["threads"] = int(status["threads"])
                f.attrs["threading_layer"] = str(status["threading_layer"])
                f.attrs["thread_steps_fraction"] = float(status["thread_steps_fraction"])
    summary = {k: v for k, v in status.items() if k != "engine"}
    summary["output"] = str(output)
    return summary
