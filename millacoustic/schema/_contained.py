"""Stage files are self-contained: no external links, external storage or virtual datasets.

HDF5 lets a file hold, in place of its own data, a link into another file
(``h5py.ExternalLink``), a dataset whose bytes live in other files (external raw storage,
``Dataset.external``) or a dataset mapped from other files' datasets (a virtual dataset,
``Dataset.is_virtual``). Followed silently, any of them turns another file's bytes into a
stage's input without its hash in the provenance. Every reader of a stage file refuses
them, naming the file, the dataset and where it points (:func:`check_self_contained`).
Soft links (inside the file) are allowed and not walked, so a soft-link loop cannot
hang the check.
"""

from __future__ import annotations

import h5py

from ..errors import SchemaError

_FIX = (
    "stage files must hold their own data; copy the data into the file (h5py: read it "
    "and write it as a plain dataset), e.g. with h5repack, or rerun the stage that made it"
)


def check_self_contained(f: h5py.File, path) -> None:
    """Refuse a file that reads data from other files.

    Raises
    ------
    SchemaError
        An external link, a dataset with external storage, or a virtual dataset, named
        with the file and where it points.
    """
    seen: set[int] = set()
    stack: list[h5py.Group] = [f]
    while stack:
        group = stack.pop()
        key = hash(group.id)
        if key in seen:  # a group hard-linked twice (or into itself)
            continue
        seen.add(key)
        for name in group:
            link = group.get(name, getlink=True)
            where = f"{group.name.rstrip('/')}/{name}"
            if isinstance(link, h5py.ExternalLink):
                raise SchemaError(
                    f"{path}: {where} is an external link to {link.filename}:{link.path}; " + _FIX
                )
            if not isinstance(link, h5py.HardLink):
                continue  # a soft link: points inside this file, to an object walked anyway
            obj = group.get(name)
            if isinstance(obj, h5py.Group):
                stack.append(obj)
            elif isinstance(obj, h5py.Dataset):
                ext = obj.external
                if ext:
                    files = ", ".join(sorted({str(e[0]) for e in ext}))
                    raise SchemaError(
                        f"{path}: dataset {where} keeps its data in other files ({files}: "
                        "external storage); " + _FIX
                    )
                if obj.is_virtual:
                    files = ", ".join(sorted({str(s.file_name) for s in obj.virtual_sources()}))
                    raise SchemaError(
                        f"{path}: dataset {where} is a virtual dataset mapped from {files}; " + _FIX
                    )
