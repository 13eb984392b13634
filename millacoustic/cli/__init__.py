"""The ``millac`` command line (entry point :func:`main`); see :mod:`.common`.

The group and its shared options are in :mod:`.common`; each command module registers its
command on the group when imported here, and imports only :mod:`.common`, so the
package has no import cycle.
"""

from .common import main

# The commands register themselves on ``main`` when their modules are imported.
from . import (  # noqa: E402, F401  isort: skip
    calibrate,
    compare,
    example_data,
    export,
    fit_tf,
    import_,
    infer,
    init_config,
    library,
    report,
    series,
    simulate,
    synth,
)

__all__ = ["main"]
