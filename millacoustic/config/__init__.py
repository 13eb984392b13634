"""The ``simulate`` configuration: YAML -> validated, frozen dataclasses.

Each key is declared once, as a field of its section's dataclass (:func:`key`: type,
default, unit, allowed range, meaning); the validation (:data:`SPEC`), the dataclasses'
defaults, ``millac simulate --keys`` and the table of ``docs/schema.md``
(:func:`config_table`) are derived from that declaration. Unknown keys are errors that
suggest the nearest known key; values outside their physical range are errors that name
the key, the value and the allowed range.

The package: the key declarations, the sections and the lookups derived from them in
:mod:`.keys`; parsing, validation and ``--set`` overrides in :mod:`.parse`; the keys as
text in :mod:`.table`. Every name is importable from ``millacoustic.config``.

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

from . import keys, parse, table
from .keys import *  # noqa: F403
from .keys import _keys  # for the tests of the declarations
from .parse import *  # noqa: F403
from .parse import _section  # for the synthesis stage's section checks
from .table import *  # noqa: F403

__all__ = [*keys.__all__, *parse.__all__, *table.__all__, "_keys", "_section"]  # noqa: PLE0605
