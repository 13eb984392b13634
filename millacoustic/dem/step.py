"""The time-step kernel: many velocity-Verlet steps of the whole charge in one call.

Integrator (per step of ``dt``): half kick ``v += dt/2 F/m``, ``w += dt/2 T/I``; drift
``x += dt v``; forces at the new positions with the half-step velocities (dashpots and
tangential springs use them); half kick. Walls rotate at ``omega``: the shell and lifters
are evaluated at the rotation angle ``omega t`` of the new time, and the wall velocity at a
contact point ``c`` is ``omega x c``.

Contact history lives in slot arrays, one buffer, rewritten in place: a ball's pair
slots (``hp_id[s, i]``, ``hp_xi[s, i, :]``, ``hp_n[i]`` of them used) hold the partner
``j > i`` (a pair's history is stored on its lower index) and the tangential spring; its
wall slots (``hw_id[s, i]``, ``hw_xi[s, i, :]``, ``hw_ev[i, s, :]``, ``hw_n[i]`` used) the
wall (:data:`WALL_SHELL`, :data:`WALL_END0`, :data:`WALL_END1`, ``WALL_LIFTER0 - k`` for
lifter ``k``), the spring and the running event record (first touch, last touch, impulse,
peak force, its time and mill-frame angle, approach speed, ...). Pair history is kept only
when friction is on (``mu > 0`` and ``k_t > 0``); wall slots are always kept because they
carry the events. A ball's slots are read and written only while that ball is handled
(the pair slots in :func:`pair_pass`, the wall slots in :func:`~.step_walls.wall_pass`),
so its old slots are first copied to a small scratch row and the new ones written over
them: against reading one buffer and writing another, half the memory
traffic (a charge of 2e5 balls: 25 % less time a step). The ids and springs are stored
slot-major, slot ``s`` of all balls side by side: the kernels walk the balls in order and
most hold 1-4 slots, so each slot is a dense stream in memory (ball-major, a ball's 24
slots took 768 bytes of which it used about 100, and a charge of 2e5 balls spent 15-25 %
more time a step); the event records, read only for wall contacts, are ball-major.
``C[C_CUR]`` (the current buffer, when there were two) is kept at 0.

Outputs are accumulated per load sample into the accumulator row that the caller gives
for each step: the radial force per mill-frame bin, the contact torque, the torque-arm
estimate and the number of steps, so that the caller can form box averages over each
sample interval. With ``IP[N_ORD] > 0`` the exact-angle channels are accumulated too, each
split by the phase of the contact (collision or sustained, :data:`PH_SUSTAINED`): the
circumferential Fourier coefficients ``sum f cos(n theta)``, ``sum f sin(n theta)``,
``n < IP[N_ORD]``, of the radial force on the shell proper at the exact mill-frame angle of
each contact: here each shell contact of a recorded step is only appended to a buffer
(``cb_r``, ``cb_f``: its row, ``exp(i theta)``, the force and its phase), and
:func:`~.orders.accumulate_orders` forms the sums after the call, vectorised over the
contacts of each sample; per lifter the radial and face-normal force at its foot and the
moment about the foot (``lift_acc``); and the outward axial force on the end walls per
theta bin (``end_acc``).

One body, two drivers: each pass of a step is one function over the balls ``lo .. hi - 1``
(:func:`drift`; :func:`pair_pass`, the ball pairs of the lower balls;
:func:`~.step_walls.wall_pass`, the wall contacts, the half kick and the checks of each
ball; :func:`apply_records`, the pass's records into the accumulators and the events), and
one driver body calls each per range of balls inside ``prange``, compiled twice:
:func:`advance`, serially (``prange`` is then ``range``) on one range of all balls, and
:func:`~.step_par.advance_par`, with numba's ``parallel``, one range per thread (as
:func:`~.cells_par.build_neighbours_par` calls the serial scan). A pass is compiled twice,
for the two drivers (``direct``, a literal): serially a pair's force goes straight onto
both balls (``frc``, ``trq``); on threads, where ``j`` may be another thread's ball, into
the pair buffer (``pf``, ``pc``) that :func:`~.step_walls.wall_pass` adds up per ball in
the order the serial pass adds them. Each ball's force is so the same sum, formed in the
same order, whatever the thread count: the results are bit-identical. The shared body
costs the serial step 2-4 % against the single-loop kernel it replaced (paired windows on
the paper's mill, docs/benchmarks/dem.md), for one place to change a step.

Speed: no array is passed to a helper inside the ball loop (each such call costs
reference-count updates): the wall contacts of a ball are first collected in a small
scratch buffer and then handled inline; helpers that take only scalars
(:func:`~.contact.model_force`, the geometry kernels) are free, and each pass is called
once per range and step. (The wall search as a helper called per ball made the step 25 %
slower, numba's ``inline="always"`` 6-16 %.)
"""

