"""The Python driver of the DEM: a :class:`Scene` (what is simulated) and an :class:`Engine`
(the state and the calls into :func:`~.step.advance`).

No per-ball Python work happens per step: each call into the kernel advances many steps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from ..config import Contact, Output
from ..config import Lifters as L
from ..defaults import THREADS
from ..errors import ParameterError, SimulationError
from . import reorder as RO
from . import step as K
from . import threads as TH
from .cells import build_neighbours
from .contact import MODELS
from .geometry import PROFILES, lab_angle, lifter_gap
from .orders import accumulate_orders

#: contact-history slots per ball: ball pairs (stored on the lower index) and walls (the
#: shell, up to three lifters, two end walls)
PAIR_SLOTS, WALL_SLOTS = 24, 8
#: wall time of one kernel call, s: Ctrl-C (and SIGTERM) is seen between calls
CALL_BUDGET_S = 0.2
#: particle-steps of the first call, before the speed is measured (~0.1 s at 1e7 /s)
FIRST_CALL_PARTICLE_STEPS = 1_000_000


#: impact speed (m/s) of the Hertz collision window's contact time: slow, so long
HERTZ_SLOW_M_S = 0.1


_COMPILED: dict[tuple, object] = {}


def _type(kernel, a):
    """numba's type of kernel argument ``a``; a bool (``direct``) as a literal."""
    return numba.types.literal(a) if isinstance(a, bool) else kernel.typeof_pyval(a)


def _compiled(kernel, model: int, args: tuple):
    """``kernel`` (:func:`~.step.advance` or :func:`~.step_par.advance_par`) compiled for
    contact model ``model`` (its last argument, a literal: one machine code per model) and
    the argument types of ``args`` (``direct``, a bool, a literal too), as the compiled
    function itself. Compiled (or loaded from the cache) for that signature directly:
    called with a plain integer, the dispatcher would first type the whole kernel for it
    before it finds the literal's version (about 1.5 s, at every call)."""
    sig = (*(_type(kernel, a) for a in args), numba.types.literal(model))
    key = (kernel.py_func, sig)
    fn = _COMPILED.get(key)
    if fn is None:
        kernel.compile(sig)
        fn = _COMPILED[key] = kernel.overloads[sig].entry_point
    return fn


