"""``millac compare``: periodicity, order spectra and figures of two signals.

Reads two records (signal files in the docs/schema.md layout, stage ``synth`` or ``recording``,
or WAV files), analyses each with :func:`millacoustic.analysis.analyse` and writes, in the
output folder, ``compare.json`` (the numbers), ``compare.h5`` (spectra, envelopes, tables;
stage ``compare``) and PNG figures. See ``docs/compare.md``.

A recording announces its tracking buzzer with root attributes ``buzzer_hz`` (tone
frequency, Hz) and optionally ``buzzer_duration_s`` (burst length, s) and
``buzzer_mark_deg`` (lab angle of the mark, degrees, 0 = bottom).
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import schema
from ._version import __version__
from .analysis import Analysis, analyse
from .analysis.pair import PairComparison, compare_pair
from .analysis.power import normalise_max, normalise_robust
from .analysis.wavio import read_wav
from .errors import OutputExistsError, ParameterError, SchemaError

log = logging.getLogger("millac")

__all__ = ["Analysis", "Record", "analyse", "compare", "load_record"]

JSON_NAME = "compare.json"
H5_NAME = "compare.h5"
FIGURES = {
    "power_time": "power_time.png",
    "order_spectrum": "order_spectrum.png",
    "psd_bands": "psd_bands.png",
    "power_angle": "power_angle.png",
}


@dataclass(frozen=True)
class Record:
    """One input record, ready for :func:`analyse`."""

    path: Path
    name: str  #: the file stem
    kind: str  #: "signal" or "wav"
    stage: str  #: "synth", "recording" or "wav"
    pressure_pa: np.ndarray  #: (n,)
    sample_rate_hz: float
    mill_speed_rpm: float
    lifter_count: int
    t0_s: float
    mic: int
    mic_theta_deg: float
    buzzer_hz: float | None
    buzzer_duration_s: float | None
    buzzer_mark_deg: float


def _attr_opt(attrs: dict, key: str, path: Path) -> float | None:
    if key not in attrs:
        return None
    try:
        v = float(np.asarray(attrs[key]).item())
    except (TypeError, ValueError):
        raise SchemaError(f"{path}: root attribute {key}={attrs[key]!r} is not a number") from None
    if not np.isfinite(v):
        raise SchemaError(f"{path}: root attribute {key}={v} must be finite")
    return v


def load_record(
    path: str | os.PathLike,
    *,
    mic: int = 0,
    mill_speed_rpm: float | None = None,
    lifter_count: int | None = None,
    buzzer_hz: float | None = None,
) -> Record:
    """Read one input of ``compare``: a signal file or a WAV file.

    Parameters
    ----------
    path : path-like
        ``.wav`` (then ``mill_speed_rpm`` and ``lifter_count`` are required) or a signal
        file in the docs/schema.md layout.
    mic : int
        Microphone (row of ``/signal/pressure_pa``, or WAV channel), from 0.
    mill_speed_rpm, lifter_count : optional
        Required for WAV; for signal files they override the file's attributes.
    buzzer_hz : float, optional
        Buzzer frequency for a file without the ``buzzer_hz`` attribute.

    Raises
    ------
    ParameterError, SchemaError
    """
    p = Path(path)
    if p.suffix.lower() == ".wav":
        missing = [
            o
            for o, v in (("--mill-speed-rpm", mill_speed_rpm), ("--lifters", lifter_count))
            if v is None
        ]
        if missing:
            raise ParameterError(
                f"{p}: a WAV file carries no mill speed or lifter count; pass "
                f"{' and '.join(missing)} (e.g. --mill-speed-rpm 24 --lifters 12)"
            )
        x, fs = read_wav(p, channel=mic)
        return Record(
            p,
            p.stem,
            "wav",
            "wav",
            x,
            fs,
            float(mill_speed_rpm),
            int(lifter_count),
            0.0,
            mic,
            0.0,
            buzzer_hz,
            None,
            0.0,
        )
    sig = schema.read_signal(p)
    n_mics = sig.pressure_pa.shape[0]
    if not 0 <= mic < n_mics:
        raise ParameterError(
            f"{p}: --mic {mic} is out of range; /signal/pressure_pa has "
            f"{n_mics} microphone(s), 0..{n_mics - 1}"
        )
    rpm, lifters = sig.mill_speed_rpm, sig.lifter_count
    if mill_speed_rpm is not None and mill_speed_rpm != rpm:
        log.warning(
            "%s: using --mill-speed-rpm %g instead of the file's %g", p, mill_speed_rpm, rpm
        )
        rpm = float(mill_speed_rpm)
    if lifter_count is not None and lifter_count != lifters:
        log.warning("%s: using --lifters %d instead of the file's %d", p, lifter_count, lifters)
        lifters = int(lifter_count)
    bz = _attr_opt(sig.attrs, "buzzer_hz", p)
    if bz is None:
        bz = buzzer_hz
    dur = _attr_opt(sig.attrs, "buzzer_duration_s", p)
    mark = _attr_opt(sig.attrs, "buzzer_mark_deg", p) or 0.0
    st = sig.attrs.get("stage", "?")
    stage = st.decode() if isinstance(st, bytes) else str(st)
    return Record(
        p,
        p.stem,
        "signal",
        stage,
        sig.pressure_pa[mic],
        sig.sample_rate_hz,
        rpm,
        lifters,
        sig.t0_s,
        mic,
        float(sig.mic_theta_deg[mic]),
        bz,
        dur,
        mark,
    )


def analyse_record(rec: Record, **kwargs) -> Analysis:
    """:func:`analyse` on a :class:`Record`; errors name the file."""
    try:
        return analyse(
            rec.pressure_pa,
            rec.sample_rate_hz,
            mill_speed_rpm=rec.mill_speed_rpm,
            lifter_count=rec.lifter_count,
            buzzer_hz=rec.buzzer_hz,
            buzzer_duration_s=rec.buzzer_duration_s,
            t0_s=rec.t0_s,
            mic_theta_deg=rec.mic_theta_deg,
            buzzer_mark_deg=rec.buzzer_mark_deg,
            **kwargs,
        )
    except ParameterError as exc:
        raise ParameterError(f"{rec.path}: {exc}") from None


def _num(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def build_json(recs: dict[str, Record], res: dict[str, Analysis], pair: PairComparison) -> dict:
    """The content of compare.json (NaN written as null)."""
    out: dict = {
        "schema": schema.SCHEMA_VERSION,
        "millac_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "versions": schema.software_versions(),
    }
    for key in schema.COMPARE_JSON_NAMES:
        r = recs[key]
        out[key] = {
            "name": r.name,
            "path": str(r.path),
            "sha256": schema.sha256_file(r.path),
            "kind": r.kind,
            "stage": r.stage,
            "mic": r.mic,
            "mic_theta_deg": r.mic_theta_deg,
            "mill_speed_rpm": r.mill_speed_rpm,
            **res[key].summary(),
        }
    out.update(
        {
            "period_discrepancy": _num(pair.period_discrepancy),
            "period_discrepancy_uncertainty": _num(pair.period_discrepancy_uncertainty),
            "period_discrepancy_sigma": _num(pair.period_discrepancy_sigma),
            "spectral_correlation": _num(pair.spectral_correlation),
            "spectral_correlation_db": _num(pair.spectral_correlation_db),
            "harmonic_correlation": _num(pair.harmonic_correlation),
            "log_spectral_distance_db": _num(pair.log_spectral_distance_db),
            "order_grid": {
                "min": float(pair.order[0]),
                "max": float(pair.order[-1]),
                "step": float(pair.order[1] - pair.order[0]),
            },
            "figures": dict(FIGURES),
        }
    )
    return out


def _write_h5(
    path: Path, recs, res, pair: PairComparison, *, force: bool, allow_incomplete: bool = False
) -> None:
    spec = schema.COMPARE_SIGNAL
    with schema.stage_writer(
        path,
        schema.STAGE_COMPARE,
        force=force,
        allow_incomplete=allow_incomplete,
        inputs={k: recs[k].path for k in schema.COMPARE_JSON_NAMES},
        attrs={
            "period_discrepancy": pair.period_discrepancy,
            "spectral_correlation": pair.spectral_correlation,
        },
    ) as f:
        for key in schema.COMPARE_JSON_NAMES:
            a, r = res[key], recs[key]
            g = f.create_group(key)
            pe = a.power
            env_at = {"sample_rate_hz": pe.envelope_rate_hz, "t0_s": pe.envelope_t0_s}
            data = {
                "power/envelope": (pe.envelope, env_at),
                "power/envelope_max_norm": (normalise_max(pe.envelope), env_at),
                "power/envelope_robust_norm": (normalise_robust(pe.envelope), env_at),
                "power/frame_power": (
                    pe.frame_power,
                    {"sample_rate_hz": pe.frame_rate_hz, "t0_s": pe.frame_t0_s},
                ),
                "orders/order": (a.order_axis, None),
                "orders/amplitude": (a.order_amplitude, None),
                "harmonics/order": (a.harmonics.orders, None),
                "harmonics/amplitude": (a.harmonics.amplitude, None),
                "harmonics/snr_db": (a.harmonics.snr_db, None),
                "comb/frequency_hz": (a.comb.grid_hz, None),
                "comb/statistic": (a.comb.grid_statistic, None),
                "psd/freq_hz": (a.psd_freq_hz, None),
                "psd/psd_pa2_hz": (a.psd_pa2_hz, None),
                "bands/third_octave_hz": (a.third_octave_hz, None),
                "bands/third_octave_db": (a.third_octave_db, None),
                "bands/octave_hz": (a.octave_hz, None),
                "bands/octave_db": (a.octave_db, None),
                "sync/angle_deg": (a.sync.angle_deg, None),
                "sync/power": (a.sync.power, None),
                "sync/count": (a.sync.count, None),
            }
            for k, (v, at) in data.items():
                schema.write_dataset(g, spec[k], np.asarray(v), attrs=at)
            if a.buzzer is not None:
                schema.write_dataset(g, schema.COMPARE_BUZZER_PASSES, a.buzzer.pass_times_s)
            for k, v in a.summary().items():
                if isinstance(v, (int, float, bool, str)):
                    g.attrs[k] = v
                elif v is None:
                    g.attrs[k] = np.nan
            g.attrs["name"] = r.name
            g.attrs["path"] = str(r.path)
        for k, v in (
            ("pair/order", pair.order),
            ("pair/a_db", pair.a_db),
            ("pair/b_db", pair.b_db),
        ):
            schema.write_dataset(f, schema.COMPARE_PAIR[k], v)


def _write_figures(outdir: Path, recs, res, *, force: bool) -> dict[str, Path]:
    from . import plotting

    keys = schema.COMPARE_JSON_NAMES
    lab = {k: f"{k}: {recs[k].name}" for k in keys}
    written = {}
    jobs = {
        "power_time": lambda p: plotting.plot_compare_power_time(
            p,
            [
                (
                    lab[k],
                    res[k].power.envelope_time() - res[k].power.envelope_t0_s,
                    normalise_max(res[k].power.envelope),
                    res[k].period_s,
                )
                for k in keys
            ],
        ),
        "order_spectrum": lambda p: plotting.plot_compare_order_spectrum(
            p,
            [
                (
                    lab[k] + ("" if res[k].periodic else " (nominal orders: no period found)"),
                    res[k].order_axis,
                    res[k].order_amplitude,
                    res[k].lifter.order,
                )
                for k in keys
            ],
            lifter_count=max(res[k].lifter_count for k in keys),
            n_orders=max(res[k].harmonics.orders.size for k in keys),
        ),
        "psd_bands": lambda p: plotting.plot_compare_psd_bands(
            p,
            [
                (
                    lab[k],
                    res[k].psd_freq_hz,
                    res[k].psd_pa2_hz,
                    res[k].third_octave_hz,
                    res[k].third_octave_db,
                )
                for k in keys
            ],
        ),
        "power_angle": lambda p: plotting.plot_compare_power_angle(
            p,
            [
                (
                    f"{lab[k]} (angle from the "
                    + ("buzzer)" if res[k].angle_reference == "buzzer" else "nominal speed)"),
                    res[k].sync.angle_deg,
                    res[k].sync.power,
                )
                for k in keys
            ],
        ),
    }
    for name, job in jobs.items():
        target = outdir / FIGURES[name]
        with schema.atomic_path(target, force=force, suffix=".png") as tmp:
            job(tmp)
        written[name] = target
    return written


def compare(
    a: Path,
    b: Path,
    outdir: Path,
    *,
    force: bool = False,
    mill_speed_rpm: float | None = None,
    lifter_count: int | None = None,
    mic: int = 0,
    buzzer_hz: float | None = None,
    n_orders: int | None = None,
    search_window: float = 0.15,
    figures: bool = True,
    allow_incomplete: bool = False,
) -> dict:
    """Compare two records: periods, order spectra, acoustics; write OUTDIR.

    Parameters
    ----------
    a, b : Path
        Signal files (docs/schema.md layout, stage ``synth`` or ``recording``) or ``.wav`` files.
    outdir : Path
        Output folder, created if missing; refused if it holds a compare.json, unless
        ``force``.
    force : bool
        Overwrite the outputs.
    mill_speed_rpm, lifter_count : optional
        Required for WAV inputs; override a signal file's attributes.
    mic : int
        Microphone index of both inputs (row of ``/signal/pressure_pa``, WAV channel).
    buzzer_hz : float, optional
        Buzzer frequency (Hz) for inputs without the ``buzzer_hz`` attribute.
    n_orders : int, optional
        Harmonics in the comb, table and order spectrum [``max(16, 2 * lifters)``].
    search_window : float
        Relative half-width of the mill-frequency search (0.15 = +-15 % of nominal).
    figures : bool
        Write the PNG figures.
    allow_incomplete : bool
        Use inputs marked ``complete = False`` (refused otherwise); compare.h5 and
        compare.json then name them in ``incomplete_inputs``.

    Returns
    -------
    dict
        Summary for the command line: period of each, discrepancy, lifter orders,
        spectral correlation, confidence.
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise OutputExistsError(f"{outdir}: exists and is not a folder")
    json_path = outdir / JSON_NAME
    if json_path.exists() and not force:
        raise OutputExistsError(f"{json_path}: output exists; pass --force to overwrite it")
    incomplete = schema.incomplete_inputs({"a": a, "b": b}, allow_incomplete=allow_incomplete)
    recs = {
        k: load_record(
            p,
            mic=mic,
            mill_speed_rpm=mill_speed_rpm,
            lifter_count=lifter_count,
            buzzer_hz=buzzer_hz,
        )
        for k, p in zip(schema.COMPARE_JSON_NAMES, (a, b), strict=True)
    }
    res = {
        k: analyse_record(r, n_orders=n_orders, search_window=search_window)
        for k, r in recs.items()
    }
    pair = compare_pair(res["a"], res["b"])
    doc = build_json(recs, res, pair)
    if incomplete:
        doc["incomplete_inputs"] = incomplete
    schema.validate_compare_json(doc, json_path)
    outdir.mkdir(parents=True, exist_ok=True)
    # compare.json is written last: its presence marks a complete output folder, so the
    # other files of an interrupted run are overwritten without --force.
    _write_h5(outdir / H5_NAME, recs, res, pair, force=True, allow_incomplete=allow_incomplete)
    if figures:
        _write_figures(outdir, recs, res, force=True)
    with schema.atomic_path(json_path, force=force, suffix=".json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    for k in schema.COMPARE_JSON_NAMES:
        for note in res[k].notes:
            log.warning("%s: %s", recs[k].path, note)

    def s(x):
        return float("nan") if x is None else x

    return {
        "output": str(outdir),
        "period_a_s": s(doc["a"]["period_s"]),
        "period_a_uncertainty_s": s(doc["a"]["period_uncertainty_s"]),
        "period_b_s": s(doc["b"]["period_s"]),
        "period_b_uncertainty_s": s(doc["b"]["period_uncertainty_s"]),
        "period_discrepancy": s(doc["period_discrepancy"]),
        "lifter_order_a": s(doc["a"]["lifter_order"]),
        "lifter_order_b": s(doc["b"]["lifter_order"]),
        "spectral_correlation": s(doc["spectral_correlation"]),
        "confidence_a": s(doc["a"]["confidence"]),
        "confidence_b": s(doc["b"]["confidence"]),
    }
