"""An output must never be one of the inputs: :func:`refuse_output_onto_input`.

``synth sim.h5 bank.h5 -o sim.h5 --force`` would replace the simulation it reads with
its own signal; the same file may also be reached through another name (a symbolic or
hard link, ``./sim.h5``, a different case on a case-insensitive file system). Files are
compared by identity (device and inode, :func:`os.path.samefile`), and by resolved path
where the output does not exist yet.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from ..errors import OutputExistsError


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name the same file (by inode where both exist, else resolved)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, RuntimeError):
        return False


def refuse_output_onto_input(
    outputs: Mapping[str, str | os.PathLike | None],
    inputs: Mapping[str, str | os.PathLike | None],
) -> None:
    """Refuse an output that is one of the inputs, or two outputs that are one file.

    Parameters
    ----------
    outputs, inputs : mapping of str to path
        What each names (an option such as ``--output``, or an argument such as ``SIM``)
        to its path; ``None`` entries are skipped. Folders among the inputs are skipped
        (an output folder may hold the inputs beside the outputs).

    Raises
    ------
    OutputExistsError
        Naming both, before anything is written.
    """
    outs = [(k, Path(v)) for k, v in outputs.items() if v is not None and str(v) != "-"]
    ins = [(k, Path(v)) for k, v in inputs.items() if v is not None and str(v) != "-"]
    for ko, po in outs:
        for ki, pi in ins:
            if pi.is_dir():
                continue
            if same_file(po, pi):
                raise OutputExistsError(
                    f"{po}: the output ({ko}) is the input {ki} ({pi}); writing it would "
                    "replace what is read: choose another output path (nothing was written)"
                )
    for i, (ka, pa) in enumerate(outs):
        for kb, pb in outs[i + 1 :]:
            if same_file(pa, pb):
                raise OutputExistsError(
                    f"{pa}: {ka} and {kb} name the same file; give each its own path"
                )
