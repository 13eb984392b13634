"""Placeholder: the simulate stage is being built."""

from .errors import MillacError


def simulate(*args, **kwargs):
    raise MillacError("simulate is not implemented yet")
