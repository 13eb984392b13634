"""Hit detection in continuous hammer records: drift, polarity, the record's end, close pairs.

Each record is built here from known pulses (half-sines at known times) and the shell
model's response, so the hits that must be found are known.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import fftconvolve

from millacoustic.errors import ParameterError
from millacoustic.formats.hits import HitSettings, local_baseline, split_hits
from millacoustic.lab.shellmodel import ShellModel, half_sine_pulse
from millacoustic.tf.gating import gate_hits

FS = 25600.0


def record(times_s, duration_s, *, peaks=None, drift_n=0.0, sign=1.0, seed=0):
    """A continuous record: soft-tip hits at ``times_s``, the response at 30 deg, noise.

    ``drift_n`` adds a slow force drift (a 0.3 Hz sine and a ramp, both of that size).
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * FS))
    t = np.arange(n) / FS
    f = np.zeros(n)
    peaks = peaks if peaks is not None else [300.0] * len(times_s)
    for t0, pk in zip(times_s, peaks, strict=True):
        f += half_sine_pulse(n, FS, start_s=t0, duration_s=1e-3, peak_n=pk)
    ir = ShellModel().impulse_response(np.array([30.0]), FS, int(0.4 * FS))[0]
    p = fftconvolve(f, ir)[:n]
    p += rng.normal(0, 1e-3 * np.std(p), n)
    f = f + rng.normal(0, 0.1, n)
    f += drift_n * (np.sin(2 * np.pi * 0.3 * t) + t / duration_s)
    return sign * f, p


def peaks_of(F):
    return np.sort(F.max(axis=1))


def test_local_baseline_follows_a_ramp_and_ignores_pulses():
    n = 20000
    x = np.linspace(-50, 50, n)
    y = x.copy()
    y[5000:5030] += 300.0  # a pulse
    assert_allclose(local_baseline(y, 1280), x, atol=0.05)


def test_ten_hits_on_a_drifting_force_are_all_found():
    times = 0.1 + 0.6 * np.arange(10)
    peaks = np.linspace(150, 400, 10)
    f, p = record(times, 6.3, peaks=peaks, drift_n=400.0)
    F, P = split_hits(f, p, FS)
    assert F.shape[0] == 10
    # the windows hold the force less its drift: each peak as it was made (noise 0.1 N)
    assert_allclose(peaks_of(F), np.sort(peaks), atol=1.5)
    g = gate_hits(F, P, FS)
    assert g.used.all(), g.reasons


def test_negative_polarity_hammer_is_found_and_negated(caplog):
    times = 0.1 + 0.5 * np.arange(4)
    f, p = record(times, 2.3, sign=-1.0)
    with caplog.at_level(logging.WARNING, logger="millac"):
        F, P = split_hits(f, p, FS)
    assert F.shape[0] == 4
    assert "negative polarity" in caplog.text
    assert_allclose(F.max(axis=1), 300.0, atol=1.0)
    assert gate_hits(F, P, FS).used.all()


def test_positive_polarity_forced_on_a_negative_hammer_gives_a_hint():
    f, p = record([0.1, 0.6], 1.3, sign=-1.0)
    with pytest.raises(ParameterError, match="negative polarity"):
        split_hits(f, p, FS, HitSettings(polarity="positive"))


def test_gate_hints_at_negative_polarity():
    f, p = record([0.05], 0.4, sign=-1.0)
    g = gate_hits(f[None, :], p[None, :], FS)
    assert not g.used[0]
    assert "negative polarity" in g.reasons[0]


def test_last_hit_is_kept_when_its_response_has_died_down():
    # spacing 0.5 s; the last hit 0.3 s before the end: the response (tens of ms) has
    # died down, so the hit is kept in a padded window
    times = [0.1, 0.6, 1.1]
    f, p = record(times, 1.4)
    F, P = split_hits(f, p, FS)
    assert F.shape[0] == 3
    assert F.shape[1] == int(0.9 * 0.5 * FS)
    assert gate_hits(F, P, FS).used.all()


def test_last_hit_cut_while_ringing_is_dropped_with_a_reason(caplog):
    times = [0.1, 0.6, 1.1]
    f, p = record(times, 1.1 + 0.004)
    with caplog.at_level(logging.WARNING, logger="millac"):
        F, _ = split_hits(f, p, FS)
    assert F.shape[0] == 2
    assert "record's end" in caplog.text


def test_a_close_pair_does_not_shrink_the_other_windows(caplog):
    # hits 0.5 s apart but one pair 0.06 s apart: the first of the pair is cut by the
    # second (dropped, or kept only if its response died down); the others keep 0.45 s
    times = [0.1, 0.6, 1.1, 1.16, 1.66, 2.16]
    f, p = record(times, 2.7)
    with caplog.at_level(logging.WARNING, logger="millac"):
        F, P = split_hits(f, p, FS)
    assert F.shape[1] == int(0.9 * 0.5 * FS)
    assert F.shape[0] in (5, 6)
    if F.shape[0] == 5:
        assert "next hit at 1.16" in caplog.text
    assert gate_hits(F, P, FS).used.sum() >= 5


def test_import_of_a_drifting_negative_hammer_keeps_every_hit(tmp_path):
    """Through the command line, as a user meets it: a .mat of two positions, each a
    negative-polarity hammer on a drifting force, the last hit 0.3 s before the end."""
    import scipy.io
    from click.testing import CliRunner

    from millacoustic.cli import main
    from millacoustic.schema import read_hammer

    times = [0.1, 0.6, 1.1]
    recs = [record(times, 1.4, drift_n=100.0, sign=-1.0, seed=s) for s in (1, 2)]
    scipy.io.savemat(
        tmp_path / "h.mat",
        {"force": np.stack([r[0] for r in recs]), "pressure": np.stack([r[1] for r in recs]),
         "phi_deg": np.array([0.0, 90.0]), "fs": FS},
    )  # fmt: skip
    r = CliRunner().invoke(
        main, ["import", "mat-hammer", str(tmp_path / "h.mat"), "-o", str(tmp_path / "h.h5")]
    )
    assert r.exit_code == 0, r.output
    h = read_hammer(tmp_path / "h.h5")
    assert h.phi_deg.tolist() == [0.0] * 3 + [90.0] * 3
    assert_allclose(h.force_n.max(axis=1), 300.0, atol=2.0)  # positive, drift removed
    assert gate_hits(h.force_n, h.pressure_pa, FS).used.all()
