"""The exact-angle synthesis of a sim.h5: channels, the force of each pulse model, shares.

A sim.h5 with the exact-angle recording (docs/schema.md: ``/shell/orders_n``,
``/lifters/*``, ``/end/*`` and ``/events/collision_*``) holds three channels of force:

shell
    the radial force on the shell proper, as circumferential orders at exact angles;
lifters
    per lifter, the radial and the face-normal force at its foot and the moment about it;
end walls
    the outward axial force on the end walls per theta bin.

One definition of the force serves every pulse model: force = slow part + collisions.
The slow part is the sustained contact (``*_sustained``: each contact after its
collision, i.e. after the rebound); the collisions are each event's collision part
(``collision_impulse_n_s`` at ``collision_t_s``, the centroid of its force, and
``collision_theta_deg``). ``load`` takes the DEM's own force history of both (the totals),
``impulse`` puts each collision's impulse in one sample, ``hertz`` spreads it over a Hertz
contact, centred on the centroid; so the three differ only in the shape of the collision
pulses, and they share the slow load, the impulses and the timing.

Without a bank of its own for lifter hits or end-wall hits (the banks of fit-tf are of
shell hits), the lifters act on the shell bank through the radial force at their foot
(the face-normal force and the moment are left out) and the end walls are left out;
:func:`impulse_shares` gives the share of the impulse left out, for signal.h5 and the
report.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import schema
from ..errors import SchemaError
from .orders import order_vectors

#: the lifter channel that drives the shell bank without a lifter bank
LIFTER_RADIAL = "lifters/radial_n"


def slow_and_total(exact: schema.SimExact, pulse: str) -> list[str]:
    """Datasets of the continuous force for ``pulse``: totals for ``load``, else the
    sustained parts (the collisions come from ``/events``)."""
    sustained = pulse != "load"
    shell = schema.SHELL_ORDERS_SUSTAINED if sustained else schema.SHELL_ORDERS
    names = [shell.path]
    if exact.lifter_theta_deg.size:
        names.append(schema._sustained_name(LIFTER_RADIAL) if sustained else LIFTER_RADIAL)
    return names


def order_reader(
    datasets: dict, names: list[str], n_max: int, lifter_theta_deg: np.ndarray, path
) -> Callable[[int, int], np.ndarray]:
    """``read(lo, hi) -> (hi - lo, 2 (n_max + 1))`` order vectors of the shell channel.

    The shell orders up to ``n_max`` (zero beyond the recorded ones) plus each lifter's radial force at its foot angle
    (exact: the foot's own order vector).
    """
    L = order_vectors(lifter_theta_deg, n_max) if lifter_theta_deg.size else None
    shell = datasets[names[0]]

    def read(lo: int, hi: int) -> np.ndarray:
        o = np.asarray(shell[lo:hi, :, : n_max + 1], dtype=np.float64)
        if o.shape[2] < n_max + 1:  # orders beyond the recorded ones are zero
            o = np.concatenate([o, np.zeros((o.shape[0], 2, n_max + 1 - o.shape[2]))], axis=2)
        x = o.reshape(o.shape[0], -1)
        if L is not None:
            x = x + np.asarray(datasets[names[1]][lo:hi], dtype=np.float64) @ L
        if x.size and not np.all(np.isfinite(x)):
            bad = int(np.argwhere(~np.isfinite(x))[0, 0]) + lo
            raise SchemaError(f"{path}: the exact-angle load holds NaN (row {bad})")
        return x

    return read


def collisions(ev: dict, lifter_theta_deg: np.ndarray) -> dict:
    """The collision parts of ``/events`` that drive the shell bank.

    Shell events at their collision angle with their collision impulse; lifter events at
    their lifter's foot with the radial part of their collision impulse. Returns arrays
    ``t_s, theta_deg, impulse_n_s`` and the mask ``used`` of the events they come from.
    """
    kind = ev["kind"]
    shell = kind == schema.EVENT_KIND_SHELL
    lift = (kind == schema.EVENT_KIND_LIFTER) & (ev["lifter"] >= 0)
    if lifter_theta_deg.size == 0:
        lift[:] = False
    theta = np.where(shell, ev["collision_theta_deg"], 0.0)
    if lift.any():
        theta[lift] = lifter_theta_deg[np.clip(ev["lifter"][lift], 0, lifter_theta_deg.size - 1)]
    J = np.where(shell, ev["collision_impulse_n_s"], ev["collision_radial_impulse_n_s"])
    used = shell | lift
    return {
        "t_s": ev["collision_t_s"][used],
        "theta_deg": theta[used],
        "impulse_n_s": J[used],
        "used": used,
    }


def impulse_shares(datasets: dict, exact: schema.SimExact, block: int = 1 << 16) -> dict:
    """Shares of the total impulse on all walls that the shell-bank synthesis leaves out.

    Impulse: the time integral of the magnitude of each channel's force (shell radial,
    lifter radial and face-normal at the foot, end-wall axial). Returns
    ``impulse_share_lifter_face``, ``impulse_share_end_wall`` and their sum
    ``impulse_share_left_out``.
    """
    sums = {"shell": 0.0, "radial": 0.0, "face": 0.0, "end": 0.0}
    ords = datasets[schema.SHELL_ORDERS.path]
    for lo in range(0, ords.shape[0], block):
        hi = min(lo + block, ords.shape[0])
        sums["shell"] += float(np.abs(np.asarray(ords[lo:hi, 0, 0], np.float64)).sum())
        if exact.lifter_theta_deg.size:
            sums["radial"] += float(np.abs(np.asarray(datasets[LIFTER_RADIAL][lo:hi])).sum())
            sums["face"] += float(np.abs(np.asarray(datasets["lifters/face_n"][lo:hi])).sum())
        if exact.has_end:
            sums["end"] += float(np.abs(np.asarray(datasets[schema.END_LOAD.path][lo:hi])).sum())
    total = sum(sums.values())
    face = sums["face"] / total if total > 0 else 0.0
    end = sums["end"] / total if total > 0 else 0.0
    return {
        "impulse_share_lifter_face": face,
        "impulse_share_end_wall": end,
        "impulse_share_left_out": face + end,
    }


def share_datasets(exact: schema.SimExact) -> list[str]:
    """The datasets :func:`impulse_shares` reads."""
    names = [schema.SHELL_ORDERS.path]
    if exact.lifter_theta_deg.size:
        names += [LIFTER_RADIAL, "lifters/face_n"]
    if exact.has_end:
        names.append(schema.END_LOAD.path)
    return names
