"""The order responses of a modal fit for a given order assignment, and the choice
between assignments by off-grid hits (:mod:`.modal_fit` step 4; issue 24).

:func:`build_orders` turns ``{(class, pole index): order}`` into a :class:`.ModalFit`:
each order's response is the sum of its poles' terms plus its share of what they leave
over, in proportion to the terms' power, so that the model returns the bank at every
bank angle whatever the assignment. :func:`decide_by_off_grid` tries each pole in doubt
at its other order and keeps what predicts the off-grid responses best.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft

from .modal_base import OFF_GRID_GAIN, ModalFit, _aliases


@dataclass
class OrderContext:
    """What the order responses are built from (one fit, any assignment)."""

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


def build_orders(
    ctx: OrderContext, assign: dict, band_hz, tau: float, disp, quality: dict
) -> ModalFit:
    """The order responses of an assignment ``{(class, pole index): order}``."""
    s_all = 2j * np.pi * ctx.freq
    terms: dict[tuple[int, int], np.ndarray] = {}
    p_hz, p_zeta, p_order, p_class = [], [], [], []
    for c, idx in ctx.groups.items():
        fit = ctx.fits[c]
        T = fit.terms(s_all) * ctx.rot[None, None, :]  # (n_resp, n_poles, n_f)
        for r, i in enumerate(idx):
            kind = int(ctx.cls_k[i])
            cands = _aliases(c, kind, ctx.m, ctx.n_max)
            signs = {n: sg for n, sg in cands}
            signs.setdefault(c, 1.0)
            acc: dict[tuple[int, int], np.ndarray] = {}
            for k, pole in enumerate(fit.poles):
                if (c, k) not in assign:
                    continue  # not a mode: left to the remainder (as the constant)
                n = assign[(c, k)]
                if n not in signs:  # an order the sin kind cannot hold (0): the class's own
                    n = c
                key = (n, kind)
                acc[key] = acc.get(key, 0.0) + signs[n] * T[r, k]
                if r == 0:
                    p_hz.append(pole.imag / (2 * np.pi))
                    p_zeta.append(-pole.real / abs(pole))
                    p_order.append(n)
                    p_class.append(c)
            if not acc:
                acc[(c, kind)] = np.zeros(ctx.freq.size, complex)
            # the sign of each order's share: shape_n = sign shape_c on the grid
            total = sum(signs[k[0]] * v for k, v in acc.items())
            resid = ctx.Bf[i] - total
            power = {k: np.abs(v) ** 2 for k, v in acc.items()}
            p_sum = sum(power.values()) + 1e-300
            if len(acc) == 1 or not np.any(p_sum > 1e-300):
                power = {k: np.ones(ctx.freq.size) for k in acc}
                p_sum = float(len(acc))
            for key, v in acc.items():
                terms[key] = v + signs[key[0]] * resid * power[key] / p_sum
    keys = sorted(terms)
    A = np.stack([terms[k] for k in keys])
    g = scipy.fft.irfft(A, ctx.n_fft, axis=1)[:, : ctx.n_taps]
    return ModalFit(
        order=np.array([k[0] for k in keys], np.int64),
        kind=np.array([k[1] for k in keys], np.uint8),
        order_ir=g,
        pole_hz=np.asarray(p_hz),
        pole_damping=np.asarray(p_zeta),
        pole_order=np.asarray(p_order, np.int64),
        pole_class=np.asarray(p_class, np.int64),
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
