"""All figures of millac. The only module that imports matplotlib (backend Agg).

Each stage has its section below; functions take plain arrays and an output path, write
a PNG and return the path. Nothing here computes what a stage reports.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 110


def _save(fig, path: str | Path) -> Path:
    p = Path(path)
    fig.tight_layout()
    fig.savefig(p, dpi=DPI)
    plt.close(fig)
    return p


def new_figure(nrows: int = 1, ncols: int = 1, *, size=(7.0, 4.0), **kw):
    """A figure and its axes (``plt.subplots``), for the plotting functions below."""
    return plt.subplots(nrows, ncols, figsize=size, **kw)


# ============================================================ simulate (charge pictures)


# ============================================================ fit-tf (bank quality)


# ============================================================ synth


# ============================================================ compare (Fig. 10 / 11 style)
_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def _save_png(fig, path: str | Path) -> Path:
    """Like ``_save`` but with the format named (the atomic writer's temporary name
    does not end in .png)."""
    p = Path(path)
    fig.tight_layout()
    fig.savefig(p, dpi=DPI, format="png")
    plt.close(fig)
    return p


def plot_compare_power_time(path, series, *, n_revolutions: float = 4.0) -> Path:
    """Power A^2 normalised to its maximum against time, a few revolutions (Fig. 10 style).

    Parameters
    ----------
    path : path-like
        PNG to write.
    series : sequence of (label, t_s (n,), power_norm (n,), period_s)
        Time from the record's start, s; power / max; the period (NaN if none), s.
    n_revolutions : float
        Revolutions shown (of the longest period).
    """
    fig, axes = new_figure(
        len(series), 1, size=(8.0, 2.2 * len(series) + 0.6), sharex=True, squeeze=False
    )
    periods = [s[3] for s in series if s[3] == s[3]]
    span = n_revolutions * (max(periods) if periods else 2.5)
    for ax, (label, t, pw, period), c in zip(axes[:, 0], series, _COLOURS, strict=False):
        sel = t <= span
        ax.plot(t[sel], pw[sel], color=c, lw=0.8)
        if period == period:
            for k in range(int(span / period) + 1):
                ax.axvline(k * period, color="0.6", lw=0.6, ls=":")
            label = f"{label} (period {period:.4g} s)"
        else:
            label = f"{label} (no period found)"
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("A$^2$ / max")
        ax.set_ylim(0, 1.05)
    axes[-1, 0].set_xlabel("time from start (s)")
    return _save_png(fig, path)


def plot_compare_order_spectrum(path, series, *, lifter_count: int, n_orders: int) -> Path:
    """Spectrum of the power against mill order, normalised to its maximum (Fig. 11 style).

    Parameters
    ----------
    series : sequence of (label, order (m,), amplitude (m,), lifter_order)
    lifter_count, n_orders : int
        Orders 1..n_orders are marked; the lifter order is marked in bold.
    """
    fig, ax = new_figure(size=(8.0, 4.0))
    for k in range(1, n_orders + 1):
        ax.axvline(k, color="0.85", lw=0.6, zorder=0)
    if lifter_count > 0:
        ax.axvline(
            lifter_count,
            color="0.3",
            lw=1.2,
            ls="--",
            zorder=0,
            label=f"lifter order {lifter_count}",
        )
    for (label, order, amp, lo), c in zip(series, _COLOURS, strict=False):
        m = amp[order >= 0.5].max() if (order >= 0.5).any() else 1.0
        extra = f", lifter peak at {lo:.3f}" if lo == lo else ""
        ax.plot(order, amp / m, color=c, lw=0.9, label=f"{label}{extra}")
    ax.set_xlim(0, n_orders + 0.5)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("mill order (frequency / mill frequency)")
    ax.set_ylabel("amplitude of A$^2$ / max")
    ax.legend(fontsize=8)
    return _save_png(fig, path)


def plot_compare_psd_bands(path, series) -> Path:
    """Welch PSD of the pressure (left) and third-octave band levels (right).

    Parameters
    ----------
    series : sequence of (label, freq_hz (m,), psd_pa2_hz (m,), band_hz (b,), band_db (b,))
    """
    import numpy as np

    fig, (ax1, ax2) = new_figure(1, 2, size=(10.0, 4.0))
    width = 0.8 / max(len(series), 1)
    top, low = -np.inf, np.inf
    for j, ((label, f, psd, bc, bl), c) in enumerate(zip(series, _COLOURS, strict=False)):
        sel = f > 0
        db = 10 * np.log10(np.maximum(psd, 1e-30) / (20e-6) ** 2)
        ax1.semilogx(f[sel], db[sel], color=c, lw=0.8, label=label)
        x = np.arange(bc.size) + (j - (len(series) - 1) / 2) * width
        ax2.bar(x, bl, width=width, color=c, label=label)
        ax2.set_xticks(np.arange(bc.size)[::3])
        ax2.set_xticklabels([_nominal_band_label(v) for v in bc[::3]], fontsize=7, rotation=45)
        top = max(top, float(np.max(db[sel]))) if sel.any() else top
        low = min(low, float(np.percentile(db[sel], 25)) - 30) if sel.any() else low
    if np.isfinite(top) and np.isfinite(low):
        ax1.set_ylim(low, top + 5)  # a notch dips far below: keep the spectrum legible
    ax1.set_xlabel("frequency (Hz)")
    ax1.set_ylabel("PSD (dB re 20 µPa²/Hz)")
    ax1.legend(fontsize=8)
    ax2.set_xlabel("third-octave band (Hz)")
    ax2.set_ylabel("band level (dB re 20 µPa)")
    ax2.legend(fontsize=8)
    return _save_png(fig, path)


def _nominal_band_label(fm: float) -> str:
    """Nominal name of an exact base-10 mid-band frequency (1000 x 10^(k/10) -> 1.25k)."""
    import math

    r10 = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
    e = math.floor(math.log10(fm) + 1e-9)
    m = fm / 10**e
    v = min(r10, key=lambda x: abs(x - m)) * 10**e
    if v >= 1000:
        return f"{v / 1000:g}k"
    return f"{v:g}"


def plot_compare_power_angle(path, series) -> Path:
    """Revolution-synchronous power against the microphone's lab angle (polar).

    0 degrees is the bottom of the mill (6 o'clock), angles counter-clockwise as seen from
    the open end, as in STAGES.md.

    Parameters
    ----------
    series : sequence of (label, angle_deg (n,), power (n,))
        Power relative to its mean.
    """
    import numpy as np

    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("S")
    ax.set_theta_direction(1)
    for (label, ang, pw), c in zip(series, _COLOURS, strict=False):
        th = np.deg2rad(np.append(ang, ang[0]))
        ax.plot(th, np.append(pw, pw[0]), color=c, lw=1.2, label=label)
    ax.set_title("power / mean against lab angle (0 = bottom)", fontsize=9)
    ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(-0.1, -0.12))
    return _save_png(fig, path)