from __future__ import annotations

import math
import types
from importlib import import_module
from pathlib import Path

import numba
import numpy as np
from numba import literally, prange

from .._numba import cache_on_sources, njit_opts
from . import step_layout as L
from .cells import build_neighbours
from .cells_par import build_neighbours_par, build_reverse
from .step_layout import *  # noqa: F403 (the layout is part of this module's interface)
from .step_pairs import pair_pass
from .step_records import apply_records, close_step, emit_event, wall_kind
from .step_walls import wall_pass

__all__ = [  # noqa: F405
    *L.__all__,
    "KERNEL_FILES",
    "KERNEL_MODULES",
    "advance",
    "apply_records",
    "close_step",
    "compiled_as",
    "drift",
    "emit_event",
    "pair_pass",
    "wall_kind",
    "wall_pass",
]


@numba.njit(**njit_opts)
def drift(lo, hi, balls, pos_ref, P, pk):
    """Half kick and drift of balls ``lo .. hi - 1``, gravity as their new force, their
    packed rows ``pk``; has one moved more than skin / 2 since the last neighbour build?
    (``balls``: the state's group of arrays, :func:`advance`.)"""
    pos, vel, angvel, frc, trq, radius, mass, inv_mass, inv_inertia = balls
    dt = P[L.DT]
    gx, gy, gz = P[L.GX], P[L.GY], P[L.GZ]
    rebuild_lim = 0.25 * P[L.SKIN] * P[L.SKIN]  # as in needs_rebuild
    mv = False
    for i in range(lo, hi):
        im = 0.5 * dt * inv_mass[i]
        iI = 0.5 * dt * inv_inertia[i]
        for d in range(3):
            vel[i, d] += frc[i, d] * im
            angvel[i, d] += trq[i, d] * iI
            pos[i, d] += dt * vel[i, d]
            trq[i, d] = 0.0  # forces of the new positions start from gravity
        frc[i, 0] = mass[i] * gx
        frc[i, 1] = mass[i] * gy
        frc[i, 2] = mass[i] * gz
        # what the pair loop reads of a partner, in one row
        pk[i, L.PK_X] = pos[i, 0]
        pk[i, L.PK_X + 1] = pos[i, 1]
        pk[i, L.PK_X + 2] = pos[i, 2]
        pk[i, L.PK_R] = radius[i]
        pk[i, L.PK_V] = vel[i, 0]
        pk[i, L.PK_V + 1] = vel[i, 1]
        pk[i, L.PK_V + 2] = vel[i, 2]
        pk[i, L.PK_W] = angvel[i, 0]
        pk[i, L.PK_W + 1] = angvel[i, 1]
        pk[i, L.PK_W + 2] = angvel[i, 2]
        pk[i, L.PK_M] = mass[i]
        e0 = pos[i, 0] - pos_ref[i, 0]
        e1 = pos[i, 1] - pos_ref[i, 1]
        e2 = pos[i, 2] - pos_ref[i, 2]
        mv |= e0 * e0 + e1 * e1 + e2 * e2 > rebuild_lim
    return mv


