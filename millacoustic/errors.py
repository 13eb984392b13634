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


class OutputWriteError(MillacError):
    """An output cannot be written (a full disk, a quota, a size limit); nothing replaced."""

    exit_code = 1


class InvalidOutputError(MillacError):
    """What a stage computed is not valid (NaN or infinite values); nothing written."""

    exit_code = 1


class ResourceLimitError(MillacError):
    """A run would need more memory or time than its limit (``--max-memory-gb`` ...)."""


class Terminated(KeyboardInterrupt):
    """The process was asked to stop (SIGTERM, SIGHUP): handled like Ctrl-C."""
