"""Initial ball sizes and non-overlapping positions.

Random placement: the points of a square (2D) or cubic (3D) lattice of pitch
``1.1 d_max`` that lie inside the free space of the drum (clear of the shell, the lifters'
reach and the end walls) are jittered at random by up to a third of the spare pitch; the
``n`` lowest of them are used, so the charge starts as a loose bed and settles quickly.
A filling that needs more points than the drum holds is refused.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError


def ball_radii(n: int, diameter_m: float, spread: float, rng: np.random.Generator) -> np.ndarray:
    """Radii (m), shape (n,): ``d/2 (1 + spread N(0, 1))``, clipped to +-3 spread."""
    if spread <= 0:
        return np.full(n, 0.5 * diameter_m)
    z = np.clip(rng.standard_normal(n), -3.0, 3.0)
    return 0.5 * diameter_m * (1.0 + spread * z)


def random_positions(
    radius: np.ndarray,
    R: float,
    length: float,
    dims: int,
    free_r: float,
    rng: np.random.Generator,
    *,
    source: str = "<config>",
) -> np.ndarray:
    """Non-overlapping positions (n, 3) in m, z = 0 in 2D; see the module docstring.

    ``free_r`` is the radius (m) of the lifter-free core in which ball centres may lie
    (``R - lifter height - r_max`` or ``R - r_max`` for a smooth shell, less a margin).
    """
    n = radius.shape[0]
    d = 2.0 * float(radius.max())
    pitch = 1.1 * d
    jit = (pitch - d) / 3.0
    m = int(math.floor(free_r / pitch))
    g = np.arange(-m, m + 1) * pitch
    x, y = np.meshgrid(g, g, indexing="ij")
    x = x.ravel()
    y = y.ravel()
    keep = x**2 + y**2 <= (free_r - jit) ** 2
    x, y = x[keep], y[keep]
    if dims == 3:
        zs = np.arange(0.5 * d + jit, length - 0.5 * d - jit + 1e-12, pitch)
        if zs.size == 0:
            raise ConfigError(
                f"{source}: mill.length_m = {length} is shorter than a ball "
                f"({d:.4g} m); allowed length_m > {d + 2 * jit:.4g} m"
            )
        x = np.repeat(x, zs.size)
        y = np.repeat(y, zs.size)
        z = np.tile(zs, keep.sum())
    else:
        z = np.zeros_like(x)
    if x.size < n:
        raise ConfigError(
            f"{source}: {n} balls do not fit in the mill (at most {x.size} at a loose start); "
            "lower charge.filling or charge.count"
        )
    order = np.lexsort((rng.random(x.size), y))  # lowest first, ties at random
    sel = order[:n]
    pos = np.stack([x[sel], y[sel], z[sel]], axis=1)
    pos[:, :dims] += rng.uniform(-jit, jit, size=(n, dims))
    return pos


def check_positions(
    pos: np.ndarray,
    radius: np.ndarray,
    R: float,
    length: float,
    dims: int,
    lifter_gap_fn=None,
    *,
    source: str = "<config>",
) -> None:
    """Refuse overlapping balls and balls outside the drum (or inside a lifter).

    ``lifter_gap_fn(i) -> gap`` (m) gives the smallest lifter gap of ball ``i`` at t = 0.

    Raises
    ------
    ConfigError
        Naming ``charge.positions_m[i]``, the position and the problem.
    """
    where = f"{source}: charge.positions_m"
    rho = np.hypot(pos[:, 0], pos[:, 1])
    out = rho + radius > R
    if dims == 3:
        out |= (pos[:, 2] - radius < 0) | (pos[:, 2] + radius > length)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        lim = f"|(x, y)| <= {R - radius[i]:.4g} m" + (
            f" and {radius[i]:.4g} <= z <= {length - radius[i]:.4g} m" if dims == 3 else ""
        )
        raise ConfigError(
            f"{where}[{i}] = {pos[i, :dims].tolist()} is outside the drum; allowed {lim}"
        )
    if lifter_gap_fn is not None:
        for i in range(pos.shape[0]):
            gap = lifter_gap_fn(i)
            if gap < 0:
                raise ConfigError(
                    f"{where}[{i}] = {pos[i, :dims].tolist()} overlaps a lifter by {-gap:.3g} m"
                )
    n = pos.shape[0]
    for i in range(n - 1):  # O(n^2) but only for hand-given positions
        dd = np.linalg.norm(pos[i + 1 :] - pos[i], axis=1) - radius[i + 1 :] - radius[i]
        if dd.size and dd.min() < 0:
            j = i + 1 + int(np.argmin(dd))
            raise ConfigError(
                f"{where}[{i}] and [{j}] overlap by {-dd.min():.3g} m "
                f"({pos[i, :dims].tolist()} and {pos[j, :dims].tolist()})"
            )
