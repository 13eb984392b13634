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
def plot_bank(path: str | Path, ir, phi_deg, band_hz, sample_rate_hz: float, *, snr_db,
              validation_error, max_time_s: float = 0.05) -> Path:
    """Quality plot of a bank: h(phi, t), |H(phi, f)| with the valid band, SNR and the
    held-out validation error per angle.

    Parameters
    ----------
    ir : ndarray, (n_angles, n_taps)
        Pa per N s.
    phi_deg : ndarray, (n_angles,)
    band_hz : (2,)
    snr_db, validation_error : ndarray, (n_angles,)
    max_time_s : float
        Time axis of the first panel (s).
    """
    import numpy as np

    ir = np.asarray(ir)
    phi = np.asarray(phi_deg)
    fs = float(sample_rate_hz)
    fig, ax = new_figure(2, 2, size=(10.0, 7.0))
    n_t = min(ir.shape[1], max(2, int(max_time_s * fs)))
    lim = float(np.max(np.abs(ir[:, :n_t]))) or 1.0
    im = ax[0, 0].imshow(ir[:, :n_t], aspect="auto", origin="lower", cmap="RdBu_r",
                         vmin=-lim, vmax=lim,
                         extent=(0, 1e3 * n_t / fs, phi[0], phi[-1] if phi.size > 1 else 360))
    fig.colorbar(im, ax=ax[0, 0], label="h (Pa per N s)")
    ax[0, 0].set(xlabel="time after impulse (ms)", ylabel="phi (deg)", title="bank h(phi, t)")
    n_fft = max(ir.shape[1], 2)
    H = np.abs(np.fft.rfft(ir, n_fft, axis=1)) / fs
    f = np.fft.rfftfreq(n_fft, 1 / fs)
    db = 20 * np.log10(np.maximum(H, 1e-12 * max(float(H.max()), 1e-300)))
    top = float(db.max())
    im = ax[0, 1].imshow(db, aspect="auto", origin="lower", cmap="viridis", vmin=top - 80,
                         vmax=top, extent=(f[0] / 1e3, f[-1] / 1e3, phi[0],
                                           phi[-1] if phi.size > 1 else 360))
    fig.colorbar(im, ax=ax[0, 1], label="|H| (dB re 1 Pa/N)")
    for b in band_hz:
        ax[0, 1].axvline(b / 1e3, color="w", ls="--", lw=1)
    ax[0, 1].set(xlabel="frequency (kHz)", ylabel="phi (deg)",
                 title=f"|H|, valid band {band_hz[0]:.3g}-{band_hz[1]:.4g} Hz")
    ax[1, 0].plot(phi, snr_db, "o-")
    ax[1, 0].set(xlabel="phi (deg)", ylabel="SNR (dB)", title="pressure SNR per angle")
    ax[1, 1].plot(phi, 100 * np.asarray(validation_error, float), "o-")
    ax[1, 1].set(xlabel="phi (deg)", ylabel="error (%)",
                 title="held-out validation error (in band)")
    return _save(fig, path)




# ============================================================ synth


# ============================================================ compare (Fig. 10 / 11 style)
