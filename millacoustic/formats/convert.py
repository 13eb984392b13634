"""``millac import``: one entry point from another tool's files to a stage file."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..config import Output
from ..errors import ParameterError
from ..schema import STAGE_RECORDING, check_output, write_bank, write_hammer, write_signal
from . import KINDS, load_hammer, load_recording_channels
from .hits import HitSettings

_HAMMER = ("uff", "tdms-hammer", "mat-hammer")
_RECORDING = ("tdms-recording", "mat-recording")
#: the kinds each option of :func:`import_file` applies to (an option given for another
#: kind is refused, not ignored)
APPLIES = {
    "mill_speed_rpm": ("lammps", *_RECORDING),
    "mill_diameter_m": ("lammps",),
    "axis": ("lammps",),
    "up": ("lammps",),
    "center_m": ("lammps",),
    "phase_deg": ("lammps",),
    "lifters": ("lammps", *_RECORDING),
    "dt_s": ("lammps",),
    "shell_bins": ("lammps",),
    "wall_fix": ("lammps",),
    "snapshot_every": ("lammps",),
    "force_channel": ("tdms-hammer", "mat-hammer"),
    "pressure_channel": ("tdms-hammer", "mat-hammer"),
    "phi_map": (*_HAMMER, "uff-frf"),
    "pretrigger_s": _HAMMER,
    "hit_length_s": _HAMMER,
    "trigger_snr": _HAMMER,
    "force_mv_per_n": _HAMMER,
    "pressure_mv_per_pa": _HAMMER,
    "sample_rate_hz": ("mat-hammer", "mat-recording"),
    "response_node": ("uff", "uff-frf"),
    "band_hz": ("uff-frf",),
    "channels": _RECORDING,
    "mic_theta_deg": _RECORDING,
    "mic_mv_per_pa": _RECORDING,
}
#: the command-line spelling of an option of :func:`import_file`
OPTION = {"phi_map": "--phi", "channels": "--channel"}


def _check_applies(kind: str, given: dict) -> None:
    import inspect

    defaults = {
        k: v.default for k, v in inspect.signature(import_file).parameters.items() if k in APPLIES
    }
    wrong = []
    for k, v in given.items():
        d = defaults[k]
        same = (v is None and d is None) or (
            v is not None and d is not None and np.array_equal(np.asarray(v), np.asarray(d))
        )
        empty = v is not None and not isinstance(v, (int, float, str)) and len(v) == 0
        if not (same or empty) and kind not in APPLIES[k]:
            wrong.append(OPTION.get(k, "--" + k.replace("_", "-")))
    if wrong:
        raise ParameterError(
            f"import {kind} does not take {', '.join(wrong)}: "
            f"{'it does' if len(wrong) == 1 else 'they do'} nothing for this kind "
            "(millac import --help says which options go with which kind)"
        )


def _one(kind: str, inputs) -> Path:
    if len(inputs) != 1:
        raise ParameterError(f"import {kind} takes one input file, got {len(inputs)}")
    return Path(inputs[0])


def import_file(
    kind: str,
    inputs,
    output: str | os.PathLike,
    *,
    force: bool = False,
    # lammps
    mill_speed_rpm: float | None = None,
    mill_diameter_m: float | None = None,
    axis: str = "z",
    up: str | None = None,
    center_m: tuple[float, float] = (0.0, 0.0),
    phase_deg: float = 0.0,
    lifters: int | None = None,
    dt_s: float | None = None,
    shell_bins: int = Output.shell_bins,
    wall_fix: str | None = None,
    snapshot_every: int = 1,
    # hammer tests
    force_channel: str | None = None,
    pressure_channel: str | None = None,
    phi_map: dict | None = None,
    pretrigger_s: float = 0.02,
    hit_length_s: float | None = None,
    trigger_snr: float = 20.0,
    force_mv_per_n: float | None = None,
    pressure_mv_per_pa: float | None = None,
    sample_rate_hz: float | None = None,
    response_node: int | None = None,
    # FRFs
    band_hz: tuple[float, float] | None = None,
    # recordings
    channels=(),
    mic_theta_deg=(),
    mic_mv_per_pa=(),
) -> dict:
    """Convert ``inputs`` of ``kind`` (one of :data:`KINDS`) to ``output``.

    Returns
    -------
    dict
        The summary the command line prints.
    """
    if kind not in KINDS:
        raise ParameterError(f"kind {kind!r} is not one of {list(KINDS)}")
    _check_applies(kind, {k: v for k, v in locals().items() if k in APPLIES})
    check_output(output, force)
    if kind == "lammps":
        from .lammps import MillGeometry, import_lammps

        missing = [
            o
            for o, v in (
                ("--mill-speed-rpm", mill_speed_rpm),
                ("--mill-diameter-m", mill_diameter_m),
            )
            if v is None
        ]
        if missing:
            raise ParameterError(f"import lammps needs {' and '.join(missing)}")
        ax = axis.lstrip("+-").lower()
        geom = MillGeometry(
            speed_rpm=float(mill_speed_rpm),
            diameter_m=float(mill_diameter_m),
            axis=axis,
            up=up or ("y" if ax != "y" else "z"),
            center_m=tuple(center_m),
            phase_deg=phase_deg,
            lifter_count=int(lifters or 0),
        )
        return import_lammps(
            inputs,
            output,
            geom,
            dt_s=dt_s,
            n_bins=shell_bins,
            wall_fix=wall_fix,
            snapshot_every=snapshot_every,
            force=force,
        )
    p = _one(kind, inputs)
    if kind == "uff-frf":
        from .uff import read_uff_frf_bank

        b = read_uff_frf_bank(p, phi_by_node=phi_map, band_hz=band_hz, response_node=response_node)
        write_bank(
            output,
            b["ir"],
            b["phi_deg"],
            b["band_hz"],
            b["sample_rate_hz"],
            quality=b["quality"],
            force=force,
            inputs={"uff": p},
            attrs={"source": "uff58 frf", "ir_method": "inverse FFT inside band_hz"},
        )
        return {
            "output": str(output),
            "angles": int(b["phi_deg"].size),
            "band_hz": f"{b['band_hz'][0]:.4g} - {b['band_hz'][1]:.4g}",
            "sample_rate_hz": b["sample_rate_hz"],
            "ir_length_s": b["ir"].shape[1] / b["sample_rate_hz"],
        }
    if kind.endswith("-recording"):
        chans = load_recording_channels(
            p, channels, sample_rate_hz=sample_rate_hz, mic_mv_per_pa=mic_mv_per_pa
        )
        missing = [
            o
            for o, v in (("--mill-speed-rpm", mill_speed_rpm), ("--lifters", lifters))
            if v is None
        ]
        if missing:
            raise ParameterError(
                f"{p}: a recording needs {' and '.join(missing)} (the file carries neither)"
            )
        theta = list(mic_theta_deg) or [0.0] * len(chans)
        if len(theta) != len(chans):
            raise ParameterError(
                f"{len(theta)} --mic-theta-deg for {len(chans)} channels "
                f"({[c.name for c in chans]}); give one per channel"
            )
        write_signal(
            output,
            np.stack([c.data for c in chans]),
            theta,
            chans[0].sample_rate_hz,
            t0_s=0.0,
            mill_speed_rpm=float(mill_speed_rpm),
            lifter_count=int(lifters),
            stage=STAGE_RECORDING,
            force=force,
            inputs={"recording": p},
            attrs={"source": kind, "channels": ", ".join(c.name for c in chans)},
        )
        return {
            "output": str(output),
            "channels": ", ".join(c.name for c in chans),
            "sample_rate_hz": chans[0].sample_rate_hz,
            "duration_s": chans[0].data.size / chans[0].sample_rate_hz,
        }
    # hammer tests: uff, tdms-hammer, mat-hammer
    expect = {"uff": (".uff", ".unv"), "tdms-hammer": (".tdms",), "mat-hammer": (".mat",)}[kind]
    if p.suffix.lower() not in expect:
        raise ParameterError(f"{p}: import {kind} reads {' or '.join(expect)} files")
    h = load_hammer(
        p,
        force_channel=force_channel,
        pressure_channel=pressure_channel,
        phi_map=phi_map,
        hits=HitSettings(trigger_snr, pretrigger_s, hit_length_s),
        force_mv_per_n=force_mv_per_n,
        pressure_mv_per_pa=pressure_mv_per_pa,
        sample_rate_hz=sample_rate_hz,
        response_node=response_node,
    )
    write_hammer(
        output,
        h.force_n,
        h.pressure_pa,
        h.phi_deg,
        h.sample_rate_hz,
        force=force,
        attrs={"source": kind, "source_file": str(p)},
    )
    return {
        "output": str(output),
        "hits": int(h.phi_deg.size),
        "positions": int(np.unique(h.phi_deg).size),
        "hit_length_s": h.force_n.shape[1] / h.sample_rate_hz,
        "sample_rate_hz": h.sample_rate_hz,
    }
