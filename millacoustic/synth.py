"""Placeholder: the synth stage is being built."""

from .errors import MillacError


def synth(*args, **kwargs):
    raise MillacError("synth is not implemented yet")
