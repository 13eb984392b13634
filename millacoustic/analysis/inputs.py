"""The two inputs of ``millac compare``: per-input options and reading each record.

Each input (``a``, ``b``) has its own options (:class:`InputOptions`; on the command line
``--a-mic``, ``--b-speed-rpm``, ``--b-buzzer-hz`` ...): a simulated signal and a lab
recording rarely share a microphone index, a buzzer or a calibration. The older shared
options keep working where they cannot be misread:

- ``--mic N`` is the microphone of both inputs, unless a per-input ``--a-mic``/``--b-mic``
  is given for one of them;
- ``--mill-speed-rpm``/``--lifters`` fill in what an input does not carry (a WAV file);
  on an input that carries a different value (a signal file) they are an error that
  names the per-input option, never a silent override of both;
- ``--buzzer-hz`` applies to the one input that is a recording (stage ``recording`` or a
  WAV) when the other is a simulation (stage ``synth``); otherwise it is an error that
  names ``--a-buzzer-hz``/``--b-buzzer-hz``. A buzzer is looked for only on an input
  where it is asked for (an option, or the file's ``buzzer_hz`` attribute).

A WAV is uncalibrated unless ``pa_per_fs`` or a calibrator recording is given
(:mod:`.analysis.calibration`); its levels are then dBFS.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import schema
from ..errors import ParameterError, SchemaError
from .calibration import CALIBRATOR_DB, CALIBRATOR_HZ, pa_per_full_scale
from .wavio import read_wav

log = logging.getLogger("millac")

__all__ = ["InputOptions", "Record", "load_record", "resolve_options"]


@dataclass(frozen=True)
class InputOptions:
    """What the user says about one input; None = not given (the file's value, or none).

    Attributes
    ----------
    mic : int, optional
        Microphone: row of ``/signal/pressure_pa``, or WAV channel, from 0 [0].
    speed_rpm : float, optional
        Mill speed, rpm: required for a WAV, overrides a signal file's ``mill_speed_rpm``.
    lifters : int, optional
        Lifter count: required for a WAV, overrides a signal file's ``lifter_count``.
    buzzer_hz : float, optional
        Tracking-buzzer tone on this input, Hz (a file's ``buzzer_hz`` attribute otherwise).
    buzzer_mark_deg : float, optional
        Lab angle of the buzzer's mark, degrees from the bottom, counter-clockwise [the
        file's ``buzzer_mark_deg``, else 0].
    buzzer_duration_s : float, optional
        Length of a buzzer burst, s [the file's ``buzzer_duration_s``, else found].
    pa_per_fs : float, optional
        WAV only: pressure (Pa) that reads as full scale.
    calibrator : Path, optional
        WAV only: a recording of a calibrator tone through the same chain.
    calibrator_db, calibrator_hz : float
        The calibrator's level (dB re 20 uPa) and frequency (Hz) [94 dB, 1000 Hz].
    """

    mic: int | None = None
    speed_rpm: float | None = None
    lifters: int | None = None
    buzzer_hz: float | None = None
    buzzer_mark_deg: float | None = None
    buzzer_duration_s: float | None = None
    pa_per_fs: float | None = None
    calibrator: Path | None = None
    calibrator_db: float = CALIBRATOR_DB
    calibrator_hz: float = CALIBRATOR_HZ


@dataclass(frozen=True)
class Record:
    """One input record, ready for :func:`millacoustic.analysis.analyse`."""

    path: Path
    name: str  #: the file stem
    kind: str  #: "signal" or "wav"
    stage: str  #: "synth", "recording" or "wav"
    pressure_pa: np.ndarray  #: (n,) Pa, or full-scale units when not ``calibrated``
    sample_rate_hz: float
    mill_speed_rpm: float
    lifter_count: int
    t0_s: float
    mic: int
    mic_theta_deg: float
    buzzer_hz: float | None
    buzzer_duration_s: float | None
    buzzer_mark_deg: float
    calibrated: bool = True
    pa_per_fs: float | None = None  #: WAV: the calibration applied (None: none)
    calibration: str = "signal file (Pa)"  #: how the pressure got its unit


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


def _is_wav(p: Path) -> bool:
    return Path(p).suffix.lower() == ".wav"


def _peek(p: Path) -> tuple[str, float | None, int | None]:
    """(stage, mill_speed_rpm, lifter_count) of an input without reading its samples."""
    if _is_wav(p):
        return "wav", None, None
    try:
        import h5py

        with h5py.File(p, "r") as f:
            a = f.attrs
            st = a.get("stage", "?")
            st = st.decode() if isinstance(st, bytes) else str(st)
            rpm = float(a["mill_speed_rpm"]) if "mill_speed_rpm" in a else None
            lc = int(a["lifter_count"]) if "lifter_count" in a else None
            return st, rpm, lc
    except (OSError, ValueError, TypeError, KeyError):
        return "?", None, None  # load_record names the problem


def resolve_options(
    paths: dict[str, Path],
    per_input: dict[str, InputOptions],
    *,
    mic: int | None = None,
    mill_speed_rpm: float | None = None,
    lifter_count: int | None = None,
    buzzer_hz: float | None = None,
) -> dict[str, InputOptions]:
    """Merge the shared options into the per-input ones (module docstring).

    Raises
    ------
    ParameterError
        A shared option that would silently apply to an input that carries its own value,
        or a ``--buzzer-hz`` that cannot be placed on one input.
    """
    out = dict(per_input)
    peek = {k: _peek(p) for k, p in paths.items()}
    for k in out:
        o = out[k]
        if o.mic is None and mic is not None:
            o = replace(o, mic=int(mic))
        for shared, flag, attr, idx, per_flag in (
            (mill_speed_rpm, "--mill-speed-rpm", "speed_rpm", 1, f"--{k}-speed-rpm"),
            (lifter_count, "--lifters", "lifters", 2, f"--{k}-lifters"),
        ):
            if shared is None or getattr(o, attr) is not None:
                continue
            carried = peek[k][idx]
            if carried is not None and float(carried) != float(shared):
                raise ParameterError(
                    f"{paths[k]}: carries {attr.replace('_', ' ')} {carried:g}; {flag} "
                    f"{shared:g} applies only to inputs without one (WAV files). To override "
                    f"this input's, use {per_flag} {shared:g}"
                )
            o = replace(o, **{attr: shared})
        out[k] = o
    if buzzer_hz is not None:
        rec = [k for k in out if peek[k][0] != schema.STAGE_SYNTH]
        if len(rec) != 1:
            raise ParameterError(
                f"--buzzer-hz {buzzer_hz:g}: the buzzer is on one input, and "
                + (
                    "both inputs are recordings"
                    if len(rec) == 2
                    else "neither input is a recording"
                )
                + f"; say which with --a-buzzer-hz {buzzer_hz:g} or --b-buzzer-hz {buzzer_hz:g}"
            )
        k = rec[0]
        if out[k].buzzer_hz is None:
            log.info(
                "%s: --buzzer-hz %g applies to this input (the recording)", paths[k], buzzer_hz
            )
            out[k] = replace(out[k], buzzer_hz=float(buzzer_hz))
    return out


def load_record(
    path: str | os.PathLike,
    opts: InputOptions | None = None,
    *,
    key: str = "a",
    **legacy,
) -> Record:
    """Read one input of ``compare``: a signal file or a WAV file.

    Parameters
    ----------
    path : path-like
        ``.wav`` (then ``opts.speed_rpm`` and ``opts.lifters`` are required) or a signal
        file in the docs/schema.md layout.
    opts : InputOptions
        What the user said about this input.
    key : str
        ``"a"`` or ``"b"``: names the per-input options in messages.
    **legacy
        ``mic``, ``mill_speed_rpm``, ``lifter_count``, ``buzzer_hz`` (the shared options),
        for callers of the earlier API; they fill in what ``opts`` leaves unset.

    Raises
    ------
    ParameterError, SchemaError
    """
    o = opts or InputOptions()
    fill = {
        "mic": legacy.get("mic"),
        "speed_rpm": legacy.get("mill_speed_rpm"),
        "lifters": legacy.get("lifter_count"),
        "buzzer_hz": legacy.get("buzzer_hz"),
    }
    o = replace(o, **{f: v for f, v in fill.items() if v is not None and getattr(o, f) is None})
    p = Path(path)
    mic = 0 if o.mic is None else int(o.mic)
    if mic < 0:
        raise ParameterError(f"{p}: --{key}-mic {mic} must be >= 0")
    if _is_wav(p):
        return _load_wav(p, o, key, mic)
    if p.suffix.lower() in (".tdms", ".mat"):
        return _load_other(p, o, key, mic)
    if o.pa_per_fs is not None or o.calibrator is not None:
        raise ParameterError(
            f"{p}: is a signal file, in Pa already; --{key}-pa-per-fs and --{key}-calibrator "
            "are for WAV inputs"
        )
    sig = schema.read_signal(p)
    n_mics = sig.pressure_pa.shape[0]
    if not mic < n_mics:
        raise ParameterError(
            f"{p}: microphone {mic} is out of range; /signal/pressure_pa has "
            f"{n_mics} microphone(s), 0..{n_mics - 1} (choose with --{key}-mic)"
        )
    rpm, lifters = sig.mill_speed_rpm, sig.lifter_count
    if o.speed_rpm is not None and o.speed_rpm != rpm:
        log.warning(
            "%s: using --%s-speed-rpm %g instead of the file's %g", p, key, o.speed_rpm, rpm
        )
        rpm = float(o.speed_rpm)
    if o.lifters is not None and o.lifters != lifters:
        log.warning(
            "%s: using --%s-lifters %d instead of the file's %d", p, key, o.lifters, lifters
        )
        lifters = int(o.lifters)
    bz = o.buzzer_hz if o.buzzer_hz is not None else _attr_opt(sig.attrs, "buzzer_hz", p)
    dur = o.buzzer_duration_s
    if dur is None:
        dur = _attr_opt(sig.attrs, "buzzer_duration_s", p)
    mark = o.buzzer_mark_deg
    if mark is None:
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
        float(mark),
    )


def _missing_speed_lifters(o: InputOptions, key: str) -> list[str]:
    """The options (``--{key}-speed-rpm``, ``--{key}-lifters``) that a recording carrying
    no mill speed or lifter count needs and was not given."""
    given = (("speed-rpm", o.speed_rpm), ("lifters", o.lifters))
    return [f"--{key}-{n}" for n, v in given if v is None]


def _load_wav(p: Path, o: InputOptions, key: str, mic: int) -> Record:
    missing = _missing_speed_lifters(o, key)
    if missing:
        raise ParameterError(
            f"{p}: a WAV file carries no mill speed or lifter count; pass "
            f"{' and '.join(missing)} (e.g. --{key}-speed-rpm 24 --{key}-lifters 12)"
        )
    if o.pa_per_fs is not None and o.calibrator is not None:
        raise ParameterError(
            f"{p}: --{key}-pa-per-fs and --{key}-calibrator both calibrate it; give one"
        )
    x, fs = read_wav(p, channel=mic)
    scale, how = None, "none: full scale = 1, levels in dBFS"
    if o.pa_per_fs is not None:
        if not (np.isfinite(o.pa_per_fs) and o.pa_per_fs > 0):
            raise ParameterError(f"{p}: --{key}-pa-per-fs {o.pa_per_fs} must be a positive number")
        scale, how = float(o.pa_per_fs), f"--{key}-pa-per-fs {o.pa_per_fs:g}"
    elif o.calibrator is not None:
        cal = Path(o.calibrator)
        ch = mic if mic < _channels(cal) else 0
        scale = pa_per_full_scale(
            cal, channel=ch, level_db=o.calibrator_db, freq_hz=o.calibrator_hz
        )
        how = (
            f"calibrator {cal.name} ({o.calibrator_db:g} dB at {o.calibrator_hz:g} Hz): "
            f"{scale:.6g} Pa per full scale"
        )
    if scale is not None:
        x = x * scale
    else:
        log.info(
            "%s: uncalibrated WAV: levels in dBFS (give --%s-pa-per-fs or --%s-calibrator "
            "for dB re 20 uPa)",
            p,
            key,
            key,
        )
    return Record(
        p,
        p.stem,
        "wav",
        "wav",
        x,
        fs,
        float(o.speed_rpm),
        int(o.lifters),
        0.0,
        mic,
        0.0,
        o.buzzer_hz,
        o.buzzer_duration_s,
        0.0 if o.buzzer_mark_deg is None else float(o.buzzer_mark_deg),
        calibrated=scale is not None,
        pa_per_fs=scale,
        calibration=how,
    )


def _load_other(p: Path, o: InputOptions, key: str, mic: int) -> Record:
    """A ``.tdms`` or ``.mat`` recording (:mod:`millacoustic.formats`), in Pa: channel
    ``mic`` of the file's channels, in order; mill speed and lifters as for WAV."""
    from ..formats import load_recording_channels

    missing = _missing_speed_lifters(o, key)
    if missing:
        raise ParameterError(
            f"{p}: a {p.suffix} recording carries no mill speed or lifter count; pass "
            f"{' and '.join(missing)} (or convert it with millac import)"
        )
    chans = load_recording_channels(p)
    if not mic < len(chans):
        raise ParameterError(
            f"{p}: --{key}-mic {mic} is out of range; channels {[c.name for c in chans]}"
        )
    c = chans[mic]
    kind = p.suffix.lower().lstrip(".")
    return Record(
        p, p.stem, kind, kind, c.data, c.sample_rate_hz, float(o.speed_rpm), int(o.lifters),
        0.0, mic, 0.0, o.buzzer_hz, o.buzzer_duration_s,
        0.0 if o.buzzer_mark_deg is None else float(o.buzzer_mark_deg),
    )  # fmt: skip


def _channels(path: Path) -> int:
    from scipy.io import wavfile

    try:
        _, d = wavfile.read(path, mmap=True)
    except (ValueError, OSError):
        return 1  # read_wav names the problem
    return 1 if d.ndim == 1 else int(d.shape[1])
