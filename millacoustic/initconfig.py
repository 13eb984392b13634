"""Writing an example configuration for the user to start from (``millac init-config``)."""

from __future__ import annotations

import os

from .configs import example_names, example_text
from .errors import ParameterError
from .schema import atomic_path


def write_example(path: str | os.PathLike, example: str = "hosseini2011", *, force=False):
    """Write the example configuration ``example`` to ``path`` (atomically).

    Raises
    ------
    ParameterError
        ``example`` is not one of :func:`millacoustic.configs.example_names`.
    OutputExistsError
        ``path`` exists and not ``force``.
    """
    names = example_names()
    if example not in names:
        raise ParameterError(f"--example {example!r} is not one of {names}")
    with atomic_path(path, force=force, suffix=".yaml") as tmp:
        tmp.write_text(example_text(example))
