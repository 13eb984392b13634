"""A family of synthetic thin-ring shells with known truth, for the bank between hammer
positions (issue 24): tests and ``benchmarks/bench_bank_family.py`` import it.

Each member is a :class:`ModalShell`, a plain list of modes (order, frequency, damping,
amplitude, shape axis), so that a test can build a shell that breaks an assumption of
the modal fit: damping rising, flat or falling with frequency; modal amplitudes rising,
flat or falling with the order; split doublets (``cos n(phi - a)`` and ``sin n(phi -
a)`` a few per cent apart); a breathing mode inside the band. The flexural frequencies
follow the thin-ring law ``f_n = k n (n^2 - 1) / sqrt(n^2 + 1)`` (orders 2-40), with
``k`` chosen so that order 13 lies at 536 Hz (the issue's shell; order 21 at 1.41 kHz,
order 24 at 1.84 kHz).

The response is the one of :class:`millacoustic.lab.shellmodel.ShellModel` (velocity of a
unit radial impulse, times an amplitude in Pa per N s, band-limited by a causal 8th-order
Butterworth at 4 x the sample rate), so :func:`millacoustic.lab.shellmodel.simulate_hammer_test`
takes a ``ModalShell`` as it takes a ``ShellModel``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from millacoustic.lab.shellmodel import simulate_hammer_test

#: ring-law coefficient (Hz): order 13 at 536 Hz
RING_K_HZ = 536.0 / (13 * 168 / np.sqrt(170))
#: the grids of the benchmark (deg)
GRIDS_DEG = (30.0, 15.0, 10.0, 5.0)


def ring_hz(n, k_hz: float = RING_K_HZ) -> np.ndarray:
    """Thin-ring flexural frequency of order ``n`` (Hz)."""
    n = np.asarray(n, np.float64)
    return k_hz * n * (n * n - 1) / np.sqrt(n * n + 1)


@dataclass(frozen=True)
class ModalShell:
    """A shell as a list of modes; ``impulse_response`` as :class:`ShellModel`'s.

    Attributes
    ----------
    order : ndarray of int, (n_modes,)
    f_hz, zeta : ndarray, (n_modes,)
        Undamped frequency (Hz), damping ratio.
    amp : ndarray, (n_modes,)
        Pa per N s per (m/s per N s): the mode's velocity response times this.
    kind : ndarray of int, (n_modes,)
        0: ``cos n(phi - a) cos(n a)``; 1: ``-sin n(phi - a) sin(n a)`` (the second mode
        of a split pair about the axis ``a``, with the microphone at 0).
    axis_deg : ndarray, (n_modes,)
        ``a`` (0 for an unsplit mode: ``cos n phi``).
    name : str
    min_decay_rate_1_s : float
        Floor of the modal decay rate (1/s), as :class:`ShellModel`'s: the supports damp
        the lowest modes more than their damping ratio says (20 1/s: 60 dB in 0.35 s, so
        that the responses die out within the 0.5 s records).
    lowpass_hz : float
        The microphone chain's band limit (Hz), as the example shells'. With the hard tip
        the band reaches about 9 kHz and holds all 40 orders: 3.3 times the 15 deg grid's
        Nyquist order 12. (A 2 kHz limit, to keep the band to twice that order, puts the
        8th-order filter's own resonant poles among the modes: worse, not easier.)
    """

    order: np.ndarray
    f_hz: np.ndarray
    zeta: np.ndarray
    amp: np.ndarray
    kind: np.ndarray
    axis_deg: np.ndarray
    name: str = ""
    lowpass_hz: float = 7000.0
    oversample: int = 4
    min_decay_rate_1_s: float = 20.0

    @property
    def zeta_eff(self) -> np.ndarray:
        """Each mode's damping ratio with the decay-rate floor."""
        w = 2 * np.pi * self.f_hz
        return np.minimum(np.maximum(self.zeta * w, self.min_decay_rate_1_s), 0.99 * w) / w

    @property
    def symmetric(self) -> bool:
        """``G(phi) = G(360 - phi)``: no split pair off the microphone's axis."""
        return bool(np.all(np.mod(self.axis_deg * self.order, 180.0) == 0.0))

    def shapes(self, phi_deg) -> np.ndarray:
        """Each mode's shape at the relative angles: (n_phi, n_modes)."""
        ph = np.deg2rad(np.atleast_1d(np.asarray(phi_deg, np.float64)))[:, None]
        n = self.order[None, :].astype(np.float64)
        a = np.deg2rad(self.axis_deg)[None, :] * n
        cos_s = np.cos(n * ph - a) * np.cos(a)
        sin_s = -np.sin(n * ph - a) * np.sin(a)
        return np.where(self.kind[None, :] == 1, sin_s, cos_s)

    def impulse_response(self, phi_deg, sample_rate_hz: float, n_taps: int) -> np.ndarray:
        """The true ``h(phi, t)`` (Pa per N s), (n_phi, n_taps), at any exact angles."""
        fs = float(sample_rate_hz)
        r = int(self.oversample)
        t = np.arange(int(n_taps) * r) / (fs * r)
        w = 2 * np.pi * self.f_hz
        sig = np.minimum(np.maximum(self.zeta * w, self.min_decay_rate_1_s), 0.99 * w)
        wd = np.sqrt(w**2 - sig**2)
        env = np.exp(-np.outer(sig, t))
        vel = env * (np.cos(np.outer(wd, t)) - (sig / wd)[:, None] * np.sin(np.outer(wd, t)))
        h = (self.shapes(phi_deg) * self.amp[None, :]) @ vel
        sos = scipy.signal.butter(8, min(self.lowpass_hz, 0.3 * fs), fs=fs * r, output="sos")
        h = scipy.signal.sosfilt(sos, h, axis=-1)
        return np.ascontiguousarray(h[:, ::r])


def _law(x, how: str, p: float) -> np.ndarray:
    x = np.asarray(x, np.float64)
    return {"rising": x**p, "flat": np.ones_like(x), "falling": x ** (-p)}[how]


def thin_ring(
    *,
    damping: str = "flat",
    amplitude: str = "flat",
    orders=range(2, 41),
    k_hz: float = RING_K_HZ,
    split: tuple[float, float] | None = None,
    split_axis_deg: float = 0.0,
    breathing_hz: float | None = None,
    name: str = "",
    seed: int = 0,
    zeta0: float = 0.02,
) -> ModalShell:
    """A thin-ring shell of the family.

    Parameters
    ----------
    damping : {"rising", "flat", "falling"}
        Damping ratio ``2 % (f / 500 Hz)^(+-0.6)``, within 0.4-15 % (flat: 2 %).
    amplitude : {"rising", "flat", "falling"}
        Modal amplitude ``(n / 8)^(+-1.5)``.
    orders : iterable of int
        Flexural orders (>= 2).
    split : (lo, hi), optional
        Split each flexural pair by a relative amount drawn in ``[lo, hi]`` (e.g. 0.005-0.02):
        ``cos n(phi - a)`` at ``f (1 - s / 2)``, ``sin n(phi - a)`` at ``f (1 + s / 2)``.
    split_axis_deg : float
        ``a``; 0 keeps the response symmetric (the ``sin`` modes are not heard).
    breathing_hz : float, optional
        A breathing mode (order 0) at this frequency, 3 % damped, with the amplitude of the
        flexural mode nearest in frequency.
    zeta0 : float
        The damping ratio at 500 Hz (and of the flat law).
    """
    rng = np.random.default_rng(seed)
    n = np.array(list(orders), np.int64)
    f = ring_hz(n, k_hz)
    zeta = np.clip(zeta0 * _law(f / 500.0, damping, 0.6), min(0.004, zeta0), 0.15)
    amp = 400.0 * _law(n / 8.0, amplitude, 1.5)
    kind = np.zeros(n.size, np.int64)
    axis = np.zeros(n.size)
    if split is not None:
        s = rng.uniform(split[0], split[1], n.size)
        n = np.concatenate([n, n])
        f = np.concatenate([f * (1 - s / 2), f * (1 + s / 2)])
        zeta = np.concatenate([zeta, zeta])
        amp = np.concatenate([amp, amp])
        kind = np.concatenate([kind, np.ones_like(kind)])
        axis = np.full(n.size, float(split_axis_deg))
    if breathing_hz is not None:
        a0 = float(amp[np.argmin(np.abs(f - breathing_hz))])
        n = np.append(n, 0)
        f = np.append(f, breathing_hz)
        zeta = np.append(zeta, 0.03)
        amp = np.append(amp, a0)
        kind = np.append(kind, 0)
        axis = np.append(axis, 0.0)
    return ModalShell(n, f, zeta, amp, kind, axis, name=name)


def issue_shell() -> ModalShell:
    """Issue 24's failing case: amplitudes rising with the order, damping falling with
    frequency (radiation and joint damping)."""
    return thin_ring(damping="falling", amplitude="rising", name="issue")


def ambiguous_shell(step_deg: float = 15.0) -> ModalShell:
    """A shell whose 15 deg grid cannot tell two orders apart.

    The ring law's orders 2-24 but 11 and 13 (class 11 of the grid), and one mode of order
    13 at the geometric mean of the law's frequencies of orders 11 and 13 (a mode pulled
    off the law, e.g. by a liner): on the grid it is equally well order 11 (18 % below its
    frequency) or order 13 (18 % above); between the positions ``cos 11 phi`` and
    ``cos 13 phi`` differ. Flat amplitudes and damping (2 %).
    """
    m = int(round(360.0 / step_deg))
    a, b = m // 2 - 1, m // 2 + 1
    base = thin_ring(orders=[n for n in range(2, 2 * m + 1) if n not in (a, b)])
    f_x = float(np.sqrt(ring_hz(a) * ring_hz(b)))
    return ModalShell(
        np.append(base.order, b),
        np.append(base.f_hz, f_x),
        np.append(base.zeta, 0.02),
        np.append(base.amp, 400.0),
        np.append(base.kind, 0),
        np.append(base.axis_deg, 0.0),
        name="ambiguous",
    )


def family() -> dict[str, ModalShell]:
    """The benchmark's members: the 3 x 3 damping and amplitude laws, split doublets
    (0.5-2 %, on and off the microphone's axis), a breathing mode in the band."""
    out = {}
    for d in ("rising", "flat", "falling"):
        for a in ("rising", "flat", "falling"):
            out[f"damping {d}, amplitude {a}"] = thin_ring(damping=d, amplitude=a)
    out["split 0.5-2 %"] = thin_ring(split=(0.005, 0.02), split_axis_deg=0.0, seed=1)
    out["split 0.5-2 %, off axis"] = thin_ring(split=(0.005, 0.02), split_axis_deg=20.0, seed=2)
    out["breathing 1.1 kHz"] = thin_ring(breathing_hz=1100.0)
    return {k: ModalShell(**{**v.__dict__, "name": k}) for k, v in out.items()}


def grid(step_deg: float, *, half: bool = False) -> np.ndarray:
    """Hammer positions every ``step_deg`` round the circle (or 0-180 deg)."""
    top = 180.0 + 1e-9 if half else 360.0 - 1e-9
    return np.arange(0.0, top, step_deg)


def hammer_test(
    shell,
    step_deg: float,
    *,
    off_grid_deg=(),
    hits: int = 5,
    tip: str = "hard",
    snr_db: float = 40.0,
    rng: np.random.Generator,
):
    """A hammer test on the grid (round the whole circle) plus hits at ``off_grid_deg``.

    Returns :class:`~millacoustic.schema.HammerData` (rows angle-major).
    """
    phi = np.concatenate([grid(step_deg), np.asarray(off_grid_deg, np.float64)])
    return simulate_hammer_test(shell, phi, hits, tip=tip, snr_db=snr_db, rng=rng)


def between_angles(step_deg: float) -> np.ndarray:
    """The angles 1/4, 1/2 and 3/4 of a step past each grid position (deg). Halfway alone is
    blind to some alias errors: there ``cos (M - c) phi = cos (M + c) phi`` (both ``-cos c
    phi``), so orders ``M - c`` and ``M + c`` cannot be told apart at the midpoints either."""
    return (grid(step_deg)[:, None] + step_deg * np.array([0.25, 0.5, 0.75])[None, :]).ravel()


def midpoints(step_deg: float) -> np.ndarray:
    """The angles halfway between the grid's positions (deg)."""
    return grid(step_deg) + step_deg / 2
