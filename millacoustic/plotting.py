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
