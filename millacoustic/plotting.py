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


# ============================================================ benchmarks
def speed_error_figure(series: dict, path: str | Path) -> Path:
    """Error against wall time, one marker series per benchmark table (log-log).

    Parameters
    ----------
    series : dict of str to list of (wall_s, error)
    path : path-like
        PNG to write.
    """
    fig, ax = new_figure(size=(7.5, 4.5))
    markers = "osD^v<>ph*"
    for i, (name, pts) in enumerate(series.items()):
        t, e = zip(*sorted(pts), strict=True)
        ax.loglog(t, e, marker=markers[i % len(markers)], ls="-", lw=0.8, label=name)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("error (as in each table)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


# ============================================================ simulate (charge pictures)


# ============================================================ fit-tf (bank quality)


# ============================================================ synth


# ============================================================ compare (Fig. 10 / 11 style)
