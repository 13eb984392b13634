"""From a recording to what the inverse works with: speed, the inversion, the features.

:func:`observe` reads every microphone of a recording (a signal file, a recording in that
layout, or a WAV, as ``compare`` takes them), finds the rotation (the buzzer when there is
one, else the stated speed unless the power's periodicity contradicts it:
:func:`choose_rotation`), removes the buzzer tone, cuts the sound into octave bands within
the bank's band, and hands the band powers against the microphones' lab angles to
:func:`.invert.invert`. It also averages the compressed band envelope (the band power on
2 ms frames, to the power 0.1) against the lab angle.

:func:`features` turns an :class:`Observation` into the numbers the library's model is
trained on. Without a calibrated level only shapes and ratios count: the speed as a fraction
of the critical speed, the shape of the inverted force power against the lab angle (its
circular mean and spread), from the revolution-averaged band power against the lab angle
(:func:`profile_features`) the band-level ratios, the modulation of the power over a turn
(its first order against the lab angle), the ratio of its second order to its first and the
lab angles by which 10, 25, 50, 75 and 90 % of a turn's power has been heard, and from the
compressed envelope (:func:`envelope_features`) the lab angle of its first circular order in
the two highest bands. With ``calibrated`` the overall level is a feature too. Threshold
crossings (the 10 % ends of a profile) are not features: on a few turns of sound they jump
by tens of degrees from seed to seed, where the cumulative quantiles move by a few.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import bankmodels, schema
from ..analysis.acoustics import lab_angle_deg
from ..analysis.buzzer import notch_buzzer
from ..analysis.charge import circular_stats, smooth_circular, toe_and_shoulder, wrap_deg
from ..analysis.sanity import check_recording
from ..analysis.stage import analyse_record, load_record
from ..errors import ParameterError
from .invert import (
    N_LAB,
    Inversion,
    band_mean_squares,
    invert,
    kernel_table,
    octave_bands,
    sync_bins,
)

log = logging.getLogger("millac")

#: frame length of the band powers, as the lab angle the microphone turns through
FRAME_DEG = 2.5
#: reference pressure of the levels, Pa
P_REF_PA = 20e-6
#: frame of the compressed band envelope, s: about one impact's ring in the upper bands
ENVELOPE_FRAME_S = 0.002
#: exponent of the compression of the envelope frames' band power
ENVELOPE_EXPONENT = 0.1


@dataclass
class Observation:
    """A recording as the inverse sees it."""

    path: str
    speed_rpm: float  #: estimated rotation speed, rpm
    speed_uncertainty_rpm: float
    speed_reference: str  #: "buzzer", "periodicity", "nominal" or "known"
    nominal_speed_rpm: float
    mic_theta_deg: np.ndarray  #: (n_mics,)
    inversion: Inversion
    overall_level_db: float  #: of the first microphone (buzzer notched), dB re 20 uPa
    calibrated: bool
    notes: list[str] = field(default_factory=list)
    #: (n_mics, n_bands, n_lab) revolution-synchronous mean of the compressed band envelope
    #: (the band power on :data:`ENVELOPE_FRAME_S` frames to the power
    #: :data:`ENVELOPE_EXPONENT`) against the lab angle; None if not computed
    envelope: np.ndarray | None = None


def _n_mics(path: Path) -> int:
    if path.suffix.lower() == ".wav":
        return 1
    return int(schema.read_signal(path).pressure_pa.shape[0])


#: the power's periodicity replaces the stated speed only when it differs from it by more
#: than this many of its standard deviations
PERIOD_SIGMAS = 2.0


def choose_rotation(
    stated_rpm: float,
    buzzer: tuple[float, float] | None,
    periodicity: tuple[float, float] | None,
) -> tuple[float, float, str, str]:
    """The mill's period for the lab angle of a recording: buzzer, stated speed or periodicity.

    A buzzer's period (a once-per-turn mark) is taken when there is one. Otherwise the
    power's periodicity is taken only when it contradicts the stated speed (by more than
    :data:`PERIOD_SIGMAS` of its uncertainty): from a few revolutions it is much less
    precise (a 10 s recording of the paper's mill: about 2 %) than a stated speed, and a
    2 % error turns the lab angle by 7 degrees a revolution, which smears the charge's
    profile over the recording.

    Parameters
    ----------
    stated_rpm : float
        The recording's stated (nominal) speed, rpm.
    buzzer, periodicity : (period_s, uncertainty_s) or None
        The periods measured, s (None: not measured, or no periodicity found).

    Returns
    -------
    period_s, uncertainty_s : float
        The period used and its uncertainty (NaN: the stated speed's is unknown).
    reference : str
        ``"buzzer"``, ``"periodicity"`` or ``"nominal"``.
    note : str
        Why the stated speed was or was not used ("" for the buzzer).
    """
    nominal = 60.0 / stated_rpm
    if buzzer is not None and np.isfinite(buzzer[0]):
        return float(buzzer[0]), float(buzzer[1]), "buzzer", ""
    if periodicity is None or not np.isfinite(periodicity[0]):
        return (
            nominal,
            math.nan,
            "nominal",
            "no periodicity found: the lab angle assumes the nominal speed",
        )
    period, unc = float(periodicity[0]), float(periodicity[1])
    rpm, rpm_unc = 60.0 / period, 60.0 * unc / period**2
    if np.isfinite(unc) and abs(period - nominal) <= PERIOD_SIGMAS * unc:
        return (
            nominal,
            math.nan,
            "nominal",
            f"the power's periodicity ({rpm:.3f} +- {rpm_unc:.3f} rpm) agrees with the stated "
            f"{stated_rpm:g} rpm: the lab angle uses the stated speed (more precise; give a "
            "buzzer for a measured one)",
        )
    return (
        period,
        unc,
        "periodicity",
        f"the power's periodicity ({rpm:.3f} +- {rpm_unc:.3f} rpm) contradicts the stated "
        f"{stated_rpm:g} rpm: the lab angle uses the periodicity",
    )


#: the analysis's notes about the power's periodicity (moot where a buzzer gave the period)
PERIODICITY_NOTES = ("no periodicity found", "autocorrelation")


def analysis_notes(notes, reference: str) -> list[str]:
    """The recording analysis's notes worth repeating, given where the period came from:
    with a buzzer's period, not those about the power's periodicity (a "no periodicity
    found" beside a measured speed misleads)."""
    if reference != "buzzer":
        return list(notes)
    return [n for n in notes if not str(n).startswith(PERIODICITY_NOTES)]


#: compare's per-input option names, as infer's options name them (in messages)
INFER_OPTION_NAMES = {
    "--a-speed-rpm": "--mill-speed-rpm",
    "--a-lifters": "--lifters",
    "--a-buzzer-hz": "--buzzer-hz",
}


def observe(
    recording: str | Path,
    bank: schema.BankData,
    *,
    interp: str | None = None,
    mill_speed_rpm: float | None = None,
    lifter_count: int | None = None,
    buzzer_hz: float | None = None,
    calibrated: bool | None = None,
    lam: float | None = None,
    n_lab: int = N_LAB,
    known_speed_rpm: float | None = None,
) -> Observation:
    """Read ``recording`` (every microphone) and invert it through ``bank``.

    Parameters
    ----------
    recording : path
        signal.h5, a recording in the signal layout, or a WAV (then ``mill_speed_rpm`` and
        ``lifter_count`` are needed, as for ``compare``).
    bank : BankData
        The shell's bank (``millac fit-tf``); its response at any angle comes from
        :func:`millacoustic.bankmodels.get` with ``interp``, by default the bank's own
        model (:func:`millacoustic.bankmodels.best`: the modal model when the bank holds
        one), the response the library's sounds were synthesised through.
    mill_speed_rpm, lifter_count, buzzer_hz : optional
        As ``compare`` takes them.
    calibrated : bool, optional
        The pressure is in true Pa (levels count). Default: the file's ``calibrated``
        attribute, else true for a ``synth`` file and false otherwise.
    lam : float, optional
        Fixed regularisation weight of the inversion (:func:`.invert.solve_band`).
    n_lab : int
        Lab bins (72 = 5 degrees).
    known_speed_rpm : float, optional
        The true speed (a simulation's): no search for the rotation, the lab angle from the
        microphones' theta and ``t`` (library runs).

    Returns
    -------
    Observation
    """
    path = Path(recording)
    model = bankmodels.get(bank, bankmodels.best(bank) if interp is None else interp)
    n_mics = _n_mics(path)
    try:
        recs = [
            load_record(
                path,
                mic=m,
                mill_speed_rpm=mill_speed_rpm,
                lifter_count=lifter_count,
                buzzer_hz=buzzer_hz,
            )
            for m in range(n_mics)
        ]
    except ParameterError as exc:  # compare's per-input option names -> infer's own
        text = str(exc)
        for a, b in INFER_OPTION_NAMES.items():
            text = text.replace(a, b)
        raise ParameterError(text) from None
    fs = recs[0].sample_rate_hz
    if abs(fs - bank.sample_rate_hz) > 1e-6 * fs:
        raise ParameterError(
            f"{path}: sampled at {fs:g} Hz but the bank {bank.path or ''} at "
            f"{bank.sample_rate_hz:g} Hz; resample the recording or fit the bank at its rate"
        )
    notes: list[str] = []
    for r in recs:  # no sound (refused), clipped or at an implausible rate (warned)
        notes += check_recording(
            r.pressure_pa,
            r.sample_rate_hz,
            where=f"{path} (mic {r.mic})",
            unit="Pa" if r.calibrated else "full scale",
        )
    r0 = recs[0]
    a0 = None
    if known_speed_rpm is not None:
        period, unc, ref = 60.0 / known_speed_rpm, 0.0, "known"
    else:
        # the rotation: buzzer first, then the power's periodicity, then the nominal speed
        try:
            a0 = analyse_record(r0, check=False)
        except ParameterError as exc:  # too short for the period estimator
            a0 = None
            notes.append(f"the rotation was not measured ({exc}); the nominal speed is used")
            log.warning("%s: the rotation was not measured; infer uses the nominal speed", path)
        if a0 is None:
            period, unc, ref = 60.0 / r0.mill_speed_rpm, math.nan, "nominal"
        else:
            buzzer = a0.buzzer
            period, unc, ref, note = choose_rotation(
                r0.mill_speed_rpm,
                (buzzer.period_s, buzzer.period_uncertainty_s) if buzzer is not None else None,
                (a0.period_s, a0.period_uncertainty_s) if a0.periodic else None,
            )
            if note:
                notes.append(note)
                log.warning("%s: %s", path, note)
    speed = 60.0 / period
    speed_unc = 60.0 * unc / period**2 if np.isfinite(unc) else math.nan

    bands = octave_bands(bank.band_hz, fs)
    kernels = kernel_table(model, bands, n_lab, speed_rpm=speed)
    frame_len = max(8, int(round(FRAME_DEG / (speed * 6.0) * fs)))
    env_len = max(1, int(round(ENVELOPE_FRAME_S * fs)))
    frames, angles, revs, envelopes = [], [], [], []
    level_db = math.nan
    for rec in recs:
        p = np.asarray(rec.pressure_pa, dtype=np.float64)
        if rec.buzzer_hz is not None and known_speed_rpm is None:
            p = notch_buzzer(p, fs, freq_hz=rec.buzzer_hz, duration_s=rec.buzzer_duration_s)
        P, E = band_mean_squares(p, fs, bands, (frame_len, env_len))
        t = rec.t0_s + (np.arange(P.shape[1]) + 0.5) * frame_len / fs
        t_env = rec.t0_s + (np.arange(E.shape[1]) + 0.5) * env_len / fs
        if ref == "buzzer":
            # the buzzer's mark is a lab angle: microphone m is (theta_m - theta_0) ahead
            theta0 = r0.buzzer_mark_deg + rec.mic_theta_deg - r0.mic_theta_deg
            t_ref = r0.t0_s + a0.buzzer.phase_s
        else:
            theta0, t_ref = rec.mic_theta_deg, 0.0
        ang = lab_angle_deg(t, theta0_deg=theta0, t_ref_s=t_ref, period_s=period)
        ang_env = lab_angle_deg(t_env, theta0_deg=theta0, t_ref_s=t_ref, period_s=period)
        rev_env = np.floor((t_env - t_env[0]) / period) if t_env.size else t_env
        envelopes.append(sync_bins(E**ENVELOPE_EXPONENT, ang_env, rev_env, n_lab)[0])
        if math.isnan(level_db):
            level_db = 10.0 * math.log10(max(float(np.mean(p**2)), 1e-30) / P_REF_PA**2)
        frames.append(P)
        angles.append(ang)
        revs.append(np.floor((t - t[0]) / period))
    inv = invert(frames, angles, revs, kernels, bands, lam=lam)
    if calibrated is None:
        attrs = {} if path.suffix.lower() == ".wav" else schema.read_signal(path).attrs
        cal = attrs.get("calibrated")
        calibrated = bool(cal) if cal is not None else (recs[0].stage == "synth")
    return Observation(
        path=str(path),
        speed_rpm=speed,
        speed_uncertainty_rpm=speed_unc,
        speed_reference=ref,
        nominal_speed_rpm=r0.mill_speed_rpm,
        mic_theta_deg=np.array([r.mic_theta_deg for r in recs]),
        inversion=inv,
        overall_level_db=level_db,
        calibrated=bool(calibrated),
        notes=notes + (analysis_notes(a0.notes, ref) if a0 is not None else []),
        envelope=np.stack(envelopes),
    )


def inversion_summary(inv: Inversion) -> dict:
    """What the inversion alone gives: the shape of the fluctuating force against the lab
    angle (degrees in (-180, 180]) and its total power (N^2)."""
    mean, spread = circular_stats(inv.lab_deg, inv.dynamic_n2)
    lo, hi = toe_and_shoulder(inv.lab_deg, inv.dynamic_n2)
    peak = (
        wrap_deg(inv.lab_deg[int(np.argmax(inv.dynamic_n2))]) if inv.dynamic_n2.any() else math.nan
    )
    return {
        "dynamic_total_n2": float(inv.dynamic_n2.sum()),
        "dynamic_peak_deg": peak,
        "dynamic_mean_deg": mean,
        "dynamic_spread_deg": spread,
        "dynamic_start_deg": lo,
        "dynamic_end_deg": hi,
        "resolution_deg": inv.resolution_deg,
    }


#: features that need the sound itself; a library run stores them (the rest are recomputed
#: from its stored band power, :func:`millacoustic.inverse.library.run_features`)
STORED_FEATURES = ("speed_fraction", "dyn_mean_deg", "dyn_spread_deg", "level_db")
#: cumulative fractions of a turn's sound power whose lab angles are features
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)
#: width of the circular smoothing that finds each band's floor and the quiet angle, degrees
FLOOR_SMOOTH_DEG = 10.0


def profile_features(
    lab_deg: np.ndarray, observed_pa2: np.ndarray, bands_hz, *, cut_deg: float | None = None
) -> dict:
    """Features of the revolution-averaged band power against the lab angle.

    Parameters
    ----------
    lab_deg : ndarray, shape (n,)
        Uniform lab-bin centres, degrees.
    observed_pa2 : ndarray, shape (n_mics, n_bands, n)
        Band power per lab bin, Pa^2 (:attr:`.invert.Inversion.observed_pa2`).
    bands_hz : ndarray, shape (n_bands, 2)
        Band edges, Hz.
    cut_deg : float, optional
        Where the quantile angles cut the circle, lab degrees [the quietest angle of this
        profile, :func:`quiet_angle_deg`]. Profiles compared with one another (``calibrate``'s
        runs against its recording) are cut at one angle: each profile's own quietest angle
        jumps between two dips of nearly equal depth, and every quantile angle with it.

    Returns
    -------
    dict
        ``band_{lo}_db`` (each band's share of the power, dB), ``modulation_cos`` and
        ``modulation_sin`` (the first circular order of the total power against the lab
        angle, relative to its mean), ``harmonic_2_ratio`` (the second order over the first)
        and ``power_q{10,25,50,75,90}_deg``: the lab angles by which that fraction of the
        turn's power has been heard, counted counter-clockwise from the quietest angle. Each
        band's floor (the minimum of its profile smoothed over 10 degrees: background noise,
        and sound that does not depend on the angle) is removed first, so that none of them
        depends on the level or on moderate background noise.
    """
    lab = np.asarray(lab_deg, dtype=np.float64)
    y = _floored_bands(lab, observed_pa2)
    step = 360.0 / lab.size
    tot = y.sum(axis=0)
    f: dict[str, float] = {}
    band_mean = y.mean(axis=1)
    total = max(float(band_mean.sum()), 1e-300)
    for b, lo in enumerate(np.asarray(bands_hz)[:, 0]):
        f[f"band_{lo:.0f}_db"] = float(10 * np.log10(max(band_mean[b], 1e-300) / total))
    s = max(float(tot.sum()), 1e-300)
    z = np.sum(tot * np.exp(1j * np.radians(lab))) / s
    f["modulation_cos"] = float(z.real)
    f["modulation_sin"] = float(z.imag)
    z2 = np.sum(tot * np.exp(2j * np.radians(lab))) / s
    f["harmonic_2_ratio"] = float(abs(z2) / max(abs(z), 1e-12))
    # the quantile angles: cut the circle at the quietest (smoothed) angle, or at cut_deg
    if cut_deg is None:
        q0 = int(np.argmin(smooth_circular(tot, step, FLOOR_SMOOTH_DEG)))
    else:
        q0 = int(np.argmin(np.abs(wrap_deg(lab - float(cut_deg)))))
    order = (np.arange(lab.size) + q0) % lab.size
    cum = np.cumsum(tot[order]) / s  # after bin k of the cut circle
    edges = lab[q0] - 0.5 * step + step * np.arange(1, lab.size + 1)  # upper bin edges
    for q in QUANTILES:
        a = float(
            np.interp(q, np.concatenate([[0.0], cum]), np.concatenate([[edges[0] - step], edges]))
        )
        f[f"power_q{round(100 * q):02d}_deg"] = wrap_deg(a)
    return f


def _floored_bands(lab: np.ndarray, observed_pa2: np.ndarray) -> np.ndarray:
    """The microphones' mean band power (n_bands, n) less each band's floor (the minimum of
    its profile smoothed over :data:`FLOOR_SMOOTH_DEG`)."""
    y = np.asarray(observed_pa2, dtype=np.float64).mean(axis=0)
    step = 360.0 / lab.size
    sm = np.stack([smooth_circular(b, step, FLOOR_SMOOTH_DEG) for b in y])
    return np.clip(y - sm.min(axis=1, keepdims=True), 0.0, None)


def quiet_angle_deg(lab_deg: np.ndarray, observed_pa2: np.ndarray) -> float:
    """The lab angle (degrees) where :func:`profile_features` cuts the circle by default:
    the minimum of the floored total power smoothed over :data:`FLOOR_SMOOTH_DEG`."""
    lab = np.asarray(lab_deg, dtype=np.float64)
    tot = _floored_bands(lab, observed_pa2).sum(axis=0)
    return float(lab[int(np.argmin(smooth_circular(tot, 360.0 / lab.size, FLOOR_SMOOTH_DEG)))])


def envelope_features(lab_deg: np.ndarray, envelope: np.ndarray) -> dict[str, float]:
    """The lab angle of the compressed envelope's first circular order, per band.

    Parameters
    ----------
    lab_deg : ndarray, shape (n,)
        Uniform lab-bin centres, degrees.
    envelope : ndarray, shape (n_mics, n_bands, n)
        :attr:`Observation.envelope` (bands in ascending frequency).

    Returns
    -------
    dict
        ``envelope_phase_top_deg`` (the highest band) and ``envelope_phase_second_deg``
        (the one below it, when there is one): the argument of sum_k m_k exp(i beta_k) of
        the band's profile m against the lab angle beta, degrees in (-180, 180]. Where the
        band power averages every impact by its energy, the envelope's compression (power
        to the 0.1 on 2 ms frames) weighs each impact nearly alike, so a few hard impacts do
        not decide where the sound comes from; the angle of the first order depends neither
        on the level nor on a background that does not depend on the angle.
    """
    y = np.asarray(envelope, dtype=np.float64).mean(axis=0)  # (n_bands, n)
    e = np.exp(1j * np.radians(np.asarray(lab_deg, dtype=np.float64)))
    f: dict[str, float] = {}
    for name, b in (("top", -1), ("second", -2)):
        if y.shape[0] >= -b:
            f[f"envelope_phase_{name}_deg"] = float(np.degrees(np.angle(np.sum(y[b] * e))))
    return f


def features(obs: Observation, critical_speed_rpm: float) -> dict[str, float]:
    """The features of :func:`observe`'s result (see the module docstring)."""
    inv = obs.inversion
    s = inversion_summary(inv)
    f = {
        "speed_fraction": obs.speed_rpm / critical_speed_rpm,
        "dyn_mean_deg": s["dynamic_mean_deg"],
        "dyn_spread_deg": s["dynamic_spread_deg"],
    }
    f.update(profile_features(inv.lab_deg, inv.observed_pa2, inv.bands_hz))
    if obs.envelope is not None:
        f.update(envelope_features(inv.lab_deg, obs.envelope))
    if obs.calibrated:
        f["level_db"] = obs.overall_level_db
    return f
