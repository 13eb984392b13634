"""Slow, obviously correct twins of the fast kernels (re-exported from the per-stage files)."""

from naive_synth import *  # noqa: F403
