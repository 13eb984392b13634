"""The written outputs of ``millac calibrate`` besides calibration.json: the posterior
figures, calibrated.yaml's text and the report section (:func:`report_section`, read by
``millac report``)."""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import numpy as np
import yaml

from .._version import __version__
from ..config import apply_overrides, safe_load_unique
from . import calcheck
from .emulator import LEVEL, Space


def posterior_figures(out: Path, result, space: Space, keys: dict) -> dict[str, str]:
    from ..plotting import calibration_posterior_figure

    figs = {}
    for i, k in enumerate(space.names):
        span = space.hi[i] - space.lo[i]
        x = space.lo[i] + result.posterior.axes[i] * span
        p = result.posterior.marginal(i)
        dens = p / max(float(np.trapezoid(p, x)), 1e-300)
        name = f"posterior_{k.replace('.', '_')}.png"
        calibration_posterior_figure(
            k,
            x,
            dens,
            value=keys[k]["value"],
            interval=keys[k]["interval"],
            identifiable=keys[k]["identifiable"],
            prior_range=(space.lo[i], space.hi[i]),
            original=keys[k]["configuration_value"],
            path=out / name,
        )
        figs[k] = name
    return figs


def calibrated_yaml(mill, overrides, keys, choice, recording, filling, speed) -> str:
    """calibrated.yaml's text: the configuration with the ``--set`` overrides and the
    values of ``choice`` (:func:`.calcheck.choose_calibrated`), headed by comments saying
    what was calibrated, to what recording and state, and where the values come from."""
    values = choice.candidate.values
    data = safe_load_unique(Path(mill).read_text(), str(mill)) or {}
    data = apply_overrides(data, [*overrides, *(f"{k}={float(v)!r}" for k, v in values.items())])
    head = [
        f"# {Path(mill).name} calibrated to the sound of {recording} by millac {__version__}",
        f"# ({_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')}), at filling "
        f"{filling:.4f} and {speed:.4f} of the critical speed; calibrated_from: {choice.source}",
    ]
    if choice.source == calcheck.FROM_CONFIGURATION and choice.warning:
        head.append(
            "# WARNING: the calibrated values are not handed on (their check run sounded less "
            "like the recording than the configuration's, or the emulators failed the check); "
            "the configuration's values are kept (calibration.json)"
        )
    elif choice.source == calcheck.FROM_RUN:
        head.append(
            f"# WARNING: the calibrated values are not handed on (their check run sounded less "
            f"like the recording than the configuration's, or the emulators failed the check); "
            f"these are the values of the best simulated run, "
            f"{choice.candidate.label} (calibration.json)"
        )
    for k, v in keys.items():
        a, b = v["interval"]
        ident = "" if v["identifiable"] else ", not identifiable from the sound"
        if k in values and choice.source == calcheck.FROM_RUN:
            head.append(f"#   {k} = {values[k]:.4g} (that run's value{ident})")
        elif k in values and "conditional" in v:
            c = v["conditional"]
            given = ", ".join(f"{g} = {x:.4g}" for g, x in c["given"].items())
            head.append(
                f"#   {k} = {values[k]:.4g} ({LEVEL:.0%} interval {c['interval'][0]:.4g}.."
                f"{c['interval'][1]:.4g} given {given}; marginal median {v['value']:.4g}, "
                f"interval {a:.4g}..{b:.4g})"
            )
        elif k in values:
            head.append(f"#   {k} = {values[k]:.4g} ({LEVEL:.0%} interval {a:.4g}..{b:.4g})")
        elif not v["identifiable"]:
            head.append(f"#   {k}: not identifiable from the sound; the configuration's value kept")
        else:
            head.append(
                f"#   {k}: calibrated to {v['value']:.4g} ({LEVEL:.0%} interval {a:.4g}..{b:.4g})"
                ", not handed on; the configuration's value kept"
            )
    for k, v in keys.items():
        if v.get("determined") is False and v.get("before_check"):
            head.append(
                f"#   {k}: not determined by the sound: the check runs showed the emulators "
                "wrong near the posterior (calibration.json: predictive_check)"
            )
    head += [f"#   --set {o}" for o in overrides]
    return "\n".join(head) + "\n" + yaml.safe_dump(data, sort_keys=False)


def _filling_note(state: dict) -> str:
    fp = state.get("filling_posterior")
    if not fp:
        return ""
    a, b = fp["interval"]
    return (
        f" The filling's uncertainty is carried (a nuisance, marginalised): its posterior "
        f"{fp['value']:.3f} ({a:.3f}..{b:.3f}) against the stated ± {state['filling_sigma']:.3f}."
    )


