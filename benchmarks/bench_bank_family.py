"""Benchmark of the bank between hammer positions on a family of synthetic shells (issue 24).

The family (``tests/shell_family.py``): thin-ring shells with flexural orders 2-40,
damping rising, flat and falling with frequency, modal amplitudes rising, flat and
falling with the order, split doublets (0.5-2 %, on and off the microphone's axis) and a
breathing mode in the band. Each is struck on grids of 30, 15, 10 and 5 deg round the
circle (5 hits per position, hard tip, 40 dB), without and with 3 off-grid hits (at the
angles the bank's own warning asks for when it has poles in doubt, else at 0.5, 0.37 and
0.63 of a step past 0, 90 and 150 deg).

The signal: 2 s of impacts (Poisson, 400 per second modulated at 4.8 Hz, the lifter
passing rate of the paper's mill; 70 % of them in a 60 deg toe sector 30-90 deg from the
microphone, the rest anywhere; impulses log-normal) at their exact angles, through the
true response and through the fitted modal bank. Waveform error: relative L2 of the
pressure inside the bank's band; envelope error: relative L2 of the 50 ms power envelope
about its mean. True between-position error: the model against the true response
at 1/4, 1/2 and 3/4 of each step between the positions (RMS, in band); reported: the bank's
``fit_between_error``.

Every member at every grid, without and with the off-grid hits (``--quick``: at 15 deg
only). Besides the targets at 15 deg, a row at any grid is a failure when the bank is
*confidently wrong*: the true between-position error over 3x the reported one (without
one, the top of the reported range), or the waveform error over 30 %, with no warning.

Run: ``python -m benchmarks.bench_bank_family [--quick] [--rows FILE]`` (``--rows``: each
row appended to FILE as it is done).
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import numpy as np
import scipy.signal

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from shell_family import (  # noqa: E402
    GRIDS_DEG,
    ambiguous_shell,
    between_angles,
    family,
    hammer_test,
)

from millacoustic.tf.between import BETWEEN_WARN  # noqa: E402
from millacoustic.tf.quality import band_error  # noqa: E402
from millacoustic.tf.stage import fit_bank  # noqa: E402

FS = 25600.0
DURATION_S = 2.0
RATE_HZ = 400.0
LIFTER_HZ = 4.8
TARGETS = {"waveform": 0.10, "envelope": 0.05, "reported_ratio": 1.5, "fit_s": 2.0}
#: at any grid, with no warning: the true between-position error over this x the
#: reported one, or the waveform error over CONFIDENT_WRONG_WAVEFORM, is a failure
CONFIDENT_WRONG_RATIO = 3.0
CONFIDENT_WRONG_WAVEFORM = 0.30


def impacts(rng: np.random.Generator, duration_s: float = DURATION_S):
    """Impact times (s), angles (deg, relative to the microphone) and impulses (N s)."""
    n = rng.poisson(RATE_HZ * duration_s * 1.8)
    t = rng.uniform(0, duration_s, n)
    keep = rng.uniform(0, 1.8, n) < 1 + 0.8 * np.cos(2 * np.pi * LIFTER_HZ * t)
    t = t[keep]
    toe = rng.uniform(0, 1, t.size) < 0.7
    phi = np.where(toe, rng.uniform(30, 90, t.size), rng.uniform(0, 360, t.size))
    imp = rng.lognormal(np.log(0.02), 0.5, t.size)
    return t, phi, imp


def pressure(responses: np.ndarray, t_s, imp, n_out: int) -> np.ndarray:
    """``sum_i I_i h_i(t - t_i)`` (each impact in its nearest sample)."""
    out = np.zeros(n_out + responses.shape[1])
    k = np.round(np.asarray(t_s) * FS).astype(int)
    for i in range(k.size):
        out[k[i] : k[i] + responses.shape[1]] += imp[i] * responses[i]
    return out[:n_out]


def _band(x, band_hz):
    sos = scipy.signal.butter(
        6, [max(band_hz[0], 20.0), min(band_hz[1], 0.45 * FS)], "bandpass", fs=FS, output="sos"
    )
    return scipy.signal.sosfiltfilt(sos, x)


def _envelope(p, frame_s=0.05):
    n = int(frame_s * FS)
    m = p.size // n
    return np.mean(p[: m * n].reshape(m, n) ** 2, axis=1)


def signal_errors(shell, model, band_hz, n_taps: int, rng) -> tuple:
    """Waveform and envelope errors of the synthesis through ``model``, in the band and
    in the band up to 1.1 x the shell's highest mode; synth time (s)."""
    t, phi, imp = impacts(rng)
    n_out = int(DURATION_S * FS)
    truth = pressure(shell.impulse_response(phi, FS, n_taps), t, imp, n_out)
    t0 = time.perf_counter()
    got = pressure(model.response(phi), t, imp, n_out)
    t_syn = time.perf_counter() - t0
    out = []
    for band in (band_hz, [band_hz[0], min(band_hz[1], 1.1 * float(np.max(shell.f_hz)))]):
        a, b = _band(got, band), _band(truth, band)
        ea, eb = _envelope(a), _envelope(b)
        out.append(float(np.linalg.norm(a - b) / np.linalg.norm(b)))
        out.append(float(np.linalg.norm(ea - eb) / np.linalg.norm(eb - eb.mean())))
    return (*out, t_syn)


