"""The ``simulate`` configuration: YAML -> validated, frozen dataclasses.

Each key is declared once, as a field of its section's dataclass (:func:`key`: type,
default, unit, allowed range, meaning); the validation (:data:`SPEC`), the dataclasses'
defaults, ``millac simulate --keys`` and the table of ``docs/schema.md``
(:func:`config_table`) are derived from that declaration. Unknown keys are errors that
suggest the nearest known key; values outside their physical range are errors that name
the key, the value and the allowed range.

Critical speed
--------------
The critical speed is the speed at which a ball of diameter ``d`` touching the shell of
a mill of inner diameter ``D`` is just held against the shell at the top:
``omega_c^2 (D - d) / 2 = g``, i.e. ``N_c = 60 / (2 pi) sqrt(2 g / (D - d))`` rpm,
which for g = 9.81 m/s^2 is the familiar ``N_c = 42.3 / sqrt(D - d)`` (D, d in m).
For the paper's mill (D = 1.524 m, d = 50.6 mm) N_c = 34.85 rpm and 24 rpm is 68.9 %.

Ball count from ``filling``
---------------------------
``filling`` is the bulk fraction of the mill volume occupied by the charge at rest
(balls and voids). In 3D, ``count = filling * V_mill * (1 - porosity) / V_ball`` with
``porosity`` 0.40 by default (random packing of spheres): the paper's mill then holds
1475 balls. In 2D the disks' centres lie in one plane and the same rule is applied to
areas, ``count = filling * A_mill * (1 - porosity) / (pi r^2)`` with the areal porosity of
a random dense disk packing, 0.18 by default; the paper's mill then holds 223 balls in the
slice, and the slice stands for ``length_m / slice_thickness_m`` such slices, where the
slice thickness holds the same solid volume as the 3D bed (see :func:`slice_scale`).
"""

from __future__ import annotations

import dataclasses
import difflib
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

log = logging.getLogger("millac")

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


# ------------------------------------------------------------------ the keys as text
#: the markers around the generated table in docs/schema.md
TABLE_BEGIN = (
    "<!-- the configuration keys: generated from millacoustic/config.py by "
    "`python -m millacoustic.config docs/schema.md`; do not edit by hand -->"
)
TABLE_END = "<!-- end of the generated configuration keys -->"


def config_table() -> str:
    """Every key as a row of the markdown table in docs/schema.md: name, default, unit,
    allowed values, meaning."""
    rows = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for name, k in KEYS.items():
        rows.append(f"| `{name}` | {k.default_text()} | {k.unit} | {k.range_text()} | {k.help} |")
    return "\n".join(rows) + "\n"


def with_config_table(text: str, source: str = "docs/schema.md") -> str:
    """``text`` with the part between :data:`TABLE_BEGIN` and :data:`TABLE_END` replaced
    by :func:`config_table`."""
    try:
        head, rest = text.split(TABLE_BEGIN + "\n", 1)
        _, tail = rest.split(TABLE_END, 1)
    except ValueError:
        raise ConfigError(f"{source}: the markers of the configuration table are missing") from None
    return f"{head}{TABLE_BEGIN}\n{config_table()}{TABLE_END}{tail}"


def keys_text() -> str:
    """Every key on one line (``millac simulate --keys``): name, default, unit, allowed, meaning."""
    lines = [f"{'key':<34} {'default':<9} {'unit':<7} {'allowed':<19} meaning"]
    for name, k in KEYS.items():
        lines.append(f"{name:<34} {k.default_text():<9} {k.unit:<7} {k.range_text():<19} {k.help}")
    return "\n".join(lines)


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


