"""The Python API for notebooks and scripts: the stages as functions, results as objects.

Each function runs the stage exactly as the command line does, writes the same file
(to ``output``, or to a session folder that is removed when Python exits) and returns it
read back as a frozen dataclass whose fields carry their unit in their name::

    import millacoustic as mc
    sim = mc.simulate("hosseini2011", set=["simulation.duration_s=2"])
    sim.shell_load_n.shape, sim.sample_rate_hz
    bank = mc.fit_tf("data/hammer.h5")
    sig = mc.synth(sim, bank)
    cmp = mc.compare(sig, "data/measured.h5")
    cmp.a_period_s, cmp.period_discrepancy
    fig = mc.plot_bank(bank)          # a matplotlib Figure; displays inline

Inputs are paths or the objects returned by earlier calls (each knows its file). Nothing
here changes matplotlib's backend or touches pyplot.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

__all__ = [
    "Bank",
    "Comparison",
    "Signal",
    "Simulation",
    "compare",
    "fit_tf",
    "plot_bank",
    "plot_comparison",
    "simulate",
    "synth",
]

_SESSION: Path | None = None


def _session_path(name: str) -> Path:
    """A fresh path in this session's folder (removed at exit)."""
    global _SESSION
    if _SESSION is None:
        _SESSION = Path(tempfile.mkdtemp(prefix="millac-"))
        atexit.register(shutil.rmtree, _SESSION, True)
    fd, p = tempfile.mkstemp(prefix=Path(name).stem + "-", suffix=Path(name).suffix, dir=_SESSION)
    os.close(fd)
    os.unlink(p)
    return Path(p)


def _path(x) -> Path:
    return Path(x.path) if hasattr(x, "path") else Path(x)


def _attrs(f) -> dict:
    return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


# ============================================================================ results
@dataclass(frozen=True)
class Simulation:
    """A sim.h5 (docs/schema.md) in memory."""

    path: Path
    shell_load_n: np.ndarray  #: (n_samples, n_bins) N, radial, per mill-frame theta bin
    bin_deg: np.ndarray  #: (n_bins,) bin-centre theta
    sample_rate_hz: float  #: of shell_load_n
    t0_s: float  #: time of its first sample
    mill_speed_rpm: float
    lifter_count: int
    torque_n_m: np.ndarray | None = None
    power_w: np.ndarray | None = None
    events: dict = field(default_factory=dict)  #: t_s, theta_deg, impulse_n_s, ...
    snapshot_t_s: np.ndarray | None = None
    snapshot_position_m: np.ndarray | None = None  #: (n_snap, n_balls, dims) lab frame
    ball_radius_m: np.ndarray | None = None
    ball_mass_kg: np.ndarray | None = None
    attrs: dict = field(default_factory=dict)

    @property
    def time_s(self) -> np.ndarray:
        """(n_samples,) times of the load samples."""
        return self.t0_s + np.arange(self.shell_load_n.shape[0]) / self.sample_rate_hz

    @classmethod
    def from_file(cls, path) -> Simulation:
        from .schema import read_sim_meta

        read_sim_meta(path)  # validates
        with h5py.File(path, "r") as f:

            def get(name):
                return np.asarray(f[name]) if name in f else None

            load = f["shell/load"]
            return cls(
                path=Path(path),
                shell_load_n=np.asarray(load),
                bin_deg=np.asarray(f["shell/bin_deg"]),
                sample_rate_hz=float(load.attrs["sample_rate_hz"]),
                t0_s=float(load.attrs["t0_s"]),
                mill_speed_rpm=float(f.attrs["mill_speed_rpm"]),
                lifter_count=int(f.attrs["lifter_count"]),
                torque_n_m=get("mill/torque_n_m"),
                power_w=get("mill/power_w"),
                events={k: np.asarray(v) for k, v in f["events"].items()} if "events" in f else {},
                snapshot_t_s=get("snapshots/t_s"),
                snapshot_position_m=get("snapshots/position_m"),
                ball_radius_m=get("balls/radius_m"),
                ball_mass_kg=get("balls/mass_kg"),
                attrs=_attrs(f),
            )


@dataclass(frozen=True)
class Bank:
    """A bank.h5 in memory."""

    path: Path
    ir_pa_per_n_s: np.ndarray  #: (n_angles, n_taps); tap 0 is the impulse's instant
    phi_deg: np.ndarray  #: (n_angles,) ascending in [0, 360)
    band_hz: np.ndarray  #: (2,) the band in which the estimate is trustworthy
    sample_rate_hz: float
    quality: dict = field(default_factory=dict)  #: per angle: n_hits_used, snr_db, ...
    attrs: dict = field(default_factory=dict)

    @classmethod
    def from_file(cls, path) -> Bank:
        from .schema import read_bank

        b = read_bank(path)
        with h5py.File(path, "r") as f:
            q = {k: np.asarray(v) for k, v in f["quality"].items()} if "quality" in f else {}
            attrs = _attrs(f)
        return cls(Path(path), b.ir, b.phi_deg, b.band_hz, b.sample_rate_hz, q, attrs)