def default_off_grid(step: float) -> list[float]:
    """Three off-grid angles: 0.5, 0.37 and 0.63 of a step past 0, 90 and 150 deg (one
    next to the microphone, where the response changes fastest with the angle)."""
    return [0.5 * step, 90.0 + 0.37 * step, 150.0 + 0.63 * step]


def run_member(
    shell, step: float, *, off_grid: bool, seed: int = 0, alias_method: str = "joint"
) -> dict:
    """Fit one hammer test of one member; its errors against the truth."""
    rng = np.random.default_rng(seed)
    off: list[float] = []
    if off_grid:  # the angles the bank asks for, or the default ones
        first = fit_bank(hammer_test(shell, step, rng=np.random.default_rng(seed)))
        asked = first.attrs.get("alias_suggested_angles_deg")
        off = list(asked) if asked is not None and len(asked) else default_off_grid(step)
    data = hammer_test(shell, step, off_grid_deg=off, rng=rng)
    t0, c0 = time.perf_counter(), time.process_time()
    fit = fit_bank(data, alias_method=alias_method)
    t_fit, c_fit = time.perf_counter() - t0, time.process_time() - c0
    m = fit.model
    mid = between_angles(step)
    n_taps = fit.ir.shape[1]
    true_mid = shell.impulse_response(mid, FS, n_taps)
    e_mid = band_error(m.response(mid), true_mid, FS, fit.band_hz)
    q_off = fit.quality.get("off_grid_phi_deg")
    e_off = (
        band_error(m.response(q_off), shell.impulse_response(q_off, FS, n_taps), FS, fit.band_hz)
        if q_off is not None
        else np.array([np.nan])
    )
    wave, env, wave_m, env_m, t_syn = signal_errors(
        shell, m, fit.band_hz, n_taps, np.random.default_rng(7)
    )
    return {
        "band": fit.band_hz,
        "wave": wave,
        "env": env,
        "wave_modes": wave_m,
        "env_modes": env_m,
        "true_between": float(np.sqrt(np.mean(e_mid**2))),
        "true_off": float(np.sqrt(np.mean(e_off**2))),
        "reported": float(fit.attrs["between_error"]),
        "range": np.asarray(fit.attrs.get("between_error_range", [np.nan, np.nan]), float),
        "at_off_grid": float(fit.attrs.get("between_error_off_grid", np.nan)),
        "source": fit.attrs["between_error_source"],
        "ambiguous": bool(fit.attrs.get("alias_ambiguous", False)),
        "doubt": int(fit.attrs.get("alias_doubt_count", 0)),
        "decided_by": fit.attrs.get("alias_decided_by", ""),
        "symmetric": bool(fit.attrs["symmetric"]),
        "t_fit": t_fit,
        "c_fit": c_fit,
        "t_syn": t_syn,
        "off": off,
    }


