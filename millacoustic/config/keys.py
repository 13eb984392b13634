"""The configuration keys, each declared once: the :class:`Key` (type, default, unit,
range, meaning) of each field of a section's dataclass (:func:`key`), the sections and
:class:`Config`, and the lookups derived from them (:data:`SPEC`, :data:`KEYS`,
:func:`default`). Parsing and validation are :mod:`.parse`; the keys as text
:mod:`.table`."""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError

__all__ = [
    "CONTACT_MODELS",
    "CONTACT_REQUIRED",
    "DEFAULT_POROSITY",
    "KEYS",
    "LIFTER_PROFILES",
    "SECTIONS",
    "SECTIONS_REQUIRED",
    "SPEC",
    "Charge",
    "Config",
    "Contact",
    "Key",
    "Lifters",
    "Materials",
    "Microphones",
    "Mill",
    "Output",
    "Simulation",
    "critical_speed_rpm",
    "default",
    "key",
    "slice_scale",
]


#: default porosity of the charge at rest, by dimension (bulk voids / bulk volume)
DEFAULT_POROSITY = {2: 0.18, 3: 0.40}


def critical_speed_rpm(
    diameter_m: float, ball_diameter_m: float, gravity_m_s2: float = 9.81
) -> float:
    """Critical speed ``N_c = (60 / 2 pi) sqrt(2 g / (D - d))`` in rpm (42.3/sqrt(D-d) at g=9.81)."""
    return 60.0 / (2.0 * math.pi) * math.sqrt(2.0 * gravity_m_s2 / (diameter_m - ball_diameter_m))


# ------------------------------------------------------------------ the keys
# Each key is declared once, as a field of its section's dataclass (``key(...)``): type,
# default, unit, allowed range and meaning. ``SPEC`` (validation), the dataclasses' defaults,
# ``millac simulate --keys`` and the table of docs/schema.md are all derived from it.
_REQ = dataclasses.MISSING
#: field metadata: the key's declaration, and a nested section's class
_KEY, _SECTION = "millac_key", "millac_section"


@dataclass(frozen=True)
class Key:
    """One configuration key: type, default, unit, allowed range and meaning."""

    type: type | tuple  # float, int, bool, str, list
    default: Any = dataclasses.MISSING
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # lo is excluded
    choices: tuple | None = None
    auto: bool = False  # the string "auto" is allowed
    help: str = ""
    unit: str = ""

    @property
    def required(self) -> bool:
        return self.default is _REQ

    def range_text(self) -> str:
        """The allowed values, as error messages and the docs write them: ``(0, 20]``."""
        if self.choices is not None:
            text = ", ".join(_text(c) for c in self.choices)
        elif self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else _text(self.lo)
            hi = "inf" if self.hi is None else _text(self.hi)
            text = f"{'(' if self.lo_open else '['}{lo}, {hi}]"
        else:
            text = {bool: "true, false", list: "list", dict: "section"}.get(self.type, "")
        return f"{text} or auto" if self.auto else text

    def default_text(self) -> str:
        """``required``, ``none`` (unset: see the key's meaning) or the value."""
        if self.required:
            return "required"
        if self.default is None:
            return "none"
        if isinstance(self.default, tuple):
            return "[" + ", ".join(_text(v) for v in self.default) + "]"
        return _text(self.default)


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def key(
    type_: type,
    default: Any = _REQ,
    lo: float | None = None,
    hi: float | None = None,
    *,
    unit: str = "",
    help: str = "",
    lo_open: bool = False,
    choices: tuple | None = None,
    auto: bool = False,
) -> Any:
    """A dataclass field that declares one configuration key (the only place it is)."""
    k = Key(type_, default, lo, hi, lo_open, choices, auto, help, unit)
    if default is _REQ:
        return field(metadata={_KEY: k})
    return field(default=default, metadata={_KEY: k})


def _subsection(cls: type, help: str) -> Any:
    """A dataclass field holding a nested section (``mill.lifters``), all its keys optional."""
    return field(default_factory=cls, metadata={_SECTION: cls, _KEY: Key(dict, None, help=help)})


def _keys(cls: type) -> dict[str, Key]:
    """The declared keys of a section's dataclass, in order; every field must declare one."""
    out = {}
    for f in dataclasses.fields(cls):
        if _KEY not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name}: declare configuration keys with key()")
        out[f.name] = f.metadata[_KEY]
    return out


#: contact models (``contact.model``), millacoustic.dem.contact.MODELS
CONTACT_MODELS = ("linear", "hertz_mindlin")
#: keys each contact model requires
CONTACT_REQUIRED = {
    "linear": (
        "normal_stiffness_n_m",
        "tangential_stiffness_n_m",
        "normal_damping_ratio",
        "tangential_damping_ratio",
    ),
    "hertz_mindlin": ("youngs_modulus_pa", "poisson_ratio", "restitution"),
}