@dataclass(frozen=True)
class Signal:
    """A signal.h5 (or a recording in the same layout) in memory."""

    path: Path
    pressure_pa: np.ndarray  #: (n_mics, n_samples)
    mic_theta_deg: np.ndarray  #: (n_mics,) mill-frame
    sample_rate_hz: float
    t0_s: float
    mill_speed_rpm: float
    lifter_count: int
    attrs: dict = field(default_factory=dict)

    @property
    def time_s(self) -> np.ndarray:
        return self.t0_s + np.arange(self.pressure_pa.shape[1]) / self.sample_rate_hz

    @classmethod
    def from_file(cls, path) -> Signal:
        from .schema import read_signal

        s = read_signal(path)
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in s.attrs.items()}
        return cls(
            Path(path),
            s.pressure_pa,
            s.mic_theta_deg,
            s.sample_rate_hz,
            s.t0_s,
            s.mill_speed_rpm,
            s.lifter_count,
            attrs,
        )


@dataclass(frozen=True)
class Comparison:
    """The numbers of ``compare`` (compare.json) with the folder it wrote."""

    path: Path  #: the output folder
    a_period_s: float | None
    b_period_s: float | None
    a_mill_frequency_hz: float | None
    b_mill_frequency_hz: float | None
    a_lifter_order: float | None
    b_lifter_order: float | None
    period_discrepancy: float | None  #: (b - a) / a as in compare.json
    spectral_correlation: float | None
    json: dict = field(default_factory=dict)  #: the whole of compare.json

    @classmethod
    def from_folder(cls, outdir) -> Comparison:
        doc = json.loads((Path(outdir) / "compare.json").read_text())
        return cls(
            Path(outdir),
            doc["a"].get("period_s"),
            doc["b"].get("period_s"),
            doc["a"].get("mill_frequency_hz"),
            doc["b"].get("mill_frequency_hz"),
            doc["a"].get("lifter_order"),
            doc["b"].get("lifter_order"),
            doc.get("period_discrepancy"),
            doc.get("spectral_correlation"),
            doc,
        )

    def table(self) -> list[dict]:
        """compare.json as rows (one per input and one for the pair), as in compare.csv."""
        from .formats.table import compare_records

        return compare_records(self.json)


# ============================================================================ stages
def simulate(
    config, *, set=(), output=None, force: bool = False, progress: bool = False, **options
):
    """Run the DEM (``millac simulate``) and return the :class:`Simulation`.

    Parameters
    ----------
    config : path, example name or mapping
        A YAML file, the name of an installed example (``"hosseini2011"``), or the
        configuration as a nested dict (docs/schema.md).
    set : sequence of str
        ``section.key=value`` overrides, as ``--set``.
    output : path, optional
        Where to write sim.h5 [a file of this session, removed at exit].
    **options
        As :func:`millacoustic.dem.stage.simulate` (``threads``, ``trajectories``,
        ``max_memory_gb``, ...), with its defaults.
    """
    from . import config as cfgmod
    from .configs import example_names, example_text
    from .dem.stage import simulate as run

    if isinstance(config, dict):
        data = cfgmod.apply_overrides(json.loads(json.dumps(config)), list(set))
        import yaml

        cfg = cfgmod.from_dict(data, text=yaml.safe_dump(data, sort_keys=False))
    elif isinstance(config, str) and config in example_names() and not Path(config).exists():
        p = _session_path(f"{config}.yaml")
        p.write_text(example_text(config))
        cfg = cfgmod.load_config(p, list(set))
    else:
        cfg = cfgmod.load_config(config, list(set))
    out = Path(output) if output is not None else _session_path("sim.h5")
    run(cfg, out, force=force, progress=progress, **options)
    return Simulation.from_file(out)


def fit_tf(hammer, *, output=None, force: bool = False, **options) -> Bank:
    """Fit the bank (``millac fit-tf``) of a hammer test and return the :class:`Bank`.

    ``hammer`` is a path (hammer.h5, a manifest, .uff, .tdms, .mat) or a
    :class:`~millacoustic.schema.HammerData`; ``options`` as :func:`millacoustic.tf.stage.fit_tf`
    (``ir_length_s``, ``regularisation``).
    """
    from .schema import HammerData, write_hammer
    from .tf.stage import fit_tf as run

    if isinstance(hammer, HammerData):
        p = _session_path("hammer.h5")
        write_hammer(p, hammer.force_n, hammer.pressure_pa, hammer.phi_deg, hammer.sample_rate_hz)
        hammer = p
    out = Path(output) if output is not None else _session_path("bank.h5")
    run(Path(hammer), out, force=force, **options)
    return Bank.from_file(out)


