"""One exception hierarchy for millac.

Every error that a user can cause derives from :class:`MillacError`. The command line
prints its message on one line and exits with a non-zero status, without a traceback.
Messages name the file, the key or dataset, the value and the allowed range or the fix.
"""


class MillacError(Exception):
    """Base class of every user-facing millac error."""

    exit_code = 2


class ConfigError(MillacError):
    """A configuration key is unknown, missing or out of its physical range."""


class ParameterError(MillacError, ValueError):
    """A function argument is malformed (shape, range, type)."""


class SchemaError(MillacError):
    """A stage file does not follow the docs/schema.md layout."""


class SimulationError(MillacError):
    """A simulation blew up or cannot proceed (NaN, a ball leaving the drum)."""

    exit_code = 3


class OutputExistsError(MillacError):
    """An output exists and ``--force`` was not given."""
