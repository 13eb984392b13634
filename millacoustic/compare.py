"""Placeholder: the compare stage is being built."""

from .errors import MillacError


def compare(*args, **kwargs):
    raise MillacError("compare is not implemented yet")
