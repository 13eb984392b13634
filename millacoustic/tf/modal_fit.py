"""A modal model of the shell from the whole hammer test: the response at any angle.

Why
---
A shell's response is a sum of modes, each with one frequency and one circumferential
shape ``cos n phi`` (and ``sin n phi`` where the shell is not symmetric). Flexural waves
travel round the shell, so the responses at neighbouring hammer positions differ in phase
and no interpolation in angle alone holds between them (docs/fit_tf.md). Identified from
all positions together, the modes give the response at any angle.

How
---
1. **Circumferential orders.** The bank angles must lie on a grid of ``M`` equal steps
   round the circle (the measured angles and, with the symmetry, their mirrors; gaps are
   allowed). The responses are projected (least squares) on the orders the grid resolves,
   ``c = 0 .. M/2`` (``cos c phi``, and ``sin c phi`` without the symmetry): the *order
   classes* ``b_c(t)``. On the grid, the orders ``n = kM +- c`` are indistinguishable
   from ``c`` (aliases): class ``c`` holds the sum of the responses of all of them.
2. **Poles per class.** Each class's frequency response in the band is fitted by a few
   damped pole pairs shared by its cos and sin parts (:func:`.vecfit.vector_fit`), after
   removing a delay common to all angles (the acquisition chain's): the one that makes
   the strong modes' modal constants real (:func:`_common_delay`).
3. **Orders by the dispersion.** Each mode has its own frequency, and the flexural
   frequencies of a shell rise with the order. The strongest mode of each class
   ``c >= 2`` anchors a dispersion law ``log f = alpha + beta log(n (n^2 - 1) / sqrt(n^2 +
   1))`` (the thin ring's shape, ``beta = 1`` for a ring, fitted with outliers dropped);
   every pole is then given the alias of its class whose predicted frequency is nearest;
   orders 0 and 1 (breathing, rigid body) only when no alias is within
   :data:`NON_FLEXURAL_RATIO`. Each class also gets a pole at the predicted frequency of
   each of its orders just above the band (up to :data:`ABOVE_BAND` x its top) that the
   fit did not find, and the residues are fitted again: those modes' tails reach into
   the band. (With ``alias_method="joint"``, :mod:`.aliases`: a class whose law orders in
   the band found no pole, or more of them than its poles, is fitted again from its poles
   and the law's frequencies of the orders it lacks: :func:`_refit_plan`.)
4. **Order responses.** Each order's response is the sum of its poles' terms, plus its
   share of what they leave over (the constants, the overdamped poles, the misfit), in
   proportion to the terms' power at each frequency. The shares add up to the class, so
   the model returns the bank itself at every bank angle; between them, each order is
   evaluated at its own ``cos n phi``. Stored as one impulse response per order and
   kind: ``h(phi, t) = sum_i g_i(t) cos(n_i phi)`` (or ``sin``).

On a regular grid the aliases of an order take the same values at every hammer position,
so no test at the measured angles (not even the leave-one-angle-out error) can tell which
was right: the choice rests on the dispersion. It holds for shells whose modes are
separated in frequency from their aliases (``n`` and ``M - n`` near ``M / 2`` are the
closest; a finer grid widens the gap).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.fft

from .aliases import CAP_RATIO, DOUBLET_RATIO, law_hz, resolve
from .modal_base import (  # noqa: F401  (re-exported: the model's public pieces)
    COS,
    MAX_GRID,
    MIN_GRID_ANGLES,
    MIN_ON_GRID,
    NON_FLEXURAL_RATIO,
    OFF_GRID_GAIN,
    SIN,
    ModalFit,
    _aliases,
    _assign,
    _classes,
    _fit_dispersion,
    _ring_shape,
    _smooth,
    grid_steps,
    mirror_fold,
    shapes,
    split_grid,
)
from .vecfit import fit_residues, vector_fit

log = logging.getLogger("millac")

#: pole pairs per order class
POLES_PER_CLASS = 8
#: ... without the symmetry, where each order holds a split pair (cos and sin modes)
POLES_PER_CLASS_ASYMMETRIC = 12
#: a class whose law predicts more modes in the band than its poles less this spare is
#: fitted again with that many more (at most MAX_POLES_PER_CLASS)
POLE_SPARE = 3
MAX_POLES_PER_CLASS = 24
#: an order of the law lacks its pole when its class's response within this frequency
#: ratio of the law's frequency reaches LACK_LEVEL x the class's in-band peak (a mode
#: there, not the noise's poles above the modes)
LACK_WINDOW = 1.03
LACK_LEVEL = 0.03
#: at most this many band bins per class fit (decimated evenly)
MAX_FIT_BINS = 250
#: candidate common delays (s) of the scan
DELAY_SCAN_S = np.arange(0.0, 0.5001e-3, 0.005e-3)
#: a pole anchors the dispersion when its peak term is at least this fraction of the class
ANCHOR_LEVEL = 0.1
#: ... and its class at least this fraction of the strongest class (in-band peak): a class
#: with no mode in the band holds only noise and the tails of the modes outside it, whose
#: "strongest pole" says nothing of the dispersion (on a 5 deg grid of the example damped
#: shell, classes 19-36 lie at 0.1-1.5 % of the strongest, those with a mode at >= 5.9 %)
ANCHOR_CLASS_LEVEL = 0.02
#: poles more damped than this are not modes (they and the constant are the remainder)
MAX_MODE_DAMPING = 0.5
#: poles are added at the predicted frequencies of the orders up to this x the band's top
ABOVE_BAND = 1.3
#: a law pole (tf/aliases.py) is lightly damped and at least this fraction of its class
LAW_MAX_DAMPING = 0.2
LAW_LEVEL = 0.01
#: a pole in doubt matters when its other order moves the response between positions
#: by at least this (relative L2 in band, RMS over the midpoints)
MIN_SPREAD = 0.01
#: at most this many poles in doubt are tried one by one
MAX_DOUBT_TRIALS = 12


def _common_delay(fits: dict, band_hz) -> float:
    """The delay common to all modes (s), from the phases of their residues.

    A mode's velocity (and on-shell pressure) response ``r / (s - lambda) + c.c.`` has
    ``r`` proportional to ``lambda / (i Im lambda)`` times a real modal constant (its sign
    the shape's); a delay ``tau`` turns it by ``-omega tau``. The delay is the one that
    makes the strong modes' constants real: the minimum over :data:`DELAY_SCAN_S` of
    ``sum_k w_k sin^2(theta_k + omega_k tau)``, ``w_k`` the peak of mode ``k``.
    """
    theta, omega, weight = [], [], []
    for fit in fits.values():
        for k, lam in enumerate(fit.poles):
            f_k, z_k = lam.imag / (2 * np.pi), -lam.real / abs(lam)
            if not (band_hz[0] <= f_k <= band_hz[1] and 0.005 < z_k < 0.3):
                continue
            r = fit.residues[0, k]
            theta.append(np.angle(r * 1j * lam.imag / lam))
            omega.append(lam.imag)
            weight.append(abs(r) / -lam.real)
    if not theta:
        return 0.0
    th, om, w = np.asarray(theta), np.asarray(omega), np.asarray(weight)
    cost = [np.sum(w * np.sin(th + om * t) ** 2) for t in DELAY_SCAN_S]
    return float(DELAY_SCAN_S[int(np.argmin(cost))])


def _refit_plan(
    fits,
    rows,
    res,
    groups,
    *,
    strength,
    top,
    m,
    n_max,
    band_hz,
    f_hi,
    symmetric,
    n_p0,
    level_c,
    freq,
) -> tuple[dict, dict]:
    """Which classes to fit again, with how many poles, started where (see fit_modal).

    A class is fitted again when its law orders in the band (up to ``f_hi``) outnumber its
    poles less :data:`POLE_SPARE`, or when one of them has no pole where the class's
    response (``level_c[c]``, magnitude per response at ``freq``) within
    :data:`LACK_WINDOW` of its law frequency reaches :data:`LACK_LEVEL` x the class's
    in-band peak (a class holding a mode: ``strength`` at least
    :data:`ANCHOR_CLASS_LEVEL` x ``top``). Start: the poles
    it has and one at the law's frequency of each order it lacks (two without the
    symmetry), the class's median law-pole damping; any spare spread evenly over the band.

    Returns
    -------
    need : dict
        Class -> pole pairs of the new fit (at most :data:`MAX_POLES_PER_CLASS`).
    seeds : dict
        Class -> its starting poles (rad/s), ``need[c]`` of them.
    """
    per = 1 if symmetric else 2
    f_top = min(f_hi * 1.05, band_hz[1])
    need, seeds = {}, {}
    for c in groups:
        pred = [
            (n, float(law_hz(n, res.law)))
            for n, _ in _aliases(c, COS, m, n_max)
            if n >= 2 and band_hz[0] <= law_hz(n, res.law) <= f_top
        ]
        n_in = len(pred) * per
        mine = [j for j, r in enumerate(rows) if r[0] == c]
        held = {int(res.order[j]) for j in mine if res.order[j] >= 2}
        # an order lacks its pole where the class's response shows a mode there: above
        # the modes the noise's poles take orders too, and no mode is lacking
        lv = np.max(level_c[c], axis=0)
        df = float(freq[1] - freq[0]) if freq.size > 1 else 0.0
        # the window reaches the nearest bins: at a low mode it is narrower than a bin
        # (order 2 at 8.6 Hz: 8.4-8.9 Hz between bins 1.2 Hz apart, so never "lacking")
        lacks = [
            f
            for n, f in pred
            if n not in held
            and np.max(
                lv[(freq >= f / LACK_WINDOW - df) & (freq <= f * LACK_WINDOW + df)], initial=0.0
            )
            >= LACK_LEVEL * strength[c]
        ]
        if strength[c] < ANCHOR_CLASS_LEVEL * top:
            lacks = []
        n_want = max(n_in + POLE_SPARE, n_p0 if not lacks else 0)
        if n_want <= n_p0 and not lacks:
            continue
        have = fits[c].poles
        zetas = [rows[j][3] for j in mine if rows[j][4]]
        z0 = float(np.median(zetas)) if zetas else 0.02
        add = [(-z0 + 1j * np.sqrt(1 - z0 * z0)) * 2 * np.pi * f for f in lacks for _ in range(per)]
        n_p = min(max(n_want, have.size + len(add)), MAX_POLES_PER_CLASS)
        init = np.concatenate([have, np.asarray(add, complex)])
        if init.size > n_p:  # the law's first, then the poles held, lowest first
            init = np.concatenate([np.asarray(add, complex), have])[:n_p]
        elif init.size < n_p:  # the spare spread over the band
            f_sp = np.linspace(band_hz[0], band_hz[1], n_p - init.size + 2)[1:-1]
            init = np.concatenate([init, (-0.05 + 1j * np.sqrt(1 - 0.0025)) * 2 * np.pi * f_sp])
        need[c], seeds[c] = int(n_p), init
    return need, seeds


def fit_modal(
    ir: np.ndarray,
    phi_deg: np.ndarray,
    sample_rate_hz: float,
    band_hz,
    *,
    symmetric: bool,
    alias_method: str = "joint",
    off_phi: np.ndarray | None = None,
    off_ir: np.ndarray | None = None,
) -> tuple[ModalFit | None, str]:
    """Identify the modal model of a bank (see the module docstring).

    Parameters
    ----------
    ir : ndarray, (n_angles, n_taps)
        The bank's responses (Pa per N s) at ``phi_deg``.
    phi_deg : ndarray, (n_angles,)
        Ascending in [0, 360), on a regular grid (gaps allowed).
    sample_rate_hz : float
    band_hz : (2,)
        The valid band; the poles are fitted inside it.
    symmetric : bool
        Cos shapes only (``G(phi) = G(360 - phi)``).
    alias_method : {"joint", "strongest"}
        The law and the assignment fitted together (:mod:`.aliases`), or the law through
        the strongest pole of each class (the method before issue 24, for comparison).
    off_phi, off_ir : ndarray, (n_off,), (n_off, n_taps), optional
        Responses measured off the grid (not used in the fit): the poles in doubt take the
        alias that predicts them best.

    Returns
    -------
    ModalFit or None
        None when the angles are not on a regular grid.
    str
        Why not, or "".
    """
    ir = np.asarray(ir, np.float64)
    phi = np.asarray(phi_deg, np.float64)
    fs = float(sample_rate_hz)
    m = grid_steps(phi)
    if m is None or phi.size < 3:
        return None, (
            f"the bank angles {phi.tolist()} are not on a regular grid round the circle "
            "(the modal model needs one; gaps are allowed)"
        )
    classes = _classes(m, symmetric)
    distinct = np.unique(np.round(mirror_fold(phi) if symmetric else phi, 6)).size
    if distinct < len(classes) - 1:
        return None, (
            f"the bank's {distinct} distinct angles do not resolve the {len(classes)} "
            f"order classes of a {360 / m:g} deg grid"
            + (
                ""
                if symmetric
                else " round the whole circle (without the symmetry the hits must go all round)"
            )
        )
    cls_c = np.array([c for c, _ in classes])
    cls_k = np.array([k for _, k in classes])
    C = shapes(cls_c, cls_k, phi)
    b = np.einsum("ca,at->ct", np.linalg.pinv(C, rcond=1e-10), ir)  # (n_cls, n_taps)
    n_taps = ir.shape[1]
    n_fft = scipy.fft.next_fast_len(2 * n_taps, real=True)
    freq = np.fft.rfftfreq(n_fft, 1 / fs)
    Bf = scipy.fft.rfft(b, n_fft, axis=1)
    inb = np.flatnonzero((freq >= max(band_hz[0], freq[1])) & (freq <= band_hz[1]))
    if inb.size < 8:
        return None, f"the band {band_hz} holds too few frequency bins for a modal fit"
    sel = inb[np.unique(np.linspace(0, inb.size - 1, min(MAX_FIT_BINS, inb.size)).astype(int))]
    s = 2j * np.pi * freq[sel]
    groups: dict[int, list[int]] = {}
    for i, c in enumerate(cls_c):
        groups.setdefault(int(c), []).append(i)
    level = np.abs(Bf[:, sel])
    scale = level.max() + 1e-300
    strength = {c: float(level[idx].max()) for c, idx in groups.items()}

    n_p0 = POLES_PER_CLASS if symmetric else POLES_PER_CLASS_ASYMMETRIC

    def fit_all(tau: float, only=None, n_iter: int = 8, n_poles=None, seeds=None):
        out, err = {}, 0.0
        rot = np.exp(s * tau)
        for c, idx in groups.items():
            if only is not None and c not in only:
                continue
            Y = Bf[idx][:, sel] * rot[None, :]
            w = 1.0 / (_smooth(np.sqrt(np.sum(np.abs(Y) ** 2, 0)), 9) + 1e-3 * scale)
            n_p = n_p0 if n_poles is None else n_poles[c]
            init = None if seeds is None else seeds.get(c)
            fit = vector_fit(s, Y, n_p, weight=w, n_iter=n_iter, init_poles=init)
            out[c] = fit
            err += float(np.sum(np.abs((fit(s) - Y) * w[None, :]) ** 2))
        return out, err

    tau = _common_delay(fit_all(0.0)[0], band_hz)
    fits, _ = fit_all(tau)

    # which order each pole belongs to: the dispersion law and the assignment together
    # (tf/aliases.py), or (alias_method="strongest", the method before issue 24) the
    # strongest pole of each class anchoring the law
    top = max(strength.values()) + 1e-300
    n_max = 4 * m

    def pole_rows(fits):
        rows = []  # (class, pole index, f, zeta, law pole, strong pole)
        for c, fit in fits.items():
            peak = np.max(np.abs(fit.residues), axis=0) / np.maximum(-fit.poles.real, 1e-300)
            for k, pole in enumerate(fit.poles):
                f_k, z_k = pole.imag / (2 * np.pi), -pole.real / abs(pole)
                if f_k < band_hz[0] or z_k > MAX_MODE_DAMPING:
                    continue  # not a mode: left to the remainder (as the constant)
                law_pole = (
                    f_k <= band_hz[1]
                    and 0.002 < z_k < LAW_MAX_DAMPING
                    and strength[c] >= ANCHOR_CLASS_LEVEL * top
                    and peak[k] >= LAW_LEVEL * strength[c]
                )
                rows.append((c, k, f_k, z_k, law_pole, peak[k] >= ANCHOR_LEVEL * strength[c]))
        return rows

    def joint(rows):
        return resolve(
            np.array([r[2] for r in rows]),
            np.array([r[0] for r in rows], np.int64),
            np.array([r[4] for r in rows], bool),
            m,
            n_max,
            per_order=1 if symmetric else 2,
            zeta=np.array([r[3] for r in rows]),
        )

    rows = pole_rows(fits)
    if alias_method == "joint":
        res = joint(rows)
        # a class holding more modes in the band than its poles can fit (a coarse grid:
        # on 30 deg, orders 2-40 put 6-7 in each class), or one whose law orders in the
        # band found no pole, is fitted again with more poles, started from the poles it
        # has and the law's frequencies of the orders it lacks (a sharp low mode among the
        # few bins below 300 Hz, e.g. orders 7, 8 and 10 on 30 deg, is otherwise left for
        # the noise at the band's top: the class's remainder, shared among its other
        # orders, then puts that mode at the wrong order between positions, unwarned)
        f_hi = max((r[2] for r, n in zip(rows, res.order, strict=True) if n >= 2), default=0.0)
        need, seeds = _refit_plan(
            fits,
            rows,
            res,
            groups,
            strength=strength,
            top=top,
            m=m,
            n_max=n_max,
            band_hz=band_hz,
            f_hi=f_hi,
            symmetric=symmetric,
            n_p0=n_p0,
            level_c={c: np.abs(Bf[idx]) for c, idx in groups.items()},
            freq=freq,
        )
        if need:
            more, _ = fit_all(tau, only=set(need), n_poles=need, seeds=seeds)
            fits.update(more)
            rows = pole_rows(fits)
            res = joint(rows)
        disp = res.law
        # a pole that fits no alias: in class 0, a strong one is the breathing mode (order
        # 0); any other is the tail of a mode nearby (noise, or a mode outside the band):
        # its nearest alias within NON_FLEXURAL_RATIO, else the class's lowest order
        assign = {
            (r[0], r[1]): (
                int(n)
                if n >= 2
                else (
                    0
                    if r[0] == 0 and r[4]
                    else _assign(r[2], _aliases(r[0], COS, m, n_max), disp)[0]
                )
            )
            for r, n in zip(rows, res.order, strict=True)
        }
    elif alias_method == "strongest":
        anchors = []
        for c, fit in fits.items():
            if c < 2 or strength[c] < ANCHOR_CLASS_LEVEL * top:
                continue
            f_p = fit.poles.imag / (2 * np.pi)
            peak = np.max(np.abs(fit.residues), axis=0) / np.maximum(-fit.poles.real, 1e-300)
            ok = (f_p >= band_hz[0]) & (f_p <= band_hz[1]) & (peak >= ANCHOR_LEVEL * strength[c])
            if ok.any():
                anchors.append((c, float(f_p[ok][np.argmax(peak[ok])])))
        disp = _fit_dispersion(anchors)
        assign = {(r[0], r[1]): _assign(r[2], _aliases(r[0], COS, m, n_max), disp)[0] for r in rows}
        res = None
    else:
        raise ValueError(f"alias_method={alias_method!r} must be 'joint' or 'strongest'")

    # the modes just above the band: their tails reach into it. Each class gets a pole at
    # the predicted frequency of each of its orders up to ABOVE_BAND x the band's top
    # (with the median damping of the modes found) that the fit has not found itself;
    # the residues are then fitted again on all the poles.
    # Only when the modes reach the band's top: a band whose upper part holds no mode
    # (the highest strong pole on the law below band_top / ABOVE_BAND) has none just
    # above it either.
    zetas = [r[3] for r in rows if r[2] <= band_hz[1] and 0.002 < r[3] < 0.3]
    zeta = float(np.median(zetas)) if zetas else 0.05
    f_top = max(
        (
            r[2]
            for r, n in zip(rows, res.order if res is not None else [2] * len(rows), strict=True)
            if r[4]
            and r[5]
            and n >= 2
            and abs(np.log(r[2] / law_hz(n, disp))) < 0.5 * np.log(CAP_RATIO)
        ),
        default=0.0,
    )
    reach = alias_method == "strongest" or f_top * ABOVE_BAND >= band_hz[1]
    if alias_method == "joint" and f_top > 0:
        # above the highest mode, a heavily damped pole is no mode (the acquisition
        # chain's filter, or the modes' tails): it joins the remainder
        for r in rows:
            if r[2] > f_top * DOUBLET_RATIO and r[3] > LAW_MAX_DAMPING:
                assign.pop((r[0], r[1]), None)
        res.doubt = [d for d in res.doubt if (rows[d[0]][0], rows[d[0]][1]) in assign]
    for c, idx in groups.items():
        if not reach:
            break
        fit = fits[c]
        f_have = fit.poles.imag / (2 * np.pi)
        new_p, new_n = [], []
        for n, _ in _aliases(c, COS, m, n_max):
            if n < 2:
                continue
            f_n = float(np.exp(disp[0] + disp[1] * np.log(_ring_shape(n))))
            if band_hz[1] < f_n <= ABOVE_BAND * band_hz[1] and not np.any(
                np.abs(f_have / f_n - 1) < 0.15
            ):
                w_n = 2 * np.pi * f_n
                new_p.append(-zeta * w_n + 1j * w_n * np.sqrt(1 - zeta**2))
                new_n.append(n)
                # two such poles within 15 % fit one tail with cancelling residues, which
                # then differ between the positions (orders 59 and 61 on 15 deg): one each
                f_have = np.append(f_have, f_n)
        if new_p:
            Y = Bf[idx][:, sel] * np.exp(s * tau)[None, :]
            w = 1.0 / (_smooth(np.sqrt(np.sum(np.abs(Y) ** 2, 0)), 9) + 1e-3 * scale)
            k0 = fit.poles.size
            fits[c] = fit_residues(s, Y, np.concatenate([fit.poles, new_p]), weight=w)
            for j, n in enumerate(new_n):
                assign[(c, k0 + j)] = n

    s_all = 2j * np.pi * freq
    rot_all = np.exp(-s_all * tau)
    from .modal_orders import OrderContext, alias_quality, build_orders, decide_by_off_grid

    ctx = OrderContext(fits, groups, cls_k, Bf, freq, rot_all, m, n_max, n_taps, n_fft)
    quality = alias_quality(res, rows, m) if res is not None else {}
    fit = build_orders(ctx, assign, band_hz, tau, disp, quality)
    if res is not None and res.doubt:
        # how far the response between positions moves with each pole in doubt at its
        # other order; those that move it by less than MIN_SPREAD are immaterial
        # 1/4, 1/2 and 3/4 of each step: halfway alone cannot tell orders M - c and M + c
        mid = (np.arange(m)[:, None] + np.array([0.25, 0.5, 0.75])[None, :]).ravel() * 360.0 / m
        ref = ctx.band_response(assign, mid, band_hz, fs)
        ref_norm = np.maximum(np.sum(np.abs(ref) ** 2, axis=1), 1e-300)

        def spread(entries):
            # the relative in-band L2 error (tf/quality.py's band_error) of the model with
            # these poles at their other orders against the model, at the angles mid
            alt = dict(assign)
            for j, n_alt, _, _ in entries:
                alt[(rows[j][0], rows[j][1])] = n_alt
            other = ctx.band_response(alt, mid, band_hz, fs)
            d2 = np.sum(np.abs(other - ref) ** 2, axis=1) / ref_norm
            return float(np.sqrt(np.mean(d2)))

        if len(res.doubt) <= MAX_DOUBT_TRIALS:
            res.doubt = [d for d in res.doubt if spread([d]) >= MIN_SPREAD]
        fit.quality["alias_doubt"] = alias_quality(res, rows, m)["alias_doubt"]
        fit.quality["alias_spread"] = spread(res.doubt) if res.doubt else 0.0
        if off_ir is not None and res.doubt:
            fit = decide_by_off_grid(ctx, fit, assign, res, rows, off_phi, off_ir, band_hz, fs)
    return fit, ""


# the leave-one-angle-out errors are in .modal_loo, the model's data and shapes in
# .modal_base (re-exported here)
__all__ = ["ModalFit", "fit_modal", "grid_steps", "mirror_fold", "shapes", "split_grid"]
