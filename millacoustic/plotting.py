"""All figures of millac. The only module that imports matplotlib.

Each stage has its section below; functions take plain arrays and an output path, write
the figure and return the path, or, given ``path=None``, return the
:class:`matplotlib.figure.Figure` unsaved (for notebooks: it displays inline). Figures are
made with :class:`matplotlib.figure.Figure` directly, never through ``pyplot``: nothing
here selects a backend or touches pyplot's state, so importing or calling millac leaves a
notebook's inline plots as they were. The file format is the path's suffix (``.png``,
``.svg``, ``.pdf``) or ``fmt``. Nothing here computes what a stage reports.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

DPI = 110
#: file formats a figure can be written in (``--figure-format``)
FIGURE_FORMATS = ("png", "svg", "pdf")


def _save(fig: Figure, path: str | Path | None, fmt: str | None = None):
    """Lay out ``fig``; write it to ``path`` (format: ``fmt``, else the suffix, else PNG)
    and return the path, or return ``fig`` itself when ``path`` is None."""
    fig.tight_layout()
    if path is None:
        return fig
    p = Path(path)
    if fmt is None:
        suffix = p.suffix.lower().lstrip(".")
        fmt = suffix if suffix in FIGURE_FORMATS else "png"
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"figure format {fmt!r} is not one of {FIGURE_FORMATS}")
    fig.savefig(p, dpi=DPI, format=fmt)
    return p


def new_figure(nrows: int = 1, ncols: int = 1, *, size=(7.0, 4.0), **kw):
    """A figure and its axes (as ``plt.subplots``, without pyplot)."""
    fig = Figure(figsize=size)
    return fig, fig.subplots(nrows, ncols, **kw)


# ============================================================ benchmarks
def speed_error_figure(series: dict, path: str | Path):
    """Error against wall time, one marker series per benchmark table (log-log).

    Parameters
    ----------
    series : dict of str to list of (wall_s, error)
    path : path-like
        PNG to write.
    """
    fig, ax = new_figure(size=(7.5, 4.5))
    markers = "osD^v<>ph*"
    for i, (name, pts) in enumerate(series.items()):
        t, e = zip(*sorted(pts), strict=True)
        ax.loglog(t, e, marker=markers[i % len(markers)], ls="none", label=name)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("error (as in each table)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def lifter_orders_figure(rows: list[dict], path: str | Path):
    """Order levels against the mill speed, one panel per order and signal, one line per
    lifter profile and height (``benchmarks/bench_lifters.py``).

    Parameters
    ----------
    rows : list of dict
        ``profile``, ``height_mm``, ``fraction_critical`` and ``dem_K``, ``sound_K`` (dB
        above the floor) for the orders K = 12, 24, 36.
    path : path-like
        PNG to write.
    """
    orders = (12, 24, 36)
    fig, axes = new_figure(2, 3, size=(9.0, 5.0), squeeze=False, sharex=True, sharey="row")
    keys = list(dict.fromkeys((r["profile"], r["height_mm"]) for r in rows))
    one_height = len({kk[1] for kk in keys}) == 1
    for i, where in enumerate(("dem", "sound")):
        for j, k in enumerate(orders):
            ax = axes[i][j]
            for prof, h in keys:
                rs = sorted(
                    (r for r in rows if (r["profile"], r["height_mm"]) == (prof, h)),
                    key=lambda r: r["fraction_critical"],
                )
                ax.plot(
                    [100 * r["fraction_critical"] for r in rs],
                    [r[f"{where}_{k}"] for r in rs],
                    "o-",
                    ms=3,
                    label=prof if one_height else f"{prof}, {h:.0f} mm",
                )
            name = "DEM shell force" if where == "dem" else "sound"
            ax.set_title(f"{name}: order {k}", fontsize=9)
            ax.grid(alpha=0.3)
            if i == 1:
                ax.set_xlabel("speed [% of critical]")
        axes[i][0].set_ylabel("dB above the floor")
    axes[0][0].legend(fontsize=6, loc="best")
    return _save(fig, path)


# ============================================================ report
def charge_figure(
    position_m,
    radius_m,
    shell_radius_m: float,
    mill_angle_deg: float,
    lifters: dict,
    toe_deg: float,
    shoulder_deg: float,
    lab_deg,
    lab_load_n,
    path: str | Path,
):
    """The charge in the lab frame (paper's Fig. 5 style) and the shell load against angle.

    Parameters
    ----------
    position_m : ndarray (n_balls, 2 or 3)
        Ball centres, lab frame, m (3D: seen along the axis).
    radius_m : ndarray (n_balls,)
        Ball radii, m.
    shell_radius_m : float
        Inner shell radius, m.
    mill_angle_deg : float
        Rotation of the mill at the snapshot (omega t), degrees.
    lifters : dict
        The config's ``mill.lifters`` (count, height_m, thickness_m, offset_deg).
    toe_deg, shoulder_deg : float
        Lab angles (from the bottom, counter-clockwise), degrees.
    lab_deg, lab_load_n : ndarray
        Mean radial shell load against lab angle.
    """
    import numpy as np
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle, Polygon

    fig, (ax, ax2) = new_figure(1, 2, size=(10.0, 4.6), gridspec_kw={"width_ratios": [1, 1.2]})
    R = shell_radius_m
    ax.add_patch(Circle((0, 0), R, fill=False, lw=1.5, color="k"))
    pos = np.asarray(position_m)
    circles = [Circle((p[0], p[1]), r) for p, r in zip(pos, radius_m, strict=True)]
    ax.add_collection(
        PatchCollection(circles, facecolor="#d9a86c", edgecolor="#7a5230", lw=0.4, alpha=0.85)
    )
    n = int(lifters.get("count", 0) or 0)
    h, w = float(lifters.get("height_m", 0.05)), float(lifters.get("thickness_m", 0.012))
    for k in range(n):
        a = np.radians(
            float(lifters.get("offset_deg", 0.0)) + 360.0 * k / max(n, 1) + mill_angle_deg
        )
        u, t = np.array([np.sin(a), -np.cos(a)]), np.array([np.cos(a), np.sin(a)])
        c = [R * u - w / 2 * t, R * u + w / 2 * t, (R - h) * u + w / 2 * t, (R - h) * u - w / 2 * t]
        ax.add_patch(Polygon(c, closed=True, color="#555555"))
    for ang, name, col in ((toe_deg, "toe", "tab:blue"), (shoulder_deg, "shoulder", "tab:red")):
        if np.isfinite(ang):
            a = np.radians(ang)
            ax.plot([0, 1.08 * R * np.sin(a)], [0, -1.08 * R * np.cos(a)], "--", color=col, lw=1)
            ax.annotate(
                name,
                (1.12 * R * np.sin(a), -1.12 * R * np.cos(a)),
                color=col,
                ha="center",
                va="center",
                fontsize=9,
            )
    ax.annotate(
        "",
        xy=(0.55 * R, -0.25 * R),
        xytext=(0.25 * R, -0.55 * R),
        arrowprops={"arrowstyle": "->", "color": "0.4"},
    )
    ax.set_aspect("equal")
    ax.set_xlim(-1.25 * R, 1.25 * R)
    ax.set_ylim(-1.25 * R, 1.25 * R)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("charge (lab frame, mill turns counter-clockwise)", fontsize=9)
    lab = (np.asarray(lab_deg) + 180.0) % 360.0 - 180.0
    order = np.argsort(lab)
    ax2.plot(lab[order], np.asarray(lab_load_n)[order], color="k", lw=1)
    for ang, col in ((toe_deg, "tab:blue"), (shoulder_deg, "tab:red")):
        if np.isfinite(ang):
            ax2.axvline(ang, color=col, ls="--", lw=1)
    ax2.set_xlim(-180, 180)
    ax2.set_xlabel("lab angle from the bottom, counter-clockwise [deg]")
    ax2.set_ylabel(f"mean radial shell load per {360 / len(lab):g}° bin [N]")
    ax2.set_title("where the charge bears on the shell", fontsize=9)
    ax2.grid(alpha=0.3)
    return _save(fig, path)


def series_figure(rows: list[dict], path: str | Path):
    """Mean power against the varied value, one panel per series (``millac series``)."""
    names = list(dict.fromkeys(r["series"] for r in rows))
    fig, axes = new_figure(1, len(names), size=(3.6 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        rs = [r for r in rows if r["series"] == name]
        x = [float(r["value"]) for r in rs]
        ax.plot(x, [r["mean_power_w"] for r in rs], "o-", label="contact torque")
        ax.plot(x, [r["mean_power_arm_w"] for r in rs], "s--", label="torque arm")
        ax.set_xlabel(rs[0]["key"])
        ax.set_ylabel("mean power [W]")
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    return _save(fig, path)


# ============================================================ simulate (charge pictures)


# ============================================================ fit-tf (bank quality)
def plot_bank(
    path: str | Path,
    ir,
    phi_deg,
    band_hz,
    sample_rate_hz: float,
    *,
    snr_db,
    validation_error,
    max_time_s: float = 0.05,
    loo_angle_error=None,
    loo_label: str = "modal",
):
    """Quality plot of a bank: h(phi, t), |H(phi, f)| with the valid band, SNR and the
    held-out validation error per angle.

    Parameters
    ----------
    ir : ndarray, (n_angles, n_taps)
        Pa per N s.
    phi_deg : ndarray, (n_angles,)
    band_hz : (2,)
    snr_db, validation_error : ndarray, (n_angles,)
    max_time_s : float
        Time axis of the first panel (s).
    """
    import numpy as np

    ir = np.asarray(ir)
    phi = np.asarray(phi_deg)
    fs = float(sample_rate_hz)
    fig, ax = new_figure(2, 2, size=(10.0, 7.0))
    n_t = min(ir.shape[1], max(2, int(max_time_s * fs)))
    lim = float(np.max(np.abs(ir[:, :n_t]))) or 1.0
    im = ax[0, 0].imshow(
        ir[:, :n_t],
        aspect="auto",
        origin="lower",
        cmap="RdBu_r",
        vmin=-lim,
        vmax=lim,
        extent=(0, 1e3 * n_t / fs, phi[0], phi[-1] if phi.size > 1 else 360),
    )
    fig.colorbar(im, ax=ax[0, 0], label="h (Pa per N s)")
    ax[0, 0].set(xlabel="time after impulse (ms)", ylabel="phi (deg)", title="bank h(phi, t)")
    n_fft = max(ir.shape[1], 2)
    H = np.abs(np.fft.rfft(ir, n_fft, axis=1)) / fs
    f = np.fft.rfftfreq(n_fft, 1 / fs)
    db = 20 * np.log10(np.maximum(H, 1e-12 * max(float(H.max()), 1e-300)))
    top = float(db.max())
    im = ax[0, 1].imshow(
        db,
        aspect="auto",
        origin="lower",
        cmap="viridis",
        vmin=top - 80,
        vmax=top,
        extent=(f[0] / 1e3, f[-1] / 1e3, phi[0], phi[-1] if phi.size > 1 else 360),
    )
    fig.colorbar(im, ax=ax[0, 1], label="|H| (dB re 1 Pa/N)")
    for b in band_hz:
        ax[0, 1].axvline(b / 1e3, color="w", ls="--", lw=1)
    ax[0, 1].set(
        xlabel="frequency (kHz)",
        ylabel="phi (deg)",
        title=f"|H|, valid band {band_hz[0]:.3g}-{band_hz[1]:.4g} Hz",
    )
    ax[1, 0].plot(phi, snr_db, "o-")
    ax[1, 0].set(xlabel="phi (deg)", ylabel="SNR (dB)", title="pressure SNR per angle")
    ax[1, 1].plot(phi, 100 * np.asarray(validation_error, float), "o-", label="held-out hits")
    title = "held-out validation error (in band)"
    if loo_angle_error is not None:  # how well the response between positions is known
        ax[1, 1].plot(
            phi,
            100 * np.asarray(loo_angle_error, float),
            "s-",
            label=f"held-out angle ({loo_label})",
        )
        ax[1, 1].legend()
        title = "held-out hits and angles: error in band"
    ax[1, 1].set(xlabel="phi (deg)", ylabel="error (%)", title=title)
    return _save(fig, path)


# ============================================================ synth


# ============================================================ compare (Fig. 10 / 11 style)
_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def _save_png(fig, path: str | Path | None, fmt: str | None = "png"):
    """``_save`` with the format named (the atomic writer's temporary name does not end in
    the format's suffix); PNG unless ``fmt`` says otherwise."""
    return _save(fig, path, fmt)


def plot_compare_power_time(path, series, *, n_revolutions: float = 4.0, fmt: str = "png"):
    """Power A^2 normalised to its maximum against time, a few revolutions (Fig. 10 style).

    Parameters
    ----------
    path : path-like
        PNG to write.
    series : sequence of (label, t_s (n,), power_norm (n,), period_s)
        Time from the record's start, s; power / max; the period (NaN if none), s.
    n_revolutions : float
        Revolutions shown (of the longest period).
    """
    fig, axes = new_figure(
        len(series), 1, size=(8.0, 2.2 * len(series) + 0.6), sharex=True, squeeze=False
    )
    periods = [s[3] for s in series if s[3] == s[3]]
    span = n_revolutions * (max(periods) if periods else 2.5)
    for ax, (label, t, pw, period), c in zip(axes[:, 0], series, _COLOURS, strict=False):
        sel = t <= span
        ax.plot(t[sel], pw[sel], color=c, lw=0.8)
        if period == period:
            for k in range(int(span / period) + 1):
                ax.axvline(k * period, color="0.6", lw=0.6, ls=":")
            label = f"{label} (period {period:.4g} s)"
        else:
            label = f"{label} (no period found)"
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("A$^2$ / max")
        ax.set_ylim(0, 1.05)
    axes[-1, 0].set_xlabel("time from start (s)")
    return _save_png(fig, path, fmt)


def plot_compare_order_spectrum(
    path, series, *, lifter_count: int, n_orders: int, fmt: str = "png"
):
    """Spectrum of the power against mill order, normalised to its maximum (Fig. 11 style).

    Parameters
    ----------
    series : sequence of (label, order (m,), amplitude (m,), lifter_order)
    lifter_count, n_orders : int
        Orders 1..n_orders are marked; the lifter order is marked in bold.
    """
    fig, ax = new_figure(size=(8.0, 4.0))
    for k in range(1, n_orders + 1):
        ax.axvline(k, color="0.85", lw=0.6, zorder=0)
    if lifter_count > 0:
        ax.axvline(
            lifter_count,
            color="0.3",
            lw=1.2,
            ls="--",
            zorder=0,
            label=f"{lifter_count} lifters (order {lifter_count})",
        )
    for (label, order, amp, lo), c in zip(series, _COLOURS, strict=False):
        m = amp[order >= 0.5].max() if (order >= 0.5).any() else 1.0
        extra = f", lifter peak at {lo:.3f}" if lo == lo else ""
        ax.plot(order, amp / m, color=c, lw=0.9, label=f"{label}{extra}")
    ax.set_xlim(0, n_orders + 0.5)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel(
        "mill order (frequency / mill frequency; the nominal one where no period was found)"
    )
    ax.set_ylabel("amplitude of A$^2$ / max")
    ax.legend(fontsize=8)
    return _save_png(fig, path, fmt)


#: dynamic range of the band-level bars, dB below the loudest band
BAND_RANGE_DB = 80.0


def plot_compare_psd_bands(path, series, *, fmt: str = "png"):
    """Welch PSD of the pressure (left) and third-octave band levels (right).

    Parameters
    ----------
    series : sequence of (label, freq_hz (m,), psd (m,), band_hz (b,), band_db (b,)[, unit])
        ``unit`` is ``"dB re 20 uPa"`` (the default; psd in Pa^2/Hz) or ``"dBFS"`` (an
        uncalibrated record; psd in FS^2/Hz, levels re a full-scale sine). Levels of the
        second unit are drawn on their own (right-hand) axes, never on the same axis as
        the first.
    """
    import numpy as np

    fig, (ax1, ax2) = new_figure(1, 2, size=(10.0, 4.0))
    series = [tuple(s) + ("dB re 20 uPa",) * (6 - len(s)) for s in series]
    units = list(dict.fromkeys(s[5] for s in series))
    axes = {units[0]: (ax1, ax2)}
    if len(units) > 1:
        axes[units[1]] = (ax1.twinx(), ax2.twinx())
    ref = {"dBFS": 0.5}
    width = 0.8 / max(len(series), 1)
    for unit, (a1, a2) in axes.items():
        top, low = -np.inf, np.inf
        bars = []
        for j, ((label, f, psd, bc, bl, u), c) in enumerate(zip(series, _COLOURS, strict=False)):
            if u != unit:
                continue
            sel = f > 0
            db = 10 * np.log10(np.maximum(psd, 1e-30) / ref.get(u, (20e-6) ** 2))
            a1.semilogx(f[sel], db[sel], color=c, lw=0.8, label=f"{label} [{u}]")
            x = np.arange(bc.size) + (j - (len(series) - 1) / 2) * width
            bars.append((x, bl, width, c, f"{label} [{u}]"))
            ax2.set_xticks(np.arange(bc.size)[::3])
            ax2.set_xticklabels([_nominal_band_label(v) for v in bc[::3]], fontsize=7, rotation=45)
            top = max(top, float(np.max(db[sel]))) if sel.any() else top
            low = min(low, float(np.percentile(db[sel], 25)) - 30) if sel.any() else low
        if np.isfinite(top) and np.isfinite(low):
            a1.set_ylim(low, top + 5)  # a notch dips far below: keep the spectrum legible
        # Band levels as bars standing on a common floor, BAND_RANGE_DB below the loudest
        # band (bars hanging from 0 dB would draw the quietest bands as the biggest).
        levels = np.concatenate([b[1][np.isfinite(b[1])] for b in bars]) if bars else np.array([])
        if levels.size:
            b_top = float(levels.max())
            floor = 10.0 * np.floor(max(float(levels.min()), b_top - BAND_RANGE_DB) / 10.0)
            for x, bl, w, c, label in bars:
                a2.bar(
                    x,
                    np.maximum(bl, floor) - floor,
                    bottom=floor,
                    width=w,
                    color=c,
                    label=label,
                    alpha=1.0 if unit == units[0] else 0.6,
                )
            a2.set_ylim(floor, b_top + 5)
        psd_unit = "dBFS²/Hz re full-scale sine" if unit == "dBFS" else "dB re 20 µPa²/Hz"
        a1.set_ylabel(f"PSD ({psd_unit})")
        a2.set_ylabel("band level (dBFS)" if unit == "dBFS" else "band level (dB re 20 µPa)")
        a1.legend(fontsize=8, loc="upper right" if unit == units[0] else "lower left")
        a2.legend(fontsize=8, loc="upper right" if unit == units[0] else "lower left")
    ax1.set_xlabel("frequency (Hz)")
    ax2.set_xlabel("third-octave band (Hz)")
    return _save_png(fig, path, fmt)


def _nominal_band_label(fm: float) -> str:
    """Nominal name of an exact base-10 mid-band frequency (1000 x 10^(k/10) -> 1.25k)."""
    import math

    r10 = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
    e = math.floor(math.log10(fm) + 1e-9)
    m = fm / 10**e
    v = min(r10, key=lambda x: abs(x - m)) * 10**e
    if v >= 1000:
        return f"{v / 1000:g}k"
    return f"{v:g}"


def plot_compare_power_angle(path, series, *, fmt: str = "png"):
    """Revolution-synchronous power against the microphone's lab angle (polar).

    0 degrees is the bottom of the mill (6 o'clock), angles counter-clockwise as seen from
    the open end, as in docs/schema.md.

    Parameters
    ----------
    series : sequence of (label, angle_deg (n,), power (n,))
        Power relative to its mean.
    """
    import numpy as np

    fig = Figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("S")
    ax.set_theta_direction(1)
    for (label, ang, pw), c in zip(series, _COLOURS, strict=False):
        th = np.deg2rad(np.append(ang, ang[0]))
        ax.plot(th, np.append(pw, pw[0]), color=c, lw=1.2, label=label)
    ax.set_rlabel_position(202.5)  # between the 180 and 225 degree spokes, out of the way
    ax.tick_params(axis="y", labelsize=7, labelcolor="0.4")
    ax.set_title("power / mean against lab angle (0 = bottom, counter-clockwise)", fontsize=9)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.06))  # clear of 0 deg
    return _save_png(fig, path, fmt)


