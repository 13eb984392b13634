"""Where a run's outputs go: appended chunk by chunk to sim.h5, or kept in memory.

Both recorders take the same calls (:meth:`append_load`, :meth:`append_events`,
:meth:`append_snapshot`, :meth:`append_exact`), so memory stays bounded for long runs
written to a file, and tests and benchmarks can run without one.
"""

from __future__ import annotations

import h5py
import numpy as np

from .. import schema as S

#: the /events columns of docs/schema.md (from the schema) and the ball index extension
EVENT_KEYS = (
    *S.EVENT_FIELDS,
    S.EVENT_BALL.path.split("/")[-1],
    *S.EVENT_COLLISION_FIELDS,
    S.EVENT_LIFTER.path.split("/")[-1],
)
#: datasets of the exact-angle recording (schema specs by path)
EXACT_SPECS = S._specs(
    S.SHELL_ORDERS, S.SHELL_ORDERS_SUSTAINED, *S.LIFTERS.values(), S.END_LOAD, S.END_LOAD_SUSTAINED
)
_EVENT_DTYPES = {"kind": np.uint8, "ball": np.int32, "lifter": np.int32}


class MemoryRecorder:
    """Keeps everything in lists of arrays; :meth:`arrays` joins them."""

    def __init__(self):
        self._load, self._tq, self._pw, self._arm = [], [], [], []
        self._ev = {k: [] for k in EVENT_KEYS}
        self._snap_t, self._snap_x, self._snap_v, self._snap_w = [], [], [], []
        self._exact: dict[str, list] = {}

    def append_load(self, load, torque, power, power_arm) -> None:
        self._load.append(np.asarray(load, np.float32))
        self._tq.append(torque)
        self._pw.append(power)
        self._arm.append(power_arm)

    def append_events(self, ev: dict) -> None:
        for k in EVENT_KEYS:
            self._ev[k].append(np.asarray(ev[k]))

    def append_exact(self, arrays: dict) -> None:
        """Rows of the exact-angle datasets: ``{path (EXACT_SPECS): (m, ...) array}``."""
        for k, v in arrays.items():
            self._exact.setdefault(k, []).append(np.asarray(v, np.float32))

    def append_snapshot(self, t, pos, vel=None, angvel=None) -> None:
        self._snap_t.append(t)
        self._snap_x.append(pos.copy())
        if vel is not None:
            self._snap_v.append(vel.copy())
            self._snap_w.append(angvel.copy())

    def arrays(self) -> dict:
        """Everything recorded, joined: keys ``load``, ``torque``, ``power``, ``power_arm``,
        ``events`` (dict), ``exact`` (dict: dataset path -> array), ``snap_t``,
        ``snap_pos`` (and ``snap_vel``, ``snap_angvel``)."""

        def cat(x, shape):
            return np.concatenate(x) if x else np.zeros(shape)

        out = {
            "load": cat(self._load, (0, 0)),
            "torque": cat(self._tq, (0,)),
            "power": cat(self._pw, (0,)),
            "power_arm": cat(self._arm, (0,)),
            "events": {
                k: cat(v, (0,)).astype(_EVENT_DTYPES.get(k, np.float64))
                for k, v in self._ev.items()
            },
            "snap_t": np.asarray(self._snap_t),
            "snap_pos": np.asarray(self._snap_x),
        }
        out["exact"] = {k: np.concatenate(v) for k, v in self._exact.items()}
        if self._snap_v:
            out["snap_vel"] = np.asarray(self._snap_v)
            out["snap_angvel"] = np.asarray(self._snap_w)
        return out


