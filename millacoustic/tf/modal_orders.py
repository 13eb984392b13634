"""The order responses of a modal fit for a given order assignment, and the choice
between assignments by off-grid hits (:mod:`.modal_fit` step 4; issue 24).

:func:`build_orders` turns ``{(class, pole index): order}`` into a :class:`.ModalFit`:
each order's response is the sum of its poles' terms plus its share of what they leave
over, in proportion to the terms' power, so that the model returns the bank at every
bank angle whatever the assignment. :func:`decide_by_off_grid` tries each pole in doubt
at its other order and keeps what predicts the off-grid responses best.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.fft

from .modal_base import OFF_GRID_GAIN, ModalFit, _aliases


@dataclass(frozen=True)
class ClassOrders:
    """One class's share of the model for one assignment of its poles.

    Attributes
    ----------
    spectra : dict of (int, int) to ndarray, (n_freq,) complex
        Each (order, kind)'s response on the full rfft grid.
    ir : dict of (int, int) to ndarray, (n_taps,)
        The same as impulse responses (the model's ``order_ir`` rows).
    poles : list of (float, float, int, int)
        (Hz, damping ratio, order, class) of each pole given an order.
    """

    spectra: dict
    ir: dict
    poles: list


@dataclass
class OrderContext:
    """What the order responses are built from (one fit, any assignment).

    A class's order responses depend only on the orders of its own poles (orders of
    different classes never coincide), so :meth:`class_orders` keeps each class's for
    each assignment of its poles that was asked: the assignments tried after the fit (each
    pole in doubt at its other order, the off-grid trials) rebuild only the class that
    changed.
    """

    fits: dict
    groups: dict
    cls_k: np.ndarray
    Bf: np.ndarray
    freq: np.ndarray
    rot: np.ndarray
    m: int
    n_max: int
    n_taps: int
    n_fft: int
    #: each class's pole terms on the full rfft grid, delayed back (filled on first use)
    _terms: dict = field(default_factory=dict, repr=False)
    #: (class, its poles' orders) -> ClassOrders
    _orders: dict = field(default_factory=dict, repr=False)
    #: (class, its poles' orders, band) -> in-band spectra of the truncated order responses
    _band: dict = field(default_factory=dict, repr=False)

    def class_terms(self, c: int) -> np.ndarray:
        """Class ``c``'s pole terms times the delay: (n_resp, n_poles, n_freq) complex.

        The same for every assignment, so computed once per class.
        """
        if c not in self._terms:
            self._terms[c] = self.fits[c].terms(2j * np.pi * self.freq) * self.rot[None, None, :]
        return self._terms[c]

    def _key(self, c: int, assign: dict) -> tuple:
        return (c, tuple(assign.get((c, k)) for k in range(self.fits[c].poles.size)))

    def class_orders(self, c: int, assign: dict) -> ClassOrders:
        """Class ``c``'s order responses under ``assign`` (``{(class, pole index): order}``).

        Each order's response is the sum of its poles' terms plus its share of what they
        leave over (the class's response less those terms), in proportion to the terms'
        power at each frequency.
        """
        key = self._key(c, assign)
        if key in self._orders:
            return self._orders[key]
        fit = self.fits[c]
        T = self.class_terms(c)  # (n_resp, n_poles, n_f)
        terms: dict[tuple[int, int], np.ndarray] = {}
        poles = []
        for r, i in enumerate(self.groups[c]):
            kind = int(self.cls_k[i])
            cands = _aliases(c, kind, self.m, self.n_max)
            signs = {n: sg for n, sg in cands}
            signs.setdefault(c, 1.0)
            acc: dict[tuple[int, int], np.ndarray] = {}
            for k, pole in enumerate(fit.poles):
                if (c, k) not in assign:
                    continue  # not a mode: left to the remainder (as the constant)
                n = assign[(c, k)]
                if n not in signs:  # an order the sin kind cannot hold (0): the class's own
                    n = c
                okey = (n, kind)
                acc[okey] = acc.get(okey, 0.0) + signs[n] * T[r, k]
                if r == 0:
                    poles.append((pole.imag / (2 * np.pi), -pole.real / abs(pole), n, c))
            if not acc:
                acc[(c, kind)] = np.zeros(self.freq.size, complex)
            # the sign of each order's share: shape_n = sign shape_c on the grid
            total = sum(signs[k[0]] * v for k, v in acc.items())
            resid = self.Bf[i] - total
            power = {k: np.abs(v) ** 2 for k, v in acc.items()}
            p_sum = sum(power.values()) + 1e-300
            if len(acc) == 1 or not np.any(p_sum > 1e-300):
                power = {k: np.ones(self.freq.size) for k in acc}
                p_sum = float(len(acc))
            for okey, v in acc.items():
                terms[okey] = v + signs[okey[0]] * resid * power[okey] / p_sum
        keys = sorted(terms)
        g = scipy.fft.irfft(np.stack([terms[k] for k in keys]), self.n_fft, axis=1)
        ir = {k: g[j, : self.n_taps] for j, k in enumerate(keys)}
        out = ClassOrders(terms, ir, poles)
        self._orders[key] = out
        return out

    def band_response(self, assign: dict, phi_deg, band_hz, fs: float) -> np.ndarray:
        """The model's frequency response at ``phi_deg`` in the band: (n_phi, n_bins).

        The spectrum, zero-padded to ``n_taps``, of :func:`build_orders`'s ``response``,
        from each order's in-band spectrum (kept per class and assignment; by linearity
        the same to rounding), so that comparing assignments between the positions costs
        no FFT of the responses at the angles.
        """
        from .modal_base import shapes
        from .quality import band_mask

        band = (float(band_hz[0]), float(band_hz[1]))
        mask = band_mask(np.fft.rfftfreq(self.n_taps, 1 / fs), band)
        rows, order, kind = [], [], []
        for c in self.groups:
            key = (*self._key(c, assign), band)
            if key not in self._band:
                part = self.class_orders(c, assign)
                ks = sorted(part.ir)
                X = scipy.fft.rfft(np.stack([part.ir[k] for k in ks]), self.n_taps, axis=1)
                self._band[key] = (ks, X[:, mask])
            ks, X = self._band[key]
            rows.append(X)
            order += [k[0] for k in ks]
            kind += [k[1] for k in ks]
        return shapes(np.array(order), np.array(kind), phi_deg) @ np.concatenate(rows)


def build_orders(
    ctx: OrderContext, assign: dict, band_hz, tau: float, disp, quality: dict
) -> ModalFit:
    """The order responses of an assignment ``{(class, pole index): order}``."""
    parts = [ctx.class_orders(c, assign) for c in ctx.groups]
    ir = {k: v for part in parts for k, v in part.ir.items()}
    poles = [p for part in parts for p in part.poles]
    keys = sorted(ir)
    return ModalFit(
        order=np.array([k[0] for k in keys], np.int64),
        kind=np.array([k[1] for k in keys], np.uint8),
        order_ir=np.stack([ir[k] for k in keys]),
        pole_hz=np.asarray([p[0] for p in poles]),
        pole_damping=np.asarray([p[1] for p in poles]),
        pole_order=np.asarray([p[2] for p in poles], np.int64),
        pole_class=np.asarray([p[3] for p in poles], np.int64),
        grid_steps=int(ctx.m),
        delay_s=tau,
        dispersion=tuple(disp),
        quality=dict(quality),
    )


def alias_quality(res, rows, m: int) -> dict:
    """How sure the assignment is (see :class:`ModalFit`'s ``quality``)."""
    doubt = [
        {
            "hz": float(rows[j][2]),
            "class": int(rows[j][0]),
            "order": int(res.order[j]) if res.order[j] >= 2 else int(rows[j][0]),
            "alternative": int(n_alt),
            "misfit": own,
            "alternative_misfit": alt,
        }
        for j, n_alt, own, alt in res.doubt
    ]
    return {
        "alias_method": "joint",
        "alias_margin": float(res.margin),
        "alias_law_residual": float(np.expm1(res.sigma)),
        "alias_doubt": doubt,
        "alias_decided_by": "dispersion",
    }


def decide_by_off_grid(ctx, fit, assign, res, rows, off_phi, off_ir, band_hz, fs):
    """Try each pole in doubt at its alternative order; keep what fits the off-grid hits."""
    from .quality import band_error

    def err(f):
        return float(np.sqrt(np.mean(band_error(f.response(off_phi), off_ir, fs, band_hz) ** 2)))

    best = err(fit)
    cur = dict(assign)
    changed = []
    # each pole in doubt alone, then those of one class together (two poles of one class
    # in doubt are often a swap of their orders)
    moves = [[(j, n_alt)] for j, n_alt, _, _ in res.doubt]
    by_class: dict[int, list] = {}
    for j, n_alt, _, _ in res.doubt:
        by_class.setdefault(rows[j][0], []).append((j, n_alt))
    moves += [m for m in by_class.values() if len(m) > 1]
    for move in moves:
        trial = dict(cur)
        for j, n_alt in move:
            trial[(rows[j][0], rows[j][1])] = n_alt
        f2 = build_orders(ctx, trial, band_hz, fit.delay_s, fit.dispersion, fit.quality)
        e2 = err(f2)
        if e2 < best * (1 - OFF_GRID_GAIN):
            cur, best, fit = trial, e2, f2
            changed += [(rows[j][2], n_alt) for j, n_alt in move]
    q = dict(fit.quality)
    q["alias_decided_by"] = "off-grid hits" if changed else "dispersion (off-grid hits agree)"
    q["alias_changed_by_off_grid"] = changed
    q["alias_doubt"] = [
        {**d, "order": cur.get((rows[j][0], rows[j][1]), d["order"])}
        for d, (j, *_) in zip(fit.quality["alias_doubt"], res.doubt, strict=True)
    ]
    q["alias_resolved"] = True
    return ModalFit(**{**fit.__dict__, "quality": q})
