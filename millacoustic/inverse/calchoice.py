"""``millac calibrate`` over a choice among categories: the lifter profile, the contact model.

A ``--vary KEY=A,B,...`` of a text key (``mill.lifters.profile=rectangular,trapezoid``) is
a structural choice, not a number: no emulator interpolates between a rectangular and a
trapezoidal lifter. Each category (each combination, with several such keys) is calibrated
on its own over the numeric keys (:func:`.calibrate.calibrate` in ``OUTDIR/<key>-<category>``,
its runs kept and skipped on a rerun), and the categories are then compared by what each
hands on: the measured feature misfit to the recording of the run its calibrated.yaml holds
(a run at the recording's state, not an emulator's prediction).

A category is chosen (``determined: true``) only when its misfit beats every other
category's by more than twice the misfits' scatter (the margin calibrate uses to prefer a
run to the configuration, :func:`.calcheck.misfit_margin`). Otherwise the sound does not
tell the categories apart: calibration.json says so, names the misfits, and calibrated.yaml
keeps the configuration's own category (its sub-calibration's values), or, when the
configuration's category is not among those varied, the closest one with the warning.

Outputs in OUTDIR: ``calibration.json`` (per combination its misfit, its sub-calibration's
keys and folder; the choice; provenance), ``calibrated.yaml`` (the handed-on combination's
calibrated.yaml, its choice in a comment) and ``calibration.md`` (the table, links to each
sub-calibration's report: :func:`.calreport.choice_report`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from pathlib import Path

from .. import schema
from ..config import load_config
from ..errors import ParameterError
from .calcheck import (
    FROM_CONFIGURATION,
    FROM_POSTERIOR,
    FROM_RUN,
    misfit_margin,
    outputs_rewritable,
    provenance,
)
from .calreport import choice_report
from .library import parse_vary

OUTPUTS = ("calibration.json", "calibrated.yaml", "calibration.md")


def split_vary(items) -> tuple[list[str], dict[str, list[str]]]:
    """``--vary`` items -> the numeric ones (``KEY=LO:HI``, as given) and the categorical
    ones, ``{KEY: [categories]}`` (``KEY=A,B,...``: at least two distinct words)."""
    numeric, cats = [], {}
    for item in items:
        key, sep, rest = str(item).partition("=")
        key = key.strip()
        if sep and "," in rest and ":" not in rest:
            if len({w.strip() for w in rest.split(",") if w.strip()}) < 2:
                raise ParameterError(
                    f"--vary {item!r}: at least two distinct categories (one: use --set)"
                )
            _, words = parse_vary(item)  # the library's reading: words, or numbers
            if not isinstance(words[0], str):
                raise ParameterError(
                    f"--vary {item!r}: a list is the categories of a text key (e.g. "
                    "mill.lifters.profile=rectangular,trapezoid); a numeric key takes a "
                    "range LO:HI (e.g. contact.friction=0.2:0.8)"
                )
            if key in cats:
                raise ParameterError(f"--vary {item!r}: {key} is varied twice")
            cats[key] = words
        else:
            numeric.append(item)
    return numeric, cats


def _folder(combo: dict[str, str]) -> str:
    return "_".join(f"{k}-{v}" for k, v in combo.items())


def _label(combo: dict[str, str]) -> str:
    """A combination as the messages name it: its value with one key, else key = value."""
    if len(combo) == 1:
        return next(iter(combo.values()))
    return ", ".join(f"{k} = {v}" for k, v in combo.items())


def handed_on_misfit(doc: dict) -> float:
    """The measured feature misfit to the recording of the run a calibration's
    calibrated.yaml holds (its calibration.json ``doc``)."""
    comp = doc.get("comparison") or {}
    src = doc.get("calibrated_from")
    if src == FROM_RUN:
        for c in doc.get("calibrated_candidates", []):
            if c.get("label") == doc.get("calibrated_run"):
                return float(c["misfit"])
    key = {FROM_POSTERIOR: "calibrated", FROM_CONFIGURATION: "uncalibrated"}.get(src)
    try:
        return float(comp[key]["feature_misfit"])
    except (KeyError, TypeError, ValueError):
        return math.nan


def category_dependent(chosen: dict, others: dict[str, dict]) -> dict[str, str]:
    """The numeric keys whose calibrated value depends on a category the sound does not
    determine: ``chosen`` is the handed-on category's calibration.json ``keys``, ``others``
    those of the categories the sound does not tell from it (label -> ``keys``). A key
    identifiable in two of them whose values lie outside each other's interval: key ->
    the reason, naming each category's value and interval."""
    out = {}
    for k, c in chosen.items():
        if not c.get("identifiable"):
            continue
        apart = []
        for lab, keys in others.items():
            o = keys.get(k)
            if not o or not o.get("identifiable"):
                continue
            (a, b), (oa, ob) = c["interval"], o["interval"]
            if not (oa <= c["value"] <= ob and a <= o["value"] <= b):
                apart.append(f"{lab} {o['value']:.4g} ({oa:.4g}..{ob:.4g})")
        if apart:
            out[k] = (
                f"{k} = {c['value']:.4g} ({c['interval'][0]:.4g}..{c['interval'][1]:.4g}) here, "
                f"but {', '.join(apart)}: its value depends on the category, which the sound "
                "does not determine; calibrated.yaml keeps the configuration's value"
            )
    return out


