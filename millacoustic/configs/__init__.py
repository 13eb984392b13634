"""The example configurations, installed with the package.

``configs/`` of the repository holds the same files (a test keeps the two in step);
``millac init-config PATH --example NAME`` writes one of them to start from.
"""

from __future__ import annotations

from importlib import resources

__all__ = ["example_names", "example_text"]


def example_names() -> list[str]:
    """Names of the example configurations (file stems), sorted."""
    return sorted(
        p.name[: -len(".yaml")]
        for p in resources.files(__name__).iterdir()
        if p.name.endswith(".yaml")
    )


def example_text(name: str) -> str:
    """The YAML text of the example ``name`` (e.g. ``"hosseini2011"``).

    Raises
    ------
    KeyError
        ``name`` is not one of :func:`example_names`.
    """
    names = example_names()
    if name not in names:
        raise KeyError(name)
    return resources.files(__name__).joinpath(f"{name}.yaml").read_text()
