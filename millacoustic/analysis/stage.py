"""``millac compare``: periodicity, order spectra and figures of two signals.

Reads two records (signal files in the docs/schema.md layout, stage ``synth`` or ``recording``,
or WAV files), analyses each with :func:`millacoustic.analysis.analyse` and writes, in the
output folder, ``compare.json`` (the numbers), ``compare.h5`` (spectra, envelopes, tables;
stage ``compare``) and PNG figures. See ``docs/compare.md``.

A recording announces its tracking buzzer with root attributes ``buzzer_hz`` (tone
frequency, Hz) and optionally ``buzzer_duration_s`` (burst length, s) and
``buzzer_mark_deg`` (lab angle of the mark, degrees, 0 = bottom); per-input options
(:mod:`.compare_inputs`) give or override them for one input. The output folder is written
as a whole (:mod:`.outfolder`): an earlier run's files are replaced only with ``force``,
and an interrupted run leaves them as they were.
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
from pathlib import Path

import numpy as np

from .. import schema
from .._version import __version__
from ..analysis.inputs import InputOptions, Record, load_record, resolve_options
from ..defaults import SEARCH_WINDOW, SPEED_TOLERANCE
from ..errors import ParameterError
from ..outfolder import check_folder, staged_folder
from . import Analysis, analyse
from .pair import PairComparison, compare_pair
from .power import normalise_max, normalise_robust
from .sanity import check_recording

log = logging.getLogger("millac")

__all__ = ["Analysis", "InputOptions", "Record", "analyse", "compare", "load_record"]

JSON_NAME = "compare.json"
H5_NAME = "compare.h5"
#: the numbers of compare.json as a table (one row per input and one for the pair)
CSV_NAME = "compare.csv"
FIGURES = {
    "power_time": "power_time.png",
    "order_spectrum": "order_spectrum.png",
    "psd_bands": "psd_bands.png",
    "power_angle": "power_angle.png",
}


def analyse_record(rec: Record, *, check: bool = True, **kwargs) -> Analysis:
    """:func:`analyse` on a :class:`Record`; errors name the file.

    ``check``: first refuse a silent, constant or non-finite record and warn of a clipped
    one or an implausible sample rate (:func:`millacoustic.analysis.sanity.check_recording`).
    """
    if check:
        check_recording(
            rec.pressure_pa,
            rec.sample_rate_hz,
            where=f"{rec.path} (mic {rec.mic})",
            unit="Pa" if rec.calibrated else "full scale",
        )
    try:
        return analyse(
            rec.pressure_pa,
            rec.sample_rate_hz,
            calibrated=rec.calibrated,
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
            "calibrated": bool(r.calibrated),
            "calibration": r.calibration,
            "pa_per_full_scale": r.pa_per_fs,
            "buzzer_requested_hz": r.buzzer_hz,
            "buzzer_mark_deg": r.buzzer_mark_deg,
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


def _unit_attrs(a: Analysis, key: str) -> dict | None:
    """The ``unit`` of a dataset whose unit depends on the calibration (None: the spec's)."""
    if a.pressure_unit == "Pa":
        return None
    fs_units = {
        "power/envelope": "FS^2",
        "power/frame_power": "FS^2",
        "psd/psd_pa2_hz": "FS^2/Hz",
        "bands/third_octave_db": "dBFS",
        "bands/octave_db": "dBFS",
    }
    return {"unit": fs_units[key]} if key in fs_units else None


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
                u = _unit_attrs(a, k)
                at = {**(at or {}), **u} if u else at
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


def _write_figures(outdir: Path, recs, res, *, force: bool, fmt: str = "png") -> dict[str, Path]:
    from .. import plotting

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
            fmt=fmt,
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
            fmt=fmt,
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
                    res[k].level_unit,
                )
                for k in keys
            ],
            fmt=fmt,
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
            fmt=fmt,
        ),
    }
    for name, job in jobs.items():
        target = outdir / Path(FIGURES[name]).with_suffix(f".{fmt}")
        with schema.atomic_path(target, force=force, suffix=f".{fmt}") as tmp:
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
    mic: int | None = None,
    buzzer_hz: float | None = None,
    options_a: InputOptions | None = None,
    options_b: InputOptions | None = None,
    n_orders: int | None = None,
    search_window: float = SEARCH_WINDOW,
    speed_tolerance: float = SPEED_TOLERANCE,
    figures: bool = True,
    figure_format: str = "png",
    allow_incomplete: bool = False,
) -> dict:
    """Compare two records: periods, order spectra, acoustics; write OUTDIR.

    Parameters
    ----------
    a, b : Path
        Signal files (docs/schema.md layout, stage ``synth`` or ``recording``) or ``.wav`` files.
    outdir : Path
        Output folder, created if missing; refused if it holds compare.json, compare.h5 or
        a figure of an earlier run, unless ``force``. Written as a whole
        (:mod:`millacoustic.outfolder`).
    force : bool
        Replace the outputs of an earlier run (and remove its figures if ``figures`` is
        false).
    mill_speed_rpm, lifter_count : optional
        For the inputs that do not carry them (WAV); an error on an input that carries
        another value (use ``options_a``/``options_b``).
    mic : int, optional
        Microphone of both inputs, unless the per-input options give one [0].
    buzzer_hz : float, optional
        Buzzer of the one input that is a recording (the other a simulation); otherwise
        give it per input.
    options_a, options_b : InputOptions, optional
        Per-input options (:class:`millacoustic.analysis.inputs.InputOptions`).
    n_orders : int, optional
        Harmonics in the comb, table and order spectrum [``max(16, 2 * lifters)``].
    search_window : float
        Relative half-width of the mill-frequency search (0.15 = +-15 % of nominal).
    speed_tolerance : float
        Relative deviation of the found mill frequency from the stated speed beyond which
        no period is reported (0.05 = 5 %; :mod:`millacoustic.analysis.consistency`).
    figures : bool
        Write the figures.
    figure_format : {"png", "svg", "pdf"}
        Their file format.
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
    own = (
        JSON_NAME,
        H5_NAME,
        CSV_NAME,
        *(
            str(Path(v).with_suffix(f".{x}"))
            for v in FIGURES.values()
            for x in ("png", "svg", "pdf")
        ),
    )
    json_path = outdir / JSON_NAME
    keys = schema.COMPARE_JSON_NAMES
    paths = dict(zip(keys, (Path(a), Path(b)), strict=True))
    check_folder(outdir, own, force=force)  # refuse an occupied folder before any work
    opts = resolve_options(
        paths,
        {"a": options_a or InputOptions(), "b": options_b or InputOptions()},
        mic=mic,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        buzzer_hz=buzzer_hz,
    )
    incomplete = schema.incomplete_inputs({"a": a, "b": b}, allow_incomplete=allow_incomplete)
    recs = {k: load_record(paths[k], opts[k], key=k) for k in keys}
    res = {
        k: analyse_record(
            r, n_orders=n_orders, search_window=search_window, speed_tolerance=speed_tolerance
        )
        for k, r in recs.items()
    }
    pair = compare_pair(res["a"], res["b"])
    doc = build_json(recs, res, pair)
    if not figures:
        doc["figures"] = {}
    elif figure_format != "png":
        doc["figures"] = {
            k: str(Path(v).with_suffix(f".{figure_format}")) for k, v in FIGURES.items()
        }
    if incomplete:
        doc["incomplete_inputs"] = incomplete
    schema.validate_compare_json(doc, json_path)
    from ..formats.table import compare_records, write_csv

    with staged_folder(outdir, own, marker=JSON_NAME, force=force) as stage:
        _write_h5(stage / H5_NAME, recs, res, pair, force=True, allow_incomplete=allow_incomplete)
        if figures:
            _write_figures(stage, recs, res, force=True, fmt=figure_format)
        write_csv(stage / CSV_NAME, compare_records(doc), force=True)
        (stage / JSON_NAME).write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    for k in keys:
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
        "levels_a": doc["a"]["level_unit"],
        "levels_b": doc["b"]["level_unit"],
    }
