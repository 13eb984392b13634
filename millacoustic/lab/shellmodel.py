"""A thin-ring modal model of the mill shell: hammer recordings with a known true response.

The shell is a thin steel ring (a short cylinder of length ``length_m``) of mean radius
``R = (D + t) / 2``. A radial impulse ``I`` (N s) at mill-frame angle ``theta_f`` excites
the breathing mode ``n = 0`` and the inextensional flexural modes ``n >= 2``; the radial
velocity at ``theta_m``, a relative angle ``phi = theta_f - theta_m`` away, is::

    v(phi, t) = I * sum_n  cos(n phi) / M_n * exp(-sigma_n t) (cos w_n t - sigma_n / w_n sin w_n t)

with, for ``n >= 2`` (Soedel, *Vibrations of Shells and Plates*, thin ring)::

    omega_n^2 = E t^2 / (12 rho R^4) * n^2 (n^2 - 1)^2 / (n^2 + 1),
    M_n = rho t L R pi (1 + 1 / n^2)            (radial and tangential kinetic energy)

and for the breathing mode ``omega_0^2 = E / (rho R^2)``, ``M_0 = 2 pi rho t L R``.
``sigma_n = max(zeta omega_n, min_decay_rate_1_s)`` is the modal decay rate and
``w_n = sqrt(omega_n^2 - sigma_n^2)``. An on-shell microphone is modelled as a plane-wave
radiation impedance, ``p = Z v`` with ``Z = rho_0 c_0 = 415 Pa s/m`` by default.

The sampled response is band-limited by a causal Butterworth low-pass (``lowpass_hz``,
``lowpass_order``) applied at ``oversample`` times the sample rate before taking every
``oversample``-th sample, so that sampled at 25.6 kHz it is 68 dB below its peak above
12 kHz and nothing aliases; tap 0 is the instant of the impulse and the response is causal.
The true discrete response ``h[phi, k]`` (Pa per N s) is what the recordings are made with:
``p[k] = sum_n f[n] (1 / fs) h[phi, k - n]``, the synth convention of docs/schema.md.

For the paper's mill (D = 1.524 m, L = 0.3048 m) and a 12.7 mm steel wall the flexural
modes lie at 13, 38, 73, 118, ... Hz (n = 2, 3, 4, 5), 490 Hz at n = 10, 2.0 kHz at
n = 20, 8.0 kHz at n = 40, and the breathing mode at 1.05 kHz.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.fft
import scipy.signal

from ..errors import ParameterError
from ..schema import HammerData, write_hammer


@dataclass(frozen=True)
class ShellModel:
    """Thin-ring modal model of the mill shell with an on-shell microphone.

    Attributes
    ----------
    inner_diameter_m : float
        Inner shell diameter D (m); the paper's mill: 1.524 m (5 ft).
    length_m : float
        Shell length L (m); 0.3048 m (1 ft).
    thickness_m : float
        Wall thickness t (m); 12.7 mm (1/2 in) of steel.
    youngs_modulus_pa, density_kg_m3 : float
        Steel: 200 GPa, 7850 kg/m^3.
    damping_ratio : float
        Modal damping ratio zeta of every mode: 10 %, a shell loaded by its charge and
        liners. It makes the response local: above 300 Hz the energy at phi = 180 deg is
        about 14 dB below that at phi = 0, so a microphone on the shell hears the impacts
        near it loudest (which is what makes the mill's sound periodic per revolution).
    min_decay_rate_1_s : float
        Floor of the modal decay rate sigma_n (1/s): the supports and the charge damp the
        lowest modes more than zeta alone says; 40 1/s = 60 dB in 0.17 s.
    max_mode_hz : float
        Modes above this frequency are left out (the ring theory's limit).
    lowpass_hz, lowpass_order : float, int
        Causal Butterworth band limit of the microphone chain; order 0: none (the bare
        modal sum, which aliases; for tests).
    mic_coupling_pa_s_m : float
        Pressure per radial shell velocity at the microphone (Pa s/m).
    oversample : int
        Oversampling factor of the band-limiting filter.
    pair_split : float
        Relative frequency split of each flexural pair (0: a perfect ring, the response
        symmetric in phi). A shell with a stiffer or heavier sector has, for each order n,
        two modes ``cos n(theta - alpha)`` and ``sin n(theta - alpha)`` at
        ``omega_n (1 -+ pair_split / 2)``; with the microphone off their axis
        (``split_angle_deg`` not a multiple of 90 / n) the response is no longer symmetric,
        ``G(phi) != G(360 - phi)``.
    split_angle_deg : float
        The axis ``alpha`` of the split pairs, degrees from the microphone.
    """

    inner_diameter_m: float = 1.524
    length_m: float = 0.3048
    thickness_m: float = 0.0127
    youngs_modulus_pa: float = 200e9
    density_kg_m3: float = 7850.0
    damping_ratio: float = 0.10
    min_decay_rate_1_s: float = 40.0
    max_mode_hz: float = 10000.0
    lowpass_hz: float = 7000.0
    lowpass_order: int = 8
    mic_coupling_pa_s_m: float = 415.0
    oversample: int = 4
    pair_split: float = 0.0
    split_angle_deg: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "inner_diameter_m",
            "length_m",
            "thickness_m",
            "youngs_modulus_pa",
            "density_kg_m3",
            "max_mode_hz",
            "lowpass_hz",
            "mic_coupling_pa_s_m",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"ShellModel: {name}={v} must be a finite positive number")
        if not 0 <= self.damping_ratio < 1:
            raise ParameterError(
                f"ShellModel: damping_ratio={self.damping_ratio} must be in [0, 1)"
            )
        if self.min_decay_rate_1_s < 0:
            raise ParameterError(
                f"ShellModel: min_decay_rate_1_s={self.min_decay_rate_1_s} must be >= 0"
            )
        if not 0 <= self.pair_split < 0.5:
            raise ParameterError(f"ShellModel: pair_split={self.pair_split} must be in [0, 0.5)")
        if self.oversample < 1 or self.lowpass_order < 0:
            raise ParameterError("ShellModel: oversample must be >= 1 and lowpass_order >= 0")

    @property
    def mean_radius_m(self) -> float:
        """Mean radius R of the wall (m)."""
        return 0.5 * (self.inner_diameter_m + self.thickness_m)

    def modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mode numbers and their parameters.

        Returns
        -------
        n : ndarray of int, (n_modes,)
            0 (breathing) then 2, 3, ... up to ``max_mode_hz``.
        omega : ndarray, (n_modes,)
            Undamped angular frequency (rad/s).
        sigma : ndarray, (n_modes,)
            Decay rate (1/s).
        mass : ndarray, (n_modes,)
            Modal mass (kg).
        """
        E, rho, t, L, R = (
            self.youngs_modulus_pa,
            self.density_kg_m3,
            self.thickness_m,
            self.length_m,
            self.mean_radius_m,
        )
        w_max = 2 * math.pi * self.max_mode_hz
        coef = math.sqrt(E * t**2 / (12 * rho * R**4))
        ns, om = [], []
        w0 = math.sqrt(E / (rho * R**2))
        if w0 < w_max:
            ns.append(0)
            om.append(w0)
        n = 2
        while True:
            w = coef * n * (n * n - 1) / math.sqrt(n * n + 1)
            if w >= w_max:
                break
            ns.append(n)
            om.append(w)
            n += 1
        n_arr = np.asarray(ns, dtype=np.int64)
        omega = np.asarray(om)
        sigma = np.maximum(self.damping_ratio * omega, self.min_decay_rate_1_s)
        sigma = np.minimum(sigma, 0.99 * omega)  # stay underdamped
        ring = rho * t * L * R * math.pi
        mass = np.where(n_arr == 0, 2 * ring, ring * (1 + 1 / np.maximum(n_arr, 1) ** 2))
        return n_arr, omega, sigma, mass

    def impulse_response(self, phi_deg, sample_rate_hz: float, n_taps: int) -> np.ndarray:
        """The true response h(phi, t): microphone pressure for a unit radial impulse.

        Parameters
        ----------
        phi_deg : array_like, (n_phi,)
            Relative angles impact - microphone (deg); any real values (periodic).
        sample_rate_hz : float
            Sample rate fs (Hz). Below 2.5 * ``lowpass_hz`` the band limit is lowered to
            0.3 fs so that nothing aliases.
        n_taps : int
            Number of taps; tap k is at time k / fs after the impulse.

        Returns
        -------
        ndarray, (n_phi, n_taps)
            Pa per N s, causal, band-limited below fs / 2; symmetric in phi unless
            ``pair_split > 0``.
        """
        phi = np.atleast_1d(np.asarray(phi_deg, dtype=np.float64))
        fs = float(sample_rate_hz)
        if not (np.isfinite(fs) and fs > 0):
            raise ParameterError(f"sample_rate_hz={fs} must be a finite positive number")
        cutoff = min(self.lowpass_hz, 0.3 * fs)
        if int(n_taps) < 1:
            raise ParameterError(f"n_taps={n_taps} must be a positive integer")
        n, omega, sigma, mass = self.modes()
        shape = np.cos(np.deg2rad(np.outer(phi, n)))
        if self.pair_split > 0:  # each flexural order: two modes about the axis alpha
            flex = n >= 2
            a = np.deg2rad(self.split_angle_deg) * n[flex]
            ph = np.deg2rad(phi)[:, None] * n[flex][None, :]
            shape_b = -np.sin(ph - a) * np.sin(a)
            shape[:, flex] = np.cos(ph - a) * np.cos(a)
            eps = 0.5 * self.pair_split
            omega_b = omega[flex] * (1 + eps)
            omega = np.concatenate([np.where(flex, omega * (1 - eps), omega), omega_b])
            sigma = np.concatenate([sigma, sigma[flex]])
            sigma = np.minimum(sigma, 0.99 * omega)
            mass = np.concatenate([mass, mass[flex]])
            shape = np.concatenate([shape, shape_b], axis=1)
        r = int(self.oversample) if self.lowpass_order > 0 else 1
        t = np.arange(int(n_taps) * r) / (fs * r)
        wd = np.sqrt(omega**2 - sigma**2)
        # modal unit-impulse velocity responses, (n_modes, n_t)
        env = np.exp(-np.outer(sigma, t))
        vel = env * (np.cos(np.outer(wd, t)) - (sigma / wd)[:, None] * np.sin(np.outer(wd, t)))
        coupling = shape / mass[None, :]
        h = self.mic_coupling_pa_s_m * (coupling @ vel)
        if self.lowpass_order > 0:
            sos = scipy.signal.butter(self.lowpass_order, cutoff, fs=fs * r, output="sos")
            h = scipy.signal.sosfilt(sos, h, axis=-1)
        return np.ascontiguousarray(h[:, ::r])


#: the example shells. ``damped``: the paper's shell loaded by its charge and liners (10 %
#: modal damping; the demo's). ``light``: a bare steel shell, lightly damped (2 % above
#: 160 Hz; the decay-rate floor of 20 1/s puts 2.7 % at 118 Hz and 8 % at 38 Hz), struck
#: with a harder tip (:data:`EXAMPLE_TIPS`) for a band to about 3 kHz: its responses at
#: neighbouring angles differ most, the hard case of the bank between hammer positions.
EXAMPLE_SHELLS = {
    "damped": ShellModel(),
    "light": ShellModel(damping_ratio=0.02, min_decay_rate_1_s=20.0),
}
#: the hammer tip of each example shell's test
EXAMPLE_TIPS = {"damped": "soft", "light": "medium"}


# ------------------------------------------------------------------------- the hammer
#: hammer tips: (contact duration in s, typical peak force in N). A rubber tip on steel
#: rings for about a millisecond (flat force spectrum to ~1 kHz, first null at 1.5 / T);
#: a steel tip for ~0.15 ms (to ~8 kHz).
TIPS = {"soft": (1.0e-3, 400.0), "medium": (0.35e-3, 800.0), "hard": (0.15e-3, 1500.0)}


def half_sine_pulse(
    n_samples: int, sample_rate_hz: float, *, start_s: float, duration_s: float, peak_n: float
) -> np.ndarray:
    """A half-sine force pulse ``peak * sin(pi (t - start) / T)`` for ``start <= t <= start + T``.

    Its spectrum is flat at low frequency, 20 dB down at about 1.3 / T and has its first
    null at 1.5 / T; the impulse is ``2 peak T / pi`` (N s).

    Returns
    -------
    ndarray, (n_samples,)
        Force in N at ``t = k / fs``.
    """
    t = np.arange(int(n_samples)) / float(sample_rate_hz) - start_s
    inside = (t >= 0) & (t <= duration_s)
    return np.where(inside, peak_n * np.sin(np.pi * np.clip(t, 0, duration_s) / duration_s), 0.0)


def _indices(v, n: int, name: str) -> np.ndarray:
    idx = np.atleast_1d(np.asarray(v, dtype=np.int64)) if v is not None else np.zeros(0, int)
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise ParameterError(f"{name}={idx.tolist()}: hit indices must be in [0, {n})")
    return idx


def convolve_response(force_n: np.ndarray, h: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """``p[k] = sum_n f[n] (1 / fs) h[k - n]``, truncated to the force's length (rows pairwise).

    Parameters
    ----------
    force_n : ndarray, (n_hits, n_samples)
    h : ndarray, (n_hits, n_taps) or (n_taps,)
        Pa per N s.
    """
    f = np.atleast_2d(force_n)
    n = f.shape[1]
    n_fft = scipy.fft.next_fast_len(n + h.shape[-1] - 1, real=True)
    p = scipy.fft.irfft(scipy.fft.rfft(f, n_fft) * scipy.fft.rfft(h, n_fft), n_fft)[..., :n]
    return p / float(sample_rate_hz)


def simulate_hammer_test(
    model: ShellModel,
    phi_deg: Sequence[float] | np.ndarray,
    hits_per_angle: int,
    *,
    sample_rate_hz: float = 25600.0,
    duration_s: float = 0.5,
    tip: str = "soft",
    snr_db: float = 40.0,
    force_snr_db: float = 60.0,
    double_hit: Sequence[int] = (),
    clipped: Sequence[int] = (),
    dc_offset: Sequence[int] = (),
    pretrigger_s: float = 0.02,
    rng: np.random.Generator,
) -> HammerData:
    """Impact-hammer test of the model shell: ``hits_per_angle`` hits at each angle.

    Each hit is a half-sine of the tip's duration (jittered by +-10 %) and peak force
    (+-30 %), starting ``pretrigger_s`` (+ up to 2 ms) into the record; the pressure is the
    force convolved with the true response plus white noise.

    Parameters
    ----------
    model : ShellModel
    phi_deg : sequence of float, (n_angles,)
        Relative angles (deg) in [0, 360).
    hits_per_angle : int
    sample_rate_hz, duration_s : float
        Record sample rate (Hz) and length (s): 25.6 kHz and 0.5 s = 12800 samples.
    tip : {"soft", "medium", "hard"}
        See :data:`TIPS`.
    snr_db : float
        Pressure SNR: mean power of the clean pressure over the records / noise power.
    force_snr_db : float
        Force SNR: mean peak force / noise standard deviation (dB).
    double_hit, clipped, dc_offset : sequence of int
        Rows (hit indices, angle-major) that get a second pulse 3-8 ms after the first
        (30-60 % of its peak), a force clipped flat at 60 % of its peak (the pressure is
        that of the true force), or a DC offset on both channels.
    pretrigger_s : float
        Record time before the pulse (s).
    rng : numpy.random.Generator
        Source of the jitter and the noise.

    Returns
    -------
    HammerData
        Rows angle-major; ``attrs`` records the settings and the corrupted rows.
    """
    if tip not in TIPS:
        raise ParameterError(f"tip={tip!r} must be one of {sorted(TIPS)}")
    phi_u = np.atleast_1d(np.asarray(phi_deg, dtype=np.float64))
    if np.any((phi_u < 0) | (phi_u >= 360)) or not np.all(np.isfinite(phi_u)):
        raise ParameterError(f"phi_deg={phi_u.tolist()} must lie in [0, 360)")
    k = int(hits_per_angle)
    if k < 1:
        raise ParameterError(f"hits_per_angle={hits_per_angle} must be >= 1")
    fs = float(sample_rate_hz)
    n = int(round(duration_s * fs))
    if n < 64 or pretrigger_s < 0 or pretrigger_s + 0.01 > duration_s:
        raise ParameterError(
            f"duration_s={duration_s} with pretrigger_s={pretrigger_s}: "
            "need at least 10 ms of record after the pre-trigger"
        )
    phi = np.repeat(phi_u, k)
    n_hits = phi.size
    t_dur, peak = TIPS[tip]
    durations = t_dur * rng.uniform(0.9, 1.1, n_hits)
    peaks = peak * rng.uniform(0.7, 1.3, n_hits)
    starts = pretrigger_s + rng.uniform(0, 2e-3, n_hits)
    force = np.stack(
        [
            half_sine_pulse(n, fs, start_s=s, duration_s=d, peak_n=p)
            for s, d, p in zip(starts, durations, peaks, strict=True)
        ]
    )
    for i in _indices(double_hit, n_hits, "double_hit"):
        force[i] += half_sine_pulse(
            n,
            fs,
            start_s=starts[i] + rng.uniform(3e-3, 8e-3),
            duration_s=durations[i],
            peak_n=peaks[i] * rng.uniform(0.3, 0.6),
        )
    h_u = model.impulse_response(phi_u, fs, n)
    pressure = convolve_response(force, np.repeat(h_u, k, axis=0), fs)
    sigma_p = math.sqrt(float(np.mean(pressure**2))) * 10 ** (-snr_db / 20)
    sigma_f = float(np.mean(peaks)) * 10 ** (-force_snr_db / 20)
    pressure = pressure + rng.normal(0.0, sigma_p, pressure.shape)
    force = force + rng.normal(0.0, sigma_f, force.shape)
    for i in _indices(clipped, n_hits, "clipped"):
        force[i] = np.minimum(force[i], 0.6 * peaks[i])
    for i in _indices(dc_offset, n_hits, "dc_offset"):
        force[i] += peaks[i] * rng.uniform(0.02, 0.05)
        pressure[i] += np.max(np.abs(pressure[i])) * rng.uniform(0.05, 0.1)
    attrs = {
        "generator": "millacoustic.lab.shellmodel.simulate_hammer_test",
        "tip": tip,
        "snr_db": float(snr_db),
        "force_snr_db": float(force_snr_db),
        "pressure_noise_pa": sigma_p,
        "force_noise_n": sigma_f,
        "double_hit_rows": _indices(double_hit, n_hits, "double_hit"),
        "clipped_rows": _indices(clipped, n_hits, "clipped"),
        "dc_offset_rows": _indices(dc_offset, n_hits, "dc_offset"),
    }
    return HammerData(force, pressure, phi, fs, "", attrs)


#: hit positions of the example hammer test: the paper's grid, 24 positions every 15
#: degrees round the whole circle (fit-tf tests the mirror symmetry on the pairs and pools
#: them; its modal model gives the response between the positions, docs/fit_tf.md).
EXAMPLE_PHI_DEG = np.arange(0.0, 360.0, 15.0)


def write_example_hammer(
    path: str | Path, *, seed: int = 0, force: bool = False, shell: str = "damped"
) -> Path:
    """Write the repository's example hammer test (``data/hammer.h5``) deterministically.

    ``shell``: one of :data:`EXAMPLE_SHELLS` (``"light"`` is struck with its own tip,
    :data:`EXAMPLE_TIPS`; the defects below are the same).

    24 positions at phi = 0, 15, ..., 345 deg (:data:`EXAMPLE_PHI_DEG`, the paper's grid),
    5 hits each, 0.5 s at 25.6 kHz, soft tip, 40 dB pressure SNR, 60 dB force SNR; one
    double hit (phi = 45 deg), one clipped hit (phi = 120 deg) and one DC offset
    (phi = 270 deg). Samples are stored with HDF5's scale-offset filter (to 1/20 of the
    noise) and deflate: about 3.5 MB.

    Returns
    -------
    pathlib.Path
    """
    rng = np.random.default_rng(seed)
    phi = EXAMPLE_PHI_DEG
    k = 5
    if shell not in EXAMPLE_SHELLS:
        raise ValueError(f"shell={shell!r}; expected one of {sorted(EXAMPLE_SHELLS)}")
    data = simulate_hammer_test(
        EXAMPLE_SHELLS[shell],
        phi,
        k,
        tip=EXAMPLE_TIPS[shell],
        snr_db=40.0,
        double_hit=[3 * k + 2],
        clipped=[8 * k + 1],
        dc_offset=[18 * k + 3],
        rng=rng,
    )
    nf = data.attrs["force_noise_n"]
    npa = data.attrs["pressure_noise_pa"]
    storage = {
        "force_n": {
            "scaleoffset": max(0, math.ceil(-math.log10(nf / 20))),
            "compression": "gzip",
            "shuffle": True,
            "chunks": (1, 2048),
        },
        "pressure_pa": {
            "scaleoffset": max(0, math.ceil(-math.log10(npa / 20))),
            "compression": "gzip",
            "shuffle": True,
            "chunks": (1, 2048),
        },
    }
    attrs = {**data.attrs, "seed": int(seed)}
    write_hammer(
        path,
        data.force_n,
        data.pressure_pa,
        data.phi_deg,
        data.sample_rate_hz,
        force=force,
        attrs=attrs,
        storage=storage,
    )
    return Path(path)


if __name__ == "__main__":  # python -m millacoustic.lab.shellmodel data/hammer.h5 [--force]
    import sys

    args = [a for a in sys.argv[1:] if a != "--force"]
    if len(args) != 1:
        raise SystemExit("usage: python -m millacoustic.lab.shellmodel OUTPUT.h5 [--force]")
    sys.stdout.write(f"{write_example_hammer(args[0], force='--force' in sys.argv[1:])}\n")
