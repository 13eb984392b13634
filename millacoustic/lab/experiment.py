"""The example data of the demo, made deterministically (``make data``).

Two files stand in for a lab's measurements, and are labelled **synthetic** everywhere:

``hammer.h5``
    An impact-hammer test of the paper's shell by the thin-ring modal model
    (:func:`millacoustic.lab.shellmodel.write_example_hammer`): known true response, noise, a
    double hit and a clipped hit.
``measured.h5``
    A "measured" mill recording from an independent *virtual experiment*
    (:func:`make_measured_recording`): a 3D simulation of the mill with another seed and a
    slightly different speed than the demo's (also 3D) simulation, synthesised with the shell
    model's **true** response (not the bank fitted from the hammer test), with
    background noise and the buzzer tone of the paper's microphone tracking added. It is
    written in the signal layout with ``stage = "recording"``, ``synthetic = True`` and a
    ``description``; the true speed and the simulation's parameters are attributes too.

Replace both with real measurements in the same layouts (docs/schema.md).
"""

from __future__ import annotations

import logging
import math
import shutil
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .. import schema
from ..config import load_config

log = logging.getLogger("millac")

#: the paper's mill, installed with the package (:mod:`millacoustic.configs`)
PAPER_CONFIG = Path(str(resources.files("millacoustic.configs").joinpath("hosseini2011.yaml")))


@dataclass(frozen=True)
class VirtualExperiment:
    """Parameters of the virtual experiment behind ``measured.h5``.

    Attributes
    ----------
    nominal_speed_rpm : float
        The drive's set speed, written as the recording's ``mill_speed_rpm`` (as a lab
        would), 24 rpm as in the paper.
    true_speed_rpm : float
        The speed the virtual mill really turns at (belt slip, drive tolerance): 24.1 rpm,
        a period of 2.490 s against the nominal 2.500 s.
    dimensions, seed : int
        A 3D simulation, with another seed than the demo's (0).
    duration_s, settle_s : float
        Recorded and settling time, s.
    dt_s : float
        DEM time step, s: 1e-4 s, the usual step for this mill (a third of the demo's auto
        step's cost; the restitution error is then about 1 %, docs/dem.md).
    sample_rate_hz : float
        The acquisition rate, Hz.
    bank_step_deg : float
        Angular step of the true response evaluated from the shell model, degrees.
    ir_length_s : float
        Length of the true response, s.
    noise_db : float
        Background noise level relative to the signal's RMS, dB.
    buzzer_hz, buzzer_duration_s, buzzer_level_db : float
        The tracking buzzer: a tone burst each time the microphone passes the lab mark at
        ``buzzer_mark_deg`` (lab angle, from the bottom, counter-clockwise), its level
        relative to the signal's RMS.
    pulse : str
        Force model of the synthesis (``synth --pulse``).
    chain_highpass_hz : float
        Lower band edge of the recording chain (AC-coupled microphone), Hz: the
        quasi-static load below it is not heard.
    """

    nominal_speed_rpm: float = 24.0
    true_speed_rpm: float = 24.1
    dimensions: int = 3
    seed: int = 1
    duration_s: float = 30.0
    settle_s: float = 3.0
    sample_rate_hz: float = 25600.0
    bank_step_deg: float = 5.0
    ir_length_s: float = 0.25
    noise_db: float = -20.0
    buzzer_hz: float = 3150.0
    buzzer_duration_s: float = 0.05
    buzzer_level_db: float = 6.0
    buzzer_mark_deg: float = 180.0
    pulse: str = "hertz"
    chain_highpass_hz: float = 20.0
    dt_s: float = 1e-4


def buzzer_pass_times(
    t0_s: float, duration_s: float, mic_theta_deg: float, speed_rpm: float, mark_deg: float
) -> np.ndarray:
    """Times (s) at which a mill-frame microphone passes the lab angle ``mark_deg``.

    The microphone is at lab angle ``mic_theta_deg + omega t``; it passes the mark when that
    is ``mark_deg`` modulo 360.
    """
    omega_deg_s = speed_rpm * 6.0
    first = ((mark_deg - mic_theta_deg) % 360.0) / omega_deg_s
    period = 360.0 / omega_deg_s
    k0 = math.ceil((t0_s - first) / period)
    k1 = math.floor((t0_s + duration_s - first) / period)
    return first + period * np.arange(k0, k1 + 1)