def _keep_configuration(yaml_text: str, values: dict[str, float]) -> str:
    """calibrated.yaml's text with the keys ``values`` (dotted -> value) set back; its
    comment lines kept at the top."""
    import yaml

    from ..config import apply_overrides

    head = [ln for ln in yaml_text.splitlines() if ln.startswith("#")]
    data = apply_overrides(
        yaml.safe_load(yaml_text), [f"{k}={float(v)!r}" for k, v in values.items()]
    )
    head += [f"#   {k}: kept at the configuration's {v:g} (its value depends on the category)"
             for k, v in values.items()]  # fmt: skip
    return "\n".join(head) + "\n" + yaml.safe_dump(data, sort_keys=False)


def choose_category(
    misfits: dict[str, float], n_features: int, own: str | None
) -> tuple[str, bool, str | None]:
    """The combination handed on, whether the sound determines it, and a warning.

    ``misfits``: combination label -> :func:`handed_on_misfit`; ``own``: the label of the
    configuration's own combination, when it is among them.
    """
    finite = {k: v for k, v in misfits.items() if math.isfinite(v)}
    if not finite:
        raise ParameterError("no category's calibration gave a check run: nothing to compare")
    best = min(finite, key=finite.get)
    margin = misfit_margin(n_features)
    rivals = {k: v for k, v in finite.items() if k != best}
    listed = ", ".join(f"{k} {v:.1f}" for k, v in sorted(finite.items(), key=lambda kv: kv[1]))
    if all(v > finite[best] + margin for v in rivals.values()):
        return best, True, None
    close = sorted(k for k, v in rivals.items() if v <= finite[best] + margin)
    head = (
        f"the sound does not tell {best} from {', '.join(close)}: their check runs' feature "
        f"misfits ({listed}) differ by less than {margin:.1f}, twice the misfits' scatter"
    )
    if own is not None and own in finite:
        return own, False, f"{head}; calibrated.yaml keeps the configuration's {own}"
    return best, False, f"{head}; calibrated.yaml holds the closest, {best}, not determined"