# ============================================================ infer
def infer_figure(
    lab_deg, dynamic_n2, dynamic_sd, load_n, load_sd, toe_deg, shoulder_deg, path
) -> Path:
    """The inferred distribution on the shell against the lab angle (-180..180 degrees):
    the fluctuating force power of the inversion (left axis) and the load profile from the
    library (right axis), each with its one-sigma band; toe and shoulder marked."""
    import numpy as np

    a = (np.asarray(lab_deg) + 180.0) % 360.0 - 180.0
    o = np.argsort(a)
    fig, ax = new_figure(size=(7.0, 3.8))
    d, ds = np.asarray(dynamic_n2)[o], np.asarray(dynamic_sd)[o]
    ax.plot(a[o], d, color="C0", label="fluctuating force power (inversion)")
    ax.fill_between(a[o], d - ds, d + ds, color="C0", alpha=0.25, lw=0)
    ax.set_xlabel("lab angle [deg] (0 = bottom, counter-clockwise)")
    ax.set_ylabel("force power [N$^2$]", color="C0")
    ax.set_xlim(-180, 180)
    L = np.asarray(load_n)[o]
    if np.any(np.isfinite(L)):
        ax2 = ax.twinx()
        Ls = np.asarray(load_sd)[o]
        ax2.plot(a[o], L, color="C1", label="load profile (library)")
        ax2.fill_between(a[o], L - Ls, L + Ls, color="C1", alpha=0.25, lw=0)
        ax2.set_ylabel("radial load [N]", color="C1")
    for x, name in ((toe_deg, "toe"), (shoulder_deg, "shoulder")):
        if x is not None and np.isfinite(x):
            ax.axvline(x, color="k", ls="--", lw=1)
            ax.text(x, ax.get_ylim()[1], f" {name} {x:.0f}°", va="top", fontsize=8)
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)


