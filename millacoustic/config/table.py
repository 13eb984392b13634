"""The configuration keys as text: the table of docs/schema.md and ``millac simulate
--keys``."""

from __future__ import annotations

from ..errors import ConfigError
from .keys import KEYS

__all__ = [
    "TABLE_BEGIN",
    "TABLE_END",
    "config_table",
    "keys_text",
    "with_config_table",
]


# ------------------------------------------------------------------ the keys as text
#: the markers around the generated table in docs/schema.md
TABLE_BEGIN = (
    "<!-- the configuration keys: generated from millacoustic/config/keys.py by "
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
