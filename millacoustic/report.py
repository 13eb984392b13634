"""The demo's report: ``out/report.md`` with the figures a mill engineer looks at.

It reads the stage files (never recomputes what a stage reports, except the lab-frame
load distribution that marks toe and shoulder) and writes markdown with:

- the charge (the last snapshot, Fig. 5 style) with toe and shoulder marked,
- the bank (``fit-tf --plot``),
- power in time and in mill orders against the recording (``compare`` figures),
- the period of each signal against its rotation period (target 0.5 %; the paper 2.4 %),
- the lifter peak, the power draw, and the wall time of each stage.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
import yaml

from . import schema
from .analysis.charge import lab_profile
from .analysis.charge import toe_and_shoulder as _charge_toe_and_shoulder
from .errors import SchemaError

PAPER_SIM_PERIOD_S = 2.44
PAPER_MEASURED_PERIOD_S = 2.50
PERIOD_TARGET = 0.005


def lab_load_profile(sim: str | Path, n_lab_bins: int = 72, max_samples: int = 200_000):
    """Mean radial shell load (N) against lab angle (degrees from the bottom, CCW).

    A mill-frame bin at theta is at lab angle ``theta + omega t`` at time t.

    Returns
    -------
    lab_deg : ndarray (n_lab_bins,)
        Lab-bin centres, degrees.
    load_n : ndarray (n_lab_bins,)
        Mean radial load per lab bin, N (summed over the mill-frame bins that fall in it).
    """
    meta = schema.read_sim_meta(sim)
    with h5py.File(sim, "r") as f:
        ds = f[schema.SHELL_LOAD.path]
        step = max(1, meta.n_samples // max_samples)
        load = np.asarray(ds[::step], dtype=np.float64)
    return lab_profile(
        load,
        meta.bin_deg,
        t0_s=meta.t0_s,
        sample_rate_hz=meta.sample_rate_hz / step,
        speed_rpm=meta.mill_speed_rpm,
        n_lab_bins=n_lab_bins,
    )


def toe_and_shoulder(lab_deg: np.ndarray, load_n: np.ndarray, level: float = 0.1):
    """Toe and shoulder of the lab load profile: a wrapper around
    :func:`millacoustic.analysis.charge.toe_and_shoulder` (the one definition that infer
    uses too: smoothed over 10 degrees, 10 % of the peak).

    Returns
    -------
    (toe_deg, shoulder_deg) : tuple of float
        Lab angles, degrees in (-180, 180]; NaN when the shell carries no load.
    """
    return _charge_toe_and_shoulder(lab_deg, load_n, level=level)


def _sim_summary(sim: Path) -> dict:
    with h5py.File(sim, "r") as f:
        a = dict(f.attrs)
        out = {
            k: (a[k].item() if hasattr(a[k], "item") else a[k])
            for k in (
                "mill_speed_rpm",
                "lifter_count",
                "dimensions",
                "dt_s",
                "n_steps",
                "wall_time_s",
                "critical_speed_rpm",
                "fraction_critical",
                "mean_power_w",
                "mean_power_arm_w",
                "particle_steps_per_s",
            )
            if k in a
        }
        out["n_balls"] = (
            int(f[schema.BALLS_RADIUS.path].shape[0]) if schema.BALLS_RADIUS.path in f else None
        )
        out["config"] = a.get("config", "")
        snap = None
        if schema.SNAP_POS.path in f and f[schema.SNAP_POS.path].shape[0] > 0:
            snap = (
                float(f[schema.SNAP_T.path][-1]),
                np.asarray(f[schema.SNAP_POS.path][-1]),
                np.asarray(f[schema.BALLS_RADIUS.path]),
            )
        out["snapshot"] = snap
        if schema.MILL_POWER.path in f:
            out["power_series"] = np.asarray(f[schema.MILL_POWER.path])
    return out


def _timings(path: Path | None) -> list[tuple[str, float]]:
    if path is None or not Path(path).exists():
        return []
    last: dict[str, float] = {}  # a stage that reran counts with its last run
    for line in Path(path).read_text().splitlines():
        try:
            d = json.loads(line)
        except json.JSONDecodeError:
            continue
        name = str(d.get("command"))
        argv = d.get("argv", [])
        if "--only" in argv[:-1]:  # example-data --only hammer|measured
            name = f"{name} {argv[argv.index('--only') + 1]}"
        last[name] = float(d.get("wall_s", float("nan")))
    return list(last.items())


def _fmt(x, spec=".4g", unit=""):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:{spec}}{unit}"


def write_report(
    outdir: str | Path,
    *,
    sim: Path,
    bank: Path,
    signal: Path,
    measured: Path,
    compare_dir: Path,
    timings: Path | None = None,
    force: bool = False,
    infer_dir: Path | None = None,
) -> Path:
    """Write ``outdir/report.md`` (and ``outdir/charge.png``); return the report's path.

    An existing report is overwritten only with ``force``. With ``infer_dir`` (the output
    folder of ``millac infer``) the report gets a section on the charge inferred from the
    recording, beside the virtual experiment's own values when the recording is synthetic.

    Raises
    ------
    SchemaError
        If a stage file is missing or malformed, or compare.json is missing.
    """
    from .plotting import charge_figure

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    schema.check_output(outdir / "report.md", force)  # before any work
    compare_dir = Path(compare_dir)
    cj = compare_dir / "compare.json"
    if not cj.exists():
        raise SchemaError(f"{cj}: no such file; run millac compare first")
    cmp_doc = json.loads(cj.read_text())
    s = _sim_summary(Path(sim))
    rec = schema.read_signal(measured)
    sig = schema.read_signal(signal)
    b = schema.read_bank(bank)
    cfg = yaml.safe_load(s["config"]) if s["config"] else {}
    D = float(cfg.get("mill", {}).get("diameter_m", 1.524))
    lifters = cfg.get("mill", {}).get("lifters") or {}

    lab_deg, lab_load = lab_load_profile(sim)
    toe, shoulder = toe_and_shoulder(lab_deg, lab_load)
    charge_png = None
    if s["snapshot"] is not None:
        t_snap, pos, radii = s["snapshot"]
        charge_png = charge_figure(
            pos,
            radii,
            D / 2,
            t_snap * s["mill_speed_rpm"] * 6.0,
            lifters,
            toe,
            shoulder,
            lab_deg,
            lab_load,
            outdir / "charge.png",
        )

    def rel(p: Path) -> str:
        p = Path(p).resolve()
        try:
            return str(p.relative_to(outdir.resolve()))
        except ValueError:
            return str(p)

    a, m = cmp_doc.get("a", {}), cmp_doc.get("b", {})
    rot_a = 60.0 / sig.mill_speed_rpm
    true_rpm = float(rec.attrs.get("true_speed_rpm", rec.mill_speed_rpm))
    rot_b = 60.0 / true_rpm
    pa, pb = a.get("period_s"), m.get("period_s")
    err_a = (pa - rot_a) / rot_a if pa else math.nan
    err_b = (pb - rot_b) / rot_b if pb else math.nan
    ok = math.isfinite(err_a) and abs(err_a) <= PERIOD_TARGET
    paper_disc = (PAPER_SIM_PERIOD_S - PAPER_MEASURED_PERIOD_S) / PAPER_MEASURED_PERIOD_S
    synthetic = bool(rec.attrs.get("synthetic", False))

    L = ["# millac demo: the lab mill of Hosseini et al. (2011)", ""]
    if synthetic:
        L += [
            f'> **The "measured" recording is synthetic**: {rec.attrs.get("description", "")}.',
            "",
        ]
    L += [
        f"Mill: {D} m x {cfg.get('mill', {}).get('length_m', '?')} m, "
        f"{s.get('lifter_count')} lifters, {s.get('n_balls')} balls in "
        f"{s.get('dimensions')}D, {s.get('mill_speed_rpm'):.4g} rpm = "
        f"{100 * s.get('fraction_critical', math.nan):.1f} % of the critical speed "
        f"{s.get('critical_speed_rpm', math.nan):.4g} rpm; dt = {s.get('dt_s', math.nan):.3g} s.",
        "",
        "## Periodicity",
        "",
        "| signal | estimated period [s] | uncertainty [s] | rotation period [s] | error |",
        "|---|---|---|---|---|",
        f"| simulated (`{Path(signal).name}`) | {_fmt(pa, '.5f')} | "
        f"{_fmt(a.get('period_uncertainty_s'), '.2g')} | {rot_a:.5f} | {_fmt(100 * err_a, '+.3f', ' %')} |",
        f"| recording (`{Path(measured).name}`) | {_fmt(pb, '.5f')} | "
        f"{_fmt(m.get('period_uncertainty_s'), '.2g')} | {rot_b:.5f}"
        f"{' (true speed)' if synthetic else ''} | {_fmt(100 * err_b, '+.3f', ' %')} |",
        "",
        f"Simulated period against the rotation period: {_fmt(100 * err_a, '+.3f', ' %')} "
        f"(target ±{100 * PERIOD_TARGET:.1f} %: **{'met' if ok else 'NOT met'}**). "
        f"The paper: {PAPER_SIM_PERIOD_S} s simulated against {PAPER_MEASURED_PERIOD_S} s "
        f"measured, {100 * paper_disc:+.1f} %. Period discrepancy simulated/recording: "
        f"{_fmt(100 * (cmp_doc.get('period_discrepancy') or math.nan), '+.3f', ' %')}"
        + (
            f" (the virtual mill turns at {true_rpm:g} rpm against the nominal "
            f"{rec.mill_speed_rpm:g}: {100 * (rot_a - rot_b) / rot_b:+.3f} % expected)"
            if synthetic
            else ""
        )
        + ".",
        "",
        f"Lifter peak: order {_fmt(a.get('lifter_order'), '.3f')} simulated "
        f"({_fmt(a.get('lifter_snr_db'), '.1f', ' dB')} above the floor), "
        f"{_fmt(m.get('lifter_order'), '.3f')} recording "
        f"({_fmt(m.get('lifter_snr_db'), '.1f', ' dB')}); {s.get('lifter_count')} lifters. "
        f"Spectral correlation of the order spectra: "
        f"{_fmt(cmp_doc.get('spectral_correlation'), '.3f')}.",
        "",
    ]
    figs = cmp_doc.get("figures", {})
    for key, title in (
        ("power_time", "Power in time (Fig. 10 style)"),
        ("order_spectrum", "Power spectrum in mill orders (Fig. 11 style)"),
        ("power_angle", "Power against the microphone's lab angle"),
        ("psd_bands", "Pressure PSD and band levels"),
    ):
        if key in figs and (compare_dir / figs[key]).exists():
            L += [f"### {title}", "", f"![{title}]({rel(compare_dir / figs[key])})", ""]
    L += ["## The charge", ""]
    L += [
        f"Toe at lab angle {_fmt(toe, '.0f', '°')}, shoulder at {_fmt(shoulder, '.0f', '°')} "
        "(from the bottom, counter-clockwise; from the mean radial shell load).",
        "",
    ]
    if charge_png is not None:
        L += [f"![charge]({rel(charge_png)})", ""]
    pw, pwa = s.get("mean_power_w"), s.get("mean_power_arm_w")
    L += [
        "## Power draw",
        "",
        f"Simulated ({s.get('dimensions')}D"
        f"{', the slice scaled to the mill length' if s.get('dimensions') == 2 else ''}): "
        f"{_fmt(pw, '.4g', ' W')} from the contact torque, {_fmt(pwa, '.4g', ' W')} from the "
        "torque arm M g omega x_cm.",
    ]
    if "mean_power_w" in rec.attrs:
        L += [
            f"Virtual experiment ({rec.attrs.get('virtual_dimensions', '?')}D): "
            f"{float(rec.attrs['mean_power_w']):.4g} W."
        ]
    L += [
        "",
        "## The bank",
        "",
        f"{b.phi_deg.size} angles, {b.ir.shape[1]} taps at {b.sample_rate_hz:g} Hz "
        f"({b.ir.shape[1] / b.sample_rate_hz:.3f} s), trustworthy band "
        f"{b.band_hz[0]:.0f}-{b.band_hz[1]:.0f} Hz.",
        "",
    ]
    bank_png = Path(bank).with_suffix(".png")
    if bank_png.exists():
        L += [f"![bank]({rel(bank_png)})", ""]
    if infer_dir is not None and (Path(infer_dir) / "state.json").exists():
        from .inverse.infer import report_section

        truth = {
            "speed_rpm": rec.attrs.get("true_speed_rpm"),
            "filling": rec.attrs.get("true_filling"),
            "toe_deg": rec.attrs.get("true_toe_deg"),
            "shoulder_deg": rec.attrs.get("true_shoulder_deg"),
            "power_w": rec.attrs.get("mean_power_w"),
        }
        truth = {k: float(v) for k, v in truth.items() if v is not None} if synthetic else None
        L += report_section(infer_dir, truth=truth, rel=rel)
    rows = _timings(timings)
    if rows:
        L += ["## Wall time of each stage", "", "| stage | wall time [s] |", "|---|---|"]
        L += [f"| {c} | {t:.1f} |" for c, t in rows]
        L += [f"| **total** | {sum(t for _, t in rows):.1f} |", ""]
    if s.get("particle_steps_per_s"):
        L += [
            f"DEM throughput: {s['particle_steps_per_s']:.3g} particle-steps/s over "
            f"{s.get('n_steps')} steps.",
            "",
        ]
    out = outdir / "report.md"
    with schema.atomic_path(out, force=force, suffix=".md") as tmp:
        tmp.write_text("\n".join(L) + "\n")
    return out
