"""Slow, obviously correct twins of the fast kernels (re-exported from the per-stage files)."""
