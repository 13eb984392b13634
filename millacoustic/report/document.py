"""The report: ``OUTDIR/report.md`` with the figures a mill engineer looks at.

It reads the stage files and compare.json (never recomputes what a stage reports, except
the lab-frame load distribution that marks toe and shoulder) and writes markdown with:

- the charge (the last snapshot, Fig. 5 style) with toe and shoulder marked,
- the bank (``fit-tf --plot``),
- power in time and in mill orders against the recording (``compare`` figures),
- the period of each signal against its stated rotation period (target 0.5 %),
- the lifter peak, the power draw, and the wall time of each stage.

It works on any configuration and any recording compare took (a signal file or a WAV):
what a file does not say is left out, never filled with a default; the paper's title
and its periods (2.44 s simulated against 2.50 s measured) appear only when the
configuration is the paper's mill (:func:`is_paper_mill`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
import yaml

from .. import schema
from ..analysis.charge import lab_load_profile, toe_and_shoulder
from ..errors import SchemaError

PAPER_SIM_PERIOD_S = 2.44
PAPER_MEASURED_PERIOD_S = 2.50
PERIOD_TARGET = 0.005
#: the paper's mill (Hosseini et al. 2011, Table 1): config key -> value
PAPER_MILL = {
    ("mill", "diameter_m"): 1.524,
    ("mill", "length_m"): 0.3048,
    ("mill", "speed_rpm"): 24.0,
    ("mill", "lifters", "count"): 12,
    ("charge", "ball_diameter_m"): 0.0506,
    ("charge", "ball_density_kg_m3"): 490.0,
    ("charge", "filling"): 0.30,
}


def is_paper_mill(cfg: dict) -> bool:
    """True when the config (a YAML mapping) has the paper's mill, speed and charge."""
    for keys, want in PAPER_MILL.items():
        v = cfg
        for k in keys:
            v = v.get(k) if isinstance(v, dict) else None
        try:
            if v is None or not math.isclose(float(v), float(want), rel_tol=1e-6):
                return False
        except (TypeError, ValueError):
            return False
    return True


def _forces_note(attrs: dict) -> list[str]:
    """What the synthesis took of the forces (signal.h5 attributes of docs/synth.md)."""
    if "impulse_share_left_out" not in attrs:
        return []
    return [
        f"Synthesis: {attrs.get('angles', '?')} angles, pulse model `{attrs.get('pulse', '?')}`; "
        "left out for want of a bank of their own: "
        f"{100 * float(attrs['impulse_share_lifter_face']):.1f} % of the impulse on the walls "
        f"(lifter faces) and {100 * float(attrs['impulse_share_end_wall']):.1f} % (end walls).",
        "",
    ]