#: lifter cross-sections (``mill.lifters.profile``), millacoustic.dem.geometry.PROFILES
LIFTER_PROFILES = ("rectangular", "round", "trapezoid")


# ------------------------------------------------------------------ the sections
@dataclass(frozen=True, kw_only=True)
class Lifters:
    """``mill.lifters``: bars on the shell, evenly spaced."""

    count: int = key(int, 0, 0, 360, help="lifter bars (0: a smooth shell)")
    height_m: float = key(float, 0.05, 0.0, 10.0, lo_open=True, unit="m", help="radial height")
    thickness_m: float = key(
        float,
        0.012,
        0.0,
        10.0,
        lo_open=True,
        unit="m",
        help="thickness along the shell (trapezoid: of its top)",
    )
    angle_deg: float = key(
        float,
        90.0,
        10.0,
        170.0,
        unit="deg",
        help="face angle to the local tangent (rectangular: the bar's axis; trapezoid: its "
        "faces, [15, 90]; round: 90)",
    )
    offset_deg: float = key(
        float, 0.0, -360.0, 360.0, unit="deg", help="mill-frame theta of the first lifter"
    )
    profile: str = key(
        str,
        "rectangular",
        choices=LIFTER_PROFILES,
        help="cross-section: rectangular bar, round bar (diameter height_m), trapezoid "
        "(faces at angle_deg, top thickness_m wide)",
    )
    top_radius_m: float = key(
        float,
        0.0,
        0.0,
        10.0,
        unit="m",
        help="radius of the rounded top edges (0: sharp; at most thickness_m / 2, trapezoid "
        "thickness_m / (2 tan(angle_deg / 2)); round: 0)",
    )


@dataclass(frozen=True, kw_only=True)
class Mill:
    """``mill``: the drum."""

    diameter_m: float = key(float, _REQ, 0.05, 20.0, unit="m", help="inner shell diameter")
    length_m: float = key(float, _REQ, 0.0, 20.0, lo_open=True, unit="m", help="inner length")
    speed_rpm: float | None = key(
        float, None, 0.0, 600.0, unit="rpm", help="mill speed (or speed_fraction_critical)"
    )
    speed_fraction_critical: float | None = key(
        float, None, 0.0, 3.0, help="speed / critical speed (or speed_rpm)"
    )
    gravity_m_s2: float = key(
        float, 9.81, 0.0, 1000.0, lo_open=True, unit="m/s^2", help="gravitational acceleration"
    )
    lifters: Lifters = _subsection(Lifters, "the lifters (below)")

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m


@dataclass(frozen=True, kw_only=True)
class Charge:
    """``charge``: the balls; exactly one of ``filling``, ``count`` and ``positions_m``."""

    filling: float | None = key(
        float, None, 0.0, 0.6, lo_open=True, help="bulk volume fraction of the mill at rest"
    )
    count: int | None = key(int, None, 1, 1_000_000, help="number of balls")
    positions_m: tuple | None = key(list, None, unit="m", help="ball centres, lab frame")
    ball_diameter_m: float = key(float, _REQ, 0.0, 1.0, lo_open=True, unit="m", help="diameter")
    ball_diameter_spread: float = key(
        float, 0.0, 0.0, 0.3, help="relative standard deviation of the diameter"
    )
    ball_density_kg_m3: float = key(
        float, _REQ, 1.0, 30000.0, unit="kg/m^3", help="density of the balls' material"
    )
    porosity: float | str = key(
        float, "auto", 0.05, 0.8, auto=True, help="bulk voids fraction (auto: 0.40 3D, 0.18 2D)"
    )
    velocities_m_s: tuple | None = key(
        list, None, unit="m/s", help="initial velocities with positions_m"
    )