def reported_ok(r: dict) -> bool:
    """The reported between-position error meets its target: within 1.5x of the true one
    where the bank gives a number, and the true one inside the reported range (a bank
    without off-grid hits gives no number, only the range)."""
    true = r["true_between"]
    lo, hi = r["range"]
    inside = bool(lo <= true <= hi) if np.isfinite(lo) else True
    if not np.isfinite(r["reported"]):
        return inside
    ratio = r["reported"] / max(true, 1e-12)
    return inside and 1 / TARGETS["reported_ratio"] <= ratio <= TARGETS["reported_ratio"]


def describe_reported(r: dict) -> str:
    """The reported between-position error, its range and its source, in %."""
    lo, hi = 100 * r["range"]
    span = f"{lo:.1f}-{hi:.1f}" if np.isfinite(lo) else "-"
    if not np.isfinite(r["reported"]):
        return f"not measured (range {span}; {r['source']})"
    return f"{100 * r['reported']:.1f} (range {span}; {r['source']})"


def confidently_wrong(r: dict) -> bool:
    """A bank that is far off with no warning: the true between-position error over
    :data:`CONFIDENT_WRONG_RATIO` x what the bank claims (the reported error, or without
    one the top of the reported range), or the waveform error over
    :data:`CONFIDENT_WRONG_WAVEFORM`, and no pole in doubt. A warning is the right answer
    where the data cannot decide; a confident wrong number never is."""
    claim = r["reported"]
    if not np.isfinite(claim):
        claim = float(np.asarray(r.get("range", [np.nan, np.nan]), float)[1])
    far = bool(np.isfinite(claim) and r["true_between"] > CONFIDENT_WRONG_RATIO * claim)
    # fit-tf warns on poles in doubt, and on a measured between-position error above
    # BETWEEN_WARN (the model misses the off-grid hits)
    warned = r["ambiguous"] or bool(np.isfinite(r["reported"]) and r["reported"] > BETWEEN_WARN)
    return bool((far or r["wave"] > CONFIDENT_WRONG_WAVEFORM) and not warned)


