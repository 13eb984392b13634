"""``millac infer``: the state of the charge from a recording of its sound.

1. :func:`.observe.observe`: the speed (buzzer or periodicity) and the regularised
   inversion of every microphone through the bank: the power of the fluctuating force
   against the lab angle (``/lab/dynamic_n2``), with its uncertainty. This is what the
   recording alone says (``inversion`` in state.json).
2. With a library (:mod:`.library`): the model (:mod:`.model`) of filling (a synthetic
   likelihood of the sound's features), toe, shoulder and power (Gaussian-process
   emulators of the simulations at that filling), calibrated by cross-validation,
   and the load profile ``/lab/load_n`` from the library's simulations near that state.
   ``in_library`` is false (and a warning says why) when the recording lies outside what the
   library spans; the numbers are then an extrapolation, labelled so.

Outputs in OUTDIR: state.json, state.h5 (docs/schema.md), state.png.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from .. import bankmodels, schema
from ..analysis.charge import toe_and_shoulder
from ..config import load_config
from ..outfolder import check_folder, staged_folder
from .observe import features, inversion_summary, observe

log = logging.getLogger("millac")

#: the files ``infer`` writes in its output folder (state.json last: it marks a whole one)
OWN_FILES = ("state.json", "state.h5", "state.png")

STATE_KEYS = ("speed_rpm", "filling", "toe_deg", "shoulder_deg", "power_w")
#: turns of the mill below which infer warns that the filling and the power are less
#: certain: the features of the sound scatter from turn to turn with the charge, and a
#: longer recording averages them (held-out virtual experiments of the paper's mill, the
#: same states recorded for 4, 8 and 12 turns: docs/benchmarks.md)
MIN_REVOLUTIONS = 8.0


def pulse_mismatch(recording, library, runs) -> str | None:
    """The warning for a synthesised recording heard with another pulse model than the
    library's runs (:func:`millacoustic.inverse.library.run_pulse`), or None.

    A signal.h5 of ``millac synth`` records its ``pulse``; a measured recording has none and
    is not checked. A LAMMPS simulation has no collision events, so it is heard through the
    load field (``pulse=load``), while a library is heard with Hertz pulses by default: the
    same charge then sounds otherwise, and the inferred state follows the hearing.
    """
    import h5py

    from .library import run_pulse

    try:
        with h5py.File(recording, "r") as f:
            rec = f.attrs.get("pulse")
    except (OSError, TypeError, ValueError):
        return None
    if rec is None:
        return None
    rec = rec.decode() if isinstance(rec, bytes) else str(rec)
    lib = sorted({run_pulse(r) for r in runs})
    if lib == [rec]:
        return None
    return (
        f"{recording} was synthesised with pulse={rec}, the library {library}'s runs were "
        f"heard with pulse={'/'.join(lib)}: the same charge sounds otherwise, so the estimate "
        f"follows the hearing (hear the library the same way from its kept simulations: "
        f"millac library ... --sims LIB/sims --pulse {rec})"
    )


def short_recording_note(recording, n_revolutions: float) -> str | None:
    """The warning for a recording of fewer than :data:`MIN_REVOLUTIONS` turns, or None."""
    if n_revolutions >= MIN_REVOLUTIONS:
        return None
    return (
        f"{recording}: {n_revolutions:.1f} turns of the mill heard; the filling and the "
        f"power are less certain from fewer than {MIN_REVOLUTIONS:g} turns (the sound "
        "scatters from turn to turn with the charge: docs/infer.md); record longer"
    )


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def infer(
    recording: str | Path,
    *,
    bank: str | Path,
    mill: str | Path,
    outdir: str | Path,
    library: str | Path | None = None,
    force: bool = False,
    mill_speed_rpm: float | None = None,
    lifter_count: int | None = None,
    buzzer_hz: float | None = None,
    calibrated: bool | None = None,
    interp: str | None = None,
) -> dict:
    """Infer the state of the charge; write state.json, state.h5 and state.png in ``outdir``.

    Parameters
    ----------
    recording : path
        signal.h5, a recording in the signal layout, or a WAV (with ``mill_speed_rpm`` and
        ``lifter_count``).
    bank : path
        bank.h5 of the shell (``millac fit-tf``).
    mill : path
        The mill's configuration (YAML): its critical speed.
    outdir : path
        Output folder (created).
    library : path, optional
        Library folder (``millac library``); without it only the speed and what the
        inversion alone gives are estimated, the rest is null.
    force : bool
        Overwrite existing outputs.
    calibrated : bool, optional
        The recording's pressure is in true Pa (levels become features).
    interp : str, optional
        The bank model of the inversion (:mod:`millacoustic.bankmodels`); by default the
        bank's own (modal when it holds one), as the library's sounds were synthesised.

    Returns
    -------
    dict
        state.json's content.
    """
    from ..plotting import infer_figure
    from .library import bank_identity, load_runs
    from .model import LibraryModel

    out = Path(outdir)
    check_folder(out, OWN_FILES, force=force)  # before any work
    cfg = load_config(mill)
    bk = schema.read_bank(bank)
    obs = observe(
        recording,
        bk,
        interp=interp,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        buzzer_hz=buzzer_hz,
        calibrated=calibrated,
    )
    inv = obs.inversion
    feats = features(obs, cfg.critical_speed_rpm)
    state: dict = {
        "speed_rpm": obs.speed_rpm,
        "speed_rpm_uncertainty": obs.speed_uncertainty_rpm,
        "speed_fraction_critical": obs.speed_rpm / cfg.critical_speed_rpm,
        "speed_reference": obs.speed_reference,
    }
    for k in STATE_KEYS[1:]:
        state[k] = math.nan
        state[f"{k}_uncertainty"] = math.nan
    state["in_library"] = False
    warnings_: list[str] = list(obs.notes)
    short = short_recording_note(recording, inv.n_revolutions) if library is not None else None
    if short:
        log.warning("%s", short)
        warnings_.append(short)
    n = inv.lab_deg.size
    load, load_sd = np.full(n, np.nan), np.full(n, np.nan)
    if library is not None:
        runs = load_runs(library)
        index = Path(library) / "library.json"
        bank_sha = schema.sha256_file(bank)
        bank_id = bank_identity(bk)

        def _same(rec_id, rec_sha) -> bool:
            # the content's identity where recorded (a bank fitted again is the same);
            # for a run or index of an earlier millac, the file's hash
            if rec_id:
                return str(rec_id) == bank_id
            if rec_sha:
                return str(rec_sha) == bank_sha
            return True

        other = [r for r in runs if not _same(r.attrs.get("bank_id"), r.attrs.get("bank_sha256"))]
        index_other = False
        if index.exists():
            try:
                idx = json.loads(index.read_text())
                index_other = not _same(idx.get("bank_id"), idx.get("bank_sha256"))
            except (ValueError, AttributeError):
                index_other = False  # a damaged index: the runs' own record decides
        if index_other or other:
            msg = (
                f"{bank} is not the bank the library {library} was built with "
                f"({len(other) if other else len(runs)} of its {len(runs)} runs were heard "
                "through another); its features may not match (rebuild the library with "
                "this bank: millac library ... --bank BANK --sims LIB/sims)"
            )
            log.warning("%s", msg)
            warnings_.append(msg)
        pulse_msg = pulse_mismatch(recording, library, runs)
        if pulse_msg:
            log.warning("%s", pulse_msg)
            warnings_.append(pulse_msg)
        stale = sum(r.envelope is None for r in runs)
        if stale:
            msg = (
                f"{stale} of the {len(runs)} runs of the library {library} lack the compressed "
                "envelope (made by a millac before 2026-12-20), so the filling is estimated "
                "without its strongest features; rerun the same `millac library` command to "
                "redo them (from the kept simulations with --sims)"
            )
            log.warning("%s", msg)
            warnings_.append(msg)
        model = LibraryModel(runs, calibrated_levels=obs.calibrated)
        a = model.assess(feats)
        pred = a.predictions
        for k in STATE_KEYS[1:]:
            state[k] = pred[k].value
            state[f"{k}_uncertainty"] = pred[k].sigma
        state["filling_interval"] = list(a.filling_interval)
        state["filling_at_edge"] = a.at_edge
        if a.at_edge:
            msg = (
                f"{recording}: the filling is pinned at the library's {a.at_edge} edge "
                f"({pred['filling'].value:.3f}); where the sound lies outside the library the "
                "edge is where the model ran out, not where the charge is: its uncertainty is "
                "widened to the prior's and its interval reaches the prior's edge "
                f"({a.filling_interval[0]:.3f}..{a.filling_interval[1]:.3f})"
            )
            log.warning("%s", msg)
            warnings_.append(msg)
        why = a.reasons
        state["in_library"] = not why
        for w in why:
            msg = (
                f"{recording}: outside the library {library}: {w}; the estimate is an extrapolation"
            )
            log.warning("%s", msg)
            warnings_.append(msg)
        s_sd = obs.speed_uncertainty_rpm / cfg.critical_speed_rpm
        _, load, load_sd = model.load_profile(
            pred["filling"], state["speed_fraction_critical"], s_sd
        )
        state["library"] = {
            "path": str(library),
            "runs": len(runs),
            "features": model.names,
            "surface_terms": list(model.chain.filling.terms),
            "sigma_calibration": model.scale,
            "cv_rms_error": model.rmse,
            "run_spread": model.spread,
            "misfit": a.posterior.misfit,
            "misfit_threshold": a.misfit_threshold,
            "misfit_dof": a.posterior.dof,
            "tempering": a.posterior.tau,
            "feature_z": a.posterior.z,
            "nuisance": {
                k: {"probabilities": v} if isinstance(v, dict) else {"mean": v[0], "sigma": v[1]}
                for k, v in a.nuisance.items()
            },
            "nuisance_sensitivity": model.sensitivity(),
        }
        toe_p, sh_p = toe_and_shoulder(inv.lab_deg, load)
        state["profile_toe_deg"], state["profile_shoulder_deg"] = toe_p, sh_p
    else:
        warnings_.append("no --library: filling, toe, shoulder and power need one")
    state["inversion"] = {
        **inversion_summary(inv),
        "bands_hz": inv.bands_hz.tolist(),
        "band_weight": inv.band_weight.tolist(),
        "microphones": int(obs.mic_theta_deg.size),
        "bank_model": interp or bankmodels.best(bk),
        "revolutions": inv.n_revolutions,
    }
    state["features"] = feats
    state["calibrated"] = obs.calibrated
    state["warnings"] = warnings_
    # the three files commit as a whole, state.json last (millacoustic.outfolder)
    with staged_folder(out, OWN_FILES, marker="state.json", force=force) as stage:
        return _write_state(stage, state, inv, load, load_sd, recording, bank, infer_figure)


def _write_state(stage: Path, state: dict, inv, load, load_sd, recording, bank, infer_figure):
    """state.h5, state.png and state.json of :func:`infer` into the staging folder."""
    schema.write_lab(
        stage / "state.h5",
        schema.STAGE_INFER,
        {
            schema.LAB_ANGLE.path: inv.lab_deg,
            schema.LAB_LOAD.path: load,
            schema.LAB_LOAD_UNC.path: load_sd,
            schema.LAB_DYNAMIC.path: inv.dynamic_n2,
            schema.LAB_DYNAMIC_UNC.path: inv.dynamic_sigma_n2,
        },
        attrs={"in_library": bool(state["in_library"])},
        inputs={"recording": recording, "bank": bank},
    )
    fig = infer_figure(
        inv.lab_deg,
        inv.dynamic_n2,
        inv.dynamic_sigma_n2,
        load,
        load_sd,
        state["toe_deg"],
        state["shoulder_deg"],
        stage / "state.png",
    )
    state["figure"] = fig.name

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        if isinstance(v, (bool, str)) or v is None:
            return v
        if isinstance(v, (int, float, np.floating, np.integer)):
            return _num(v)
        return v

    doc = clean(state)
    (stage / "state.json").write_text(json.dumps(doc, indent=2) + "\n")
    return doc
