"""Universal File Format data set 58 (LMS/Simcenter Testlab, m+p, pyFRF scripts), via pyuff.

Two kinds of UFF58 records are read:

* time records (function type 1) of a hammer test, :func:`read_uff_hammer`: the force
  records are those whose ordinate is an excitation or reaction force (specific data
  type 13 or 9), the pressure records those of a (sound) pressure (15 or 21), each a
  continuous record with one or several hits. A force record's node (``rsp_node``) is the
  point hit; a pressure record's reference node (``ref_node``) names the hit it answers and
  its response node (``rsp_node``) the microphone. Each pressure record pairs with the
  force record of its reference node and load case (``load_case_id``), whatever their
  order in the file; pressure records without a reference (``ref_node`` and ``ref_dir``
  0) pair with the one force record of their load case. A record that has no partner, or
  a node and load case shared by two records, is refused. Pressure records of several microphones are refused unless one is
  chosen (``response_node``). The position's relative angle phi is the hit node: through
  ``phi_by_node``, or, without it, the node number itself in degrees (number the hit
  points by their angle, 0 to 359).
* frequency response functions (function type 4), :func:`read_uff_frf_bank`: pressure per
  force only (ordinate type 15 or 21 over 13 or 9; an accelerance or a mobility is
  refused), Pa/N (``kPa/N`` and the like converted), of one microphone (``rsp_node``; FRFs
  of several are refused unless ``response_node`` picks one), one per excitation node
  (``ref_node``, mapped to phi as above; FRFs of one node are averaged). The response is
  the inverse FFT of the FRF inside the valid band (the band of the records, or
  ``band_hz``), with half-cosine tapers of ``taper_fraction`` of the band inside its
  edges and zero outside: ``h = irfft(fs * H)`` Pa/(N s) at ``fs = 2 f_max``, whose DFT
  convention is that of docs/schema.md (``p[k] = sum_n f[n] (1/fs) h[k - n]``).

A file that is not UFF, that holds no data set 58, or whose last data set is cut off (pyuff
would drop it silently) is refused.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from ..errors import ParameterError, SchemaError
from .records import UNITS, Channel, normalise_unit

log = logging.getLogger("millac")

#: UFF58 specific data types (record 8/9 of the data set)
FORCE_TYPES = (9, 13)
PRESSURE_TYPES = (15, 21)
DATA_TYPE_NAMES = {
    0: "unknown",
    1: "general",
    2: "stress",
    3: "strain",
    5: "temperature",
    6: "heat flux",
    8: "displacement",
    9: "reaction force",
    11: "velocity",
    12: "acceleration",
    13: "excitation force",
    15: "pressure",
    16: "mass",
    17: "time",
    18: "frequency",
    19: "rpm",
    20: "order",
    21: "sound pressure",
    22: "sound intensity",
    23: "sound power",
}
#: the option that maps nodes to angles, and the one that picks a microphone
PHI_OPTION = "--phi NODE=DEG"
RESPONSE_OPTION = "--response-node"


def _type_name(t: int) -> str:
    return f"{t} ({DATA_TYPE_NAMES.get(t, 'unlisted')})"


def _check_framing(path: Path) -> None:
    """A UFF file is data sets between lines ``    -1``: refuse a file that does not start
    with one (not UFF) or does not end with one (cut off: pyuff drops the last set)."""
    size = path.stat().st_size
    if size == 0:
        raise SchemaError(f"{path}: is empty (expected a UFF file)")
    with open(path, "rb") as fh:
        head = fh.read(4096)
        fh.seek(max(0, size - 4096))
        tail = fh.read()
    lines = head.lstrip(b"\r\n ").splitlines()
    if not lines or lines[0].strip() != b"-1":
        first = lines[0][:40].decode("latin-1") if lines else ""
        raise SchemaError(
            f"{path}: is not a UFF file (a UFF file starts with a line '    -1'; this one "
            f"starts with {first!r})"
        )
    # a binary data set's bytes run up to the closing delimiter, with no line break
    if tail.rstrip()[-6:].strip() != b"-1":
        raise SchemaError(
            f"{path}: is cut off: its last data set does not end with the line '    -1' "
            "(a truncated copy? copy or export the file again)"
        )


def _sets(path: Path) -> list[dict]:
    try:
        import pyuff
    except ImportError:  # pragma: no cover - the formats extra is installed for tests
        raise ParameterError(
            "reading UFF needs pyuff: pip install 'millacoustic[formats]'"
        ) from None
    if not path.exists():
        raise SchemaError(f"{path}: no such file (expected a UFF file)")
    _check_framing(path)
    try:
        u = pyuff.UFF(str(path))
        types = [int(t) for t in u.get_set_types()]
        sets = u.read_sets() if types else []
    except Exception as exc:  # pyuff raises bare Exceptions
        raise SchemaError(f"{path}: cannot be read as UFF ({type(exc).__name__}: {exc})") from None
    if not types:
        raise SchemaError(f"{path}: is not a UFF file (no data set between '    -1' lines)")
    if isinstance(sets, dict):
        sets = [sets]
    out = [s for s in sets if int(s.get("type", 0)) == 58]
    if not out:
        raise SchemaError(
            f"{path}: holds no data set 58 (the file's UFF data sets are of types "
            f"{sorted(set(types))}); millac reads UFF58 time records and FRFs"
        )
    for k, s in enumerate(out):
        n = int(s.get("num_pts", -1))
        if np.size(s.get("data", ())) != n:
            raise SchemaError(
                f"{path}: data set 58 number {k + 1} ({str(s.get('id1', '')).strip()!r}) "
                f"holds {np.size(s.get('data', ()))} values of its {n}: a truncated file?"
            )
    return out


def _phi(node: int, phi_by_node: dict | None, where: str) -> float:
    if phi_by_node:
        if node not in phi_by_node:
            raise ParameterError(
                f"{where}: node {node} is not among the nodes given with {PHI_OPTION} "
                f"({sorted(phi_by_node)}); give {PHI_OPTION} for every hit node"
            )
        return float(phi_by_node[node])
    if not 0 <= node < 360:
        raise ParameterError(
            f"{where}: node {node} is not an angle in [0, 360); map nodes to angles with "
            f"{PHI_OPTION}"
        )
    return float(node)


def _rate(s: dict, where: str) -> float:
    if int(s.get("abscissa_spacing", 1)) != 1:
        raise SchemaError(f"{where}: record {s.get('id1', '')!r} has uneven abscissa spacing")
    inc = float(s["abscissa_inc"])
    if not inc > 0:
        raise SchemaError(f"{where}: abscissa increment {inc} must be positive")
    return inc


def _one_response(sets: list[dict], response_node: int | None, what: str, where: str):
    """The records of one microphone (response node)."""
    nodes = sorted({int(s["rsp_node"]) for s in sets})
    if response_node is not None:
        keep = [s for s in sets if int(s["rsp_node"]) == int(response_node)]
        if not keep:
            raise ParameterError(
                f"{where}: {RESPONSE_OPTION} {response_node} is not the response node of any "
                f"{what}; the file's are {nodes}"
            )
        return keep
    if len(nodes) > 1:
        raise ParameterError(
            f"{where}: the {what}s are of {len(nodes)} microphones (response nodes {nodes}); "
            f"a bank is of one: choose it with {RESPONSE_OPTION} NODE (millac import uff or "
            "uff-frf)"
        )
    return sets


def _label(s: dict, key: str) -> str:
    return normalise_unit(str(s.get(key, "")))


def _key(s: dict, node_field: str) -> tuple[int, int]:
    return int(s[node_field]), int(s.get("load_case_id", 0) or 0)


def read_uff_hammer(
    path: str | os.PathLike,
    *,
    phi_by_node: dict | None = None,
    response_node: int | None = None,
) -> list[tuple[float, Channel, Channel]]:
    """(phi_deg, force, pressure) per pair of time records (see the module docstring).

    Parameters
    ----------
    path : path
    phi_by_node : dict of int to float, optional
        Hit node -> phi (deg) [the node number in degrees].
    response_node : int, optional
        The microphone's node, where the pressure records are of several.

    Raises
    ------
    ParameterError
        Records that cannot be paired (a pressure whose hit node and load case match no
        force record or several), several microphones without ``response_node``.
    """
    p = Path(path)
    where = str(p)
    sets = [s for s in _sets(p) if int(s["func_type"]) == 1]
    if not sets:
        raise ParameterError(
            f"{p}: holds no time records (function type 1); FRFs are imported as a bank "
            "with 'millac import uff-frf'"
        )
    forces = [s for s in sets if int(s["ordinate_spec_data_type"]) in FORCE_TYPES]
    press = [s for s in sets if int(s["ordinate_spec_data_type"]) in PRESSURE_TYPES]
    if not forces or not press:
        kinds = sorted({int(s["ordinate_spec_data_type"]) for s in sets})
        raise ParameterError(
            f"{p}: {len(forces)} force record(s) (specific data type 9 or 13) and "
            f"{len(press)} pressure record(s) (15 or 21) among time records of types "
            f"{[_type_name(k) for k in kinds]}; a hammer test needs both"
        )
    press = _one_response(press, response_node, "pressure record", where)
    by_force: dict[tuple[int, int], list[dict]] = {}
    for s in forces:
        by_force.setdefault(_key(s, "rsp_node"), []).append(s)
    # pressure records without a reference (ref_node 0, ref_dir 0, as some analysers
    # export time data) name their hit by their load case alone: the force record of that
    # load case, where it is the only one
    no_ref = all(int(s["ref_node"]) == 0 and int(s.get("ref_dir", 0) or 0) == 0 for s in press)
    node_of_case: dict[int, list[int]] = {}
    for k in by_force:
        node_of_case.setdefault(k[1], []).append(k[0])
    by_press: dict[tuple[int, int], list[dict]] = {}
    for s in press:
        k = _key(s, "ref_node")
        if no_ref and len(node_of_case.get(k[1], ())) == 1:
            k = (node_of_case[k[1]][0], k[1])
        by_press.setdefault(k, []).append(s)
    rule = (
        "a pressure record pairs with the force record of its reference node (its ref_node "
        "= the force record's rsp_node, the point hit) and the same load_case_id; without "
        "a reference (ref_node and ref_dir 0), with the one force record of its load_case_id"
    )
    for k in sorted(set(by_force) | set(by_press)):
        nf, n_p = len(by_force.get(k, ())), len(by_press.get(k, ()))
        if nf > 1 or n_p > 1:
            raise ParameterError(
                f"{p}: node {k[0]}, load case {k[1]} has {nf} force and {n_p} pressure "
                "records: the file does not say which goes with which; give each hit its "
                f"own load_case_id ({rule})"
            )
    lone_f = sorted(set(by_force) - set(by_press))
    lone_p = sorted(set(by_press) - set(by_force))
    if lone_f or lone_p:
        raise ParameterError(
            f"{p}: cannot pair the records: force records of (node, load case) {lone_f} and "
            f"pressure records of (reference node, load case) {lone_p} have no partner "
            f"({rule})"
        )
    out = []
    for sf in forces:
        k = _key(sf, "rsp_node")
        sp = by_press[k][0]
        fs = 1.0 / _rate(sf, where)
        fs_p = 1.0 / _rate(sp, where)
        if abs(fs - fs_p) > 1e-9 * fs:
            raise ParameterError(
                f"{p}: node {k[0]}: force at {fs:g} Hz and pressure at {fs_p:g} Hz"
            )
        phi = _phi(k[0], phi_by_node, where)
        log.debug("%s: node %d load case %d: force + pressure of mic node %d", p, *k,
                  int(sp["rsp_node"]))  # fmt: skip
        out.append(
            (
                phi,
                Channel(
                    f"{str(sf.get('id1', 'force')).strip()}@{k[0]}",
                    np.real(sf["data"]),
                    fs,
                    _label(sf, "ordinate_axis_units_lab"),
                ),
                Channel(
                    f"{str(sp.get('id1', 'pressure')).strip()}@{k[0]}",
                    np.real(sp["data"]),
                    fs,
                    _label(sp, "ordinate_axis_units_lab"),
                ),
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


def _frf_scale(s: dict, where: str) -> float:
    """The factor from an FRF's unit to Pa/N; refuse what is not a pressure per force."""
    num, den = int(s.get("ordinate_spec_data_type", 0)), int(s.get("orddenom_spec_data_type", 0))
    lab = _label(s, "ordinate_axis_units_lab")
    lab_den = _label(s, "orddenom_axis_units_lab")
    if "/" in lab:
        lab, _, lab_den = lab.partition("/")
    name = f"FRF {str(s.get('id1', '')).strip()!r} (reference node {int(s['ref_node'])})"
    known = num in PRESSURE_TYPES and den in FORCE_TYPES
    by_label = num == 0 and den == 0 and lab in UNITS["pressure"] and lab_den in UNITS["force"]
    if not (known or by_label):
        raise ParameterError(
            f"{where}: {name} is {_type_name(num)} per {_type_name(den)} (unit "
            f"{s.get('ordinate_axis_units_lab', '')!r}); a bank is pressure per force (types "
            "15 or 21 over 13 or 9, Pa/N): an accelerance or a mobility cannot make one"
        )
    f_num = 1.0 if lab == "" else UNITS["pressure"].get(lab)
    f_den = 1.0 if lab_den == "" else UNITS["force"].get(lab_den)
    if f_num is None or f_den is None:
        raise ParameterError(
            f"{where}: {name} has unit {s.get('ordinate_axis_units_lab', '')!r} over "
            f"{s.get('orddenom_axis_units_lab', '')!r}; expected Pa/N (or one of "
            f"{sorted(UNITS['pressure'])} over {sorted(UNITS['force'])})"
        )
    return float(f_num / f_den)