def main(quick: bool = False, rows_path: str | None = None) -> str:
    """Run the benchmark, print and return its markdown table.

    The full run: every member at every grid of :data:`GRIDS_DEG`, without and with the
    off-grid hits; ``quick``: every member at 15 deg. ``rows_path``: each row is appended
    to this file as it is done (a long run interrupted keeps the rows it finished).
    """
    logging.getLogger("millac").setLevel(logging.ERROR)
    members = {**family(), "ambiguous (tests)": ambiguous_shell()}
    rows, fails = [], []
    for name, shell in members.items():
        for step in (15.0,) if quick else GRIDS_DEG:
            for off in (False, True):
                r = run_member(shell, step, off_grid=off)
                if confidently_wrong(r):
                    fails.append(
                        f"{name}, {step:g} deg, off-grid {off}: confidently wrong (true "
                        f"between {100 * r['true_between']:.1f} %, reported "
                        f"{describe_reported(r)}, waveform {100 * r['wave']:.1f} %, "
                        "no warning)"
                    )
                ratio = r["reported"] / max(r["true_between"], 1e-12)
                ok_ratio = reported_ok(r)
                if step == 15.0:
                    ok = r["wave"] <= TARGETS["waveform"] and r["env"] <= TARGETS["envelope"]
                    if not ok and not (r["ambiguous"] and not off):
                        fails.append(f"{name}, {step:g} deg, off-grid {off}: targets")
                    if not ok_ratio:
                        fails.append(f"{name}, {step:g} deg, off-grid {off}: reported error")
                    if r["c_fit"] >= TARGETS["fit_s"] and not off:
                        fails.append(f"{name}: fit {r['c_fit']:.2f} s CPU")
                rows.append(
                    f"| {name} | {step:g} | "
                    + (", ".join(f"{a:g}" for a in r["off"]) if off else "-")
                    + f" | {r['band'][0]:.0f}-{r['band'][1]:.0f} | {100 * r['wave']:.1f} | "
                    f"{100 * r['env']:.1f} | {100 * r['wave_modes']:.1f} | "
                    f"{100 * r['env_modes']:.1f} | {100 * r['true_between']:.1f} | "
                    f"{describe_reported(r)} | {ratio:.2f} | "
                    + (f"{100 * r['true_off']:.1f} | " if off else "- | ")
                    + f"{'yes' if r['ambiguous'] else 'no'} ({r['doubt']}) | "
                    f"{r['t_fit']:.2f} ({r['c_fit']:.2f}) | {r['t_syn']:.2f} |"
                )
                print(rows[-1], flush=True)
                if rows_path is not None:
                    with open(rows_path, "a", encoding="utf-8") as fh:
                        fh.write(rows[-1] + "\n")
    # the method before issue 24 on the shell, for comparison
    old = run_member(
        members["damping falling, amplitude rising"], 15.0, off_grid=False, alias_method="strongest"
    )
    rows.append(
        f"| damping falling, amplitude rising, **strongest-pole method (before)** | 15 | - | "
        f"{old['band'][0]:.0f}-{old['band'][1]:.0f} | {100 * old['wave']:.1f} | "
        f"{100 * old['env']:.1f} | {100 * old['wave_modes']:.1f} | {100 * old['env_modes']:.1f} "
        f"| {100 * old['true_between']:.1f} | {describe_reported(old)} | "
        f"{old['reported'] / max(old['true_between'], 1e-12):.2f} | - | "
        f"{'yes' if old['ambiguous'] else 'no'} ({old['doubt']}) | "
        f"{old['t_fit']:.2f} ({old['c_fit']:.2f}) | "
        f"{old['t_syn']:.2f} |"
    )
    md = "\n".join(
        [
            "### The bank between hammer positions on a family of shells",
            "",
            "Synthetic thin-ring shells (tests/shell_family.py: orders 2-40, order 13 at "
            "536 Hz, 5 hits per position round the circle, hard tip, 40 dB); 2 s of "
            "impacts at exact angles through the true response and the fitted modal bank. "
            "Errors in %: waveform and 50 ms envelope in the bank's band, and in the band "
            "up to 1.1 x the shell's highest mode (above it the band holds only the "
            "modes' tails, filtered); between: the "
            "model against the truth at 1/4, 1/2 and 3/4 of each step (RMS); reported: the "
            "bank's `fit_between_error` (not measured without off-grid hits), its range "
            "`fit_between_error_range` and its source; ratio reported / true; true at the "
            "off-grid angles: the model's true error where the off-grid hits were (what "
            "they measure); in doubt: the warning, and how many poles it names.",
            "",
            "| shell | grid [deg] | off-grid hits [deg] | band [Hz] | waveform % | "
            "envelope % | waveform % to 1.1 f_max | envelope % to 1.1 f_max | "
            "true between % | reported between % | ratio | true at the off-grid angles % | "
            "in doubt | fit wall (CPU) [s] | synth [s] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "Targets at 15 deg (waveform <= 10 %, envelope <= 5 %, or a warning and the "
            "targets with the off-grid hits it asks for; reported within 1.5x of the true "
            "where a number is reported, and the true inside the reported range; "
            "fit < 2 s of CPU; at every grid, never confidently wrong: true between > "
            f"{CONFIDENT_WRONG_RATIO:g}x the reported (or the range's top), or waveform > "
            f"{100 * CONFIDENT_WRONG_WAVEFORM:g} %, with no warning): "
            + ("all met." if not fails else "NOT met: " + "; ".join(fails)),
            "",
        ]
    )
    print(md)
    return md


if __name__ == "__main__":
    _args = sys.argv[1:]
    main(
        quick="--quick" in _args,
        rows_path=_args[_args.index("--rows") + 1] if "--rows" in _args else None,
    )
