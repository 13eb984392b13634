"""``millac synth``: shell forces x impulse-response bank -> on-shell pressure (signal.h5).

Eq. 17 of Hosseini et al. (2011), ``A(t) = sum_i f_i h(phi_i, t - t_i)``, for a microphone
that turns with the shell, so that each bin's relative angle ``phi`` is fixed. The numerics
live in :mod:`millacoustic.synthesis`; this module reads the files, chooses the force model
and the quasi-static treatment, and writes ``signal.h5`` (and a WAV) block by block.
:func:`synth` is the sequence of its steps: :func:`_read_inputs` (options, outputs and
input files checked), :func:`_choose_method` (the bank's kernels and projection),
:func:`_plan` (quasi-static filter, resampling, the output's time axis),
:func:`_impulse_shares` and :func:`_signal_attrs` (provenance), :func:`_stream` (Eq. 17
block by block into the file), :func:`_write_wav` and :func:`_summary`. Method and
choices: ``docs/synth.md``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

from .. import bankmodels, limits, schema
from ..config import SPEC, _section
from ..errors import ConfigError, ParameterError, SchemaError
from . import channels
from .blocks import Plan, run_plan, stream
from .convolve import fft_length, highpass_gain
from .orders import bank_orders, order_vectors, order_weights, orders_needed
from .project import bank_weights, projector
from .pulses import (
    Collisions,
    PulseSource,
    default_max_contact_s,
    effective_modulus_pa,
    hertz_contact_time_s,
    nearest_bin,
)
from .resample import rational_ratio, resampled_length
from .slices import OrderSliceCombiner, SliceCombiner
from .wav import write_wav

log = logging.getLogger("millac")

PULSES = ("load", "impulse", "hertz")
QUASI_STATIC = ("remove", "keep")
#: angles of the shell load: the exact-angle recording where the file has it, or the bins
ANGLES = ("auto", "exact", "binned")
#: collisions at exact angles are expanded up to this many times the file's orders
PULSE_ORDER_FACTOR = 2
#: ``--quasi-static remove`` cuts at least this many times the lifter frequency
LIFTER_CUTOFF_FACTOR = 2.0


def synth(
    sim: Path,
    bank: Path,
    output: Path,
    *,
    mic_theta_deg: list[float] | None = None,
    pulse: str = "load",
    wav: Path | None = None,
    force: bool = False,
    quasi_static: str = "keep",
    max_contact_s: float | None = None,
    n_fft: int | None = None,
    interp: str | None = None,
    wav_format: str = "pcm16",
    allow_incomplete: bool = False,
    max_memory_gb: float | None = None,
    no_limits: bool = False,
    angles: str = "auto",
) -> dict:
    """Synthesise the on-shell pressure of ``sim`` through ``bank`` and write ``output``.

    Parameters
    ----------
    sim : path
        ``sim.h5`` (docs/schema.md: at least ``/shell/load``, ``/shell/bin_deg`` and the root
        attributes ``mill_speed_rpm``, ``lifter_count``; ``/events/*`` for the pulse models).
    bank : path
        ``bank.h5`` from ``millac fit-tf``.
    output : path
        ``signal.h5`` to write (refused if it exists, unless ``force``).
    mic_theta_deg : list of float, optional
        Mill-frame microphone angles, degrees. Default: ``/microphones/theta_deg`` of
        ``sim``, else the ``microphones.theta_deg`` of its config, else 7.5.
    pulse : {"load", "impulse", "hertz"}
        Force model: the DEM load field; each collision of ``/events`` as its impulse
        (Eq. 6); or as a Hertz pulse of the same impulse (``docs/synth.md``).
    wav : path, optional
        Also write the first microphone as a WAV (``wav_format``).
    force : bool
        Overwrite existing outputs.
    quasi_static : {"remove", "keep"}
        ``"keep"`` (default): exactly the docs/schema.md formula. ``"remove"``: zero-phase
        high-pass at the bank's ``band_hz[0]``, because a hammer-measured (AC-coupled)
        response cannot carry the weight of the charge turning with the shell (the demo
        uses it).
    max_contact_s : float, optional
        Pulse models on binned files (``angles="binned"``, or a file without the
        collision parts of its events): longer contacts are the charge riding the shell
        and are left out. Default: 4 times the median event duration. With exact angles
        each event's collision is taken and its sustained contact stays in the slow load.
    interp : {"linear", "nearest", "modal"}, optional
        The bank between its angles (:mod:`millacoustic.bankmodels`): linear in phi
        (docs/schema.md), the nearest bank angle, or the bank's modal model (each bin's
        response at its exact relative angle). Default: the best the bank offers, modal
        when it holds a model, else linear.
    n_fft : int, optional
        FFT block length (memory ~ ``n_fft (n_bins + 3 n_mics n_angles)`` float64).
    wav_format : {"pcm16", "float32"}
        ``pcm16``: 16-bit, normalised to its peak (to listen to); ``float32``: pascals.
    allow_incomplete : bool
        Use a ``sim`` marked ``complete = False`` (refused otherwise); the output records
        it in ``incomplete_inputs``.
    max_memory_gb, no_limits
        Limits of the up-front memory and disk estimate (:func:`millacoustic.limits.check`).
    angles : {"auto", "exact", "binned"}
        ``exact``: the exact-angle recording of ``sim`` (``/shell/orders_n``, lifter
        channels, collision parts of the events; :mod:`.synthesis.channels`); ``binned``:
        ``/shell/load`` and ``/events`` as in docs/schema.md; ``auto`` (default): exact
        where the file has it.

    Returns
    -------
    dict
        Summary for the command line (samples, duration, microphones, peak and RMS
        pressure, what the quasi-static filter and the pulse model did, wall time).
    """
    t_start = time.perf_counter()
    inp = _read_inputs(
        sim,
        bank,
        output,
        wav,
        mic_theta_deg=mic_theta_deg,
        pulse=pulse,
        quasi_static=quasi_static,
        angles=angles,
        wav_format=wav_format,
        force=force,
        allow_incomplete=allow_incomplete,
    )
    limits.check(
        _estimate(inp.meta, inp.bk, len(inp.mics), n_fft),
        output=output,
        max_memory_gb=max_memory_gb,
        no_limits=no_limits,
    )
    method = _choose_method(sim, inp, interp, pulse)
    layout = _plan(sim, bank, inp, method, quasi_static, n_fft)
    extra = dict(method.summary)  # what the method, the pulse model and the WAV add
    if inp.exact is not None:
        extra.update(_impulse_shares(sim, inp.exact))
    attrs = _signal_attrs(inp, method, layout, extra, pulse=pulse, quasi_static=quasi_static)
    stats = _Stats(len(inp.mics))
    with schema.signal_writer(
        output,
        len(inp.mics),
        layout.n_out,
        inp.mics,
        inp.fs,
        t0_s=layout.t0_out,
        mill_speed_rpm=inp.meta.mill_speed_rpm,
        lifter_count=inp.meta.lifter_count,
        force=force,
        inputs={"sim": sim, "bank": bank},
        attrs=attrs,
        allow_incomplete=allow_incomplete,
    ) as (_f, ds):
        sink = _signal_sink(ds, stats)
        extra.update(_stream(sim, inp, method, layout, sink, pulse, max_contact_s))
        if wav is not None:
            peak = float(stats.peak[0])
            extra.update(_write_wav(wav, wav_format, ds, layout.n_out, inp.fs, peak, force))
    return _summary(output, inp, method, layout, stats, extra, pulse=pulse, t_start=t_start)


@dataclasses.dataclass(frozen=True)
class _Inputs:
    """What :func:`synth` reads of ``sim.h5`` and ``bank.h5``, checked."""

    meta: schema.SimMeta  #: the root attributes and bins of sim.h5
    bk: schema.BankData  #: the bank, responses (n_angles, n_taps) in Pa/(N s)
    config_text: str | None  #: the YAML config stored in sim.h5
    mics: np.ndarray  #: (n_mics,) mill-frame microphone angles in [0, 360), degrees
    exact: schema.SimExact | None  #: the exact-angle recording; None: the binned load

    @property
    def fs(self) -> float:
        """Sample rate of the bank and of the output, Hz."""
        return self.bk.sample_rate_hz


def _read_inputs(
    sim: Path,
    bank: Path,
    output: Path,
    wav: Path | None,
    *,
    mic_theta_deg: list[float] | None,
    pulse: str,
    quasi_static: str,
    angles: str,
    wav_format: str,
    force: bool,
    allow_incomplete: bool,
) -> _Inputs:
    """Check :func:`synth`'s options and outputs, then read and check its input files.

    Parameters
    ----------
    sim, bank, output, wav, mic_theta_deg, pulse, quasi_static, angles, wav_format, force, \
allow_incomplete
        As in :func:`synth`.

    Returns
    -------
    _Inputs
        ``exact`` is None with ``angles="binned"`` or where ``sim`` holds no exact-angle
        recording (then ``angles="exact"`` is refused).

    Raises
    ------
    ParameterError
        An option outside its choices, or microphone angles that are not finite.
    SchemaError
        An input that does not follow docs/schema.md, an output that exists (without
        ``force``) or replaces an input, or exact angles asked of a file without them.
    """
    if pulse not in PULSES:
        raise ParameterError(f"pulse={pulse!r}; expected one of {list(PULSES)}")
    if quasi_static not in QUASI_STATIC:
        raise ParameterError(f"quasi_static={quasi_static!r}; expected one of {list(QUASI_STATIC)}")
    if angles not in ANGLES:
        raise ParameterError(f"angles={angles!r}; expected one of {list(ANGLES)}")
    schema.check_output(output, force)
    if wav is not None:
        schema.check_output(wav, force)
    if wav_format not in ("pcm16", "float32"):
        raise ParameterError(f"wav_format={wav_format!r} must be 'pcm16' or 'float32'")
    schema.incomplete_inputs({"sim": sim, "bank": bank}, allow_incomplete=allow_incomplete)
    meta = schema.read_sim_meta(sim)
    bk = schema.read_bank(bank)
    config_text = schema.read_sim_config_text(sim)
    mics = _microphones(mic_theta_deg, meta, config_text, sim)
    exact = schema.read_sim_exact(sim, meta) if angles != "binned" else None
    if angles == "exact" and exact is None:
        raise SchemaError(
            f"{sim}: --angles exact needs the exact-angle load (/shell/orders_n, "
            "docs/schema.md), which this file does not hold; use --angles binned, or "
            "simulate again with output.shell_orders > 0"
        )
    if exact is not None and pulse != "load" and not exact.has_collisions:
        raise SchemaError(
            f"{sim}: --pulse {pulse} with exact angles needs /events/collision_*; "
            "use --angles binned"
        )
    if pulse != "load":
        _refuse_pulses_without_events(sim, pulse)
    return _Inputs(meta, bk, config_text, mics, exact)


def _refuse_pulses_without_events(sim: Path, pulse: str) -> None:
    """Refuse a pulse model on a simulation that recorded no collision events.

    The pulse models hear ``/events``; on a file without any (the LAMMPS engine records none,
    docs/dem.md) they wrote a silent signal and exited as if all were well.
    """
    import h5py

    with h5py.File(sim, "r") as f:
        try:
            ds = f.get("events/t_s")
        except (KeyError, TypeError, ValueError):  # /events not a group
            ds = None
        # a malformed /events is the reader's to name (schema.read_sim_events), later
        n = ds.shape[0] if isinstance(ds, h5py.Dataset) and ds.ndim == 1 else None
        engine = f.attrs.get("engine", "millac")
    engine = engine.decode(errors="replace") if isinstance(engine, bytes) else str(engine)
    if n == 0:
        why = (
            "the LAMMPS engine records no collisions"
            if engine == "lammps"
            else "no ball struck a wall in the recorded time"
        )
        raise SchemaError(
            f"{sim}: --pulse {pulse} hears the collision events of /events, and this file "
            f"has none (engine = {engine}: {why}), so its sound would be silent; use --pulse "
            "load (the shell load field)"
        )


@dataclasses.dataclass(frozen=True)
class _Method:
    """How the bank is taken between its angles (:func:`_choose_method`)."""

    interp: str  #: "linear", "nearest" or "modal"
    ir: np.ndarray  #: (n_k, n_taps) kernels, Pa/(N s): at angles (binned) or orders (exact)
    project: Callable[[np.ndarray], np.ndarray]  #: force rows -> kernel inputs (projector)
    summary: dict  #: shell_orders, bank_order_energy_left_out (exact), interp_quality


def _choose_method(sim: Path, inp: _Inputs, interp: str | None, pulse: str) -> _Method:
    """The bank's kernels and the projection of the force onto them.

    Binned load: the bank at its angles (linear, nearest) or the modal model at every
    relative angle of the bins, ``(n_k, n_taps)``. Exact angles: the bank in
    circumferential orders ``a_0, a_1 .. a_N, b_1 .. b_N``, ``(2 N + 1, n_taps)``, with N the
    file's orders, or up to :data:`PULSE_ORDER_FACTOR` N for the collisions of a pulse
    model; warns when the orders leave out more than :data:`ORDER_LOSS_WARN` of the
    bank's energy.

    Parameters
    ----------
    sim : path
        ``sim.h5``, for the messages.
    inp : _Inputs
    interp : {"linear", "nearest", "modal"} or None
        None: :func:`millacoustic.bankmodels.best`.
    pulse : {"load", "impulse", "hertz"}
    """
    bk, exact, mics = inp.bk, inp.exact, inp.mics
    interp = bankmodels.best(bk) if interp is None else interp
    summary: dict = {}
    if exact is None:
        phi_k, ir, weighting = bankmodels.kernels_for_bins(bk, interp, inp.meta.bin_deg, mics)
        project = projector(bank_weights(inp.meta.bin_deg, phi_k, mics, interp=weighting))
    else:
        # the recorded load has N orders; collisions, at exact angles, are expanded as far
        # as the bank needs (up to 2 N)
        model = bankmodels.get(bk, interp)
        n_max = exact.n_orders
        if pulse != "load":
            n_max = orders_needed(model, n_max, PULSE_ORDER_FACTOR * n_max)
        ir, left = bank_orders(model, n_max)
        project = projector(order_weights(n_max, mics))
        summary.update(shell_orders=n_max, bank_order_energy_left_out=left)
        if left > ORDER_LOSS_WARN:
            top = int(np.max(bk.model.order)) if interp == "modal" and bk.model else None
            log.warning(
                "%s: the load holds orders up to %d, and the bank keeps %.1f %% of its "
                "energy above them, which this synthesis leaves out; simulate with "
                "output.shell_orders >= %s",
                sim,
                n_max,
                100 * left,
                top if top is not None else f"{2 * n_max}",
            )
    summary["interp_quality"] = _interp_quality(bk, interp)
    return _Method(interp, ir, project, summary)


@dataclasses.dataclass(frozen=True)
class _Layout:
    """The plan of Eq. 17 and the output's time axis (:func:`_plan`)."""

    plan: Plan  #: projection, kernels and quasi-static filter
    qs_attrs: dict  #: what the quasi-static filter leaves (:func:`_highpass_hz`)
    up: int  #: bank rate / load rate = up / down
    down: int
    n_out: int  #: output samples
    t0_out: float  #: time of output sample 0, s
    slice_scale: float  #: a 2D slice's depth scale (:mod:`.synthesis.slices`); 1: none


def _plan(
    sim: Path, bank: Path, inp: _Inputs, method: _Method, quasi_static: str, n_fft: int | None
) -> _Layout:
    """The :class:`.blocks.Plan` and the output's samples.

    The output is at the bank's rate, ``n_out`` samples of the load resampled by
    ``up / down``. A load sample is the mean over ``[t0 + n / fs_load, t0 + (n + 1) /
    fs_load)``: output sample k is at the centre of that interval's image, as are the
    pulses, so ``t0_out = t0 + 0.5 / fs_load`` (s).

    Parameters
    ----------
    sim, bank : path
        The inputs, for the messages.
    inp : _Inputs
    method : _Method
    quasi_static : {"remove", "keep"}
    n_fft : int or None
        FFT block length.
    """
    meta = inp.meta
    hp, qs_attrs = _highpass_hz(inp.bk, quasi_static, bank, meta)
    plan = Plan(method.project, method.ir, inp.fs, len(inp.mics), hp, n_fft)
    up, down = rational_ratio(meta.sample_rate_hz, inp.fs)
    n_out = resampled_length(meta.n_samples, up, down)
    t0_out = meta.t0_s + 0.5 / meta.sample_rate_hz
    slice_scale = schema.read_slice_scale(sim)  # 2D: fluctuation x 1/sqrt(s) (slices.py)
    return _Layout(plan, qs_attrs, up, down, n_out, t0_out, slice_scale)


def _impulse_shares(sim: Path, exact: schema.SimExact) -> dict:
    """Shares of the total wall impulse that the exact-angle synthesis leaves out (lifter
    faces, end walls; :func:`.channels.impulse_shares`), for the summary and the
    attributes."""
    with schema.open_sim_datasets(sim, channels.share_datasets(exact)) as dsets:
        return channels.impulse_shares(dsets, exact)


def _signal_attrs(
    inp: _Inputs, method: _Method, layout: _Layout, extra: dict, *, pulse: str, quasi_static: str
) -> dict:
    """Root attributes of ``signal.h5`` (docs/schema.md): how the synthesis was made.

    ``extra``: the summary so far; with exact angles its orders, the bank's energy left out
    and the impulse shares (:func:`.channels.impulse_shares`) are recorded too.
    """
    hp = layout.plan.highpass_hz
    attrs = {
        "pulse": pulse,
        "interp": method.interp,
        "angles": "binned" if inp.exact is None else "exact",
        "quasi_static": quasi_static,
        "quasi_static_highpass_hz": hp if hp is not None else 0.0,
        **layout.qs_attrs,
        "load_rate_hz": inp.meta.sample_rate_hz,
        "load_time_offset_s": layout.t0_out - inp.meta.t0_s,
        "resample_up": layout.up,
        "resample_down": layout.down,
        "slice_scale": layout.slice_scale,
        "slice_fluctuation_gain": 1.0 / math.sqrt(layout.slice_scale),
    }
    if inp.exact is not None:
        attrs.update(
            {
                k: extra[k]
                for k in (
                    "shell_orders",
                    "bank_order_energy_left_out",
                    "impulse_share_lifter_face",
                    "impulse_share_end_wall",
                    "impulse_share_left_out",
                )
            }
        )
    return attrs


def _signal_sink(ds, stats: _Stats) -> Callable[[int, np.ndarray], None]:
    """``sink(i0, y)``: writes the block ``y`` (n_mics, m), Pa, at sample ``i0`` of ``ds``
    (``/signal/pressure_pa``, float32) and adds it to ``stats``."""

    def sink(i0: int, y: np.ndarray) -> None:
        with np.errstate(over="ignore"):  # beyond float32: refused when the file closes
            ds[:, i0 : i0 + y.shape[1]] = y.astype(np.float32)
        stats.add(y)

    return sink


def _stream(
    sim: Path,
    inp: _Inputs,
    method: _Method,
    layout: _Layout,
    sink: Callable[[int, np.ndarray], None],
    pulse: str,
    max_contact_s: float | None,
) -> dict:
    """Eq. 17 block by block into ``sink``: the exact-angle channels (:func:`_run_exact`),
    the binned load field (:func:`_stream_load`) or its collisions as pulses
    (:func:`_stream_pulses`). Returns the collision counts for the summary."""
    if inp.exact is not None:
        run = _ExactRun(
            sim,
            inp.exact,
            pulse,
            method.summary["shell_orders"],
            (layout.up, layout.down),
            layout.n_out,
            layout.t0_out,
            inp.config_text,
            inp.meta,
            layout.slice_scale,
        )
        return _run_exact(layout.plan, run, sink)
    if pulse == "load":
        _stream_load(sim, inp, layout, sink)
        return {}
    return _stream_pulses(sim, inp, layout, sink, pulse, max_contact_s)


def _stream_load(
    sim: Path, inp: _Inputs, layout: _Layout, sink: Callable[[int, np.ndarray], None]
) -> None:
    """The binned load field ``/shell/load`` (n_samples, n_bins), N, through the plan; a 2D
    slice's fluctuation combines like independent slices (:class:`.slices.SliceCombiner`)."""
    meta = inp.meta
    with schema.open_sim_load(sim) as load_ds:
        comb = None
        if layout.slice_scale != 1.0:
            comb = SliceCombiner(
                load_ds,
                meta.bin_deg,
                meta.sample_rate_hz,
                meta.t0_s,
                meta.mill_speed_rpm,
                layout.slice_scale,
            )

        def read(a, lo, hi):
            rows = schema.read_load_rows(a, lo, hi, sim)
            return rows if comb is None else comb(rows, lo)

        stream(layout.plan, load_ds, read, (layout.up, layout.down), sink, n_out=layout.n_out)


def _stream_pulses(
    sim: Path,
    inp: _Inputs,
    layout: _Layout,
    sink: Callable[[int, np.ndarray], None],
    pulse: str,
    max_contact_s: float | None,
) -> dict:
    """The collisions of ``/events`` at their bins as impulses or Hertz pulses
    (:class:`.pulses.PulseSource`), at the bank's rate; warns of events outside the load
    field's time span. Returns the event counts of :func:`_collisions`."""
    meta, fs, n_out = inp.meta, inp.fs, layout.n_out
    col, counts = _collisions(sim, pulse, meta.bin_deg, max_contact_s, inp.config_text)
    if layout.slice_scale != 1.0:  # impacts of independent slices: amplitude x sqrt(s)
        col = dataclasses.replace(col, impulse_n_s=col.impulse_n_s / math.sqrt(layout.slice_scale))
    outside = np.count_nonzero((col.t_s < meta.t0_s) | (col.t_s >= meta.t0_s + n_out / fs))
    if outside:
        log.warning(
            "%s: %d of %d events lie outside the load field's time span "
            "[%.6g, %.6g) s and are not heard",
            sim,
            outside,
            counts["events_used"],
            meta.t0_s,
            meta.t0_s + n_out / fs,
        )
    src = PulseSource(col, meta.bin_deg.size, fs, layout.t0_out, n_out)
    run_plan(layout.plan, lambda k0, k1: layout.plan.project(src.block(k0, k1)), n_out, sink)
    return counts


def _write_wav(
    wav: Path, wav_format: str, ds, n_out: int, fs: float, peak_pa: float, force: bool
) -> dict:
    """The first microphone of ``ds`` (n_mics, n_out), Pa, as a WAV at ``fs`` Hz:
    ``pcm16`` normalised to ``peak_pa``, or ``float32`` in pascals. Returns what the
    summary says of it."""
    if wav_format == "float32":
        from ..formats.wavfloat import write_wav_float32

        write_wav_float32(wav, lambda k0, k1: ds[0, k0:k1], n_out, fs, force=force)
        return {"wav": str(wav), "wav_format": "float32 Pa"}
    scale = write_wav(wav, lambda k0, k1: ds[0, k0:k1], n_out, fs, peak_pa, force=force)
    return {"wav": str(wav), "wav_pa_per_count": scale}


def _summary(
    output: Path,
    inp: _Inputs,
    method: _Method,
    layout: _Layout,
    stats: _Stats,
    extra: dict,
    *,
    pulse: str,
    t_start: float,
) -> dict:
    """:func:`synth`'s summary for the command line; ``t_start``: its
    :func:`time.perf_counter` at the start, s."""
    n_out, fs, hp = layout.n_out, inp.fs, layout.plan.highpass_hz
    up, down = layout.up, layout.down
    return {
        "output": str(output),
        "pulse": pulse,
        "interp": method.interp,
        "angles": "binned" if inp.exact is None else "exact",
        "microphones_deg": ", ".join(f"{m:g}" for m in inp.mics),
        "samples": n_out,
        "duration_s": n_out / fs,
        "sample_rate_hz": fs,
        "load_rate_hz": inp.meta.sample_rate_hz,
        "resampling": "none" if up == down else f"x {up}/{down} (polyphase)",
        "quasi_static": f"removed below {hp:g} Hz" if hp is not None else "kept",
        "peak_pa": float(stats.peak.max()) if n_out else 0.0,
        "rms_pa_mic0": stats.rms(n_out),
        **extra,
        "wall_s": time.perf_counter() - t_start,
    }


#: warn when the load's orders leave out more than this share of the bank's energy
ORDER_LOSS_WARN = 0.01


def _interp_quality(bk: schema.BankData, interp: str) -> str:
    """What the bank says of the method synth uses between hammer positions."""
    a = bk.attrs or {}
    if interp != "modal":
        return f"{interp} interpolation between the bank's {bk.phi_deg.size} angles"
    text = f"modal model ({a.get('fit_alias_method', 'joint')} order assignment)"
    if "fit_between_error" in a:
        err = float(a["fit_between_error"])
        rng = a.get("fit_between_error_range")
        span = (
            f"{100 * float(rng[0]):.2g}-{100 * float(rng[1]):.2g} %"
            if rng is not None and len(rng) == 2
            else ""
        )
        if np.isfinite(err):
            text += f"; between-position error {100 * err:.3g} %" + (
                f" (within {span}; " if span else " ("
            )
            text += f"{a.get('fit_between_error_source', '')})"
        else:  # a bank without off-grid hits: the grid alone cannot say
            text += "; between-position error not measured (no off-grid hits" + (
                f"; {span} from the grid alone)" if span else ")"
            )
    if bool(a.get("fit_alias_ambiguous", False)):
        text += "; orders in doubt (see fit-tf's warning): the sound between positions is uncertain"
        log.warning(
            "%s: the bank's modal model has poles whose order is in doubt (%s); the sound "
            "between hammer positions is uncertain by up to %.0f %%",
            bk.path,
            a.get("fit_between_summary", ""),
            100 * float(a.get("fit_alias_spread", 0.0)),
        )
    return text


def _estimate(meta: schema.SimMeta, bk: schema.BankData, n_mics: int, n_fft) -> limits.Estimate:
    """Peak memory and output size of :func:`synth` (the FFT blocks dominate)."""
    n_b, n_a = meta.bin_deg.size, bk.phi_deg.size
    nf = int(n_fft) if n_fft else fft_length(bk.ir.shape[1])
    n_out = meta.n_samples * max(1.0, bk.sample_rate_hz / meta.sample_rate_hz)
    memory = nf * (n_b + 3 * n_mics * n_a) * 8 + n_mics * n_b * n_a * 8 + bk.ir.nbytes * 4 + 64e6
    return limits.Estimate(
        "synth",
        memory,
        0.0,
        n_mics * n_out * 4,
        f"{n_mics} microphones x {n_a} bank angles, FFT blocks of {nf}",
    )


def _highpass_hz(
    bk: schema.BankData, quasi_static: str, bank, meta: schema.SimMeta
) -> tuple[float | None, dict]:
    """Cut-off of the quasi-static filter, or None (keep), and what it leaves.

    The cut-off is the larger of the bank's ``band_hz[0]`` and
    :data:`LIFTER_CUTOFF_FACTOR` times the lifter frequency (lifters x mill frequency),
    so that the lifter order, the strongest component of the quasi-static load, lies in the
    filter's stop band. Returns the attributes ``quasi_static_gain_lifter_order`` and
    ``quasi_static_gain_mill_order`` (amplitude gain of the filter at the lifter frequency
    and at the mill frequency: what remains of each).
    """
    if quasi_static == "keep":
        return None, {}
    hp = float(bk.band_hz[0])
    f_mill = meta.mill_speed_rpm / 60.0
    f_lift = meta.lifter_count * f_mill
    if f_lift > 0:
        hp = max(hp, LIFTER_CUTOFF_FACTOR * f_lift)
    if hp <= 0:
        log.info("%s: band_hz[0] = %g Hz: no quasi-static component to remove", bank, hp)
        return None, {}
    if hp >= 0.5 * bk.sample_rate_hz:
        raise SchemaError(
            f"{bank}: /bank/band_hz[0] = {hp} Hz is above the Nyquist frequency "
            f"{0.5 * bk.sample_rate_hz} Hz of the bank"
        )
    gains = highpass_gain(hp, bk.sample_rate_hz, [f_lift, f_mill])
    return hp, {
        "quasi_static_gain_lifter_order": float(gains[0]) if f_lift > 0 else 0.0,
        "quasi_static_gain_mill_order": float(gains[1]),
    }


class _Stats:
    """Running peak and sum of squares per microphone."""

    def __init__(self, n_mics: int):
        self.peak = np.zeros(n_mics)
        self.sumsq = np.zeros(n_mics)

    def add(self, y: np.ndarray) -> None:
        if y.size:
            self.peak = np.maximum(self.peak, np.abs(y).max(axis=1))
            self.sumsq += np.einsum("mk,mk->m", y, y)

    def rms(self, n: int) -> float:
        return float(math.sqrt(self.sumsq[0] / n)) if n else 0.0


def _microphones(given, meta: schema.SimMeta, config_text: str | None, sim) -> np.ndarray:
    """Microphone angles: the argument, else sim.h5's /microphones, else its config, else 7.5."""
    if given:
        mics = np.asarray(given, dtype=np.float64)
        if not np.all(np.isfinite(mics)):
            raise ParameterError(f"--mic-theta-deg {mics.tolist()}: angles must be finite")
        return np.mod(mics, 360.0)
    if meta.mic_theta_deg is not None and meta.mic_theta_deg.size:
        return np.mod(meta.mic_theta_deg, 360.0)
    raw = _config_section(config_text, "microphones", sim)
    theta = raw.get("theta_deg", SPEC["microphones"]["theta_deg"].default)
    try:
        mics = np.atleast_1d(np.asarray(theta, dtype=np.float64))
    except (TypeError, ValueError):
        raise ConfigError(
            f"{sim}: config microphones.theta_deg = {theta!r}; expected angles in degrees"
        ) from None
    if mics.size == 0 or not np.all(np.isfinite(mics)):
        raise ConfigError(f"{sim}: config microphones.theta_deg = {theta!r}; need finite angles")
    return np.mod(mics, 360.0)


def _config_section(config_text: str | None, name: str, sim) -> dict:
    """One section of the YAML config stored in sim.h5 (empty when there is none)."""
    if not config_text:
        return {}
    try:
        data = yaml.safe_load(config_text)
    except yaml.YAMLError as exc:
        raise SchemaError(f"{sim}: root attribute 'config' is not valid YAML ({exc})") from None
    section = data.get(name) if isinstance(data, dict) else None
    return section if isinstance(section, dict) else {}


def _collisions(
    sim: os.PathLike,
    pulse: str,
    bin_deg: np.ndarray,
    max_contact_s: float | None,
    config_text: str | None,
):
    """The collisions of ``/events`` for a pulse model, and counts for the summary.

    Left out: contacts longer than ``max_contact_s`` (the charge riding the shell) and
    end-wall contacts (the load field, and the bank, are of the shell and its lifters).
    """
    ev = schema.read_sim_events(sim)
    f = ev.fields
    dur = f["duration_s"]
    cut = default_max_contact_s(dur) if max_contact_s is None else float(max_contact_s)
    if not cut > 0:
        raise ParameterError(f"max_contact_s={max_contact_s} must be positive")
    end_wall = f["kind"] == schema.EVENT_KIND_END_WALL
    long = (dur > cut) & ~end_wall
    keep = ~long & ~end_wall
    counts = {
        "events_used": int(np.count_nonzero(keep)),
        "events_skipped_long_contacts": int(np.count_nonzero(long)),
        "events_skipped_end_wall": int(np.count_nonzero(end_wall)),
        "max_contact_s": cut,
    }
    if counts["events_skipped_long_contacts"]:
        log.info(
            "%s: %d of %d events last longer than %.3g s (the charge riding the shell): "
            "left out of the %s model",
            sim,
            counts["events_skipped_long_contacts"],
            dur.size,
            cut,
            pulse,
        )
    contact = _hertz_contact_s(sim, config_text, keep, ev) if pulse == "hertz" else None
    col = Collisions(
        t_s=f["t_s"][keep],
        bin_index=nearest_bin(f["theta_deg"][keep], bin_deg),
        impulse_n_s=f["impulse_n_s"][keep],
        contact_s=contact,
    )
    return col, counts


def _ball_properties(ev: schema.SimEvents, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mass (kg) and radius (m) of the ball of each kept event."""
    if ev.radius_m is None or ev.mass_kg is None or ev.radius_m.size == 0:
        raise SchemaError(
            f"{ev.path}: --pulse hertz needs the balls' size and mass: datasets "
            "/balls/radius_m and /balls/mass_kg are missing"
        )
    if ev.ball is not None:
        return ev.mass_kg[ev.ball[keep]], ev.radius_m[ev.ball[keep]]
    n = int(np.count_nonzero(keep))
    log.info(
        "%s: no /events/ball; using the mean ball (r = %.4g m, m = %.4g kg)",
        ev.path,
        ev.radius_m.mean(),
        ev.mass_kg.mean(),
    )
    return np.full(n, ev.mass_kg.mean()), np.full(n, ev.radius_m.mean())


@dataclasses.dataclass(frozen=True)
class _ExactRun:
    """The exact-angle synthesis' inputs beside its :class:`.blocks.Plan`."""

    sim: Path
    exact: schema.SimExact
    pulse: str
    n_orders: int  #: the orders synthesised (>= those recorded)
    ratio: tuple[int, int]  #: (up, down), bank rate / load rate
    n_out: int
    t0_out: float  #: time of output sample 0, s
    config_text: str | None
    meta: schema.SimMeta
    slice_scale: float  #: a 2D slice's fluctuation combines like independent slices


def _run_exact(plan: Plan, run: _ExactRun, sink) -> dict:
    """The exact-angle synthesis (:mod:`.synthesis.channels`) into ``sink``; a 2D slice's
    fluctuation combines like independent slices (:class:`.synthesis.slices.OrderSliceCombiner`).
    Returns the collision counts for the summary (none with ``pulse = "load"``)."""
    sim, exact, n_max, meta, slice_scale = (
        run.sim,
        run.exact,
        run.n_orders,
        run.meta,
        run.slice_scale,
    )
    names = channels.slow_and_total(exact, run.pulse)
    counts: dict = {}
    with schema.open_sim_datasets(sim, names) as dsets:
        read = channels.order_reader(dsets, names, n_max, exact.lifter_theta_deg, sim)
        if slice_scale != 1.0:
            comb = OrderSliceCombiner(
                read,
                dsets[names[0]].shape[0],
                n_max,
                meta.sample_rate_hz,
                meta.t0_s,
                meta.mill_speed_rpm,
                slice_scale,
            )
            read_raw = read

            def read(lo: int, hi: int) -> np.ndarray:
                return comb(read_raw(lo, hi), lo)

        add = None
        if run.pulse != "load":
            ev = schema.read_sim_collisions(sim)
            col = channels.collisions(ev, exact.lifter_theta_deg)
            if slice_scale != 1.0:  # impacts of independent slices: amplitude x sqrt(s)
                col["impulse_n_s"] = col["impulse_n_s"] / math.sqrt(slice_scale)
            contact = None
            if run.pulse == "hertz":
                contact = _hertz_contact_s(sim, run.config_text, col["used"])
            pulses = PulseSource(
                Collisions(
                    col["t_s"], np.zeros(col["t_s"].size, np.int64), col["impulse_n_s"], contact
                ),
                2 * (n_max + 1),
                plan.bank_rate_hz,
                run.t0_out,
                run.n_out,
                weights=order_vectors(col["theta_deg"], n_max),
            )
            total = float(np.sum(ev["impulse_n_s"]))
            counts.update(
                events_collisions_shell=int(
                    np.count_nonzero(col["used"] & (ev["kind"] == schema.EVENT_KIND_SHELL))
                ),
                events_collisions_lifter=int(
                    np.count_nonzero(col["used"] & (ev["kind"] == schema.EVENT_KIND_LIFTER))
                ),
                events_end_wall_left_out=int(
                    np.count_nonzero(ev["kind"] == schema.EVENT_KIND_END_WALL)
                ),
                collision_impulse_share=float(np.sum(ev["collision_impulse_n_s"]) / total)
                if total > 0
                else 0.0,
            )

            def add(k0: int, k1: int) -> np.ndarray:
                return plan.project(pulses.block(k0, k1))

        stream(
            plan, dsets[names[0]], lambda _a, lo, hi: read(lo, hi), run.ratio, sink,
            add=add, n_out=run.n_out,
        )  # fmt: skip
    return counts


def _hertz_contact_s(sim, config_text, used: np.ndarray, ev=None) -> np.ndarray:
    """Hertz contact time (s) of the events ``used`` (:func:`hertz_contact_time_s`);
    ``ev``: the events of ``sim`` where already read."""
    ev = schema.read_sim_events(sim) if ev is None else ev
    mass, radius = _ball_properties(ev, used)
    mat = _section(
        f"{sim}: config",
        "materials",
        _config_section(config_text, "materials", sim),
        SPEC["materials"],
    )
    e_star = effective_modulus_pa(
        mat["ball_youngs_modulus_pa"],
        mat["ball_poisson_ratio"],
        mat["shell_youngs_modulus_pa"],
        mat["shell_poisson_ratio"],
    )
    return hertz_contact_time_s(mass, radius, ev.fields["normal_speed_m_s"][used], e_star)