def read_uff_frf_bank(
    path: str | os.PathLike,
    *,
    phi_by_node: dict | None = None,
    band_hz: tuple[float, float] | None = None,
    taper_fraction: float = 0.05,
    response_node: int | None = None,
) -> dict:
    """FRFs (function type 4) -> the arrays of a bank (see the module docstring).

    Raises
    ------
    ParameterError
        An FRF that is not a pressure per force (an accelerance, a mobility ...), a unit
        that cannot be converted to Pa/N, FRFs of several microphones without
        ``response_node``, different frequency grids.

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
    sets = _one_response(sets, response_node, "FRF", str(p))
    scale = [_frf_scale(s, str(p)) for s in sets]
    grids = {(float(s["abscissa_min"]), _rate(s, str(p)), int(s["num_pts"])) for s in sets}
    if len(grids) != 1:
        raise ParameterError(f"{p}: the FRFs have different frequency grids {sorted(grids)}")
    f0, df, m = grids.pop()
    freq = f0 + df * np.arange(m)
    by_phi: dict[float, list[np.ndarray]] = {}
    for s, k in zip(sets, scale, strict=True):
        phi = _phi(int(s["ref_node"]), phi_by_node, str(p))
        by_phi.setdefault(phi, []).append(k * np.asarray(s["data"], complex))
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
