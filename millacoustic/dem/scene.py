"""From a validated :class:`~millacoustic.config.Config` to a :class:`~.engine.Scene` and
the initial positions.

The load-field rate for ``output.load_rate_hz: auto`` is 2560 Hz (a tenth of the usual
25.6 kHz acquisition rate, so that the synthesis resamples by an integer ratio) unless
the shortest normal contact lasts less than 10 samples; then it is the first of 5120,
12800, 25600, 51200, 128000, 256000 Hz ... (ratios to 25.6 kHz that are integers or
their inverses) that gives 10 samples per contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Config, slice_scale
from ..errors import ConfigError
from .contact_hertz import damping_for_restitution, effective_moduli
from .engine import Scene
from .placement import ball_radii, check_positions, random_positions
from .timestep import ContactScales, choose_dt, contact_scales, hertz_scales, rayleigh_time

#: candidate load-field rates for ``auto``, Hz
LOAD_RATES_HZ = (2560.0, 5120.0, 12800.0, 25600.0, 51200.0, 128000.0, 256000.0, 512000.0)
#: samples per shortest contact that ``auto`` asks for
SAMPLES_PER_CONTACT = 10


@dataclass(frozen=True)
class Setup:
    """A scene with its initial state and the derived numbers the outputs report."""

    scene: Scene
    pos: np.ndarray  #: (n, 3) m
    vel: np.ndarray  #: (n, 3) m/s
    scales: ContactScales
    load_rate_hz: float
    force_scale: float  #: slice_scale in 2D, 1 in 3D


def auto_load_rate(contact_time_s: float) -> float:
    """The ``auto`` load-field rate in Hz for a shortest contact of ``contact_time_s``."""
    need = SAMPLES_PER_CONTACT / contact_time_s
    for fs in LOAD_RATES_HZ:
        if fs >= need:
            return fs
    return LOAD_RATES_HZ[-1]


def shell_orders(value, shell_bins: int) -> int:
    """Highest circumferential order of the exact-angle recording (``output.shell_orders``).

    ``auto`` is ``shell_bins // 2`` (36 for 72 bins): about as many numbers per sample as
    the binned load field (2 N + 1 against n_bins) and the same angular Nyquist order, but
    without binning (docs/dem.md). 0 turns the recording off.
    """
    return int(shell_bins) // 2 if value == "auto" else int(value)


def max_impact_speed(cfg: Config) -> float:
    """Highest expected impact speed, m/s: ``contact.max_impact_speed_m_s``, or for ``auto``
    a ball thrown at ``v0`` that falls across the diameter, against the shell coming the
    other way at the tip speed ``omega R``: ``omega R + sqrt(v0^2 + 2 g D)``, with ``v0``
    the larger of the tip speed and the fastest initial velocity the scene gives
    (``charge.velocities_m_s``), and twice that when two balls are given opposite ones."""
    v = cfg.contact.max_impact_speed_m_s
    if v != "auto":
        return float(v)
    tip = cfg.omega_rad_s * cfg.mill.radius_m
    v0 = tip
    vel = cfg.charge.velocities_m_s
    if vel is not None and len(vel):
        va = np.asarray(vel, dtype=np.float64)
        v0 = max(v0, float(np.max(np.linalg.norm(va, axis=1))))
        if len(va) > 1:  # a head-on pair closes at up to the spread of the velocities
            v0 = max(v0, float(np.max(np.linalg.norm(va.max(0) - va.min(0)))))
    return tip + math.sqrt(v0 * v0 + 2.0 * cfg.mill.gravity_m_s2 * cfg.mill.diameter_m)


def hertz_coefficients(cfg: Config) -> tuple[tuple, tuple]:
    """``(E*, G*, g_n, g_t)`` of ball pairs and of ball-wall contacts from the contact
    section (:mod:`.contact_hertz`); the wall's material is the balls' unless given."""
    co = cfg.contact
    e_b, nu_b = co.youngs_modulus_pa, co.poisson_ratio
    e_w = co.wall_youngs_modulus_pa if co.wall_youngs_modulus_pa is not None else e_b
    nu_w = co.wall_poisson_ratio if co.wall_poisson_ratio is not None else nu_b
    g = damping_for_restitution(co.restitution, co.clamp_normal_force)
    return (*effective_moduli(e_b, nu_b, e_b, nu_b), g, g), (
        *effective_moduli(e_b, nu_b, e_w, nu_w),
        g,
        g,
    )


def contact_setup(cfg: Config, r_min: float, m_min: float) -> tuple[tuple, tuple, ContactScales]:
    """The contact model's coefficients of ball pairs and of walls (empty for ``linear``)
    and its contact scales (:mod:`.timestep`) for the smallest ball, radius ``r_min`` (m)
    and mass ``m_min`` (kg): what :func:`build` and the up-front estimate both use."""
    co = cfg.contact
    if co.model == "hertz_mindlin":
        coeffs_pair, coeffs_wall = hertz_coefficients(cfg)
        scales = hertz_scales(
            coeffs_pair,
            coeffs_wall,
            m_min,
            r_min,
            max_impact_speed(cfg),
            co.friction,
            rayleigh_time(
                r_min, cfg.charge.ball_density_kg_m3, co.youngs_modulus_pa, co.poisson_ratio
            ),
        )
        return coeffs_pair, coeffs_wall, scales
    scales = contact_scales(
        co.normal_stiffness_n_m,
        co.tangential_stiffness_n_m,
        co.normal_damping_ratio,
        co.tangential_damping_ratio,
        m_min,
        co.friction,
    )
    return (), (), scales


def build(cfg: Config, rng: np.random.Generator) -> Setup:
    """Sizes, positions, contact parameters, time step and rates for ``cfg``.

    Raises
    ------
    ConfigError
        Positions outside the drum, in a lifter or overlapping; a filling that does not fit.
    ParameterError
        An unstable explicit ``dt_s``; a load rate above ``1 / dt``.
    """
    src = cfg.source
    m, ch, co, sim = cfg.mill, cfg.charge, cfg.contact, cfg.simulation
    dims = sim.dimensions
    n = cfg.ball_count
    R = m.radius_m
    radius = ball_radii(n, ch.ball_diameter_m, ch.ball_diameter_spread, rng)
    mass = ch.ball_density_kg_m3 * 4.0 / 3.0 * math.pi * radius**3  # spheres, also in 2D
    coeffs_pair, coeffs_wall, scales = contact_setup(cfg, float(radius.min()), float(mass.min()))
    dt = choose_dt(scales, sim.dt_s, sim.dt_fraction)
    lf = m.lifters
    scene = Scene(
        radius=radius,
        mass=mass,
        R=R,
        length=m.length_m,
        dims=dims,
        omega=cfg.omega_rad_s,
        gravity=(0.0, -m.gravity_m_s2, 0.0),
        k_n=co.normal_stiffness_n_m or 0.0,
        k_t=co.tangential_stiffness_n_m or 0.0,
        zeta_n=co.normal_damping_ratio or 0.0,
        zeta_t=co.tangential_damping_ratio or 0.0,
        mu=co.friction,
        clamp=co.clamp_normal_force,
        dt=dt,
        lifters=(lf.count, lf.height_m, lf.thickness_m, lf.angle_deg, lf.offset_deg),
        lifter_profile=lf.profile,
        lifter_top_radius=lf.top_radius_m,
        n_bins=cfg.output.shell_bins,
        shell_orders=shell_orders(cfg.output.shell_orders, cfg.output.shell_bins),
        model=co.model,
        coeffs_pair=coeffs_pair,
        coeffs_wall=coeffs_wall,
        mu_roll=co.rolling_friction,
    )
    if ch.positions_m is not None:
        pos = np.zeros((n, 3))
        pos[:, :dims] = np.asarray(ch.positions_m, dtype=np.float64)
        check_positions(
            pos,
            radius,
            R,
            m.length_m,
            dims,
            lambda i: scene.lifter_gap_at(pos[i], radius[i]),
            source=src,
        )
        vel = np.zeros((n, 3))
        if ch.velocities_m_s is not None:
            vel[:, :dims] = np.asarray(ch.velocities_m_s, dtype=np.float64)
    else:
        rmax = float(radius.max())
        h = lf.height_m if lf.count > 0 else 0.0
        free = R - h - rmax - 0.1 * rmax
        if free <= rmax:
            raise ConfigError(
                f"{src}: no room for balls inside the lifters "
                f"(mill.lifters.height_m = {lf.height_m})"
            )
        pos = random_positions(radius, R, m.length_m, dims, free, rng, source=src)
        vel = np.zeros((n, 3))
    fs = cfg.output.load_rate_hz
    fs = auto_load_rate(scales.contact_time_s) if fs == "auto" else float(fs)
    if fs * dt > 1.0:
        raise ConfigError(
            f"{src}: output.load_rate_hz = {fs:g} exceeds 1 / dt = "
            f"{1 / dt:.6g} Hz; allowed (0, {1 / dt:.6g}]"
        )
    scale = 1.0
    if dims == 2:
        scale = slice_scale(cfg, n, float(np.mean(4.0 / 3.0 * math.pi * radius**3)))
    return Setup(scene, pos, vel, scales, fs, scale)