def advance(
    pos,
    vel,
    angvel,
    frc,
    trq,
    radius,
    mass,
    inv_mass,
    inv_inertia,
    lift_sc,
    pos_ref,
    nbr_start,
    nbr_list,
    hp_id,
    hp_xi,
    hp_n,
    hw_id,
    hw_xi,
    hw_ev,
    hw_n,
    P,
    IP,
    C,
    g0,
    n_steps,
    rows,
    load_acc,
    tq_acc,
    arm_acc,
    cnt,
    ev_f,
    ev_i,
    cb_r,
    cb_f,
    lift_acc,
    end_acc,
    pk,
    wr_f,
    wr_i,
    er,
    erf,
    armb,
    direct,
    bounds,
    pf,
    pc,
    rv_start,
    rv_list,
    model,
):
    """Advance the charge by up to ``n_steps`` steps: each pass once a step per range of
    balls (a wrapper-free kernel; see the module). Compiled twice from this one body:
    :func:`advance`, serial (``prange`` is ``range``), and :func:`~.step_par.advance_par`,
    one range per thread.

    Parameters
    ----------
    pos, vel, angvel, frc, trq : (n, 3) float64 arrays
        State, updated in place: position (m), velocity (m/s), angular velocity (rad/s),
        and the force (N) and torque (N m) of the last step.
    radius, mass, inv_mass, inv_inertia : (n,) float64 arrays
        Radius (m), mass (kg), 1 / mass, 1 / moment of inertia.
    lift_sc : (n_lifters, 2) float64 array
        Sine and cosine of each lifter's mill-frame angle.
    pos_ref : (n, 3) float64 array
        Positions at the last neighbour-list build.
    nbr_start, nbr_list : int64 arrays
        Half neighbour list (:func:`~.cells.build_neighbours`).
    hp_id, hp_xi, hp_n : (SP, n) int64, (SP, n, 3) float64, (n,) int64 arrays
        Pair history: partner ids, tangential springs, slots used (see the module).
    hw_id, hw_xi, hw_ev, hw_n : (SW, n) int64, (SW, n, 3), (n, SW, N_EV) float64, (n,) int64
        Wall history: wall ids, tangential springs, event records, slots used.
    P, IP : float64 and int64 arrays
        Parameters (indices at the top of this module).
    C : int64 array
        Counters (in/out).
    g0 : int
        Steps done before this call; step ``g`` ends at time ``g dt``.
    n_steps : int
        Steps to do.
    rows : (n_steps,) int64 array, or empty
        Accumulator row of each step (-1: not recorded); empty: nothing recorded.
    load_acc : (n_rows, n_bins) float64; tq_acc, arm_acc : (n_rows,) float64; cnt : (n_rows,) int64
        Accumulators (sums over the steps of each sample).
    ev_f : (cap, N_EV) float64; ev_i : (cap, 2) int64
        Finished events (t_start, duration, impulse, peak, t_peak, theta, vn0, phase,
        collision impulse, its first moment in time, collision duration, collision peak
        force and its theta) and (ball, kind), appended from ``C[C_EVENTS]``.
    cb_r : (cap_c,) int64; cb_f : (cap_c, N_CB) float64
        Shell contacts of the recorded steps (row; cos and sin of theta, radial force,
        sustained flag), appended from ``C[C_CONTACTS]`` when ``IP[N_ORD] > 0``.
    lift_acc : (n_rows, 2, n_lifters, 3) float64
        ``[row, phase, k, :]``: radial (outward) and face-normal force on lifter ``k`` and
        the moment about its foot centre (:data:`LF_RADIAL`, :data:`LF_FACE`, :data:`LF_MOMENT`).
    end_acc : (n_rows, 2, n_bins) float64
        ``[row, phase, bin]``: outward axial force on the end walls per theta bin.
    pk : (n, N_PK) float64
        Scratch: each ball's position, radius, velocity, angular velocity and mass in one
        row (:data:`PK_X`, ...), written in the drift loop: the pair loop reads a partner's
        data from one or two cache lines instead of five arrays.
    wr_f : (rec, N_WR) float64; wr_i : (rec, N_WI) int64; er : (rec, 2) int64;
    erf : (rec, N_EV) float64
        Scratch, ``rec >= REC_PER_BALL n + REC_PAD T``: the wall-contact records and the
        ended contacts (ball, wall id; event record) of a step (:func:`~.step_walls.wall_pass`).
    armb : (n,) float64
        Scratch: each ball's term of the torque-arm estimate.
    direct : bool
        A literal: one range (``bounds = [0, n]``) whose pair forces go straight onto both
        balls, and the serial neighbour build (:func:`advance`); otherwise the pair buffer
        and the threaded build with its reverse list (:func:`~.step_par.advance_par`).
    bounds : (T + 1,) int64 array
        Range ``c`` holds balls ``bounds[c] .. bounds[c + 1] - 1``; ``bounds[0] = 0``,
        ``bounds[T] = n``.
    pf : (len(nbr_list), N_PF) float64; pc : (len(nbr_list),) int8
        Scratch: pair results per neighbour-list entry (unused when ``direct``).
    rv_start, rv_list : int64 arrays
        Reverse lists of the current neighbour list (:func:`~.cells_par.build_reverse`),
        rebuilt here with it (unused when ``direct``).
    model : int
        The contact model (``IP[MODEL]``, :data:`~.contact.MODELS`), a compile-time constant:
        the kernel is compiled once per model (``numba.literally``), so the linear springs
        do not pay for the branch to Hertz-Mindlin (14-20 % of the step when it was a
        run-time branch).

    Returns
    -------
    int
        Steps done: ``n_steps``, fewer when the event buffer is nearly full or on an error
        (``C[C_ERROR]``, ``C[C_ERR_STEP]``, ``C[C_ERR_BALL]``).
    """
    literally(model)  # one compiled kernel per contact model
    literally(direct)  # and per driver
    n = pos.shape[0]
    T = bounds.shape[0] - 1
    dt = P[L.DT]
    om = P[L.OMEGA]
    # the arrays in the groups the passes take (packed once a call)
    balls = (pos, vel, angvel, frc, trq, radius, mass, inv_mass, inv_inertia)
    hp = (hp_id, hp_xi, hp_n)
    hw = (hw_id, hw_xi, hw_ev, hw_n)
    pairs = (nbr_start, nbr_list, rv_start, rv_list, pf, pc)
    rec = (wr_f, wr_i, er, erf)
    acc = (load_acc, tq_acc, cb_r, cb_f, lift_acc, end_acc, ev_f, ev_i)
    moved_c = np.zeros(T, np.bool_)
    res = np.zeros((T, 5), np.int64)  # per range: n_wall, n_ended, overflows, error, ball
    for step in range(n_steps):
        g = g0 + step + 1
        t = g * dt
        phi = om * t
        cphi = math.cos(phi)
        sphi = math.sin(phi)
        row = rows[step] if rows.shape[0] > 0 else -1
        tm = (row, t, phi, cphi, sphi)
        # ---- 1. half kick and drift; has some ball moved more than skin / 2 since the build?
        # (serially the one range is called directly: drift and the pair pass in a loop of
        # one range cost the serial step 4-9 %, paired windows, docs/benchmarks/dem.md)
        if direct:
            moved = drift(0, n, balls, pos_ref, P, pk)
        else:
            for c in prange(T):
                moved_c[c] = drift(bounds[c], bounds[c + 1], balls, pos_ref, P, pk)
            moved = np.any(moved_c)
        if moved:
            if direct:
                m = build_neighbours(
                    pos, radius, P[L.RADIUS], P[L.LENGTH], IP[L.DIMS], P[L.CELL], P[L.SKIN],
                    nbr_start, nbr_list,
                )  # fmt: skip
            else:
                m = build_neighbours_par(
                    pos, radius, P[L.RADIUS], P[L.LENGTH], IP[L.DIMS], P[L.CELL], P[L.SKIN],
                    nbr_start, nbr_list, bounds,
                )  # fmt: skip
            C[L.C_REBUILDS] += 1
            C[L.C_NBR] = m
            if m < 0:
                C[L.C_ERROR] = L.ERR_NEIGHBOURS
                C[L.C_ERR_STEP] = g
                C[L.C_ERR_BALL] = -m
                return step
            if not direct:
                build_reverse(nbr_start, nbr_list, n, rv_start, rv_list, bounds)
            for i in range(n):
                for d in range(3):
                    pos_ref[i, d] = pos[i, d]
        # ---- 2. ball pairs, on the range of the lower ball (threads: into the pair buffer)
        if direct:
            res[0, 2] = pair_pass(0, n, balls, pairs, hp, P, IP, pk, model, direct)
        else:
            for c in prange(T):
                lo, hi = bounds[c], bounds[c + 1]
                res[c, 2] = pair_pass(lo, hi, balls, pairs, hp, P, IP, pk, model, direct)
        # ---- 3. per ball: (threads: the pair sums in serial order), walls, half kick, checks
        for c in prange(T):
            e_w0 = L.REC_PER_BALL * bounds[c] + L.REC_PAD * c
            lo, hi = bounds[c], bounds[c + 1]
            nw_, ne_, ov_, bad_, badi_ = wall_pass(
                lo, hi, e_w0, tm, balls, lift_sc, pairs, hw, rec, armb, P, IP, model, direct
            )
            res[c, 0] = nw_
            res[c, 1] = ne_
            res[c, 2] += ov_
            res[c, 3] = bad_
            res[c, 4] = badi_
        # ---- 4. the ranges' records in range (= ball) order
        for c in range(T):
            C[L.C_OVERFLOW] += res[c, 2]
            e0 = L.REC_PER_BALL * bounds[c] + L.REC_PAD * c
            apply_records(e0, res[c, 0], res[c, 1], row, rec, acc, C, IP, dt)
        for c in range(T):
            if res[c, 3] != L.ERR_NONE:
                C[L.C_ERROR] = res[c, 3]
                C[L.C_ERR_STEP] = g
                C[L.C_ERR_BALL] = res[c, 4]
                return step + 1
        if close_step(row, armb, arm_acc, cnt, C, IP, ev_f.shape[0], cb_r.shape[0]):
            return step + 1
    return n_steps