def _sim_summary(sim: Path) -> dict:
    with h5py.File(sim, "r") as f:
        a = dict(f.attrs)
        out = {
            k: _plain(a[k].item() if hasattr(a[k], "item") else a[k])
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
                "mill_diameter_m",
                "mill_length_m",
                "slice_scale",
                "slice_scale_from",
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


def _plain(v):
    return v.decode() if isinstance(v, bytes) else v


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


def _read_recording(path: Path) -> dict:
    """What the report uses of the recording: a signal file's attributes, or {} for a WAV."""
    if Path(path).suffix.lower() == ".wav":
        if not Path(path).exists():
            raise SchemaError(f"{path}: no such file (expected the recording compare took)")
        return {}
    return dict(schema.read_signal(path).attrs)


def _num(x) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v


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
    allow_incomplete: bool = False,
    infer_dir: Path | None = None,
    calibrate_dir: Path | None = None,
) -> Path:
    """Write ``outdir/report.md`` (and ``outdir/charge.png``); return the report's path.

    An existing report is overwritten only with ``force``. With ``infer_dir`` (the output
    folder of ``millac infer``) the report gets a section on the charge inferred from the
    recording, beside the virtual experiment's own values when the recording is synthetic;
    with ``calibrate_dir`` (of ``millac calibrate``) one on the DEM calibrated by the sound. Stage files marked ``complete = False`` are refused unless
    ``allow_incomplete``; the report then says so.

    Raises
    ------
    SchemaError
        If a stage file is missing or malformed, or compare.json is missing.
    """
    from ..plotting import charge_figure

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    schema.check_output(outdir / "report.md", force)  # before any work
    incomplete = schema.incomplete_inputs(
        {"sim": sim, "bank": bank, "signal": signal, "measured": measured},
        allow_incomplete=allow_incomplete,
    )
    compare_dir = Path(compare_dir)
    cj = compare_dir / "compare.json"
    if not cj.exists():
        raise SchemaError(f"{cj}: no such file; run millac compare first")
    cmp_doc = json.loads(cj.read_text())
    s = _sim_summary(Path(sim))
    rec_attrs = _read_recording(Path(measured))
    sig_attrs = dict(schema.read_signal(signal).attrs)  # validates the simulated signal
    b = schema.read_bank(bank)
    try:
        cfg = yaml.safe_load(s["config"]) if s["config"] else {}
    except yaml.YAMLError:
        cfg = {}
    cfg = cfg if isinstance(cfg, dict) else {}
    mill_cfg = cfg.get("mill") if isinstance(cfg.get("mill"), dict) else {}
    paper = is_paper_mill(cfg)
    D = _num(s.get("mill_diameter_m", mill_cfg.get("diameter_m")))
    length = _num(s.get("mill_length_m", mill_cfg.get("length_m")))
    lifters = mill_cfg.get("lifters") or {}

    lab_deg, lab_load = lab_load_profile(sim)
    toe, shoulder = toe_and_shoulder(lab_deg, lab_load)
    charge_png = None
    if s["snapshot"] is not None and math.isfinite(D):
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
    synthetic = bool(rec_attrs.get("synthetic", False))
    rot_a = _num(a.get("nominal_period_s"))
    if not math.isfinite(rot_a):
        rot_a = 60.0 / _num(a.get("mill_speed_rpm"))
    true_rpm = _num(rec_attrs.get("true_speed_rpm"))
    has_true = synthetic and math.isfinite(true_rpm)
    rot_b = 60.0 / true_rpm if has_true else _num(m.get("nominal_period_s"))
    pa, pb = a.get("period_s"), m.get("period_s")
    err_a = (pa - rot_a) / rot_a if pa else math.nan
    err_b = (pb - rot_b) / rot_b if pb else math.nan
    ok = math.isfinite(err_a) and abs(err_a) <= PERIOD_TARGET
    paper_disc = (PAPER_SIM_PERIOD_S - PAPER_MEASURED_PERIOD_S) / PAPER_MEASURED_PERIOD_S

    title = (
        "# millac report: the lab mill of Hosseini et al. (2011)"
        if paper
        else f"# millac report: `{Path(sim).name}`"
    )
    L = [title, ""]
    if synthetic:
        L += [
            f'> **The "measured" recording is synthetic**: {rec_attrs.get("description", "")}.',
            "",
        ]
    mill = []
    if math.isfinite(D):
        mill.append(f"{D:g} m" + (f" x {length:g} m" if math.isfinite(length) else " diameter"))
    if s.get("lifter_count") is not None:
        mill.append(f"{s['lifter_count']} lifters")
    if s.get("n_balls") is not None:
        dims = s.get("dimensions")
        mill.append(f"{s['n_balls']} balls" + (f" in {dims}D" if dims in (2, 3) else ""))
    speed = f"{s['mill_speed_rpm']:.4g} rpm" if s.get("mill_speed_rpm") is not None else ""
    fc, nc = _num(s.get("fraction_critical")), _num(s.get("critical_speed_rpm"))
    if speed and math.isfinite(fc) and math.isfinite(nc):
        speed += f" = {100 * fc:.1f} % of the critical speed {nc:.4g} rpm"
    if speed:
        mill.append(speed)
    dt = _num(s.get("dt_s"))
    L += ["Mill: " + ", ".join(mill) + (f"; dt = {dt:.3g} s." if math.isfinite(dt) else "."), ""]
    L += [
        *_forces_note(sig_attrs),
        "## Periodicity",
        "",
        "| signal | estimated period [s] | uncertainty [s] | rotation period [s] | error |",
        "|---|---|---|---|---|",
        f"| simulated (`{Path(signal).name}`) | {_fmt(pa, '.5f')} | "
        f"{_fmt(a.get('period_uncertainty_s'), '.2g')} | {_fmt(rot_a, '.5f')} | "
        f"{_fmt(100 * err_a, '+.3f', ' %')} |",
        f"| recording (`{Path(measured).name}`) | {_fmt(pb, '.5f')} | "
        f"{_fmt(m.get('period_uncertainty_s'), '.2g')} | {_fmt(rot_b, '.5f')}"
        f"{' (true speed)' if has_true else ' (stated speed)'} | {_fmt(100 * err_b, '+.3f', ' %')} |",
        "",
        "The error of each is its estimated period against its own rotation period (the "
        "estimator's accuracy on that record), not simulation against measurement.",
        "",
        f"Simulated period against the rotation period: {_fmt(100 * err_a, '+.3f', ' %')} "
        f"(target ±{100 * PERIOD_TARGET:.1f} %: **{'met' if ok else 'NOT met'}**). "
        f"Period discrepancy simulated/recording: "
        f"{_fmt(100 * _num(cmp_doc.get('period_discrepancy')), '+.3f', ' %')}"
        + (
            f" (the virtual mill turns at {true_rpm:g} rpm against the nominal "
            f"{60 / _num(m.get('nominal_period_s')):g}: {100 * (rot_a - rot_b) / rot_b:+.3f} % "
            "expected)"
            if has_true
            else ""
        )
        + "."
        + (
            f" The paper's simulation against its measurement: {PAPER_SIM_PERIOD_S} s against "
            f"{PAPER_MEASURED_PERIOD_S} s, {100 * paper_disc:+.1f} % (comparable with the "
            "discrepancy, not with the error)."
            if paper
            else ""
        ),
        "",
    ]
    for k, r in (("simulated", a), ("recording", m)):
        for note in r.get("notes") or []:
            L += [f"- {k}: {note}"]
    if any(r.get("notes") for r in (a, m)):
        L += [""]
    L += [
        f"Lifter peak: order {_fmt(a.get('lifter_order'), '.3f')} simulated "
        f"({_fmt(a.get('lifter_snr_db'), '.1f', ' dB')} above the floor), "
        f"{_fmt(m.get('lifter_order'), '.3f')} recording "
        f"({_fmt(m.get('lifter_snr_db'), '.1f', ' dB')})"
        + (f"; {s['lifter_count']} lifters" if s.get("lifter_count") is not None else "")
        + ". Spectral correlation of the order spectra: "
        f"{_fmt(cmp_doc.get('spectral_correlation'), '.3f')}.",
        "",
    ]
    levels = [
        f"{k} {_fmt(r.get('overall_level_db'), '.1f', ' ' + str(r.get('level_unit', 'dB')))}"
        for k, r in (("simulated", a), ("recording", m))
    ]
    L += [f"Overall level: {'; '.join(levels)}.", ""]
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
    dims = s.get("dimensions")
    sc = _num(s.get("slice_scale"))
    if dims == 2 and math.isfinite(sc) and sc != 1.0:
        what = f"2D, the slice's means scaled to the mill length, x {sc:.4g}"
    elif dims == 2:
        what = "2D, the slice's own forces: not scaled, the scene is not a slice of a filled mill"
    else:
        what = f"{dims}D" if dims in (2, 3) else "dimension not recorded"
    L += [
        "## Power draw",
        "",
        f"Simulated ({what}): {_fmt(pw, '.4g', ' W')} from the contact torque x omega, "
        f"{_fmt(pwa, '.4g', ' W')} from the torque arm M g omega x_cm. These are not two "
        "independent estimates: they differ by omega dL/dt (L the charge's angular "
        "momentum) by construction, which averages to zero in a steady state, so their "
        "agreement checks the bookkeeping, not the power.",
    ]
    if "mean_power_w" in rec_attrs:
        vd = rec_attrs.get("virtual_dimensions")
        L += [
            "Virtual experiment"
            + (f" ({vd}D)" if vd is not None else "")
            + f": {float(rec_attrs['mean_power_w']):.4g} W."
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
    for key, label in (("fit_symmetry_summary", "Symmetry"), ("fit_between_summary", "Between")):
        if b.attrs and key in b.attrs:  # how well the response between positions is known
            L += [
                f"{label} hammer positions: {b.attrs[key]}."
                if label == "Between"
                else f"{label}: {b.attrs[key]}.",
                "",
            ]
    bank_png = Path(bank).with_suffix(".png")
    if bank_png.exists():
        L += [f"![bank]({rel(bank_png)})", ""]
    if infer_dir is not None and (Path(infer_dir) / "state.json").exists():
        from .infer import infer_section

        truth = {
            "speed_rpm": rec_attrs.get("true_speed_rpm"),
            "filling": rec_attrs.get("true_filling"),
            "toe_deg": rec_attrs.get("true_toe_deg"),
            "shoulder_deg": rec_attrs.get("true_shoulder_deg"),
            "power_w": rec_attrs.get("mean_power_w"),
        }
        truth = {k: float(v) for k, v in truth.items() if v is not None} if synthetic else None
        L += infer_section(infer_dir, truth=truth, rel=rel)
    if calibrate_dir is not None:
        from ..inverse.calibrate import report_section as calibrate_section

        if not (Path(calibrate_dir) / "calibration.json").exists():
            raise SchemaError(
                f"{Path(calibrate_dir) / 'calibration.json'}: no such file; run millac calibrate"
            )
        L += calibrate_section(calibrate_dir, rel=rel)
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
    if incomplete:
        L += [
            f"**Made from incomplete inputs** (interrupted runs, --allow-incomplete): "
            f"{', '.join(incomplete)}.",
            "",
        ]
    out = outdir / "report.md"
    with schema.atomic_path(out, force=force, suffix=".md") as tmp:
        tmp.write_text("\n".join(L) + "\n")
    return out