@dataclass(frozen=True, kw_only=True)
class Contact:
    """``contact``: the contact law (the four linear keys are required for ``model: linear``,
    the three material keys for ``hertz_mindlin``; checked in :func:`from_dict`)."""

    normal_stiffness_n_m: float | None = key(
        float, None, 0.0, 1e12, lo_open=True, unit="N/m", help="k_n (linear)"
    )
    tangential_stiffness_n_m: float | None = key(
        float, None, 0.0, 1e12, unit="N/m", help="k_t (linear)"
    )
    normal_damping_ratio: float | None = key(float, None, 0.0, 20.0, help="normal (linear)")
    tangential_damping_ratio: float | None = key(float, None, 0.0, 20.0, help="tangential (linear)")
    friction: float = key(float, _REQ, 0.0, 10.0, help="Coulomb friction coefficient")
    clamp_normal_force: bool = key(bool, True, help="no attractive normal (dashpot) force")
    model: str = key(str, "linear", choices=CONTACT_MODELS, help="contact model")
    youngs_modulus_pa: float | None = key(
        float, None, 1e3, 1e13, unit="Pa", help="balls' Young's modulus (hertz_mindlin)"
    )
    poisson_ratio: float | None = key(
        float, None, -1.0, 0.5, help="balls' Poisson ratio (hertz_mindlin)"
    )
    restitution: float | None = key(
        float, None, 0.0, 1.0, lo_open=True, help="coefficient of restitution (hertz_mindlin)"
    )
    wall_youngs_modulus_pa: float | None = key(
        float, None, 1e3, 1e13, unit="Pa", help="shell and lifters (none: the balls')"
    )
    wall_poisson_ratio: float | None = key(
        float, None, -1.0, 0.5, help="shell and lifters (none: the balls')"
    )
    max_impact_speed_m_s: float | str = key(
        float, "auto", 0.0, 1e3, lo_open=True, auto=True, unit="m/s", help="for the Hertz auto dt"
    )
    rolling_friction: float = key(float, 0.0, 0.0, 1.0, help="rolling resistance (0: none)")


@dataclass(frozen=True, kw_only=True)
class Simulation:
    """``simulation``: the run."""

    dimensions: int = key(int, 2, choices=(2, 3), help="2: a slice of the mill; 3: all of it")
    duration_s: float = key(
        float, _REQ, 0.0, 1e5, lo_open=True, unit="s", help="recorded time, after settling"
    )
    settle_s: float = key(float, 5.0, 0.0, 1e5, unit="s", help="settling time, not recorded")
    dt_s: float | str = key(
        float, "auto", 0.0, 1.0, lo_open=True, auto=True, unit="s", help="time step"
    )
    dt_fraction: float = key(
        float, 0.01, 0.0, 0.2, lo_open=True, help="auto dt / the shortest contact period"
    )
    seed: int = key(int, 0, 0, 2**63 - 1, help="seed of the random placement")
    slice_scale: float | str = key(
        float,
        "auto",
        0.0,
        1e6,
        lo_open=True,
        auto=True,
        help="2D: slices the length holds (auto: from filling; 1 for count or positions_m)",
    )


@dataclass(frozen=True, kw_only=True)
class Output:
    """``output``: what sim.h5 records."""

    shell_bins: int = key(int, 72, 1, 36000, help="mill-frame theta bins of /shell/load")
    load_rate_hz: float | str = key(
        float, "auto", 0.0, 1e7, lo_open=True, auto=True, unit="Hz", help="load-field rate"
    )
    snapshot_rate_hz: float = key(float, 20.0, 0.0, 1e6, unit="Hz", help="snapshots (0: none)")
    shell_orders: int | str = key(
        int,
        "auto",
        0,
        4096,
        auto=True,
        help="orders of the exact-angle shell load (auto: shell_bins / 2; 0: off)",
    )


@dataclass(frozen=True, kw_only=True)
class Microphones:
    """``microphones``: where synth hears the shell."""

    theta_deg: tuple = key(list, (7.5,), unit="deg", help="mill-frame microphone angles")


@dataclass(frozen=True, kw_only=True)
class Materials:
    """``materials``: for ``synth --pulse hertz`` only."""

    ball_youngs_modulus_pa: float = key(
        float, 12e9, 1e3, 1e13, unit="Pa", help="balls (birch along the grain)"
    )
    ball_poisson_ratio: float = key(float, 0.3, -1.0, 0.5, help="balls")
    shell_youngs_modulus_pa: float = key(float, 200e9, 1e3, 1e13, unit="Pa", help="shell (steel)")
    shell_poisson_ratio: float = key(float, 0.29, -1.0, 0.5, help="shell")


def _section_field(cls: type, *, required: bool = False) -> Any:
    if required:
        return field(metadata={_SECTION: cls})
    return field(default_factory=cls, metadata={_SECTION: cls})


