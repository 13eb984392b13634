"""``python -m millacoustic.config docs/schema.md``: regenerate the table of the keys."""

from __future__ import annotations

import sys
from pathlib import Path

from .table import with_config_table

for arg in sys.argv[1:] or ["docs/schema.md"]:
    doc = Path(arg)
    doc.write_text(with_config_table(doc.read_text(), arg))
