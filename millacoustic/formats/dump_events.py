"""Ball-wall collisions (``/events`` of sim.h5) from per-frame contacts of a dump.

One event per run of consecutive frames in which an atom touches the shell: its time and
theta at the peak of the compressive radial force, the peak, the impulse (the force summed
over the frames times the frame interval) and the duration, at the dump's resolution; the
approach speed is the outward normal velocity at first touch.
"""

from __future__ import annotations

import numpy as np

from ..schema import EVENT_KIND_SHELL


def contact_events(t, touching, radial, theta, vel, rhat):
    """One event per run of consecutive frames of an atom in contact with the shell.

    Vectorised over all runs: the frames in contact, atom-major, are split into runs
    where the frame index jumps or the atom changes; per run, the sum and the maximum of
    the (compressive) radial force and the frame of the maximum (the first of a tie).
    """
    dt = float(t[1] - t[0])
    n_f = touching.shape[0]
    flat = np.flatnonzero(touching.T.ravel())  # atom-major: k = atom * n_f + frame
    if flat.size == 0:
        empty = np.zeros(0)
        ev = {k: empty for k in ("t_s", "theta_deg", "impulse_n_s", "peak_force_n")}
        ev.update(duration_s=empty, normal_speed_m_s=empty, kind=np.zeros(0, np.uint8))
        return ev, np.zeros(0, np.int32)
    start = np.ones(flat.size, bool)
    start[1:] = (flat[1:] != flat[:-1] + 1) | (flat[1:] % n_f == 0)
    seg = np.cumsum(start) - 1
    n_seg = int(seg[-1]) + 1
    atom, frame = flat // n_f, flat % n_f
    f = np.maximum(radial[frame, atom], 0.0)
    order = np.lexsort((-f, seg))
    first = order[np.searchsorted(seg[order], np.arange(n_seg))]
    j_pk, k_pk = atom[first], frame[first]
    j0, k0 = atom[start], frame[start]
    # approach speed along the outward normal at first touch (>= 0)
    speed = np.maximum(0.0, np.einsum("ij,ij->i", vel[k0, j0, :2], rhat[k0, j0]))
    ev = {
        "t_s": t[k_pk],
        "theta_deg": theta[k_pk, j_pk],
        "impulse_n_s": np.bincount(seg, f, n_seg) * dt,
        "peak_force_n": f[first],
        "duration_s": np.bincount(seg, minlength=n_seg) * dt,
        "normal_speed_m_s": speed,
    }
    o = np.argsort(ev["t_s"], kind="stable")
    ev = {k: np.asarray(v, np.float64)[o] for k, v in ev.items()}
    ev["kind"] = np.full(n_seg, EVENT_KIND_SHELL, np.uint8)
    return ev, j0[o].astype(np.int32)
