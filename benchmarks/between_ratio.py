"""The reported between-position error against the true one on the shell family (issue 24).

A small companion of :mod:`benchmarks.bench_bank_family` (its ``run_member``): every member
at the 15 deg grid without and with 3 off-grid hits, and a few members at 30 and 10 deg with
them. Per fit: the true error round the circle (RMS at 1/4, 1/2 and 3/4 of each step), the
rule before (the off-grid error at the hits' angles; the leave-one-angle-out error / 2.5
without hits) and now (``fit_between_error`` and its range ``fit_between_error_range``),
each over the true error.

With ``--spread``: three hits against the nine the bank asks for (one in each 20 deg of
the half circle, :func:`millacoustic.tf.between.default_angles`), every member at 30, 15
and 10 deg (``--seed`` picks the hammer test's noise).

Run: ``python -m benchmarks.between_ratio [--spread [--seed N]]``.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from shell_family import ambiguous_shell, between_angles, family, hammer_test  # noqa: E402

from benchmarks.bench_bank_family import FS, run_member  # noqa: E402
from millacoustic.tf.between import LOO_RATIO, default_angles  # noqa: E402
from millacoustic.tf.quality import band_error  # noqa: E402
from millacoustic.tf.stage import fit_bank  # noqa: E402

OTHER_GRIDS = (
    "damping falling, amplitude rising",
    "damping flat, amplitude flat",
    "split 0.5-2 %",
    "ambiguous (tests)",
)


def row(name: str, step: float, off: bool) -> str:
    r = run_member(MEMBERS[name], step, off_grid=off)
    true = r["true_between"]
    lo, hi = r["range"]
    if off:
        before = r["at_off_grid"]
    else:  # the rule before: the leave-one-angle-out error (lo = it / LOO_RATIO[1]) / 2.5
        before = lo * LOO_RATIO[1] / 2.5
    now = r["reported"]
    now_txt = f"{now / true:.2f}" if np.isfinite(now) else "not measured"
    line = (
        f"| {name} | {step:g} | {', '.join(f'{a:g}' for a in r['off']) if off else '-'} | "
        f"{100 * true:.1f} | {before / true:.2f} | {now_txt} | "
        f"{lo / true:.2f}-{hi / true:.2f} | {'yes' if lo <= true <= hi else 'NO'} |"
    )
    print(line, flush=True)
    return line


MEMBERS = {**family(), "ambiguous (tests)": ambiguous_shell()}


def _true_between(fit, shell, step: float) -> float:
    """The model's true error round the circle (RMS at 1/4, 1/2, 3/4 of each step)."""
    q = between_angles(step)
    truth = shell.impulse_response(q, FS, fit.ir.shape[1])
    return float(np.sqrt(np.mean(band_error(fit.model.response(q), truth, FS, fit.band_hz) ** 2)))


def spread_rows(step: float, seed: int = 0) -> list[str]:
    """Per member: the estimate over the true error with 3 hits spread so and with the 9 the
    bank asks for."""
    out = []
    for name, shell in MEMBERS.items():
        cells = []
        for off in (default_angles(step, 3), default_angles(step)):
            data = hammer_test(shell, step, off_grid_deg=off, rng=np.random.default_rng(seed))
            fit = fit_bank(data)
            if fit.model is None:
                cells.append("no model")
                continue
            true = _true_between(fit, shell, step)
            cells.append(f"{fit.attrs['between_error'] / true:.2f} ({100 * true:.1f} %)")
        out.append(f"| {name} | {step:g} | {seed} | {cells[0]} | {cells[1]} |")
    return out


def main() -> str:
    logging.getLogger("millac").setLevel(logging.ERROR)
    rows = [row(n, 15.0, off) for n in MEMBERS for off in (False, True)]
    rows += [row(n, s, True) for s in (30.0, 10.0) for n in OTHER_GRIDS]
    md = "\n".join(
        [
            "| shell | grid [deg] | off-grid hits [deg] | true between % | before / true | "
            "now / true | range / true | true in range |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    print(md)
    return md


def spread_section(seed: int = 0) -> str:
    """The markdown section of the three-against-nine-hits study (what ``make bench``
    writes): every member at 30, 15 and 10 deg."""
    logging.getLogger("millac").setLevel(logging.ERROR)
    rows = [r for step in (30.0, 15.0, 10.0) for r in spread_rows(step, seed)]
    return "\n".join(
        [
            "### Nine hits spread round the circle: the reported error against the true one",
            "",
            "`python -m benchmarks.between_ratio --spread`: the reported between-position "
            "error over the true RMS round the circle (the true error in brackets), with 3 "
            "and with the 9 off-grid hits fit-tf asks for.",
            "",
            "| shell | grid [deg] | seed | 3 hits: estimate / true (true) | "
            "9 hits: estimate / true (true) |",
            "|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


if __name__ == "__main__":
    if "--spread" in sys.argv:
        seed = int(sys.argv[sys.argv.index("--seed") + 1]) if "--seed" in sys.argv else 0
        print(spread_section(seed))
    else:
        main()