# ============================================================ calibrate
def calibration_posterior_figure(
    name, x, density, *, value, interval, identifiable, prior_range, original=None, path=None
):
    """One varied key's marginal posterior against its range (the uniform prior drawn flat),
    with its median, credible interval and the configuration's own value.

    Parameters
    ----------
    name : str
        The config key.
    x, density : ndarray, shape (m,)
        Grid of the key's values and the marginal posterior density there (1/unit).
    value : float
        The reported value (median).
    interval : (float, float)
        The credible interval.
    identifiable : bool
        Whether the sound determines the key (the title says so).
    prior_range : (float, float)
        The varied range.
    original : float, optional
        The uncalibrated configuration's value.
    """
    import numpy as np

    fig, ax = new_figure(size=(5.5, 3.4))
    lo, hi = prior_range
    ax.plot(x, density, color="C0", label="posterior")
    ax.hlines(1.0 / (hi - lo), lo, hi, color="0.5", ls=":", label="prior (uniform)")
    a, b = interval
    inside = (np.asarray(x) >= a) & (np.asarray(x) <= b)
    ax.fill_between(np.asarray(x)[inside], np.asarray(density)[inside], color="C0", alpha=0.25)
    ax.axvline(value, color="C0", lw=1.2, label=f"median {value:.3g} [{a:.3g}, {b:.3g}]")
    if original is not None:
        ax.axvline(original, color="C3", ls="--", lw=1, label=f"configuration {original:.3g}")
    ax.set_xlim(lo, hi)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(name)
    ax.set_ylabel("density")
    verdict = "identifiable" if identifiable else "NOT identifiable from the sound"
    ax.set_title(f"{name}: {verdict}", fontsize=10)
    ax.legend(fontsize=7)
    return _save(fig, path)