@dataclass(frozen=True)
class Config:
    """A validated simulate configuration. ``text`` is the YAML it came from (provenance)."""

    mill: Mill = _section_field(Mill, required=True)
    charge: Charge = _section_field(Charge, required=True)
    contact: Contact = _section_field(Contact, required=True)
    simulation: Simulation = _section_field(Simulation, required=True)
    output: Output = _section_field(Output)
    microphones: Microphones = _section_field(Microphones)
    materials: Materials = _section_field(Materials)
    source: str = "<config>"
    text: str = ""

    # -- derived quantities -------------------------------------------------------
    @property
    def critical_speed_rpm(self) -> float:
        return critical_speed_rpm(
            self.mill.diameter_m, self.charge.ball_diameter_m, self.mill.gravity_m_s2
        )

    @property
    def speed_rpm(self) -> float:
        """Mill speed in rpm, whichever of the two keys was given."""
        if self.mill.speed_rpm is not None:
            return self.mill.speed_rpm
        return self.mill.speed_fraction_critical * self.critical_speed_rpm

    @property
    def omega_rad_s(self) -> float:
        return self.speed_rpm * 2.0 * math.pi / 60.0

    @property
    def fraction_critical(self) -> float:
        return self.speed_rpm / self.critical_speed_rpm

    @property
    def porosity(self) -> float:
        p = self.charge.porosity
        return DEFAULT_POROSITY[self.simulation.dimensions] if p == "auto" else float(p)

    @property
    def ball_count(self) -> int:
        """Number of balls: ``count``, ``len(positions_m)`` or from ``filling`` (module doc)."""
        c = self.charge
        if c.count is not None:
            return c.count
        if c.positions_m is not None:
            return len(c.positions_m)
        r = 0.5 * c.ball_diameter_m
        R = self.mill.radius_m
        if self.simulation.dimensions == 3:
            solid = c.filling * math.pi * R**2 * self.mill.length_m * (1.0 - self.porosity)
            return max(1, round(solid / (4.0 / 3.0 * math.pi * r**3)))
        solid = c.filling * math.pi * R**2 * (1.0 - self.porosity)
        return max(1, round(solid / (math.pi * r**2)))


def _derive_spec() -> tuple[dict[str, dict[str, Key]], dict[str, Key], tuple, tuple]:
    spec: dict[str, dict[str, Key]] = {}
    paths: dict[str, Key] = {}
    sections, required = [], []
    for f in dataclasses.fields(Config):
        if _SECTION not in f.metadata:
            continue
        sections.append(f.name)
        if f.default_factory is dataclasses.MISSING:
            required.append(f.name)
        todo = [(f.name, f.name, f.metadata[_SECTION])]
        while todo:
            name, path, cls = todo.pop(0)
            spec[name] = _keys(cls)
            for g in dataclasses.fields(cls):
                if _SECTION in g.metadata:
                    todo.append((g.name, f"{path}.{g.name}", g.metadata[_SECTION]))
                else:
                    paths[f"{path}.{g.name}"] = g.metadata[_KEY]
    return spec, paths, tuple(sections), tuple(required)


#: the keys of each section (``SPEC["lifters"]``: ``mill.lifters``), from the dataclasses
SPEC: dict[str, dict[str, Key]]
#: every key by its dotted name (``"mill.lifters.count"``), in the order of the dataclasses
KEYS: dict[str, Key]
SPEC, KEYS, SECTIONS, SECTIONS_REQUIRED = _derive_spec()


def default(name: str) -> Any:
    """The default of the key ``name`` (``"output.shell_bins"``), for functions that share it."""
    try:
        k = KEYS[name]
    except KeyError:
        raise ConfigError(f"unknown key {name!r}{_nearest(name, list(KEYS))}") from None
    if k.required:
        raise ConfigError(f"key {name!r} is required and has no default")
    return k.default


def _nearest(name: str, known: Sequence[str]) -> str:
    m = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f"; did you mean {m[0]!r}?" if m else f"; known keys: {', '.join(known)}"


def slice_scale(cfg: Config, n_balls_2d: int, ball_volume_m3: float) -> float:
    """How many 2D slices stand for the mill's length (``simulation.slice_scale``).

    ``auto`` with ``charge.filling``: ``length_m / t_slice``, where ``t_slice`` is the axial
    length of a 3D bed at porosity 0.40 that holds the slice's solid volume, so that the 2D
    charge has the mass of the 3D one. ``auto`` with ``charge.count`` or ``positions_m``:
    1 (the scene is what it is, not a slice of a filled mill; its forces are the slice's
    own). A number: that scale. The fluctuating forces of the slices combine like
    independent impacts (``millacoustic.synthesis.slices``).
    """
    given = cfg.simulation.slice_scale
    if given != "auto":
        return float(given)
    if cfg.charge.filling is None:
        return 1.0
    bed_area = cfg.charge.filling * math.pi * cfg.mill.radius_m**2
    t_slice = n_balls_2d * ball_volume_m3 / (bed_area * (1.0 - DEFAULT_POROSITY[3]))
    return cfg.mill.length_m / t_slice
