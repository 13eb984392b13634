"""Placeholder: the fit_tf stage is being built."""

from .errors import MillacError


def fit_tf(*args, **kwargs):
    raise MillacError("fit_tf is not implemented yet")