def true_bank(path: Path, vx: VirtualExperiment, *, force: bool = False, shell=None) -> Path:
    """Write the shell model's true response as a bank file (for the virtual experiment).

    ``shell``: a :class:`~millacoustic.lab.shellmodel.ShellModel` [default: the demo's shell].
    """
    from .shellmodel import ShellModel

    model = shell if shell is not None else ShellModel()
    phi = np.arange(0.0, 360.0, vx.bank_step_deg)
    n_taps = int(round(vx.ir_length_s * vx.sample_rate_hz))
    ir = model.impulse_response(phi, vx.sample_rate_hz, n_taps)
    n = phi.size
    quality = {
        "n_hits_used": np.zeros(n, int),
        "n_hits_rejected": np.zeros(n, int),
        "snr_db": np.full(n, np.inf),
        "validation_error": np.zeros(n),
    }
    # the band of the recording chain: an AC-coupled microphone (20 Hz) to its low-pass
    band = [vx.chain_highpass_hz, model.lowpass_hz]
    schema.write_bank(
        path,
        ir,
        phi,
        band,
        vx.sample_rate_hz,
        quality=quality,
        force=force,
        attrs={"true_response": True, "source": "millacoustic.lab.shellmodel.ShellModel()"},
    )
    return path


def experiment_overrides(vx: VirtualExperiment, overrides=()) -> list[str]:
    """The config overrides of the virtual experiment ``vx`` (``KEY=VALUE``), then
    ``overrides``; one of ``overrides`` for a key the experiment sets (``simulation.dt_s=auto``
    for a Hertz-Mindlin charge) replaces the experiment's."""
    own = [
        f"simulation.dimensions={vx.dimensions}",
        f"simulation.seed={vx.seed}",
        f"mill.speed_rpm={vx.true_speed_rpm}",
        f"simulation.duration_s={vx.duration_s}",
        f"simulation.settle_s={vx.settle_s}",
        f"simulation.dt_s={vx.dt_s}",
        "output.snapshot_rate_hz=0",
    ]
    given = {o.split("=", 1)[0].strip() for o in overrides}
    return [*(o for o in own if o.split("=", 1)[0] not in given), *overrides]