class H5Recorder:
    """Appends to the datasets of an open sim.h5 (from :func:`~millacoustic.schema.stage_writer`).

    Parameters
    ----------
    f : h5py.File
        Open for writing.
    n_bins : int
        Load-field bins.
    bin_deg : (n_bins,) array
        Bin-centre theta, deg.
    load_rate_hz, t0_s : float
        Rate and start time of the load field (and of the torque and power series).
    n_balls, dims : int
        For the snapshot shapes.
    trajectories : bool
        Also store velocities and angular velocities in the snapshots.
    """

    def __init__(
        self,
        f: h5py.File,
        *,
        n_bins: int,
        bin_deg,
        load_rate_hz: float,
        t0_s: float,
        n_balls: int,
        dims: int,
        trajectories: bool,
    ):
        self.f = f
        self.dims = dims
        rate = {"sample_rate_hz": float(load_rate_hz), "t0_s": float(t0_s)}
        rows = max(1, min(4096, (1 << 20) // max(1, 4 * n_bins)))
        self.load = S.write_dataset(
            f,
            S.SHELL_LOAD,
            np.zeros((0, n_bins), np.float32),
            maxshape=(None, n_bins),
            chunks=(rows, n_bins),
            attrs=rate,
        )
        S.write_dataset(f, S.SHELL_BIN_DEG, np.asarray(bin_deg, np.float64))
        series = {"maxshape": (None,), "chunks": (8192,)}
        self.torque = S.write_dataset(f, S.MILL_TORQUE, np.zeros(0), attrs=rate, **series)
        self.power = S.write_dataset(f, S.MILL_POWER, np.zeros(0), attrs=rate, **series)
        self.power_arm = S.write_dataset(f, S.MILL_POWER_ARM, np.zeros(0), attrs=rate, **series)
        self.events = {}
        for k in EVENT_KEYS:
            spec = S.EVENT_BALL if k == "ball" else {**S.EVENTS, **S.EVENT_COLLISION}[f"events/{k}"]
            dt = _EVENT_DTYPES.get(k, np.float64)
            self.events[k] = S.write_dataset(
                f, spec, np.zeros(0, dt), maxshape=(None,), chunks=(4096,)
            )
        f["events"].attrs["kinds"] = "1 shell, 2 lifter, 3 end wall"
        self._rate = rate
        self.exact: dict[str, h5py.Dataset] = {}
        snap = {"maxshape": (None, n_balls, dims), "chunks": (1, n_balls, dims)}
        self.snap_t = S.write_dataset(f, S.SNAP_T, np.zeros(0), maxshape=(None,), chunks=(1024,))
        self.snap_x = S.write_dataset(f, S.SNAP_POS, np.zeros((0, n_balls, dims)), **snap)
        self.snap_v = self.snap_w = None
        if trajectories:
            self.snap_v = S.write_dataset(f, S.SNAP_VEL, np.zeros((0, n_balls, dims)), **snap)
            self.snap_w = S.write_dataset(
                f,
                S.SNAP_ANGVEL,
                np.zeros((0, n_balls, 3)),
                maxshape=(None, n_balls, 3),
                chunks=(1, n_balls, 3),
            )

    @staticmethod
    def _append(ds: h5py.Dataset, data) -> None:
        data = np.asarray(data)
        n0 = ds.shape[0]
        ds.resize(n0 + data.shape[0], axis=0)
        ds[n0:] = data

    def append_load(self, load, torque, power, power_arm) -> None:
        self._append(self.load, np.asarray(load, np.float32))
        self._append(self.torque, torque)
        self._append(self.power, power)
        self._append(self.power_arm, power_arm)
        S.check_writable(self.f)  # a full disk stops the run here, by name

    def append_events(self, ev: dict) -> None:
        for k in EVENT_KEYS:
            self._append(self.events[k], np.asarray(ev[k], self.events[k].dtype))

    def append_exact(self, arrays: dict) -> None:
        """Rows of the exact-angle datasets (created, chunked, on the first call)."""
        for k, v in arrays.items():
            v = np.asarray(v, np.float32)
            if k not in self.exact:
                shape = (0, *v.shape[1:])
                per_row = max(1, int(np.prod(v.shape[1:])))
                rows = max(1, min(4096, (1 << 20) // (4 * per_row)))
                self.exact[k] = S.write_dataset(
                    self.f,
                    EXACT_SPECS[k],
                    np.zeros(shape, np.float32),
                    maxshape=(None, *v.shape[1:]),
                    chunks=(rows, *v.shape[1:]),
                    attrs=self._rate,
                )
            self._append(self.exact[k], v)

    def append_snapshot(self, t, pos, vel=None, angvel=None) -> None:
        self._append(self.snap_t, [t])
        self._append(self.snap_x, pos[None, :, : self.dims])
        if self.snap_v is not None and vel is not None:
            self._append(self.snap_v, vel[None, :, : self.dims])
            self._append(self.snap_w, angvel[None])