@dataclass(frozen=True)
class Scene:
    """Everything the kernel needs besides the state. SI units throughout.

    Attributes
    ----------
    radius, mass : (n,) float64 arrays
        Ball radii (m) and masses (kg); moments of inertia are those of solid spheres.
    R, length : float
        Shell radius and inner length, m.
    dims : int
        2 (centres in the plane z = 0) or 3 (between the end walls z = 0 and z = length).
    omega : float
        Mill angular speed, rad/s, counter-clockwise.
    gravity : (3,) tuple
        m/s^2; the mill's is ``(0, -g, 0)``.
    k_n, k_t, zeta_n, zeta_t, mu : float
        Linear contact law (:mod:`.contact_linear`) and the friction coefficient of every
        model.
    clamp : bool
        No attractive normal force.
    dt : float
        Time step, s.
    lifters : tuple
        ``(count, height_m, thickness_m, angle_deg, offset_deg)``.
    lifter_profile : str
        ``rectangular``, ``round`` or ``trapezoid`` (:mod:`.geometry`).
    lifter_top_radius : float
        Radius of the lifters' rounded top edges, m (0: sharp).
    n_bins : int
        Mill-frame bins of the load field.
    shell_orders : int
        Highest circumferential order N of the exact-angle recording (orders 0..N of the
        radial shell force, lifter and end-wall channels); 0: not recorded.
    skin : float
        Verlet skin, m (<= 0: 0.4 of the mean radius).
    model : str
        Contact model, a key of :data:`.contact.MODELS`.
    coeffs_pair, coeffs_wall : tuple
        The model's four coefficients (:func:`.contact.model_force`) for ball pairs and for
        ball-wall contacts; empty for ``linear``: ``(k_n, k_t, zeta_n, zeta_t)``.
    mu_roll : float
        Rolling-resistance coefficient (:mod:`.rolling`); 0: none.
    """

    radius: np.ndarray
    mass: np.ndarray
    R: float
    length: float
    dims: int
    omega: float
    gravity: tuple
    k_n: float
    k_t: float
    zeta_n: float
    zeta_t: float
    mu: float
    clamp: bool
    dt: float
    # the defaults of a scene are the configuration's (millacoustic.config)
    lifters: tuple = (L.count, L.height_m, L.thickness_m, L.angle_deg, L.offset_deg)
    n_bins: int = Output.shell_bins
    skin: float = field(default=-1.0)
    shell_orders: int = 0
    model: str = Contact.model
    coeffs_pair: tuple = ()
    coeffs_wall: tuple = ()
    mu_roll: float = Contact.rolling_friction
    lifter_profile: str = "rectangular"
    lifter_top_radius: float = 0.0

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    @property
    def inertia(self) -> np.ndarray:
        return 0.4 * self.mass * self.radius**2

    @property
    def history(self) -> bool:
        if self.model != "linear":
            return self.mu > 0 and len(self.coeffs_pair) == 4 and self.coeffs_pair[1] > 0
        return self.mu > 0 and self.k_t > 0

    def params(self) -> tuple[np.ndarray, np.ndarray]:
        """The kernel's float and integer parameter vectors."""
        P = np.zeros(K.N_P)
        count, h, w, ang, off = self.lifters
        P[K.K_N], P[K.K_T], P[K.ZETA_N], P[K.ZETA_T] = self.k_n, self.k_t, self.zeta_n, self.zeta_t
        P[K.MU], P[K.CLAMP] = self.mu, 1.0 if self.clamp else 0.0
        P[K.RADIUS], P[K.LENGTH], P[K.OMEGA] = self.R, self.length, self.omega
        P[K.GX], P[K.GY], P[K.GZ] = self.gravity
        P[K.DT] = self.dt
        P[K.LIFT_H], P[K.LIFT_W] = h, w
        P[K.LIFT_COS], P[K.LIFT_SIN] = math.cos(math.radians(ang)), math.sin(math.radians(ang))
        P[K.LIFT_OFFSET] = math.radians(off)
        # angular half-width (rad) of a bar seen from the axis, with a 25 % margin; the
        # kernel adds the ball's own angular radius and skips lifters further away
        inner = self.R - h - 2.0 * w
        P[K.LIFT_PROFILE] = self._profile_id()
        P[K.LIFT_TOP_R] = self.lifter_top_radius
        lean = h * abs(math.cos(math.radians(ang))) / math.sin(math.radians(ang))
        if self.lifter_profile == "round":
            lean, w = 0.0, h
        elif self.lifter_profile == "trapezoid":
            lean = 2.0 * lean  # both faces widen the foot
        P[K.LIFT_REACH] = 1.25 * (w + lean) / max(inner, 1e-9)
        lin = (self.k_n, self.k_t, self.zeta_n, self.zeta_t)
        P[K.PC0 : K.PC3 + 1] = self.coeffs_pair or lin
        P[K.WC0 : K.WC3 + 1] = self.coeffs_wall or self.coeffs_pair or lin
        P[K.MU_ROLL] = self.mu_roll
        P[K.SKIN] = self.skin_m
        P[K.CELL] = 2.0 * float(self.radius.max()) + self.skin_m
        # collision window: 1.5 linear-spring contact times pi / w_d of a ball on a wall,
        # w_d = sqrt(k_n / m (1 - zeta^2)) (overdamped: as zeta = 0.87)
        # Hertz-Mindlin: 1.5 Hertz contact times 2.87 (m^2 / (R E*^2 v))^(1/5) of a ball of
        # unit mass and the mean radius on a wall at a slow 0.1 m/s (a generous upper bound)
        if self.model == "hertz_mindlin" and self.coeffs_wall:
            e_star = float(self.coeffs_wall[0])
            r = float(self.radius.mean())
            P[K.COLL_WIN] = 1.5 * 2.87 * (1.0 / (r * e_star**2 * HERTZ_SLOW_M_S)) ** 0.2
        elif self.k_n > 0:
            P[K.COLL_WIN] = 1.5 * math.pi / math.sqrt(self.k_n * max(1.0 - self.zeta_n**2, 0.25))
        else:
            P[K.COLL_WIN] = 0.0
        IP = np.zeros(K.N_IP, np.int64)
        IP[K.DIMS], IP[K.N_LIFT], IP[K.N_BINS] = self.dims, count, self.n_bins
        IP[K.HISTORY] = 1 if self.history else 0
        IP[K.N_ORD] = self.shell_orders + 1 if self.shell_orders > 0 else 0
        if self.model not in MODELS:
            raise ParameterError(
                f"contact model {self.model!r} is not known; allowed: {', '.join(MODELS)}"
            )
        IP[K.MODEL] = MODELS[self.model]
        return P, IP

    def _profile_id(self) -> int:
        if self.lifter_profile not in PROFILES:
            raise ParameterError(
                f"lifter profile {self.lifter_profile!r} is not known; "
                f"allowed: {', '.join(PROFILES)}"
            )
        return PROFILES[self.lifter_profile]

    @property
    def skin_m(self) -> float:
        """Verlet skin, m: 0.4 of the mean radius unless given."""
        return self.skin if self.skin > 0 else 0.4 * float(self.radius.mean())

    def lifter_sincos(self) -> np.ndarray:
        """(count, 2): sine and cosine of each lifter's mill-frame angle."""
        count, _, _, _, off = self.lifters
        th = np.radians(off) + 2 * np.pi * np.arange(count) / max(count, 1)
        return np.ascontiguousarray(np.stack([np.sin(th), np.cos(th)], axis=1).reshape(-1, 2))

    def lifter_gap_at(self, p: np.ndarray, r: float, t: float = 0.0) -> float:
        """Smallest gap (m) between a ball at lab position ``p`` and any lifter at time t."""
        count, h, w, ang, off = self.lifters
        if count == 0:
            return math.inf
        phi = self.omega * t
        xm = p[0] * math.cos(phi) + p[1] * math.sin(phi)
        ym = -p[0] * math.sin(phi) + p[1] * math.cos(phi)
        ca, sa = math.cos(math.radians(ang)), math.sin(math.radians(ang))
        prof, top = self._profile_id(), self.lifter_top_radius
        return min(
            lifter_gap(xm, ym, r, self.R, s, c, ca, sa, h, w, prof, top)[0]
            for s, c in self.lifter_sincos()
        )