# ------------------------------------------------------------------ parsing
class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, but a key given twice in one mapping is an error.

    (PyYAML keeps the last value silently: a second ``mill:`` section would replace the
    first one whole.)
    """

    source = "<config>"

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                try:
                    key = self.construct_object(key_node, deep=True)
                    hash(key)
                except TypeError:
                    continue  # an unhashable key: PyYAML's own error follows
                if key in seen:
                    raise ConfigError(
                        f"{self.source}: line {key_node.start_mark.line + 1}: key {key!r} "
                        f"is given twice (first on line {seen[key]}); give it once"
                    )
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def safe_load_unique(text: str, source: str = "<config>"):
    """``yaml.safe_load`` that refuses duplicate keys (:class:`_UniqueKeyLoader`).

    Raises
    ------
    ConfigError
        A duplicate key (naming it and both lines) or invalid YAML.
    """

    class Loader(_UniqueKeyLoader):
        pass

    Loader.source = source
    try:
        return yaml.load(text, Loader=Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{source}: not valid YAML ({where}{problem})") from None
    except RecursionError:
        raise ConfigError(f"{source}: not valid YAML (nested too deeply)") from None


def _nearest(name: str, known: Sequence[str]) -> str:
    m = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f"; did you mean {m[0]!r}?" if m else f"; known keys: {', '.join(known)}"


def _check_value(source: str, where: str, key: Key, value: Any) -> Any:
    """Coerce and range-check one value; raise ConfigError naming it."""
    loc = f"{source}: {where}"
    if value is None and key.default is None:
        return None
    if key.auto and isinstance(value, str):
        if value.strip().lower() == "auto":
            return "auto"
        try:  # PyYAML reads 1e-4 (no dot) as a string
            value = float(value)
        except (ValueError, OverflowError):
            raise ConfigError(f"{loc} = {value!r}; expected a number or 'auto'") from None
    t = key.type
    if t is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{loc} = {value!r}; expected true or false")
        return value
    if t is int:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or (isinstance(value, float) and (not math.isfinite(value) or value != int(value)))
        ):
            raise ConfigError(f"{loc} = {value!r}; expected an integer")
        value = int(value)
    elif t is float:
        if isinstance(value, str):  # PyYAML reads 1.0e9 (no exponent sign) as a string
            try:
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{loc} = {value!r}; expected a number")
        try:
            value = float(value)
        except OverflowError:
            raise ConfigError(f"{loc} = {value!r}; expected a finite number") from None
        if not math.isfinite(value):
            raise ConfigError(f"{loc} = {value!r}; expected a finite number")
    elif t is list:
        if not isinstance(value, (list, tuple)):
            value = [value]
        return value
    elif t is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{loc} = {value!r}; expected a mapping of keys")
        return value
    if key.choices is not None and value not in key.choices:
        raise ConfigError(f"{loc} = {value!r}; allowed values: {list(key.choices)}")
    lo_bad = key.lo is not None and (value <= key.lo if key.lo_open else value < key.lo)
    hi_bad = key.hi is not None and value > key.hi
    if lo_bad or hi_bad:
        raise ConfigError(f"{loc} = {value!r} is out of range; allowed {key.range_text()}")
    return value


def _section(source: str, name: str, raw: Any, spec: Mapping[str, Key]) -> dict[str, Any]:
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{source}: section '{name}' must be a mapping of keys, got {raw!r}")
    for k in raw:
        if k not in spec:
            raise ConfigError(f"{source}: unknown key '{name}.{k}'{_nearest(str(k), list(spec))}")
    out = {}
    for k, key in spec.items():
        if k in raw:
            out[k] = _check_value(source, f"{name}.{k}", key, raw[k])
        elif key.default is _REQ:
            raise ConfigError(f"{source}: required key '{name}.{k}' is missing")
        else:
            out[k] = key.default
    return out


def _points(source: str, where: str, value, dims: int) -> tuple:
    try:
        pts = tuple(tuple(float(c) for c in p) for p in value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(
            f"{source}: {where} must be a list of [x, y{', z' if dims == 3 else ''}] points in m"
        ) from None
    for i, p in enumerate(pts):
        if len(p) != dims or not all(math.isfinite(c) for c in p):
            raise ConfigError(
                f"{source}: {where}[{i}] = {list(p)}; expected {dims} finite "
                f"coordinates in m for dimensions = {dims}"
            )
    return pts


def _check_profile(source: str, lift: dict, pitch: float) -> None:
    """The lifter profile's own ranges: a round bar has no faces or edges, a trapezoid's
    faces widen it towards the shell (angle at most 90) and must fit the pitch, a rounded
    edge must fit the top."""
    prof, ang, top = lift["profile"], lift["angle_deg"], lift["top_radius_m"]
    h, w = lift["height_m"], lift["thickness_m"]
    key = f"{source}: mill.lifters"
    if prof == "round":
        if ang != 90.0:
            raise ConfigError(
                f"{key}.angle_deg = {ang}: a round bar has no face angle; "
                "remove the key or give 90 (or use profile: trapezoid)"
            )
        if top != 0.0:
            raise ConfigError(
                f"{key}.top_radius_m = {top}: a round bar is round already (its radius is "
                "height_m / 2); remove the key or give 0"
            )
        if h >= pitch:
            raise ConfigError(
                f"{key}.height_m = {h} (the round bar's diameter) is wider than the lifter "
                f"pitch {pitch:.4g} m"
            )
        return
    sin_a = math.sin(math.radians(ang))
    if prof == "trapezoid":
        if not 15.0 <= ang <= 90.0:
            raise ConfigError(
                f"{key}.angle_deg = {ang}: a trapezoid's face angle to the tangent must be "
                "in [15, 90] deg (90: a radial bar)"
            )
        base = w + 2.0 * h * math.cos(math.radians(ang)) / sin_a
        if base >= pitch:
            raise ConfigError(
                f"{key}: the trapezoid's foot, {base:.4g} m wide (thickness_m = {w} at the "
                f"top, angle_deg = {ang}), is wider than the lifter pitch {pitch:.4g} m; "
                "raise angle_deg or lower height_m"
            )
        top_max = 0.5 * w * sin_a / (1.0 - math.cos(math.radians(ang)))
    else:
        top_max = 0.5 * w
    top_max = min(top_max, h / sin_a if prof == "rectangular" else h)
    if top > top_max:
        raise ConfigError(
            f"{key}.top_radius_m = {top} does not fit the lifter's top "
            f"(thickness_m = {w}, height_m = {h}, angle_deg = {ang}); allowed [0, {top_max:.4g}] m"
        )


def from_dict(data: Mapping[str, Any], *, source: str = "<config>", text: str = "") -> Config:
    """Validate a parsed configuration mapping; see the module docstring for the rules."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a mapping of sections, got {type(data).__name__}")
    for s in data:
        if s not in SECTIONS:
            raise ConfigError(f"{source}: unknown section '{s}'{_nearest(str(s), SECTIONS)}")
    for s in SECTIONS_REQUIRED:
        if s not in data:
            raise ConfigError(f"{source}: required section '{s}' is missing")
    mill = _section(source, "mill", data["mill"], SPEC["mill"])
    lift = _section(source, "mill.lifters", mill.pop("lifters"), SPEC["lifters"])
    charge = _section(source, "charge", data["charge"], SPEC["charge"])
    contact = _section(source, "contact", data["contact"], SPEC["contact"])
    sim = _section(source, "simulation", data["simulation"], SPEC["simulation"])
    out = _section(source, "output", data.get("output"), SPEC["output"])
    mics = _section(source, "microphones", data.get("microphones"), SPEC["microphones"])
    mat = _section(source, "materials", data.get("materials"), SPEC["materials"])

    for k in CONTACT_REQUIRED[contact["model"]]:
        if contact[k] is None:
            raise ConfigError(
                f"{source}: required key 'contact.{k}' is missing "
                f"(contact.model = {contact['model']})"
            )
    # exactly one speed key
    if (mill["speed_rpm"] is None) == (mill["speed_fraction_critical"] is None):
        raise ConfigError(
            f"{source}: give exactly one of 'mill.speed_rpm' and 'mill.speed_fraction_critical'"
        )
    # exactly one way of placing the charge
    given = [k for k in ("filling", "count", "positions_m") if charge[k] is not None]
    if len(given) != 1:
        raise ConfigError(
            f"{source}: give exactly one of 'charge.filling', 'charge.count' and "
            f"'charge.positions_m' (got {given or 'none'})"
        )
    dims = sim["dimensions"]
    if charge["positions_m"] is not None:
        charge["positions_m"] = _points(source, "charge.positions_m", charge["positions_m"], dims)
    if charge["velocities_m_s"] is not None:
        if charge["positions_m"] is None:
            raise ConfigError(f"{source}: 'charge.velocities_m_s' needs 'charge.positions_m'")
        v = _points(source, "charge.velocities_m_s", charge["velocities_m_s"], dims)
        if len(v) != len(charge["positions_m"]):
            raise ConfigError(
                f"{source}: charge.velocities_m_s has {len(v)} rows for "
                f"{len(charge['positions_m'])} positions"
            )
        charge["velocities_m_s"] = v
    R = 0.5 * mill["diameter_m"]
    d = charge["ball_diameter_m"]
    if d * (1 + 3 * charge["ball_diameter_spread"]) >= R:
        raise ConfigError(
            f"{source}: charge.ball_diameter_m = {d} does not fit a mill of "
            f"diameter {mill['diameter_m']} m; allowed (0, {R / 2:.4g}] m"
        )
    if lift["count"] > 0:
        if lift["height_m"] + d >= R:
            raise ConfigError(
                f"{source}: mill.lifters.height_m = {lift['height_m']} leaves no "
                f"room for a ball; allowed (0, {R - d:.4g}) m for this mill and ball"
            )
        pitch = 2 * math.pi * R / lift["count"]
        if lift["thickness_m"] >= pitch:
            raise ConfigError(
                f"{source}: mill.lifters.thickness_m = {lift['thickness_m']} is "
                f"wider than the lifter pitch {pitch:.4g} m"
            )
        _check_profile(source, lift, pitch)
    mic = mics["theta_deg"]
    try:
        mic = tuple(float(x) for x in mic)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(
            f"{source}: microphones.theta_deg = {mic!r}; expected a list of angles in degrees"
        ) from None
    if not mic or not all(math.isfinite(x) for x in mic):
        raise ConfigError(f"{source}: microphones.theta_deg = {list(mic)}; need finite angles")

    cfg = Config(
        mill=Mill(lifters=Lifters(**lift), **mill),
        charge=Charge(**charge),
        contact=Contact(**contact),
        simulation=Simulation(**sim),
        output=Output(**out),
        microphones=Microphones(theta_deg=tuple(x % 360.0 for x in mic)),
        materials=Materials(**mat),
        source=source,
        text=text,
    )
    if cfg.charge.filling is not None and cfg.ball_count < 1:
        raise ConfigError(f"{source}: charge.filling = {cfg.charge.filling} holds no ball")
    _warn_unusual(cfg)
    return cfg


