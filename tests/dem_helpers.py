"""Small scenes for the DEM tests (re-exported from dem_probe.py)."""

from dem_probe import M_BALL, R_BALL, scene
from dem_probe import head_on_collision as collide

__all__ = ["M_BALL", "PAPER_CONTACT", "R_BALL", "collide", "scene", "turning_drum"]

#: the config section ``contact`` of the paper's reference case (configs/hosseini2011.yaml)
PAPER_CONTACT = {
    "normal_stiffness_n_m": 1e4,
    "tangential_stiffness_n_m": 2e4,
    "normal_damping_ratio": 0.3,
    "tangential_damping_ratio": 0.4,
    "friction": 0.5,
}


def turning_drum(n: int, *, dims: int = 3, dt: float = 1e-4, length: float = 0.15):
    """``n`` balls in a 0.6 m drum with 8 lifters, turning at 2.5 rad/s, friction 0.5,
    gravity along -y: every wall and the events in a few hundred steps."""
    return scene(
        n,
        dt=dt,
        mu=0.5,
        dims=dims,
        omega=2.5,
        gravity=(0.0, -9.81, 0.0),
        R=0.3,
        length=length,
        lifters=(8, 0.04, 0.012, 75.0, 10.0),
    )