class Engine:
    """State of the charge and the loop over kernel calls.

    Parameters
    ----------
    scene : Scene
    pos : (n, 3) or (n, dims) array
        Initial lab-frame positions, m.
    vel, angvel : array, optional
        Initial velocities (m/s) and angular velocities (rad/s); zero by default.
    threads : int
        Threads of the time-step kernel: 1 the serial :func:`~.step.advance`, more the
        parallel :func:`~.step_par.advance_par` (bit-identical results); 0: all cores
        (:func:`.threads.resolve`); fewer for a small scene (:func:`.threads.for_balls`;
        the count used is ``self.threads``). Default :data:`millacoustic.defaults.THREADS`,
        as ``millac simulate``.
    adaptive : bool, optional
        Default: ``threads == 0``. With ``threads > 1``: run each kernel call on the threads or serially, whichever
        was faster when last measured (:class:`.threads.ParallelBuffers`); for a machine
        shared with other jobs, where a thread may wait for a core. The results are the
        same either way.
    sort : bool, optional
        Renumber the balls by neighbour-list cell now and then (:mod:`.reorder`); default
        for scenes of :data:`.reorder.SORT_MIN_BALLS` balls or more. The state arrays
        (``pos``, ``vel``, ...) are then in the engine's order: :meth:`in_ball_order`
        gives them in the scene's; event ball ids are the scene's.
    clock : callable, optional
        Wall clock in seconds (default :func:`time.perf_counter`) that times each kernel
        call for the steps per call and the adaptive choice of kernel; the tests inject a
        scripted one so that no result depends on the machine's load.
    """

    def __init__(
        self,
        scene: Scene,
        pos,
        vel=None,
        angvel=None,
        threads: int = THREADS,
        adaptive: bool | None = None,
        sort: bool | None = None,
        clock=time.perf_counter,
    ):
        n = scene.n
        self._clock = clock
        self.scene = scene
        self.pos = _as3(pos, n, "pos")
        self.vel = _as3(vel, n, "vel") if vel is not None else np.zeros((n, 3))
        self.angvel = _as3(angvel, n, "angvel") if angvel is not None else np.zeros((n, 3))
        if scene.dims == 2 and (np.any(self.pos[:, 2] != 0) or np.any(self.vel[:, 2] != 0)):
            raise ParameterError("2D positions and velocities must have z = 0")
        # forces at t = 0: gravity (the start is free of overlaps; contacts act from step 1)
        self.frc = scene.mass[:, None] * np.asarray(scene.gravity, dtype=np.float64)[None, :]
        self.trq = np.zeros((n, 3))
        self.radius = np.array(scene.radius, dtype=np.float64)  # in the engine's order
        self.mass = np.array(scene.mass, dtype=np.float64)
        #: scene ball id of each engine index (the identity unless sorted)
        self.order = np.arange(n, dtype=np.int64)
        self.inertia = scene.inertia
        self.inv_mass = 1.0 / scene.mass
        self.inv_inertia = 1.0 / self.inertia
        self.lift_sc = scene.lifter_sincos()
        self.P, self.IP = scene.params()
        self.C = np.zeros(K.N_C, np.int64)
        # history slots: ids and springs slot-major, event records ball-major (step.py)
        self.hp_id = np.full((PAIR_SLOTS, n), np.iinfo(np.int64).min, np.int64)
        self.hp_xi = np.zeros((PAIR_SLOTS, n, 3))
        self.hp_n = np.zeros(n, np.int64)
        self.hw_id = np.full((WALL_SLOTS, n), np.iinfo(np.int64).min, np.int64)
        self.hw_xi = np.zeros((WALL_SLOTS, n, 3))
        self.hw_ev = np.zeros((n, WALL_SLOTS, K.N_EV))
        self.hw_n = np.zeros(n, np.int64)
        self.nbr_start = np.zeros(n + 1, np.int64)
        self.nbr_list = np.zeros(max(64, 48 * n), np.int64)
        self.pos_ref = self.pos.copy()
        self._pk = np.zeros((n, K.N_PK))  # the kernels' packed rows (step.advance)
        self.sort = n >= RO.SORT_MIN_BALLS if sort is None else bool(sort)
        self._sorted_at = 0  # C[C_REBUILDS] at the last reordering
        self.reorders = 0  #: renumberings so far
        if self.sort:
            self._reorder()
        self._build()
        cap = 8 * n + 4096
        self._ev_f = np.zeros((cap, K.N_EV))
        self._ev_i = np.zeros((cap, 2), np.int64)
        self.events_f: list[np.ndarray] = []
        self.events_i: list[np.ndarray] = []
        self.g = 0  #: steps done; the state is at time g * dt
        #: steps per kernel call, adapted to the measured speed (:data:`CALL_BUDGET_S`)
        self.steps_per_call = max(1, FIRST_CALL_PARTICLE_STEPS // max(1, n))
        self._none = np.zeros(0, np.int64)
        self._dummy1 = np.zeros(1)
        self._dummy2 = np.zeros((1, scene.n_bins))
        self._dummyc = np.zeros(1, np.int64)
        n_lift = max(1, int(scene.lifters[0]))
        self._cb_r = np.zeros(16 * n + 1024, np.int64)  # shell contacts of recorded steps
        self._cb_f = np.zeros((16 * n + 1024, K.N_CB))
        self._dummy_lift = np.zeros((1, 2, n_lift, 3))
        self._dummy_end = np.zeros((1, 2, scene.n_bins))
        self.threads = TH.for_balls(threads, n)
        adaptive = threads == 0 if adaptive is None else adaptive
        self._rec = TH.record_buffers(n, self.threads)  # the kernels' records (step.advance)
        self._serial = TH.serial_arguments(n)  # the serial kernel's one range
        self._par = None
        if self.threads > 1:
            self._par = TH.ParallelBuffers(n, self.threads, self.nbr_list, adaptive=adaptive)

    @property
    def t(self) -> float:
        return self.g * self.scene.dt

    def _build(self) -> None:
        s = self.scene
        P = self.P
        # a negative return is minus the list length needed: grow the list and build again
        while (
            m := build_neighbours(
                self.pos,
                self.radius,
                s.R,
                s.length,
                s.dims,
                P[K.CELL],
                P[K.SKIN],
                self.nbr_start,
                self.nbr_list,
            )
        ) < 0:
            self.nbr_list = np.zeros(2 * -m, np.int64)
        self.pos_ref[:] = self.pos
        if getattr(self, "_par", None) is not None:
            self._par.invalidate()

    def _reorder(self) -> None:
        """Renumber the balls by cell (:mod:`.reorder`), history and all."""
        s = self.scene
        p = RO.cell_order(self.pos, s.R, s.length, s.dims, float(self.P[K.CELL]))
        for name in (
            "pos",
            "vel",
            "angvel",
            "frc",
            "trq",
            "radius",
            "mass",
            "inertia",
            "inv_mass",
            "inv_inertia",
            "order",
        ):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[p]))
        self.C[K.C_OVERFLOW] += RO.permute_history(
            self.hp_id, self.hp_xi, self.hp_n, self.hw_id, self.hw_xi, self.hw_ev, self.hw_n, p
        )
        self._sorted_at = int(self.C[K.C_REBUILDS])
        self.reorders += 1

    def in_ball_order(self, a: np.ndarray) -> np.ndarray:
        """A per-ball array of the engine (``(n, ...)``) in the scene's ball order."""
        out = np.empty_like(a)
        out[self.order] = a
        return out

    def _call(self, n_steps, rows, load, tq, arm, cnt, ord_acc, lift_acc, end_acc) -> int:
        """One kernel call; the buffered shell contacts go into ``ord_acc`` (or nowhere)."""
        on_threads = self._par is not None and self._par.choose()
        if self._par is not None and self._par.adaptive:
            # each kernel its own steps per call: a try of the slower one stays short
            self.steps_per_call = self._par.steps_per_call(on_threads, self.steps_per_call)
        n_steps = min(int(n_steps), self.steps_per_call)
        if self.sort and self.C[K.C_REBUILDS] - self._sorted_at >= RO.SORT_EVERY_REBUILDS:
            self._reorder()
            self._build()
        t_call = self._clock()
        args = (
            self.pos,
            self.vel,
            self.angvel,
            self.frc,
            self.trq,
            self.radius,
            self.mass,
            self.inv_mass,
            self.inv_inertia,
            self.lift_sc,
            self.pos_ref,
            self.nbr_start,
            self.nbr_list,
            self.hp_id,
            self.hp_xi,
            self.hp_n,
            self.hw_id,
            self.hw_xi,
            self.hw_ev,
            self.hw_n,
            self.P,
            self.IP,
            self.C,
            self.g,
            n_steps,
            rows,
            load,
            tq,
            arm,
            cnt,
            self._ev_f,
            self._ev_i,
            self._cb_r,
            self._cb_f,
            lift_acc,
            end_acc,
            self._pk,
            *self._rec,
        )
        model = int(self.IP[K.MODEL])
        if on_threads:
            kernel, extra = self._par.kernel(self.nbr_start, self.nbr_list, self.C)
        else:
            kernel, extra = K.advance, self._serial
        args = (*args, *extra)
        done = _compiled(kernel, model, args)(*args, model)
        nc = int(self.C[K.C_CONTACTS])
        if nc:
            if ord_acc is not None:
                accumulate_orders(self._cb_r, self._cb_f, nc, ord_acc)
            self.C[K.C_CONTACTS] = 0
        self.g += done
        wall = self._clock() - t_call
        self._adapt(done, wall)
        if self._par is not None:
            self._par.measured(on_threads, done, wall, self.C, self.steps_per_call)
        ne = int(self.C[K.C_EVENTS])
        if ne:
            self.events_f.append(self._ev_f[:ne].copy())
            ev_i = self._ev_i[:ne].copy()
            ev_i[:, 0] = self.order[ev_i[:, 0]]  # the scene's ball ids
            self.events_i.append(ev_i)
            self.C[K.C_EVENTS] = 0
        err = int(self.C[K.C_ERROR])
        if err != K.ERR_NONE:
            self._raise(err)
        return done

    def _adapt(self, done: int, wall_s: float) -> None:
        """Steps per call from the measured speed: about :data:`CALL_BUDGET_S` of wall time."""
        if done <= 0 or done < self.steps_per_call:
            return
        target = done * CALL_BUDGET_S / max(wall_s, 1e-6)
        self.steps_per_call = int(max(1, min(4 * self.steps_per_call, target)))

    def _raise(self, err: int) -> None:
        g, i = int(self.C[K.C_ERR_STEP]), int(self.C[K.C_ERR_BALL])
        t = g * self.scene.dt
        if err != K.ERR_NEIGHBOURS:
            i_scene = int(self.order[i])
        if err == K.ERR_NEIGHBOURS:
            raise SimulationError(
                f"neighbour list overflow at step {g} (t = {t:.6g} s): "
                f"{i} pairs; the charge is far too dense (blown up?)"
            )
        p = self.pos[i, : self.scene.dims].tolist()
        what = "NaN or infinite state" if err == K.ERR_NAN else "left the drum"
        raise SimulationError(
            f"blow-up at step {g} (t = {t:.6g} s): ball {i_scene} {what} (position {p} m, "
            f"|v| = {float(np.linalg.norm(self.vel[i])):.4g} m/s); lower simulation.dt_s or "
            "use 'auto', or check the contact stiffness"
        )

    def step(self, n_steps: int) -> None:
        """Advance ``n_steps`` steps without recording the load field."""
        left = int(n_steps)
        while left > 0:
            left -= self._call(
                left,
                self._none,
                self._dummy2,
                self._dummy1,
                self._dummy1,
                self._dummyc,
                None,
                self._dummy_lift,
                self._dummy_end,
            )

    def record(
        self, rows: np.ndarray, n_rows: int, exact: dict | None = None
    ) -> tuple[np.ndarray, ...]:
        """Advance ``len(rows)`` steps; step ``s`` is accumulated into sample ``rows[s]``.

        With ``scene.shell_orders > 0`` and a dict ``exact``, the exact-angle channels
        (sums over the steps of each sample, :func:`~.step.advance`) are put in it:
        ``orders`` (n_rows, 2, 2, N + 1) ``[row, phase, cos / sin, n]`` of the radial shell
        force (phase 0 collision, 1 sustained), ``lifters`` (n_rows, 2, n_lifters, 3)
        (radial and face-normal force, N; moment about the foot, N m) and ``end``
        (n_rows, 2, n_bins) (outward axial force on the end walls per bin).

        Returns
        -------
        load : (n_rows, n_bins) float64
            Sum over the steps of each sample of the radial wall force per bin, N.
        torque, arm : (n_rows,) float64
            Sums of the contact torque and of the torque-arm estimate ``sum m_i g x_i``, N m.
        count : (n_rows,) int64
            Steps per sample.
        """
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        load = np.zeros((n_rows, self.scene.n_bins))
        tq = np.zeros(n_rows)
        arm = np.zeros(n_rows)
        cnt = np.zeros(n_rows, np.int64)
        n_ord = int(self.IP[K.N_ORD])
        if n_ord > 0:
            acc = (
                np.zeros((n_rows, 2, 2, n_ord)),
                np.zeros((n_rows, 2, max(1, int(self.scene.lifters[0])), 3)),
                np.zeros((n_rows, 2, self.scene.n_bins)),
            )
        else:
            acc = (None, self._dummy_lift, self._dummy_end)
        s = 0
        while s < rows.shape[0]:
            s += self._call(rows.shape[0] - s, rows[s:], load, tq, arm, cnt, *acc)
        if n_ord > 0 and exact is not None:
            n_lift = int(self.scene.lifters[0])
            exact.update(orders=acc[0], lifters=acc[1][:, :, :n_lift], end=acc[2])
        return load, tq, arm, cnt

    def take_events(self) -> tuple[np.ndarray, np.ndarray]:
        """Finished wall events since the last call: ``(f (m, N_EV), i (m, 2))``."""
        if not self.events_f:
            return np.zeros((0, K.N_EV)), np.zeros((0, 2), np.int64)
        f = np.concatenate(self.events_f)
        i = np.concatenate(self.events_i)
        self.events_f, self.events_i = [], []
        return f, i

    # ---- diagnostics used by tests and summaries
    def thread_steps_fraction(self) -> float:
        """Share of the steps done so far on the threads (0 for a serial engine)."""
        if self._par is None:
            return 0.0
        done = self._par.steps[True] + self._par.steps[False]
        return self._par.steps[True] / done if done else 1.0

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy, J (velocities at full steps)."""
        return float(
            0.5 * np.sum(self.mass[:, None] * self.vel**2)
            + 0.5 * np.sum(self.inertia[:, None] * self.angvel**2)
        )

    def potential_energy(self) -> float:
        """Gravitational potential energy ``-sum m g . x``, J."""
        return float(-np.sum(self.mass[:, None] * self.pos * np.asarray(self.scene.gravity)))

    def mill_frame_theta_deg(self) -> np.ndarray:
        """Mill-frame angle of each ball centre, deg in [0, 360)."""
        a = np.array([lab_angle(x, y) for x, y in self.in_ball_order(self.pos)[:, :2]])
        return np.degrees(a - self.scene.omega * self.t) % 360.0


def _as3(a, n: int, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in (2, 3):
        raise ParameterError(f"{name} has shape {a.shape}; expected ({n}, 2) or ({n}, 3)")
    out = np.zeros((n, 3))
    out[:, : a.shape[1]] = a
    return out