def calibrate_categories(recording, *, outdir, vary, mill, overrides=None, force=False, **kw):
    """Calibrate each combination of the categorical ``--vary`` keys over the numeric ones,
    and choose among them (module docstring). ``kw``: as :func:`.calibrate.calibrate`."""
    from .calibrate import calibrate

    numeric, cats = split_vary(vary)
    if not cats:
        return calibrate(
            recording, outdir=outdir, vary=vary, mill=mill, overrides=overrides, force=force, **kw
        )
    if not numeric:
        raise ParameterError(
            f"--vary {', '.join(cats)}: give at least one numeric key to calibrate in each "
            "category too (e.g. --vary contact.friction=0.2:0.8)"
        )
    overrides = list(overrides or [])
    given = {o.split("=", 1)[0].strip() for o in overrides}
    clash = sorted(given & set(cats))
    if clash:
        raise ParameterError(f"--vary {clash[0]} and --set {clash[0]}: give one of them")
    base = load_config(mill, overrides)
    own = {k: str(_get(base, k)) for k in cats}
    combos = [dict(zip(cats, c, strict=True)) for c in itertools.product(*cats.values())]
    for c in combos:  # every category must load before the first run
        load_config(mill, [*overrides, *(f"{k}={v}" for k, v in c.items())])
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {n: out / n for n in OUTPUTS}
    setup = hashlib.sha256(
        json.dumps(
            {"vary": sorted(map(str, vary)), "overrides": overrides,
             "config": schema.sha256_file(mill), "recording": schema.sha256_file(recording),
             "filling": str(kw.get("filling"))}, sort_keys=True,
        ).encode()
    ).hexdigest()  # fmt: skip
    rewrite = outputs_rewritable(paths, setup, force)
    rows = []
    for c in combos:
        sub = out / _folder(c)
        calibrate(
            recording,
            outdir=sub,
            vary=numeric,
            mill=mill,
            overrides=[*overrides, *(f"{k}={v}" for k, v in c.items())],
            force=force,
            **kw,
        )
        doc = json.loads((sub / "calibration.json").read_text())
        rows.append((c, sub, doc, handed_on_misfit(doc)))
    label = {_label(c): c for c, *_ in rows}
    k = max(len(doc.get("features", [])) for *_, doc, _ in rows)
    own_label = _label(own) if own in combos else None
    chosen, determined, warning = choose_category(
        {_label(c): m for c, _, _, m in rows}, k, own_label
    )
    c_doc = next(doc for c, _, doc, _ in rows if _label(c) == chosen)
    folder = _folder(label[chosen])
    keys = {
        name: {
            "categories": values,
            "value": label[chosen][name],
            "configuration": own[name],
            "identifiable": determined,
            "determined": determined,
        }
        for name, values in cats.items()
    }
    keys |= {n: dict(v) for n, v in c_doc["keys"].items()}
    warnings_ = [warning] if warning else []
    dependent = {}
    if not determined:  # a numeric key that follows the undetermined category
        best = min(m for *_, m in rows if math.isfinite(m))
        close = {
            _label(c): d["keys"]
            for c, _, d, m in rows
            if _label(c) != chosen and m <= best + misfit_margin(k)
        }
        dependent = category_dependent(c_doc["keys"], close)
        for n, why in dependent.items():
            keys[n] |= {"determined": False, "category_dependent": why}
            keys[n]["calibrated_value"] = keys[n].get("configuration_value")
            warnings_.append(why)
    doc = {
        **provenance(setup),
        "inputs": c_doc.get("inputs"),
        "overrides": overrides,
        "state": c_doc.get("state"),
        "method": {
            "categories": "each combination calibrated on its own over the numeric keys; "
            "chosen by the measured misfit of the run each hands on, by more than twice the "
            "misfits' scatter",
            "margin": misfit_margin(k),
        },
        "categorical": cats,
        "combinations": [
            {
                "values": c,
                "folder": sub.name,
                "handed_on_misfit": m,
                "calibrated_from": d.get("calibrated_from"),
                "keys": {
                    n: v.get("calibrated_value", v.get("value")) for n, v in d["keys"].items()
                },
                "simulations": (d.get("simulations") or {}).get("total"),
            }
            for c, sub, d, m in rows
        ],
        "chosen": label[chosen],
        "determined": determined,
        "keys": keys,
        "calibrated_config": paths["calibrated.yaml"].name,
        "warnings": warnings_
        + [f"{_folder(c)}: {w}" for c, _, d, _ in rows for w in d.get("warnings", [])],
    }
    yaml_text = (out / folder / "calibrated.yaml").read_text()
    kept = {n: keys[n]["configuration_value"] for n in dependent
            if keys[n].get("configuration_value") is not None}  # fmt: skip
    if kept:
        yaml_text = _keep_configuration(yaml_text, kept)
    note = (
        f"# millac calibrate: {', '.join(f'{n} = {v}' for n, v in label[chosen].items())} "
        + ("(determined by the sound" if determined else "(not determined by the sound")
        + f"; the calibration of this category: {folder}/calibration.json)\n"
    )
    with schema.atomic_path(paths["calibration.json"], force=rewrite, suffix=".json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2, default=str) + "\n")
    with schema.atomic_path(paths["calibrated.yaml"], force=rewrite, suffix=".yaml") as tmp:
        tmp.write_text(note + yaml_text)
        load_config(tmp)  # it must load: never hand on a broken config
    with schema.atomic_path(paths["calibration.md"], force=rewrite, suffix=".md") as tmp:
        tmp.write_text("\n".join(choice_report(doc)) + "\n")
    return {
        **{n: v["value"] for n, v in keys.items() if n in cats},
        "determined": determined,
        "misfits": {_folder(c): round(m, 2) for c, _, _, m in rows},
        "simulations": sum(r["simulations"] or 0 for r in doc["combinations"]),
        "output": str(out),
    }


def _get(cfg, dotted: str):
    obj = cfg
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj
