"""The configuration from YAML: duplicate keys refused, each section checked against
its keys (:mod:`.keys`), cross-key checks (lifter profiles, microphones), ``--set``
overrides, and the frozen :class:`~.keys.Config`."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError
from .keys import (
    _REQ,
    CONTACT_REQUIRED,
    SECTIONS,
    SECTIONS_REQUIRED,
    SPEC,
    Charge,
    Config,
    Contact,
    Key,
    Lifters,
    Materials,
    Microphones,
    Mill,
    Output,
    Simulation,
    _nearest,
)

__all__ = [
    "FEW_BALLS",
    "MAX_TEXT_BYTES",
    "apply_overrides",
    "from_dict",
    "load_config",
    "load_config_text",
    "parse_override",
    "read_text_file",
    "safe_load_unique",
]


log = logging.getLogger("millac")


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
