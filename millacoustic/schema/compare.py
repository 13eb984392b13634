"""compare.h5 and compare.json, written by ``millac compare``."""

from __future__ import annotations

import os
from collections.abc import Mapping

from ._core import (
    DatasetSpec,
    _fail,
    _specs,
)

COMPARE_JSON_SIGNAL_KEYS = ("mill_frequency_hz", "period_s", "lifter_order", "harmonics")
COMPARE_JSON_PAIR_KEYS = ("period_discrepancy", "spectral_correlation")
COMPARE_JSON_NAMES = ("a", "b")

#: datasets of compare.h5, relative to each signal's group (/a, /b)
COMPARE_SIGNAL = _specs(
    DatasetSpec(
        "power/envelope",
        "Pa^2",
        1,
        "f",
        ("sample_rate_hz", "t0_s"),
        "power A^2 = p^2, low-pass filtered and decimated",
    ),
    DatasetSpec(
        "power/envelope_max_norm",
        None,
        1,
        "f",
        ("sample_rate_hz", "t0_s"),
        "envelope / max (Fig. 10)",
    ),
    DatasetSpec(
        "power/envelope_robust_norm", None, 1, "f", ("sample_rate_hz", "t0_s"), "envelope / median"
    ),
    DatasetSpec(
        "power/frame_power",
        "Pa^2",
        1,
        "f",
        ("sample_rate_hz", "t0_s"),
        "mean of p^2 over ~1 ms frames",
    ),
    DatasetSpec("orders/order", None, 1, "f", (), "mill order nu / f_mill"),
    DatasetSpec("orders/amplitude", None, 1, "f", (), "power's sinusoid amplitude / mean power"),
    DatasetSpec("harmonics/order", None, 1, "iu", (), "orders 1..N"),
    DatasetSpec("harmonics/amplitude", None, 1, "f", (), "amplitude / mean power"),
    DatasetSpec("harmonics/snr_db", "dB", 1, "f", (), "periodogram over noise floor"),
    DatasetSpec("comb/frequency_hz", "Hz", 1, "f", (), "search grid"),
    DatasetSpec("comb/statistic", None, 1, "f", (), "comb S(f); mean N under noise"),
    DatasetSpec("psd/freq_hz", "Hz", 1, "f"),
    DatasetSpec("psd/psd_pa2_hz", "Pa^2/Hz", 1, "f", (), "Welch PSD of the pressure"),
    DatasetSpec("bands/third_octave_hz", "Hz", 1, "f", (), "exact base-10 mid-band"),
    DatasetSpec("bands/third_octave_db", "dB re 20 uPa", 1, "f"),
    DatasetSpec("bands/octave_hz", "Hz", 1, "f"),
    DatasetSpec("bands/octave_db", "dB re 20 uPa", 1, "f"),
    DatasetSpec("sync/angle_deg", "deg", 1, "f", (), "lab angle, 0 = bottom, counter-clockwise"),
    DatasetSpec("sync/power", None, 1, "f", (), "revolution-synchronous power / mean"),
    DatasetSpec("sync/count", None, 1, "iu", (), "frames per angle bin"),
)
COMPARE_BUZZER_PASSES = DatasetSpec(
    "buzzer/pass_times_s", "s", 1, "f", (), "buzzer onsets, from the first sample"
)
COMPARE_PAIR = _specs(
    DatasetSpec("pair/order", None, 1, "f", (), "common order grid"),
    DatasetSpec("pair/a_db", "dB", 1, "f", (), "order spectrum of a on the grid"),
    DatasetSpec("pair/b_db", "dB", 1, "f", (), "order spectrum of b on the grid"),
)


def validate_compare_json(data: Mapping, path: str | os.PathLike = "compare.json") -> None:
    """Check that a compare.json mapping holds the keys of docs/schema.md.

    Raises
    ------
    SchemaError
        Naming the first missing key.
    """
    for name in COMPARE_JSON_NAMES:
        entry = data.get(name)
        if not isinstance(entry, Mapping):
            raise _fail(path, f"key {name!r} is missing or not an object")
        for k in COMPARE_JSON_SIGNAL_KEYS:
            if k not in entry:
                raise _fail(path, f"key {name}.{k} is missing")
        if not isinstance(entry["harmonics"], list):
            raise _fail(path, f"key {name}.harmonics must be a list")
    for k in COMPARE_JSON_PAIR_KEYS:
        if k not in data:
            raise _fail(path, f"key {k!r} is missing")
