"""The scene of a config as a LAMMPS input (``in.lmp``) and data file (``balls.data``).

Pure text, no LAMMPS needed. Units SI (``units si``), ``atom_style sphere``, the same
initial positions, radii and masses as millac's own run (:func:`millacoustic.dem.scene.build`).

* **Contacts**: ``pair_style granular``; the linear model as ``hooke k_n e damping
  coeff_restitution tangential linear_history k_t x_gt mu`` (LAMMPS's restitution damping
  of a Hooke spring is exactly ``c_n = 2 zeta_n sqrt(k_n m*)`` for ``e = exp(-pi zeta_n /
  sqrt(1 - zeta_n^2))``), Hertz-Mindlin as ``hertz/material E e nu ... tangential mindlin
  NULL x_gt mu`` (the same effective moduli and the same Tsuji damping; ``e`` is the one
  whose unclamped map gives millac's damping factor). ``limit_damping`` when
  ``clamp_normal_force``. Rolling resistance: ``rolling sds`` with millac's ``mu_r``
  (a spring-dashpot-slider, not millac's constant torque).
* **Walls**: three rotating regions, each a ``fix wall/gran/region`` with its own contact
  record (``contacts``): the shell (an open cylinder), the end walls (its caps) and each
  lifter (a block, ``side out``; a round bar a cylinder), all turning at ``omega`` about the axis
  (``rotate v_phi``); the wall's velocity at a contact is that of the turning region.
  The walls' material is given so that LAMMPS's wall moduli ``E / (2 (1 - nu^2))`` and
  ``E / (4 (2 - nu)(1 + nu))`` are millac's mixed ball-wall ``E*`` and ``G*``.
* **Integrator**: ``fix nve/sphere`` (velocity Verlet), ``fix gravity``.

Only the 3D mill with sharp radial bars (``angle_deg: 90``, ``profile: rectangular``,
``top_radius_m: 0``) or round bars (``profile: round``) is written; the other cases are
refused with the reason.
"""

from __future__ import annotations

import math

import numpy as np

from ...config import Config
from ...dem.contact_hertz import restitution_of_damping
from ...dem.scene import Setup
from ...errors import ConfigError

#: fixes whose per-atom contact record the runner reads, in this order
WALL_FIXES = ("shell", "ends", "lift")


def _e_of_zeta(zeta: float) -> float:
    """Restitution whose LAMMPS ``coeff_restitution`` damping is ``2 zeta sqrt(k m)``."""
    if zeta <= 0.0:
        return 1.0
    if zeta >= 1.0:
        raise ConfigError(
            f"contact.normal_damping_ratio = {zeta}: --engine lammps needs an underdamped "
            "contact (allowed [0, 1))"
        )
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))


def _wall_material(e_star: float, g_star: float) -> tuple[float, float]:
    """``(E, nu)`` for which LAMMPS's wall moduli are ``(e_star, g_star)``."""
    r = g_star / e_star  # = (1 - nu) / (2 (2 - nu))
    nu = (4.0 * r - 1.0) / (2.0 * r - 1.0)
    return 2.0 * (1.0 - nu * nu) * e_star, nu


def contact_args(setup: Setup, cfg: Config, wall: bool) -> str:
    """The granular model words of ``pair_coeff * *`` (``wall=False``) or of the wall fixes."""
    sc, co = setup.scene, cfg.contact
    if sc.model == "hertz_mindlin":
        e_star, g_star, g_n, g_t = sc.coeffs_wall if wall else sc.coeffs_pair
        e_l = restitution_of_damping(g_n)
        if wall:
            youngs, nu = _wall_material(e_star, g_star)
        else:
            youngs, nu = co.youngs_modulus_pa, co.poisson_ratio
        x_gt = (g_t / g_n) * math.sqrt(4.0 * g_star / e_star) if g_n > 0 else 0.0
        words = (
            f"hertz/material {youngs:.10g} {e_l:.10g} {nu:.10g} damping coeff_restitution "
            f"tangential mindlin NULL {x_gt:.10g} {sc.mu:.10g}"
        )
        k_roll = 8.0 * g_star * math.sqrt(0.5 * float(sc.radius.mean()) * 1e-5)
    else:
        e_l = _e_of_zeta(sc.zeta_n)
        x_gt = 0.0
        if sc.zeta_n > 0:
            x_gt = (sc.zeta_t / sc.zeta_n) * math.sqrt(sc.k_t / sc.k_n)
        words = (
            f"hooke {sc.k_n:.10g} {e_l:.10g} damping coeff_restitution "
            f"tangential linear_history {sc.k_t:.10g} {x_gt:.10g} {sc.mu:.10g}"
        )
        k_roll = sc.k_t
    if sc.mu_roll > 0:
        words += f" rolling sds {k_roll:.10g} 0.0 {sc.mu_roll:.10g}"
    if sc.clamp:
        words += " limit_damping"
    return words


def check_supported(setup: Setup, cfg: Config) -> None:
    """Refuse what the LAMMPS input does not model (naming the key and the fix)."""
    src = cfg.source
    if setup.scene.dims != 3:
        raise ConfigError(
            f"{src}: --engine lammps runs the 3D mill; set simulation.dimensions = 3 "
            "(--set simulation.dimensions=3)"
        )
    lf = cfg.mill.lifters
    if lf.count > 0 and (lf.profile == "trapezoid" or lf.top_radius_m > 0):
        raise ConfigError(
            f"{src}: mill.lifters.profile = {lf.profile} (top_radius_m = {lf.top_radius_m}): "
            "--engine lammps writes sharp rectangular bars and round bars only (profile: "
            "rectangular or round, top_radius_m: 0)"
        )
    if lf.count > 0 and abs(lf.angle_deg - 90.0) > 1e-9:
        raise ConfigError(
            f"{src}: mill.lifters.angle_deg = {lf.angle_deg}: --engine lammps writes radial "
            "lifters only (allowed 90)"
        )