def calibration_comparison_figure(series, *, lifter_count: int, path=None):
    """The recording against the calibrated and the uncalibrated simulation's sound: the
    power against the lab angle (each over its mean), the order spectrum of the power (over
    its maximum beyond order 0.5) and the octave bands' shares of the power (dB).

    Parameters
    ----------
    series : sequence of dict
        Each with ``label``, ``lab_deg`` (n,), ``power`` (n,), ``order`` (m,),
        ``order_amplitude`` (m,), ``band_hz`` (b,) band lower edges and ``band_db`` (b,).
    lifter_count : int
        Marked on the order axis.
    """
    import numpy as np

    fig, axes = new_figure(1, 3, size=(13.0, 3.8))
    ax0, ax1, ax2 = axes
    width = 0.8 / max(len(series), 1)
    for i, s in enumerate(series):
        a = (np.asarray(s["lab_deg"]) + 180.0) % 360.0 - 180.0
        o = np.argsort(a)
        p = np.asarray(s["power"], float)
        ax0.plot(a[o], p[o] / max(float(p.mean()), 1e-300), color=f"C{i}", label=s["label"])
        if s.get("order") is not None:
            order, amp = np.asarray(s["order"]), np.asarray(s["order_amplitude"])
            sel = order >= 0.5
            m = float(amp[sel].max()) if sel.any() else 1.0
            ax1.plot(order, amp / max(m, 1e-300), color=f"C{i}", lw=0.9, label=s["label"])
        k = np.arange(len(s["band_db"]))
        ax2.bar(k + (i - 0.5 * (len(series) - 1)) * width, s["band_db"], width, color=f"C{i}")
    ax0.set_xlim(-180, 180)
    ax0.set_xlabel("lab angle [deg] (0 = bottom)")
    ax0.set_ylabel("band power / its mean")
    ax0.legend(fontsize=7)
    if lifter_count > 0:
        ax1.axvline(lifter_count, color="0.3", ls="--", lw=1)
    ax1.set_xlim(0, max(2 * lifter_count, 16) + 0.5)
    ax1.set_ylim(0, 1.05)
    ax1.set_xlabel("mill order")
    ax1.set_ylabel("amplitude of A$^2$ / max")
    if series:
        edges = series[0]["band_hz"]
        ax2.set_xticks(np.arange(len(edges)), [f"{e:.0f}" for e in edges], fontsize=7)
    ax2.set_xlabel("octave band from [Hz]")
    ax2.set_ylabel("share of the power [dB]")
    return _save(fig, path)
