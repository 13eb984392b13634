"""Rational fit of frequency responses with common poles (vector fitting).

The responses ``F_r(s)``, ``s = i omega``, of one circumferential order class are fitted
by a sum of complex-conjugate pole pairs shared by all of them and a constant::

    F_r(s) ~ sum_k [ c_rk / (s - a_k) + conj(c_rk) / (s - conj(a_k)) ] + d_r

by the pole relocation of Gustavsen and Semlyen (IEEE Trans. Power Delivery 14 (1999)
1052-1061): with the poles fixed, ``sigma(s) F(s)`` and ``sigma(s)`` (a rational function
on the same poles, tending to 1) are fitted by linear least squares; the zeros of
``sigma`` are the new poles. Unstable poles are reflected into the left half-plane. With
the poles converged, the residues follow from one more linear least-squares solve. Frequencies
are scaled by ``omega_ref`` inside, so the normal equations stay well conditioned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RationalFit:
    """Poles (rad/s, upper half-plane), residues ``(n_resp, n_poles)`` and constants."""

    poles: np.ndarray  #: (n_poles,) complex, Im > 0, Re < 0
    residues: np.ndarray  #: (n_resp, n_poles) complex
    const: np.ndarray  #: (n_resp,) real

    def terms(self, s: np.ndarray) -> np.ndarray:
        """Each pole pair's term at ``s``: (n_resp, n_poles, n_s) complex."""
        s = np.asarray(s)[None, None, :]
        a = self.poles[None, :, None]
        c = self.residues[:, :, None]
        return c / (s - a) + np.conj(c) / (s - np.conj(a))

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """The fitted responses at ``s``: (n_resp, n_s)."""
        return self.terms(s).sum(axis=1) + self.const[:, None]