def data_text(setup: Setup) -> str:
    """``read_data`` file: one sphere per ball (id, type 1, diameter, density, x, y, z)."""
    sc = setup.scene
    n = sc.n
    r = sc.radius
    dens = sc.mass / (4.0 / 3.0 * math.pi * r**3)
    R, L = sc.R, sc.length
    pad = 0.1 * R
    lines = [
        "millac scene: balls of the mill charge (SI units)",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
        f"{-R - pad:.10g} {R + pad:.10g} xlo xhi",
        f"{-R - pad:.10g} {R + pad:.10g} ylo yhi",
        f"{-pad:.10g} {L + pad:.10g} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    p = setup.pos
    lines += [
        f"{i + 1} 1 {2 * r[i]:.12g} {dens[i]:.12g} {p[i, 0]:.12g} {p[i, 1]:.12g} {p[i, 2]:.12g}"
        for i in range(n)
    ]
    if np.any(setup.vel != 0):
        v = setup.vel
        lines += ["", "Velocities", ""]
        lines += [f"{i + 1} {v[i, 0]:.12g} {v[i, 1]:.12g} {v[i, 2]:.12g} 0 0 0" for i in range(n)]
    return "\n".join(lines) + "\n"


def input_text(setup: Setup, cfg: Config, data_file: str = "balls.data") -> str:
    """The LAMMPS input script of the scene (see the module doc)."""
    check_supported(setup, cfg)
    sc = setup.scene
    R, L, om = sc.R, sc.length, sc.omega
    g = -sc.gravity[1]
    count, h, w, _ang, off = sc.lifters
    skin = sc.skin_m
    pair = contact_args(setup, cfg, wall=False)
    wall = contact_args(setup, cfg, wall=True)
    out = [
        "# millac scene as a LAMMPS input (millacoustic.engines.lammps.writer)",
        "units si",
        "atom_style sphere",
        "dimension 3",
        "boundary f f f",
        "newton off",
        "comm_modify vel yes",
        "atom_modify map array",
        f"read_data {data_file}",
        f"neighbor {skin:.10g} bin",
        "neigh_modify delay 0 every 1 check yes",
        "pair_style granular",
        f"pair_coeff * * {pair}",
        f"timestep {sc.dt:.12g}",
        f"fix grav all gravity {g:.10g} vector 0 -1 0",
        "fix integrate all nve/sphere",
        f"variable phi equal {om:.12g}*time",
        f"region shell cylinder z 0 0 {R:.12g} 0 {L:.12g} side in open 1 open 2 units box "
        "rotate v_phi 0 0 0 0 0 1",
        f"region ends cylinder z 0 0 {R:.12g} 0 {L:.12g} side in open 3 units box "
        "rotate v_phi 0 0 0 0 0 1",
        f"fix shell all wall/gran/region granular {wall} region shell contacts",
        f"fix ends all wall/gran/region granular {wall} region ends contacts",
    ]
    fx = list(WALL_FIXES[:2])
    if count > 0:
        for k in range(count):
            th = math.radians(off) + 2.0 * math.pi * k / count
            out.append(f"variable ph{k} equal {th:.12g}+{om:.12g}*time")
            # the bar at the bottom (lab angle 0), turned to its place: foot one
            # thickness below the shell, top at height h above it; one fix per bar (a
            # union of turning regions gives its walls no velocity)
            if sc.lifter_profile == "round":  # a bar of diameter h touching the shell
                shape = f"cylinder z 0 {-R + 0.5 * h:.12g} {0.5 * h:.12g} "
                shape += f"{-0.1 * L:.12g} {1.1 * L:.12g}"
            else:
                shape = f"block {-0.5 * w:.12g} {0.5 * w:.12g} {-R - w:.12g} {-R + h:.12g} "
                shape += f"{-0.1 * L:.12g} {1.1 * L:.12g}"
            out.append(f"region l{k} {shape} side out units box rotate v_ph{k} 0 0 0 0 0 1")
            out.append(f"fix l{k} all wall/gran/region granular {wall} region l{k} contacts")
            fx.append(f"l{k}")
        # the bars' contact records summed into one (flag, force, point, radius), as the
        # shell's (a ball touches one bar at a time)
        cols = []
        for c in range(1, 9):
            out.append(f"variable lift{c} atom {'+'.join(f'f_l{k}[{c}]' for k in range(count))}")
            cols.append(f"v_lift{c}")
        out.append(f"fix lift all ave/atom 1 1 1 {' '.join(cols)}")
    # contact torque of the walls on the charge, (c x F_ball)_z, per wall
    for f in fx:
        out.append(f"variable tq_{f} atom f_{f}[5]*f_{f}[3]-f_{f}[6]*f_{f}[2]")
    out.append(f"compute tq all reduce sum {' '.join(f'v_tq_{f}' for f in fx)}")
    out.append(f"variable torque equal {'+'.join(f'c_tq[{k + 1}]' for k in range(len(fx)))}")
    out.append(f"variable arm equal mass(all)*{g:.10g}*xcm(all,x)")
    out.append("thermo_style custom step time v_torque v_arm")
    out.append("thermo 0")
    return "\n".join(out) + "\n"