def report_section(calib_dir: str | Path, *, rel=None) -> list[str]:
    """Markdown lines of the report's section on a calibrate output folder.

    ``rel`` turns a figure's path into the link the report writes [default: the path from
    ``calib_dir`` itself, as calibrate's own calibration.md there needs: a link with the
    folder in it, ``cal/comparison.png``, resolved from inside the folder, is broken].
    """
    d = Path(calib_dir)
    if rel is None:

        def rel(p: Path) -> str:
            return Path(p).relative_to(d).as_posix()

    doc = json.loads((d / "calibration.json").read_text())
    if "categorical" in doc:  # over categories: the choice, then the chosen one's section
        chosen = next(c for c in doc["combinations"] if c["values"] == doc["chosen"])
        lines = choice_report(doc, link=lambda f: rel(d / f / "calibration.md"))
        return [*lines, "", *report_section(d / chosen["folder"], rel=rel)]
    st = doc["state"]
    L = [
        "## The DEM calibrated by the sound (`millac calibrate`)",
        "",
        f"Recording `{doc['inputs']['recording']['path']}` at filling {st['filling']:.3f} "
        f"({st['filling_source']}) and {st['speed_rpm']:.3f} rpm "
        f"({st['speed_fraction_critical']:.3f} of critical); "
        f"{doc['simulations']['total']} simulations "
        f"({doc['simulations']['built']} run now, {doc['simulations']['skipped']} reused)."
        + _filling_note(st),
        "",
        f"| key | configuration | calibrated | {doc['method']['credible_level']:.0%} interval "
        "| identifiable | in calibrated.yaml |",
        "|---|---|---|---|---|---|",
    ]
    for k, v in doc["keys"].items():
        cv, yv = v.get("configuration_value"), v.get("calibrated_value")
        L.append(
            f"| `{k}` | {'n/a' if cv is None else f'{cv:.4g}'} | {v['value']:.4g} | "
            f"{v['interval'][0]:.4g}..{v['interval'][1]:.4g} | "
            f"{'yes' if v['identifiable'] else '**no**'} | {'n/a' if yv is None else f'{yv:.4g}'} |"
        )
    for k, v in doc["keys"].items():
        if v.get("determined") is False and v.get("before_check"):
            a, b = v["before_check"]["interval"]
            L.append(
                f"\n`{k}` is not determined by the sound: the design's emulators gave "
                f"{v['before_check']['value']:.4g} ({a:.4g}..{b:.4g}), but {v['determined_reason']}."
            )
    c = doc.get("comparison", {})
    if c:
        L += [
            "",
            "| | calibrated | uncalibrated |",
            "|---|---|---|",
        ]
        rows = (
            ("feature misfit (Mahalanobis, expected ≈ features)", "feature_misfit", ".1f"),
            ("power against angle, RMS difference (relative)", "power_angle_rms_difference", ".3f"),
            ("band levels, RMS difference [dB]", "band_level_rms_difference_db", ".2f"),
            ("mean power draw [W]", "power_w", ".1f"),
            ("toe [°]", "toe_deg", ".1f"),
            ("shoulder [°]", "shoulder_deg", ".1f"),
        )
        for label, key, spec in rows:
            a = c.get("calibrated", {}).get(key)
            b = c.get("uncalibrated", {}).get(key)
            fa = "n/a" if a is None else f"{a:{spec}}"
            fb = "n/a" if b is None else f"{b:{spec}}"
            L.append(f"| {label} | {fa} | {fb} |")
    rows = sorted(
        (r for r in doc.get("check_features", []) if r.get("z_calibrated") is not None),
        key=lambda r: -abs(r["z_calibrated"]),
    )[:5]
    if rows:
        L += [
            "",
            f"calibrated.yaml's values: {doc.get('calibrated_from', 'posterior')}. The features "
            "the calibrated check run misses most (z = difference / (√2 × one run's scatter)):",
            "",
            "| feature | recording | calibrated | uncalibrated | z calibrated | z uncalibrated |",
            "|---|---|---|---|---|---|",
        ]
        for r in rows:
            zu = r.get("z_uncalibrated")
            L.append(
                f"| `{r['feature']}` | {r['recording']:.4g} | {r['calibrated']:.4g} | "
                f"{r.get('uncalibrated', float('nan')):.4g} | {r['z_calibrated']:+.1f}"
                f"{' (jump)' if r.get('jump') else ''} | "
                f"{'n/a' if zu is None else f'{zu:+.1f}'} |"
            )
    if doc.get("warnings"):
        L += [""] + [f"> {w}" for w in doc["warnings"]]
    L += ["", f"![comparison]({rel(d / doc['figures']['comparison'])})", ""]
    for _, f in doc["figures"]["posterior"].items():
        L.append(f"![posterior]({rel(d / f)})")
    L.append("")
    return L


def choice_report(doc: dict, link=lambda folder: f"{folder}/calibration.md") -> list[str]:
    """The report's lines on a calibration over categories (its ``doc``): the table of the
    combinations, ``link(folder)`` to each one's report, and the choice."""
    L = [
        "## The DEM calibrated by the sound: a choice among categories (`millac calibrate`)",
        "",
        "| " + " | ".join(doc["categorical"]) + " | misfit of the run handed on | "
        "calibrated from | numeric keys handed on | report |",
        "|" + "---|" * (len(doc["categorical"]) + 4),
    ]
    for c in doc["combinations"]:
        vals = ", ".join(f"{k} = {v:.4g}" for k, v in c["keys"].items() if v is not None)
        L.append(
            "| " + " | ".join(c["values"].values())
            + f" | {c['handed_on_misfit']:.1f} | {c['calibrated_from']} | {vals} | "
            f"[{c['folder']}]({link(c['folder'])}) |"
        )  # fmt: skip
    chosen = ", ".join(f"{k} = {v}" for k, v in doc["chosen"].items())
    folder = next(c["folder"] for c in doc["combinations"] if c["values"] == doc["chosen"])
    L += [
        "",
        f"Handed on: {chosen} ([its calibration]({link(folder)})), "
        + ("determined by the sound." if doc["determined"] else "**not determined** by the sound.")
        + f" (margin {doc['method']['margin']:.1f}: twice the misfits' scatter)",
    ]
    if doc["warnings"]:
        L += ["", "Warnings:", "", *(f"- {w}" for w in doc["warnings"])]
    return L


__all__ = ["calibrated_yaml", "choice_report", "posterior_figures", "report_section"]
