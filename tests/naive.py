"""Slow, obviously correct twins of the fast kernels (re-exported from the per-stage files)."""

from naive_compare import *  # noqa: F403
from naive_dem import *  # noqa: F403
from naive_synth import *  # noqa: F403
from naive_tf import *  # noqa: F403
