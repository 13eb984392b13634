"""The report's section on an infer output folder (``state.json``, docs/infer.md)."""

from __future__ import annotations

import json
from pathlib import Path


def infer_section(infer_dir: str | Path, *, truth: dict | None = None, rel=str) -> list[str]:
    """Markdown lines of the report's section on an infer output folder.

    ``truth`` (optional): the virtual experiment's own values, same keys as state.json;
    ``rel`` turns the figure's path into the link the report writes.
    """
    d = Path(infer_dir)
    doc = json.loads((d / "state.json").read_text())

    def fmt(k, spec=".3g"):
        v, u = doc.get(k), doc.get(f"{k}_uncertainty")
        if v is None:
            return "n/a"
        return f"{v:{spec}} ± {u:{spec}}" if u is not None else f"{v:{spec}}"

    L = ["## The charge from its sound (`millac infer`)", ""]
    if not doc.get("in_library"):
        L += ["> **Outside the library** (or no library): " + "; ".join(doc["warnings"]), ""]
    L += ["| | inferred | truth |", "|---|---|---|"]
    for k, label in (
        ("speed_rpm", "speed [rpm]"),
        ("filling", "filling"),
        ("toe_deg", "toe [°]"),
        ("shoulder_deg", "shoulder [°]"),
        ("power_w", "power [W]"),
    ):
        t = (truth or {}).get(k)
        L.append(f"| {label} | {fmt(k)} | {'n/a' if t is None else f'{t:.3g}'} |")
    nus = (doc.get("library") or {}).get("nuisance") or {}
    if nus:  # what the library marginalised, and what the sound says of it
        parts = []
        for k, v in nus.items():
            if "probabilities" in v:
                pr = ", ".join(f"{c} {q:.2f}" for c, q in v["probabilities"].items())
                parts.append(f"`{k}`: {pr}")
            else:
                parts.append(f"`{k}` {v['mean']:.3g} ± {v['sigma']:.2g}")
        L += [
            "",
            "Marginalised over the library's nuisances (their posterior, uncalibrated: what "
            "the sound says of them, not a calibration): " + "; ".join(parts) + ".",
        ]
    iv = doc.get("inversion", {})
    L += [
        "",
        "The inversion alone: the fluctuating force is strongest at "
        f"{iv.get('dynamic_peak_deg')}° and spans {iv.get('dynamic_start_deg')}° to "
        f"{iv.get('dynamic_end_deg')}° (10 % of its peak), resolution "
        f"{iv.get('resolution_deg')}°.",
        "",
        f"![state]({rel(d / doc.get('figure', 'state.png'))})",
        "",
    ]
    return L
