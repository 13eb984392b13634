"""Small scenes for the DEM tests (re-exported from millacoustic.dem.probe)."""

from millacoustic.dem.probe import M_BALL, R_BALL, scene
from millacoustic.dem.probe import head_on_collision as collide

__all__ = ["M_BALL", "R_BALL", "collide", "scene"]
