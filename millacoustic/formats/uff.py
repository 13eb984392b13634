"""Universal File Format data set 58 (LMS/Simcenter Testlab, m+p, pyFRF scripts), via pyuff.

Two kinds of UFF58 records are read:

* time records (function type 1) of a hammer test, :func:`read_uff_hammer`: the force
  records are those whose ordinate is an excitation or reaction force (specific data
  type 13 or 9), the pressure records those of a pressure (15); the k-th force record
  goes with the k-th pressure record (in file order), each a continuous record with one
  or several hits. The position's relative angle phi comes from the force record's node
  (``rsp_node``, the point hit): through ``phi_by_node``, or, without it, the node
  number itself in degrees (number the hit points by their angle, 0 to 359).
* frequency response functions (function type 4), :func:`read_uff_frf_bank`: pressure per
  force, Pa/N, one per excitation node (``ref_node``, mapped to phi as above). The
  response is the inverse FFT of the FRF inside the valid band (the band of the records,
  or ``band_hz``), with half-cosine tapers of ``taper_fraction`` of the band inside its
  edges and zero outside: ``h = irfft(fs * H)`` Pa/(N s) at ``fs = 2 f_max``, whose DFT
  convention is that of docs/schema.md (``p[k] = sum_n f[n] (1/fs) h[k - n]``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ParameterError, SchemaError
from .records import Channel

#: UFF58 specific data types (record 8/9 of the data set)
FORCE_TYPES = (9, 13)
PRESSURE_TYPES = (15,)


def _sets(path: Path) -> list[dict]:
    try:
        import pyuff
    except ImportError:  # pragma: no cover - the formats extra is installed for tests
        raise ParameterError(
            "reading UFF needs pyuff: pip install 'millacoustic[formats]'"
        ) from None
    if not path.exists():
        raise SchemaError(f"{path}: no such file (expected a UFF file)")
    try:
        u = pyuff.UFF(str(path))
        types = list(u.get_set_types())
        sets = u.read_sets() if types else []
    except Exception as exc:  # pyuff raises bare Exceptions
        raise SchemaError(f"{path}: cannot be read as UFF ({type(exc).__name__}: {exc})") from None
    if isinstance(sets, dict):
        sets = [sets]
    out = [s for s in sets if int(s.get("type", 0)) == 58]
    if not out:
        raise SchemaError(f"{path}: holds no data set 58 (found types {sorted(set(types))})")
    return out


def _phi(node: int, phi_by_node: dict | None, where: str) -> float:
    if phi_by_node:
        if node not in phi_by_node:
            raise ParameterError(f"{where}: node {node} is not in --node-phi {phi_by_node}")
        return float(phi_by_node[node])
    if not 0 <= node < 360:
        raise ParameterError(
            f"{where}: node {node} is not an angle in [0, 360); map nodes to angles with "
            "--node-phi NODE=DEG"
        )
    return float(node)


def _rate(s: dict, where: str) -> float:
    if int(s.get("abscissa_spacing", 1)) != 1:
        raise SchemaError(f"{where}: record {s.get('id1', '')!r} has uneven abscissa spacing")
    inc = float(s["abscissa_inc"])
    if not inc > 0:
        raise SchemaError(f"{where}: abscissa increment {inc} must be positive")
    return inc


def read_uff_hammer(
    path: str | os.PathLike, *, phi_by_node: dict | None = None
) -> list[tuple[float, Channel, Channel]]:
    """(phi_deg, force, pressure) per pair of time records (see the module docstring)."""
    p = Path(path)
    sets = [s for s in _sets(p) if int(s["func_type"]) == 1]
    if not sets:
        raise ParameterError(
            f"{p}: holds no time records (function type 1); FRFs are imported as a bank "
            "with 'millac import uff-frf'"
        )
    forces = [s for s in sets if int(s["ordinate_spec_data_type"]) in FORCE_TYPES]
    press = [s for s in sets if int(s["ordinate_spec_data_type"]) in PRESSURE_TYPES]
    if not forces or len(forces) != len(press):
        raise ParameterError(
            f"{p}: {len(forces)} force record(s) (specific data type 9 or 13) and "
            f"{len(press)} pressure record(s) (15); expected one pressure per force"
        )
    out = []
    for sf, sp in zip(forces, press, strict=True):
        fs = 1.0 / _rate(sf, str(p))
        fs_p = 1.0 / _rate(sp, str(p))
        if abs(fs - fs_p) > 1e-9 * fs:
            raise ParameterError(f"{p}: force at {fs:g} Hz and pressure at {fs_p:g} Hz")
        phi = _phi(int(sf["rsp_node"]), phi_by_node, str(p))
        unit_f = str(sf.get("ordinate_axis_units_lab", "")).replace("NONE", "")
        unit_p = str(sp.get("ordinate_axis_units_lab", "")).replace("NONE", "")
        out.append(
            (
                phi,
                Channel(f"{sf.get('id1', 'force')}".strip(), np.real(sf["data"]), fs, unit_f),
                Channel(f"{sp.get('id1', 'pressure')}".strip(), np.real(sp["data"]), fs, unit_p),
            )
        )
    return out


def frf_to_ir(
    freq_hz: np.ndarray,
    frf: np.ndarray,
    band_hz: tuple[float, float],
    *,
    taper_fraction: float = 0.05,
) -> tuple[np.ndarray, float]:
    """Impulse response of an FRF on an even frequency grid, inside ``band_hz``.

    Parameters
    ----------
    freq_hz : ndarray, (m,)
        Even grid, ``freq_hz[0] >= 0``; filled down to 0 Hz with zeros.
    frf : ndarray, (n_angles, m) complex
        Pa/N.
    band_hz : (2,)
        Kept band; zero outside, half-cosine tapers inside its edges.

    Returns
    -------
    ir : ndarray, (n_angles, n_taps)
        Pa/(N s), ``n_taps = 2 (m0 - 1)`` for the grid of ``m0`` bins from 0 Hz.
    sample_rate_hz : float
        ``2 f_max``.
    """
    df = float(freq_hz[1] - freq_hz[0])
    k0 = int(round(freq_hz[0] / df))
    m0 = k0 + freq_hz.size
    f = np.arange(m0) * df
    H = np.zeros((frf.shape[0], m0), complex)
    H[:, k0:] = frf
    lo, hi = band_hz
    w = ((f >= lo) & (f <= hi)).astype(np.float64)
    edge = max(taper_fraction * (hi - lo), df)
    up = (f >= lo) & (f < lo + edge)
    w[up] = 0.5 - 0.5 * np.cos(np.pi * (f[up] - lo) / edge)
    dn = (f > hi - edge) & (f <= hi)
    w[dn] = 0.5 - 0.5 * np.cos(np.pi * (hi - f[dn]) / edge)
    H[:, 0] = 0.0
    H[:, -1] = H[:, -1].real  # the Nyquist bin of a real response is real
    fs = 2.0 * f[-1]
    n_taps = 2 * (m0 - 1)
    return np.fft.irfft(fs * H * w, n_taps, axis=1), fs


def read_uff_frf_bank(
    path: str | os.PathLike,
    *,
    phi_by_node: dict | None = None,
    band_hz: tuple[float, float] | None = None,
    taper_fraction: float = 0.05,
) -> dict:
    """FRFs (function type 4) -> the arrays of a bank (see the module docstring).

    Returns
    -------
    dict
        ``ir`` (n_angles, n_taps) Pa/(N s), ``phi_deg`` (ascending), ``band_hz``,
        ``sample_rate_hz``, ``quality`` (per angle: ``n_hits_used`` = records averaged
        into the angle, ``n_hits_rejected`` = 0, ``snr_db`` and ``validation_error``
        NaN: a UFF FRF carries neither).
    """
    p = Path(path)
    sets = [s for s in _sets(p) if int(s["func_type"]) == 4]
    if not sets:
        raise ParameterError(
            f"{p}: holds no FRF (function type 4); time records are imported as a hammer "
            "test with 'millac import uff'"
        )
    grids = {(float(s["abscissa_min"]), _rate(s, str(p)), int(s["num_pts"])) for s in sets}
    if len(grids) != 1:
        raise ParameterError(f"{p}: the FRFs have different frequency grids {sorted(grids)}")
    f0, df, m = grids.pop()
    freq = f0 + df * np.arange(m)
    by_phi: dict[float, list[np.ndarray]] = {}
    for s in sets:
        phi = _phi(int(s["ref_node"]), phi_by_node, str(p))
        by_phi.setdefault(phi, []).append(np.asarray(s["data"], complex))
    phis = np.array(sorted(by_phi))
    frf = np.stack([np.mean(by_phi[x], axis=0) for x in phis])
    lo_rec = max(freq[0], df)
    band = (lo_rec, freq[-1]) if band_hz is None else (float(band_hz[0]), float(band_hz[1]))
    if not (lo_rec - 1e-9 <= band[0] < band[1] <= freq[-1] + 1e-9):
        raise ParameterError(
            f"{p}: band_hz={band} must lie within the FRFs' band [{lo_rec:g}, {freq[-1]:g}] Hz"
        )
    ir, fs = frf_to_ir(freq, frf, band, taper_fraction=taper_fraction)
    n = phis.size
    return {
        "ir": ir,
        "phi_deg": phis,
        "band_hz": np.asarray(band, np.float64),
        "sample_rate_hz": fs,
        "quality": {
            "n_hits_used": np.array([len(by_phi[x]) for x in phis]),
            "n_hits_rejected": np.zeros(n, np.int64),
            "snr_db": np.full(n, np.nan),
            "validation_error": np.full(n, np.nan),
        },
    }
