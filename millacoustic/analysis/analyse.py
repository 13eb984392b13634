"""The whole analysis of one pressure record: :func:`analyse`."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..defaults import SEARCH_WINDOW
from ..errors import ParameterError
from . import acoustics, mill_orders
from .buzzer import BuzzerPasses, detect_buzzer, notch_buzzer
from .consistency import CONFIDENCE_CAP, SPEED_TOLERANCE, SpeedCheck, check_speed
from .power import PowerEnvelope, power_envelope

log = logging.getLogger("millac")

#: the autocorrelation period must agree with the comb's within this (relative), or within
#: five of the comb's standard uncertainties where that is wider
ACF_TOLERANCE = 0.01
#: normalised autocorrelation peak below which the cross-check is inconclusive
ACF_MIN_PEAK = 0.2
#: fewest nominal revolutions that can be analysed
MIN_REVOLUTIONS = 2.0


@dataclass(frozen=True)
class Analysis:
    """Everything :func:`analyse` finds in one record (numbers and arrays).

    Frequencies in Hz, times in s, angles in degrees, power in Pa^2. NaN where a number
    does not exist (no periodicity, no lifters, no buzzer).
    """

    sample_rate_hz: float
    duration_s: float
    nominal_mill_frequency_hz: float
    lifter_count: int
    # periodicity of the power
    mill_frequency_hz: float
    mill_frequency_uncertainty_hz: float
    period_s: float
    period_uncertainty_s: float
    confidence: float
    false_alarm_probability: float
    periodic: bool
    comb: mill_orders.CombFit
    acf: mill_orders.AcfPeriod
    acf_agrees: bool
    lifter: mill_orders.LifterPeak
    harmonics: mill_orders.HarmonicTable
    order_axis: np.ndarray  #: (m,) mill orders (of the nominal if not periodic)
    order_amplitude: np.ndarray  #: (m,) relative amplitude of the power's spectrum
    power: PowerEnvelope
    # acoustics
    psd_freq_hz: np.ndarray
    psd_pa2_hz: np.ndarray
    third_octave_hz: np.ndarray
    third_octave_db: np.ndarray
    octave_hz: np.ndarray
    octave_db: np.ndarray
    overall_level_db: float
    sync: acoustics.SyncAverage
    angle_reference: str  #: "buzzer" or "nominal" (mill speed, t0_s and mic_theta_deg)
    buzzer: BuzzerPasses | None = None
    notes: list[str] = field(default_factory=list)
    speed_check: SpeedCheck | None = None  #: the estimate against the stated speed
    comb_period_s: float = float("nan")  #: the comb's period before the checks' veto
    level_unit: str = acoustics.LEVEL_UNIT_PA  #: "dB re 20 uPa", or "dBFS" (uncalibrated)
    pressure_unit: str = "Pa"  #: "Pa", or "FS" (full scale = 1, uncalibrated)

    def summary(self) -> dict:
        """The numbers of compare.json for this record (NaN as None)."""

        def num(x):
            x = float(x)
            return x if np.isfinite(x) else None

        b = self.buzzer
        return {
            "mill_frequency_hz": num(self.mill_frequency_hz),
            "mill_frequency_uncertainty_hz": num(self.mill_frequency_uncertainty_hz),
            "period_s": num(self.period_s),
            "period_uncertainty_s": num(self.period_uncertainty_s),
            "nominal_period_s": num(1.0 / self.nominal_mill_frequency_hz),
            "confidence": num(self.confidence),
            "false_alarm_probability": num(self.false_alarm_probability),
            "periodic": bool(self.periodic),
            "comb_statistic": num(self.comb.statistic),
            "comb_orders": int(self.comb.comb_orders),
            "comb_orders_used": [int(k) for k in self.comb.used_orders],
            "acf_period_s": num(self.acf.period_s),
            "acf_peak": num(self.acf.peak),
            "acf_agrees": bool(self.acf_agrees),
            "lifter_count": int(self.lifter_count),
            "lifter_order": num(self.lifter.order),
            "lifter_order_uncertainty": num(self.lifter.uncertainty),
            "lifter_snr_db": num(self.lifter.snr_db),
            "lifter_detected": bool(self.lifter.detected),
            "harmonics": [num(a) for a in self.harmonics.amplitude],
            "harmonics_snr_db": [num(a) for a in self.harmonics.snr_db],
            "harmonic_orders": [int(k) for k in self.harmonics.orders],
            "duration_s": num(self.duration_s),
            "sample_rate_hz": num(self.sample_rate_hz),
            "overall_level_db": num(self.overall_level_db),
            "level_unit": self.level_unit,
            "pressure_unit": self.pressure_unit,
            "comb_period_s": num(self.comb_period_s),
            "speed_check": None if self.speed_check is None else self.speed_check.summary(),
            "loudest_lab_angle_deg": num(self.sync.loudest_deg),
            "angle_reference": self.angle_reference,
            "buzzer": None
            if b is None
            else {
                "freq_hz": num(b.freq_hz),
                "duration_s": num(b.duration_s),
                "n_passes": b.n_passes,
                "period_s": num(b.period_s),
                "period_uncertainty_s": num(b.period_uncertainty_s),
                "phase_s": num(b.phase_s),
                "contrast": num(b.contrast),
            },
            "notes": list(self.notes),
        }


def _fmt_confidence(c: float) -> str:
    """A confidence below the threshold, with digits enough not to read as reaching it."""
    for d in range(3, 9):
        txt = f"{c:.{d}f}".rstrip("0").rstrip(".")
        if float(txt) < mill_orders.CONFIDENCE_PERIODIC:
            return txt
    return f"{c:.9f}"


def default_n_orders(lifter_count: int) -> int:
    """Harmonics in the comb and the table: ``max(16, 2 * lifter_count)``."""
    return max(16, 2 * int(lifter_count))


def check_pressure(pressure, sample_rate_hz: float, mill_speed_rpm: float) -> np.ndarray:
    """Validate a pressure record; return it as a float64 1-D array.

    Raises
    ------
    ParameterError
        Not 1-D, NaN or infinite values, a constant record, a non-positive rate or speed,
        or fewer than ``MIN_REVOLUTIONS`` nominal revolutions.
    """
    p = np.asarray(pressure)
    if p.ndim != 1:
        raise ParameterError(f"pressure has shape {p.shape}; expected one record (n_samples,)")
    if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise ParameterError(f"sample_rate_hz={sample_rate_hz} must be a positive number")
    if not (np.isfinite(mill_speed_rpm) and mill_speed_rpm > 0):
        raise ParameterError(
            f"mill_speed_rpm={mill_speed_rpm} must be a positive number (e.g. --mill-speed-rpm 24)"
        )
    p = p.astype(np.float64)
    bad = ~np.isfinite(p)
    if bad.any():
        raise ParameterError(
            f"pressure holds {int(bad.sum())} NaN or infinite samples "
            f"(first at sample {int(np.argmax(bad))}); clean the record first"
        )
    if p.size < 2 or np.ptp(p) == 0:
        v = p[0] if p.size else float("nan")
        raise ParameterError(
            f"pressure is constant (all {p.size} samples = {v}); nothing to analyse"
        )
    dur = p.size / sample_rate_hz
    rev = dur * mill_speed_rpm / 60.0
    if rev < MIN_REVOLUTIONS:
        need = MIN_REVOLUTIONS * 60.0 / mill_speed_rpm
        raise ParameterError(
            f"record lasts {dur:.4g} s = {rev:.3g} revolutions at "
            f"{mill_speed_rpm:g} rpm; at least {MIN_REVOLUTIONS:g} revolutions "
            f"({need:.4g} s) are needed"
        )
    return p


def analyse(
    pressure: np.ndarray,
    sample_rate_hz: float,
    *,
    mill_speed_rpm: float,
    lifter_count: int,
    buzzer_hz: float | None = None,
    buzzer_duration_s: float | None = None,
    t0_s: float = 0.0,
    mic_theta_deg: float = 0.0,
    buzzer_mark_deg: float = 0.0,
    n_orders: int | None = None,
    search_window: float = SEARCH_WINDOW,
    speed_tolerance: float = SPEED_TOLERANCE,
    calibrated: bool = True,
    rng: np.random.Generator | None = None,
) -> Analysis:
    """Analyse one on-shell pressure record: power periodicity, mill orders, acoustics.

    Parameters
    ----------
    pressure : ndarray (n,)
        Pressure, Pa (float32 or float64); sample ``k`` at ``t0_s + k / sample_rate_hz``.
    sample_rate_hz : float
        Sampling rate, Hz (e.g. 25600).
    mill_speed_rpm : float
        Nominal mill speed, rpm; the mill frequency is searched within
        ``mill_speed_rpm / 60 * (1 +- search_window)``.
    lifter_count : int
        Lifters on the shell (0: smooth shell, no lifter peak).
    buzzer_hz : float, optional
        Frequency of the tracking buzzer, Hz: its passes are detected, give the rotation
        period and phase, and the tone is notched out before the analysis.
    buzzer_duration_s : float, optional
        Burst length, s (improves the onsets; see :mod:`.buzzer`).
    t0_s : float
        Time of the first sample, s (the signal files' ``/signal`` attribute ``t0_s``).
    mic_theta_deg : float
        Mill-frame angle of the microphone, degrees: its lab angle is
        ``mic_theta_deg + 360 * f_rot * t`` without a buzzer.
    buzzer_mark_deg : float
        Lab angle of the buzzer's mark, degrees (0 = bottom): with a buzzer the microphone's
        lab angle is ``buzzer_mark_deg + 360 (t - t_pass) / T_buzzer``.
    n_orders : int, optional
        Harmonics in the comb and table [default ``max(16, 2 * lifter_count)``].
    search_window : float
        Relative half-width of the frequency search (0.15 = +-15 %).
    speed_tolerance : float
        Relative deviation of the estimated mill frequency from ``mill_speed_rpm / 60``
        beyond which the estimate is not trusted (:mod:`.consistency`; 0.05 = 5 %).
    calibrated : bool
        True: ``pressure`` is in Pa and levels are dB re 20 uPa. False: it is in full-scale
        units (an uncalibrated WAV, full scale = 1) and levels are dBFS (a full-scale sine
        is 0 dBFS, AES17).
    rng : numpy.random.Generator, optional
        Source of the Monte Carlo null behind ``confidence`` (see :mod:`.mill_orders`); by
        default a fixed seed, so that the same record always gets the same confidence.

    Returns
    -------
    Analysis

    Raises
    ------
    ParameterError
        Bad input (see :func:`check_pressure`), or ``n_orders`` too high for the rate.
    """
    fs = float(sample_rate_hz)
    p = check_pressure(pressure, fs, mill_speed_rpm)
    if not 0 < search_window < 0.5:
        raise ParameterError(
            f"search_window={search_window} must be in (0, 0.5) (0.15 = +-15 % of the nominal)"
        )
    if lifter_count < 0:
        raise ParameterError(f"lifter_count={lifter_count} must be >= 0")
    if not speed_tolerance > 0:
        raise ParameterError(
            f"speed_tolerance={speed_tolerance} must be positive (0.05 = 5 % of the stated speed)"
        )
    ref_pa2 = acoustics.P_REF_PA**2 if calibrated else acoustics.FS_REF_MEAN_SQUARE
    notes: list[str] = []
    f_nom = mill_speed_rpm / 60.0
    k_max = int(n_orders) if n_orders is not None else default_n_orders(lifter_count)
    if k_max < 1:
        raise ParameterError(f"n_orders={n_orders} must be >= 1")
    f_top = k_max * f_nom * (1 + search_window)
    if f_top > 0.4 * fs:
        raise ParameterError(
            f"n_orders={k_max} reaches {f_top:.4g} Hz, above 0.4 x "
            f"sample_rate_hz={fs:g}; lower n_orders"
        )

    buzz = None
    if buzzer_hz is not None:
        buzz = detect_buzzer(p, fs, freq_hz=buzzer_hz, duration_s=buzzer_duration_s)
        if buzz.n_passes == 0:
            notes.append(f"no buzzer tone found at {buzzer_hz:g} Hz")
            log.warning("no buzzer tone found at %g Hz", buzzer_hz)
        p = notch_buzzer(p, fs, freq_hz=buzzer_hz, duration_s=buzzer_duration_s)

    pe = power_envelope(p, fs, min_envelope_rate_hz=max(100.0, 4.0 * f_top), t0_s=t0_s)
    spec = mill_orders.envelope_spectrum(pe.envelope, pe.envelope_rate_hz, floor_width_hz=3 * f_nom)
    comb = mill_orders.comb_fit(
        spec, nominal_hz=f_nom, n_orders=k_max, window=search_window, rng=rng
    )
    f_mill, f_unc = comb.frequency_hz, comb.uncertainty_hz
    acf = mill_orders.acf_period(
        pe.envelope,
        pe.envelope_rate_hz,
        nominal_hz=f_nom,
        window=search_window,
        period_hint_s=1.0 / comb.peak_hz if comb.periodic else None,
    )
    # The autocorrelation vetoes the comb only where it is itself clear (a peak of at least
    # ACF_MIN_PEAK) and disagrees beyond 1 % or 5 of the comb's standard uncertainties.
    rel_u = comb.uncertainty_hz / comb.peak_hz if np.isfinite(comb.uncertainty_hz) else 0.0
    tol = max(ACF_TOLERANCE, 5.0 * rel_u)
    acf_clear = bool(np.isfinite(acf.period_s) and acf.peak >= ACF_MIN_PEAK)
    acf_agrees = bool(acf_clear and abs(acf.period_s * comb.peak_hz - 1.0) <= tol)
    confidence = comb.confidence
    comb_period = 1.0 / comb.peak_hz if comb.periodic else float("nan")
    speed = check_speed(
        spec,
        mill_hz=comb.peak_hz if comb.periodic else float("nan"),
        nominal_hz=f_nom,
        sample_rate_hz=fs,
        n_orders=k_max,
        tolerance=speed_tolerance,
    )
    if not speed.consistent:
        confidence = min(confidence, CONFIDENCE_CAP)
        notes.append(speed.note)
        log.warning("%s", speed.note)
    if comb.periodic and acf_clear and not acf_agrees:
        confidence *= 0.5
        notes.append(
            f"autocorrelation period {acf.period_s:.5g} s disagrees with the comb's "
            f"{1 / comb.peak_hz:.5g} s"
        )
    elif comb.periodic and not acf_clear:
        notes.append("autocorrelation inconclusive (weak or no peak); the comb alone decides")
    periodic = bool(comb.periodic and confidence >= mill_orders.CONFIDENCE_PERIODIC)
    if not periodic:
        f_mill = f_unc = float("nan")
        halved = " after the autocorrelation's veto halved it" if comb.periodic else ""
        if not speed.consistent:
            halved = " after the speed check capped it"
        notes.append(
            f"no periodicity found within +-{100 * search_window:g} % of "
            f"{mill_speed_rpm:g} rpm: confidence {_fmt_confidence(confidence)}{halved} is "
            f"below the {mill_orders.CONFIDENCE_PERIODIC:g} needed (false-alarm probability "
            f"{comb.false_alarm_probability:.2g}, best comb: "
            + ("order 1)" if comb.comb_orders == 1 else f"orders 1..{comb.comb_orders})")
        )
    period = 1.0 / f_mill
    period_unc = f_unc / f_mill**2

    lifter = mill_orders.lifter_peak(
        spec, mill_hz=f_mill, mill_unc_hz=f_unc, lifter_count=lifter_count
    )
    table = mill_orders.harmonic_table(spec, f_mill, k_max)
    f_axis = f_mill if periodic else f_nom
    max_order = min(k_max + 0.5, 0.5 * pe.envelope_rate_hz / f_axis)
    order_axis, order_amp = mill_orders.order_spectrum(spec, f_axis, max_order)

    f_psd, psd = acoustics.welch_psd(p, fs)
    c3, l3 = acoustics.band_levels(f_psd, psd, fraction=3, ref_pa2=ref_pa2)
    c1, l1 = acoustics.band_levels(f_psd, psd, fraction=1, ref_pa2=ref_pa2)

    t_frames = pe.frame_time()
    if buzz is not None and np.isfinite(buzz.period_s):
        ang = acoustics.lab_angle_deg(
            t_frames,
            theta0_deg=buzzer_mark_deg,
            t_ref_s=t0_s + buzz.phase_s,
            period_s=buzz.period_s,
        )
        ref = "buzzer"
    else:
        ang = acoustics.lab_angle_deg(
            t_frames, theta0_deg=mic_theta_deg, t_ref_s=0.0, period_s=1.0 / f_nom
        )
        ref = "nominal"
    sync = acoustics.sync_average(pe.frame_power, ang)

    return Analysis(
        sample_rate_hz=fs,
        duration_s=p.size / fs,
        nominal_mill_frequency_hz=f_nom,
        lifter_count=int(lifter_count),
        mill_frequency_hz=f_mill,
        mill_frequency_uncertainty_hz=f_unc,
        period_s=period,
        period_uncertainty_s=period_unc,
        confidence=float(confidence),
        false_alarm_probability=comb.false_alarm_probability,
        periodic=periodic,
        comb=comb,
        acf=acf,
        acf_agrees=acf_agrees,
        lifter=lifter,
        harmonics=table,
        order_axis=order_axis,
        order_amplitude=order_amp,
        power=pe,
        psd_freq_hz=f_psd,
        psd_pa2_hz=psd,
        third_octave_hz=c3,
        third_octave_db=l3,
        octave_hz=c1,
        octave_db=l1,
        overall_level_db=acoustics.overall_level_db(p, ref_pa2=ref_pa2),
        sync=sync,
        angle_reference=ref,
        buzzer=buzz,
        notes=notes,
        speed_check=speed,
        comb_period_s=comb_period,
        level_unit=acoustics.LEVEL_UNIT_PA if calibrated else acoustics.LEVEL_UNIT_FS,
        pressure_unit="Pa" if calibrated else "FS",
    )