def make_measured_recording(
    path: str | Path,
    *,
    config: str | Path = PAPER_CONFIG,
    vx: VirtualExperiment | None = None,
    force: bool = False,
    progress: bool = False,
    overrides: list[str] | tuple[str, ...] = (),
    shell=None,
    keep_sim: str | Path | None = None,
) -> dict:
    """Run the virtual experiment and write the synthetic recording ``path``.

    Parameters
    ----------
    path : path-like
        Output, signal layout with ``stage = "recording"``.
    config : path-like
        The mill's configuration; the experiment overrides dimensions, seed, speed, times.
    vx : VirtualExperiment, optional
        Its parameters (defaults above).
    force : bool
        Overwrite ``path``.
    progress : bool
        Progress bar of the simulation.
    overrides : list of str
        More config overrides (``KEY=VALUE``, e.g. ``charge.filling=0.25``); one of a key
        the experiment sets (``simulation.dt_s=auto``) replaces the experiment's.
    shell : ShellModel, optional
        The true shell [default: the demo's].
    keep_sim : path-like, optional
        Keep the simulation there, and reuse it when it is complete and of the same
        configuration (the same experiment heard through another shell).

    Returns
    -------
    dict
        Summary: true and nominal speed, simulation wall time, signal RMS, buzzer passes.
    """
    from ..analysis.buzzer import add_buzzer
    from ..dem.stage import simulate
    from ..inverse.library import reusable_sim
    from ..synthesis.stage import synth

    vx = vx or VirtualExperiment()
    out = schema.check_output(path, force)
    cfg = load_config(config, experiment_overrides(vx, overrides))
    mic = float(cfg.microphones.theta_deg[0])
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".virtual-") as tmp:
        tmp_p = Path(tmp)
        log.info(
            "virtual experiment: %dD, %d balls, %.4g rpm, seed %d",
            vx.dimensions,
            cfg.ball_count,
            vx.true_speed_rpm,
            vx.seed,
        )
        sim = tmp_p / "sim.h5" if keep_sim is None else Path(keep_sim)
        power = None if keep_sim is None else reusable_sim(sim, cfg.text)
        if power is None:
            sim_summary = simulate(cfg, sim, progress=progress, force=True)
        else:
            sim_summary = {"mean_power_w": power}
        truth = _charge_truth(sim)
        true_bank(tmp_p / "bank.h5", vx, shell=shell)
        synth(
            sim,
            tmp_p / "bank.h5",
            tmp_p / "clean.h5",
            mic_theta_deg=[mic],
            pulse=vx.pulse,
            quasi_static="remove",
        )
        clean = schema.read_signal(tmp_p / "clean.h5")
    p = clean.pressure_pa[0].astype(np.float64)
    fs = clean.sample_rate_hz
    rms = float(np.sqrt(np.mean(p**2))) if p.size else 0.0
    rng = np.random.default_rng(vx.seed + 1000)
    p = p + rng.standard_normal(p.size) * rms * 10 ** (vx.noise_db / 20)
    passes = buzzer_pass_times(clean.t0_s, p.size / fs, mic, vx.true_speed_rpm, vx.buzzer_mark_deg)
    amp = rms * 10 ** (vx.buzzer_level_db / 20) * math.sqrt(2)
    p = add_buzzer(
        p,
        fs,
        pass_times_s=passes - clean.t0_s,
        freq_hz=vx.buzzer_hz,
        duration_s=vx.buzzer_duration_s,
        amplitude_pa=amp,
    )
    desc = (
        "SYNTHETIC recording from a virtual experiment, not a measurement: "
        f"{vx.dimensions}D DEM (seed {vx.seed}) of {Path(config).name} at "
        f"{vx.true_speed_rpm} rpm (nominal {vx.nominal_speed_rpm}), synthesised with the "
        "shell model's true response, plus background noise "
        f"({vx.noise_db:g} dB re signal RMS) and a {vx.buzzer_hz:g} Hz tracking buzzer"
    )
    schema.write_signal(
        out,
        p[None, :],
        [mic],
        fs,
        t0_s=clean.t0_s,
        mill_speed_rpm=vx.nominal_speed_rpm,
        lifter_count=clean.lifter_count,
        stage=schema.STAGE_RECORDING,
        force=force,
        config_text=cfg.text,
        attrs={
            "synthetic": True,
            "description": desc,
            "true_speed_rpm": vx.true_speed_rpm,
            "buzzer_hz": vx.buzzer_hz,
            "buzzer_duration_s": vx.buzzer_duration_s,
            "buzzer_mark_deg": vx.buzzer_mark_deg,
            "virtual_dimensions": vx.dimensions,
            "virtual_seed": vx.seed,
            "virtual_pulse": vx.pulse,
            "noise_db": vx.noise_db,
            "mean_power_w": float(sim_summary.get("mean_power_w", float("nan"))),
            "true_filling": float(cfg.charge.filling or float("nan")),
            **truth,
        },
    )
    return {
        "output": str(out),
        "true_speed_rpm": vx.true_speed_rpm,
        "nominal_speed_rpm": vx.nominal_speed_rpm,
        "balls": cfg.ball_count,
        "simulation_wall_s": float(sim_summary.get("wall_time_s", float("nan"))),
        "signal_rms_pa": rms,
        "buzzer_passes": int(passes.size),
    }


def _charge_truth(sim: Path) -> dict:
    """The virtual experiment's own toe and shoulder (what ``millac infer`` estimates)."""
    from ..analysis.charge import lab_load_profile, toe_and_shoulder

    toe, shoulder = toe_and_shoulder(*lab_load_profile(sim))
    return {"true_toe_deg": float(toe), "true_shoulder_deg": float(shoulder)}


def make_example_data(
    folder: str | Path = "data",
    *,
    force: bool = False,
    progress: bool = False,
    only: str | None = None,
) -> dict:
    """Write ``hammer.h5`` and ``measured.h5`` (or ``only`` one) into ``folder`` (default:
    ``data`` in the working folder, as ``millac example-data``).

    Existing files are kept unless ``force``. If a file fails, the files this call
    created are removed, and so is ``folder`` if this call created it: a failed run
    leaves no half-made example folder behind.
    """
    from .shellmodel import write_example_hammer

    folder = Path(folder)
    created = _first_missing(folder)
    folder.mkdir(parents=True, exist_ok=True)
    done = {}
    new: list[Path] = []
    try:
        hammer = folder / "hammer.h5"
        if only in (None, "hammer") and (force or not hammer.exists()):
            if not hammer.exists():
                new.append(hammer)
            write_example_hammer(hammer, force=force)
            done["hammer"] = str(hammer)
        measured = folder / "measured.h5"
        if only in (None, "measured") and (force or not measured.exists()):
            if not measured.exists():
                new.append(measured)
            done["measured"] = make_measured_recording(measured, force=force, progress=progress)
    except BaseException:
        for p in new:
            p.unlink(missing_ok=True)
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise
    return done


def _first_missing(folder: Path) -> Path | None:
    """The outermost of ``folder`` and its parents that does not exist yet (None: all do)."""
    missing = None
    for p in (folder, *folder.parents):
        if p.exists():
            break
        missing = p
    return missing