def compiled_as(fn, name: str, options: dict):
    """``fn`` compiled with numba ``options`` under its own ``name``: the same code object
    under another qualified name, so that each compilation of one body keeps its own
    on-disk cache (numba names a cache by the function's module and qualified name)."""
    twin = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__, fn.__closure__)
    twin.__qualname__ = name
    twin.__doc__ = fn.__doc__
    twin.__module__ = fn.__module__
    return numba.njit(**options)(twin)


advance = numba.njit(**njit_opts)(advance)


#: the modules whose code the time-step kernels hold: an edit of any recompiles them all
#: (:func:`~millacoustic._numba.cache_on_sources`)
KERNEL_MODULES = (
    "cells",
    "cells_par",
    "contact",
    "contact_hertz",
    "contact_linear",
    "contact_tangential",
    "geometry",
    "rolling",
    "step",
    "step_layout",
    "step_pairs",
    "step_par",
    "step_records",
    "step_walls",
)
KERNEL_FILES = tuple(str(Path(__file__).with_name(f"{m}.py")) for m in KERNEL_MODULES)
cache_on_sources(
    tuple(import_module(f".{m}", __package__) for m in KERNEL_MODULES if m != "step_par"),
    KERNEL_FILES,
)  # step_par, which imports this module, keys its own kernel