def _basis(s: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Real-coefficient basis of the pole pairs: (n_s, 2 n_poles) complex."""
    d1 = 1.0 / (s[:, None] - poles[None, :])
    d2 = 1.0 / (s[:, None] - np.conj(poles)[None, :])
    out = np.empty((s.size, 2 * poles.size), complex)
    out[:, 0::2] = d1 + d2
    out[:, 1::2] = 1j * (d1 - d2)
    return out


def _lstsq_real(A: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Real least squares of the complex system ``w A x = w b`` (rows stacked re, im).

    ``b`` may hold several right-hand sides as columns, ``(n_s, n_rhs)``: one factorisation
    serves them all (``x`` is then ``(n_cols, n_rhs)``).
    """
    bw = b * (w[:, None] if b.ndim == 2 else w)
    Aw = A * w[:, None]
    M = np.concatenate([Aw.real, Aw.imag])
    v = np.concatenate([bw.real, bw.imag])
    scale = np.maximum(np.sqrt(np.einsum("ij,ij->j", M, M)), 1e-300)
    Ms = M / scale
    # normal equations of the column-scaled system, with a ridge far below its conditioning.
    # BLAS products: 5-10 x faster than einsum on one thread, and fit_bank runs with one
    # BLAS thread (on these small systems a second thread only waits, spinning)
    G = Ms.T @ Ms
    G[np.diag_indices_from(G)] += 1e-12
    x = np.linalg.solve(G, Ms.T @ v)
    return x / (scale[:, None] if x.ndim == 2 else scale)


def vector_fit(
    s: np.ndarray,
    F: np.ndarray,
    n_poles: int,
    *,
    weight: np.ndarray | None = None,
    n_iter: int = 8,
    init_damping: float = 0.05,
    init_poles: np.ndarray | None = None,
) -> RationalFit:
    """Fit ``n_poles`` common pole pairs to the responses ``F`` (vector fitting).

    Parameters
    ----------
    s : ndarray, (n_s,) complex
        ``i omega`` (rad/s) of the fitted bins.
    F : ndarray, (n_resp, n_s) complex
        The responses.
    n_poles : int
        Number of complex-conjugate pole pairs.
    weight : ndarray, (n_s,), optional
        Least-squares weight per bin (default 1).
    n_iter : int
        Pole relocations.
    init_damping : float
        Damping ratio of the starting poles, spread evenly over the fitted frequencies.
    init_poles : ndarray of complex, (n_poles,), optional
        Starting poles (rad/s, upper half-plane) instead of the even spread: e.g. the
        frequencies a dispersion law predicts, so that a sharp mode among few bins is not
        left to the noise elsewhere in the band.

    Returns
    -------
    RationalFit
        Poles in rad/s.
    """
    F = np.atleast_2d(F)
    w_ref = float(np.max(np.abs(s)))
    z = np.asarray(s) / w_ref
    w = np.ones(z.size) if weight is None else np.asarray(weight, float)
    if init_poles is None:
        beta = np.linspace(np.abs(z).min(), np.abs(z).max(), n_poles + 2)[1:-1]
        poles = -init_damping * beta + 1j * beta
    else:
        poles = np.sort_complex(np.asarray(init_poles, complex)) / w_ref
        if poles.size != n_poles:
            raise ValueError(f"init_poles holds {poles.size} poles, n_poles={n_poles}")
    n_r = F.shape[0]
    m = 2 * n_poles
    for _ in range(n_iter):
        B = _basis(z, poles)
        # unknowns: per response [c_r (m), d_r], then the common sigma residues (m)
        cols = n_r * (m + 1) + m
        A = np.zeros((n_r * z.size, cols), complex)
        b = np.zeros(n_r * z.size, complex)
        for r in range(n_r):
            rows = slice(r * z.size, (r + 1) * z.size)
            A[rows, r * (m + 1) : r * (m + 1) + m] = B
            A[rows, r * (m + 1) + m] = 1.0
            A[rows, n_r * (m + 1) :] = -F[r][:, None] * B
            b[rows] = F[r]
        x = _lstsq_real(A, b, np.tile(w, n_r))
        ct = x[n_r * (m + 1) :]
        # zeros of sigma: eigenvalues of A_p - b c~^T in the real block form
        H = np.zeros((m, m))
        for k, p in enumerate(poles):
            i = 2 * k
            H[i : i + 2, i : i + 2] = [[p.real, p.imag], [-p.imag, p.real]]
        bvec = np.zeros(m)
        bvec[0::2] = 2.0
        H -= np.outer(bvec, ct)
        ev = np.linalg.eigvals(H)
        ev = np.where(ev.real > 0, -ev.real + 1j * ev.imag, ev)
        ev = ev[ev.imag > 0]
        if ev.size < n_poles:  # real pole pairs: keep them as lightly complex ones
            extra = np.sort(np.abs(np.linalg.eigvals(H).real))[: n_poles - ev.size]
            ev = np.concatenate([ev, -extra + 1j * 1e-3 * np.maximum(extra, 1e-6)])
        ev = ev[np.argsort(ev.imag)]
        poles = ev[:n_poles]
    return fit_residues(s, F, poles * w_ref, weight=w)


def fit_residues(
    s: np.ndarray, F: np.ndarray, poles: np.ndarray, *, weight: np.ndarray | None = None
) -> RationalFit:
    """Residues and constants of ``F`` on fixed ``poles`` (rad/s): linear least squares."""
    F = np.atleast_2d(F)
    w_ref = float(np.max(np.abs(s)))
    z = np.asarray(s) / w_ref
    p = np.asarray(poles) / w_ref
    w = np.ones(z.size) if weight is None else np.asarray(weight, float)
    m = 2 * p.size
    A = np.concatenate([_basis(z, p), np.ones((z.size, 1))], axis=1)
    x = _lstsq_real(A, F.T, w)  # (m + 1, n_resp): all responses in one solve
    res = (x[0:m:2] + 1j * x[1:m:2]).T
    const = x[m].copy()
    return RationalFit(p * w_ref, res * w_ref, const)
