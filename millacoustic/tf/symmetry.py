"""Does the hammer test support the mirror symmetry ``G(phi) = G(360 - phi)``?

Where both angles of a mirrored pair were measured, their estimates differ by the
measurement noise if the shell is symmetric. The test compares the in-band difference
``sum |H(phi) - H(360 - phi)|^2`` over all pairs with what the hit-to-hit scatter alone
gives, ``sum (var H(phi) + var H(360 - phi))`` (the noise model of
:mod:`millacoustic.tf.deconv`): a ratio about 1 is symmetric within the noise. The symmetry
is accepted when the ratio is at most :data:`MAX_RATIO`, or when the relative asymmetry
is at most :data:`MAX_RELATIVE` (a real shell is never exactly symmetric; below that,
pooling the mirrored hits gains more than it costs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bank import ANGLE_TOL_DEG, mirror_deg

#: the asymmetry may be this many times the scatter's expectation (in power)
MAX_RATIO = 4.0
#: or this small relative to the responses (RMS in band)
MAX_RELATIVE = 0.03


@dataclass(frozen=True)
class SymmetryTest:
    """The outcome of :func:`symmetry_test`.

    Attributes
    ----------
    n_pairs : int
        Mirrored pairs measured on both sides (0: the symmetry cannot be tested).
    ratio : float
        Asymmetry power over what the scatter gives (NaN without pairs).
    relative : float
        ``||H(phi) - H(360 - phi)|| / ||mean||`` in band over all pairs (NaN without pairs).
    supported : bool
        The data support the symmetry (True without pairs: nothing speaks against it).
    """

    n_pairs: int
    ratio: float
    relative: float
    supported: bool

    def describe(self) -> str:
        if self.n_pairs == 0:
            return "no mirrored pair measured: the symmetry cannot be tested"
        verdict = "agree" if self.supported else "differ"
        return (
            f"{self.n_pairs} mirrored pairs {verdict}: asymmetry {100 * self.relative:.2g} % "
            f"= {self.ratio:.3g} x the hit-to-hit scatter"
        )


def mirror_pairs(measured: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs ``i < j`` of measured angles that are each other's mirror (not self)."""
    out = []
    mir = mirror_deg(measured)
    for i in range(measured.size):
        for j in range(i + 1, measured.size):
            if abs(mir[i] - measured[j]) < ANGLE_TOL_DEG:
                out.append((i, j))
    return out


def symmetry_test(
    measured: np.ndarray,
    H: np.ndarray,
    var_H: np.ndarray,
    band_mask: np.ndarray,
) -> SymmetryTest:
    """Test ``G(phi) = G(360 - phi)`` on the mirrored pairs of a hammer test.

    Parameters
    ----------
    measured : ndarray, (n_measured,)
        Distinct measured angles (deg).
    H : ndarray, (n_measured, n_freq) complex
        Estimated frequency responses per measured angle.
    var_H : ndarray, (n_measured, n_freq)
        Their noise variance per bin.
    band_mask : ndarray of bool, (n_freq,)
    """
    pairs = mirror_pairs(np.asarray(measured, np.float64))
    if not pairs:
        return SymmetryTest(0, float("nan"), float("nan"), True)
    i = np.array([p[0] for p in pairs])
    j = np.array([p[1] for p in pairs])
    d = H[i][:, band_mask] - H[j][:, band_mask]
    num = float(np.sum(np.abs(d) ** 2))
    den = float(np.sum(var_H[i][:, band_mask] + var_H[j][:, band_mask]))
    ref = float(np.sum(np.abs(0.5 * (H[i][:, band_mask] + H[j][:, band_mask])) ** 2))
    ratio = num / max(den, 1e-300)
    rel = float(np.sqrt(num / max(ref, 1e-300)))
    return SymmetryTest(len(pairs), ratio, rel, bool(ratio <= MAX_RATIO or rel <= MAX_RELATIVE))