#: fewer balls than this from ``charge.filling`` is warned about (not a charge)
FEW_BALLS = 10


def _warn_unusual(cfg: Config) -> None:
    """Warnings for a valid but probably unintended configuration."""
    src = cfg.source
    fc = cfg.fraction_critical
    if fc > 1.0:
        log.warning(
            "%s: the mill turns at %.0f %% of its critical speed (%.4g of %.4g rpm): the "
            "charge centrifuges onto the shell and hardly tumbles; intended?",
            src,
            100 * fc,
            cfg.speed_rpm,
            cfg.critical_speed_rpm,
        )
    if cfg.charge.filling is not None and cfg.ball_count < FEW_BALLS:
        log.warning(
            "%s: charge.filling = %g gives %d ball%s in this mill (%dD): not a charge; "
            "intended? (charge.count or positions_m place single balls)",
            src,
            cfg.charge.filling,
            cfg.ball_count,
            "" if cfg.ball_count == 1 else "s",
            cfg.simulation.dimensions,
        )


def parse_override(item: str) -> tuple[list[str], Any]:
    """Parse one ``--set section.key=value`` (the value is YAML: ``3``, ``true``, ``[1, 2]``)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected section.key=value, e.g. mill.speed_rpm=20")
    lhs, rhs = item.split("=", 1)
    path = [p.strip() for p in lhs.strip().split(".") if p.strip()]
    if len(path) < 2:
        raise ConfigError(f"--set {item!r}: expected section.key=value, e.g. mill.speed_rpm=20")
    try:
        value = yaml.safe_load(rhs) if rhs.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {item!r}: value is not valid YAML ({exc})") from None
    return path, value


def apply_overrides(data: dict, overrides: Sequence[str]) -> dict:
    """Apply ``--set`` items to a parsed configuration mapping (in place; returned).

    Setting one of a mutually exclusive pair (``speed_rpm`` / ``speed_fraction_critical``,
    ``filling`` / ``count`` / ``positions_m``) replaces the one the file gives (and says
    so); setting both of a pair with ``--set``, or one key twice, is an error.

    Raises
    ------
    ConfigError
        Conflicting or repeated ``--set`` items, naming both.
    """
    exclusive = {
        ("mill", "speed_rpm"): [("mill", "speed_fraction_critical")],
        ("mill", "speed_fraction_critical"): [("mill", "speed_rpm")],
        ("charge", "filling"): [("charge", "count"), ("charge", "positions_m")],
        ("charge", "count"): [("charge", "filling"), ("charge", "positions_m")],
        ("charge", "positions_m"): [("charge", "filling"), ("charge", "count")],
    }
    given: dict[tuple, str] = {}
    for item in overrides:
        path, value = parse_override(item)
        key = tuple(path)
        if key in given:
            raise ConfigError(
                f"--set {item!r}: {'.'.join(path)} is already set by --set {given[key]!r}"
            )
        for other in exclusive.get(key, []):
            if other in given and value is not None:  # `key=null` unsets, it sets nothing
                raise ConfigError(
                    f"--set {item!r} conflicts with --set {given[other]!r}: give only one "
                    f"of {'.'.join(path)} and {'.'.join(other)}"
                )
        if value is not None:
            given[key] = item
        node = data
        for p in path[:-1]:
            if node.get(p) is None:
                node[p] = {}
            node = node[p]
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: '{p}' is not a section")
        node[path[-1]] = value
        for sec, k in exclusive.get(key, []):
            sect = data.get(sec)
            if isinstance(sect, dict) and sect.get(k) is not None:
                log.info("--set %s replaces %s.%s = %r of the file", item, sec, k, sect[k])
            if isinstance(sect, dict):
                sect.pop(k, None)
    return data


def load_config(path: str | Path, overrides: Sequence[str] = ()) -> Config:
    """Read, override and validate a YAML configuration file.

    Parameters
    ----------
    path : path-like
        YAML file laid out as in docs/schema.md.
    overrides : sequence of str
        ``section.key=value`` items applied before validation.

    Raises
    ------
    ConfigError
        Naming the file, the key, the value and the allowed range.
    """
    p = Path(path)
    text = read_text_file(p, "configuration")
    data = safe_load_unique(text, str(p))
    if data is None:
        raise ConfigError(f"{p}: the configuration is empty")
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of sections at the top level")
    if overrides:
        data = apply_overrides(data, overrides)
        text = (
            f"# {p} with --set overrides:\n"
            + "".join(f"#   {o}\n" for o in overrides)
            + yaml.safe_dump(data, sort_keys=False)
        )
    return from_dict(data, source=str(p), text=text)


def load_config_text(text: str, *, source: str = "<config>") -> Config:
    """Validate a configuration from YAML text (e.g. the ``config`` attribute of sim.h5)."""
    data = safe_load_unique(text, source)
    return from_dict(data or {}, source=source, text=text)


#: a text file larger than this is not a configuration, bytes
MAX_TEXT_BYTES = 16 << 20


def read_text_file(p: Path, what: str) -> str:
    """The UTF-8 text of ``p``; a missing, huge or binary file is a ConfigError naming it."""
    try:
        if p.is_dir():
            raise ConfigError(f"{p}: is a folder, expected a YAML {what} file")
        if p.stat().st_size > MAX_TEXT_BYTES:
            raise ConfigError(f"{p}: {p.stat().st_size} bytes is too large for a YAML {what} file")
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the {what} ({exc.strerror or exc})") from None
    if b"\0" in raw:
        raise ConfigError(f"{p}: is a binary file, not a YAML {what} (docs/schema.md)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: is not UTF-8 text (byte {exc.start}); expected a YAML {what}"
        ) from None


if __name__ == "__main__":  # python -m millacoustic.config docs/schema.md
    import sys

    for arg in sys.argv[1:] or ["docs/schema.md"]:
        doc = Path(arg)
        doc.write_text(with_config_table(doc.read_text(), arg))