def synth(sim, bank, *, output=None, force: bool = False, **options) -> Signal:
    """Synthesise the on-shell pressure (``millac synth``) and return the :class:`Signal`.

    ``sim`` and ``bank`` are paths or :class:`Simulation` / :class:`Bank`; ``options`` as
    :func:`millacoustic.synthesis.stage.synth` (``mic_theta_deg``, ``pulse``, ``quasi_static``, ...).
    """
    from .synthesis.stage import synth as run

    out = Path(output) if output is not None else _session_path("signal.h5")
    run(_path(sim), _path(bank), out, force=force, **options)
    return Signal.from_file(out)


def compare(a, b, *, output=None, force: bool = False, figures: bool = False, **options):
    """Compare two signals (``millac compare``) and return the :class:`Comparison`.

    ``a`` and ``b`` are paths (signal files, WAV, .tdms, .mat) or :class:`Signal`; the
    figures are not written unless ``figures`` (draw them with :func:`plot_comparison`).
    """
    from .analysis.stage import compare as run

    out = Path(output) if output is not None else _session_path("compare")
    run(_path(a), _path(b), out, force=force, figures=figures, **options)
    return Comparison.from_folder(out)


# ============================================================================ figures
def plot_bank(bank, *, max_time_s: float = 0.05):
    """The bank's quality figure (as ``fit-tf --plot``) as a matplotlib Figure."""
    from . import plotting

    b = bank if isinstance(bank, Bank) else Bank.from_file(bank)
    q = b.quality
    n = b.phi_deg.size
    return plotting.plot_bank(
        None,
        b.ir_pa_per_n_s,
        b.phi_deg,
        b.band_hz,
        b.sample_rate_hz,
        snr_db=q.get("snr_db", np.full(n, np.nan)),
        validation_error=q.get("validation_error", np.full(n, np.nan)),
        max_time_s=max_time_s,
    )


def plot_comparison(comparison, which: str = "power_time"):
    """One of compare's figures as a matplotlib Figure, from its compare.h5.

    ``which``: ``power_time``, ``order_spectrum``, ``psd_bands`` or ``power_angle``.
    """
    from . import plotting

    c = comparison if isinstance(comparison, Comparison) else Comparison.from_folder(comparison)
    doc = c.json
    with h5py.File(c.path / "compare.h5", "r") as f:
        g = {k: f[k] for k in ("a", "b")}

        def lab(k):
            return f"{k}: {doc[k]['name']}"

        if which == "power_time":
            series = []
            for k in ("a", "b"):
                ds = g[k]["power/envelope_max_norm"]
                t = np.arange(ds.shape[0]) / float(ds.attrs["sample_rate_hz"])
                per = doc[k].get("period_s")
                series.append((lab(k), t, np.asarray(ds), np.nan if per is None else per))
            return plotting.plot_compare_power_time(None, series)
        if which == "order_spectrum":
            series = [
                (
                    lab(k),
                    np.asarray(g[k]["orders/order"]),
                    np.asarray(g[k]["orders/amplitude"]),
                    np.nan if doc[k].get("lifter_order") is None else doc[k]["lifter_order"],
                )
                for k in ("a", "b")
            ]
            n = max(g[k]["harmonics/order"].shape[0] for k in ("a", "b"))
            lifters = max(int(doc[k].get("lifter_count", 0) or 0) for k in ("a", "b"))
            return plotting.plot_compare_order_spectrum(
                None, series, lifter_count=lifters, n_orders=n
            )
        if which == "psd_bands":
            series = [
                (
                    lab(k),
                    np.asarray(g[k]["psd/freq_hz"]),
                    np.asarray(g[k]["psd/psd_pa2_hz"]),
                    np.asarray(g[k]["bands/third_octave_hz"]),
                    np.asarray(g[k]["bands/third_octave_db"]),
                )
                for k in ("a", "b")
            ]
            return plotting.plot_compare_psd_bands(None, series)
        if which == "power_angle":
            series = [
                (lab(k), np.asarray(g[k]["sync/angle_deg"]), np.asarray(g[k]["sync/power"]))
                for k in ("a", "b")
            ]
            return plotting.plot_compare_power_angle(None, series)
    raise ValueError(
        f"which={which!r} must be power_time, order_spectrum, psd_bands or power_angle"
    )
