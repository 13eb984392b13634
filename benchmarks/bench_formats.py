"""Benchmark of the readers of other tools' files (``millac import``): the time to import
a file of a realistic size, written by the format's own library.

* LAMMPS: a ``dump custom`` of 1475 balls (the paper's 3D mill) with the 8 contact
  columns of ``fix wall/gran/region ... contacts`` and velocities, 21 columns, 200 frames
  (0.2 s at 1 kHz; a 30 s run is 150 times that);
* hammer tests, UFF58 (pyuff, binary), TDMS (npTDMS), .mat (scipy): 19 positions, one
  continuous 1.25 s record at 25.6 kHz each with 5 hits (the demo's hammer test);
* UFF58 FRFs: 19 FRFs of 12,801 lines;
* mill recordings, TDMS and .mat: one microphone, 60 s at 25.6 kHz.

Run: ``python -m benchmarks.bench_formats [--quick]``.
"""

from __future__ import annotations

import argparse
import gzip
import logging
import sys
import tempfile
from pathlib import Path

import numpy as np
import scipy.io

from millacoustic.formats.convert import import_file
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test

from ._timing import best_of

# the writers of other tools' files that the reader tests use (tests/formats_gen.py)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

log = logging.getLogger("millac")
FS = 25600.0
PHIS = [10.0 * k for k in range(19)]


def write_dump(path: Path, n_atoms: int, n_frames: int, rng) -> None:
    cols = "id type radius mass x y z vx vy vz fx fy fz " + " ".join(
        f"f_shell[{k}]" for k in range(1, 9)
    )
    with open(path, "w") as fh:
        for k in range(n_frames):
            a = rng.uniform(0, 2 * np.pi, n_atoms)
            r = rng.uniform(0.3, 0.74, n_atoms)
            touch = (r > 0.7).astype(np.float64)
            x, y = r * np.sin(a), -r * np.cos(a)
            data = np.column_stack(
                [
                    np.arange(1, n_atoms + 1), np.ones(n_atoms), np.full(n_atoms, 0.0253),
                    np.full(n_atoms, 0.0333), x, y, rng.uniform(0, 0.3, n_atoms),
                    rng.normal(size=(n_atoms, 6)), touch, -touch * np.sin(a), touch * np.cos(a),
                    np.zeros(n_atoms), touch * 0.762 * np.sin(a), -touch * 0.762 * np.cos(a),
                    rng.uniform(0, 0.3, n_atoms), np.full(n_atoms, 0.0253),
                ]
            )  # fmt: skip
            fh.write(
                f"ITEM: TIMESTEP\n{100 * k}\nITEM: NUMBER OF ATOMS\n{n_atoms}\n"
                f"ITEM: BOX BOUNDS ff ff ff\n-0.8 0.8\n-0.8 0.8\n0 0.31\nITEM: ATOMS {cols}\n"
            )
            np.savetxt(fh, data, fmt="%.6g")


def hammer_records(rng):
    h = simulate_hammer_test(ShellModel(), PHIS, 5, duration_s=0.25, rng=rng)
    return [(phi, h.force_n[5 * i : 5 * i + 5].ravel(), h.pressure_pa[5 * i : 5 * i + 5].ravel())
            for i, phi in enumerate(PHIS)]  # fmt: skip


def write_uff(path, recs):
    """The hammer records as UFF58 time records (the tests' writer)."""
    from formats_gen import write_uff58_time

    write_uff58_time(path, recs, FS)


def write_uff_frf(path, n_lines: int):
    from formats_gen import write_uff58_frf

    h = ShellModel().impulse_response(np.array(PHIS), FS, 2 * (n_lines - 1))
    H = np.fft.rfft(h, axis=1) / FS
    f = np.fft.rfftfreq(h.shape[1], 1 / FS)
    write_uff58_frf(path, PHIS, H, f, binary=1)


def write_tdms(path, recs):
    from formats_gen import write_tdms_hammer

    write_tdms_hammer(path, recs, FS)


def main(quick: bool = False) -> str:
    logging.getLogger("millac").setLevel(logging.ERROR)
    rng = np.random.default_rng(0)
    repeat = 1 if quick else 3
    n_frames = 50 if quick else 200
    rows = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_dump(d / "mill.dump", 1475, n_frames, rng)
        with open(d / "mill.dump", "rb") as src, gzip.open(d / "mill.dump.gz", "wb", 6) as dst:
            dst.write(src.read())
        lam = {"mill_speed_rpm": 24.0, "mill_diameter_m": 1.524, "dt_s": 1e-5}
        recs = hammer_records(rng)
        write_uff(d / "h.uff", recs)
        write_uff_frf(d / "frf.uff", 12801)
        write_tdms(d / "h.tdms", recs)
        scipy.io.savemat(
            d / "h.mat",
            {"force": np.stack([r[1] for r in recs]), "pressure": np.stack([r[2] for r in recs]),
             "phi_deg": np.array(PHIS), "fs": FS},
        )  # fmt: skip
        mic = rng.normal(size=int(60 * FS)).astype(np.float32)
        from nptdms import ChannelObject, TdmsWriter

        with TdmsWriter(d / "rec.tdms") as w:
            w.write_segment(
                [ChannelObject("mill", "mic", mic, properties={"wf_increment": 1 / FS})]
            )
        scipy.io.savemat(d / "rec.mat", {"mic": mic, "fs": FS})
        rec = {"mill_speed_rpm": 24.0, "lifters": 12}
        cases = [
            ("lammps", "mill.dump", f"1475 balls x {n_frames} frames, 21 columns", lam),
            ("lammps", "mill.dump.gz", "the same, gzip", lam),
            ("uff", "h.uff", "19 positions x 1.25 s (5 hits), binary", {}),
            ("uff-frf", "frf.uff", "19 FRFs x 12,800 lines", {}),
            ("tdms-hammer", "h.tdms", "19 positions x 1.25 s (5 hits)", {}),
            ("mat-hammer", "h.mat", "19 positions x 1.25 s (5 hits)", {}),
            ("tdms-recording", "rec.tdms", "1 microphone, 60 s at 25.6 kHz", rec),
            ("mat-recording", "rec.mat", "1 microphone, 60 s at 25.6 kHz", rec),
        ]
        for kind, name, what, opts in cases:
            size = (d / name).stat().st_size / 1e6
            t = best_of(
                lambda kind=kind, name=name, opts=opts: import_file(
                    kind, [d / name], d / "out.h5", force=True, **opts
                ),
                repeat,
            )
            rows.append(f"| {kind} | {what} | {size:.1f} | {t:.2f} | {size / t:.0f} |")
    md = "\n".join(
        [
            "## formats",
            "",
            "`millac import` of files of realistic size written by each format's own library "
            f"(best of {repeat}; file to stage file, hit detection included).",
            "",
            "| kind | file | MB | s | MB/s |",
            "|---|---|---|---|---|",
            *rows,
            "",
            "A LAMMPS dump is parsed at about the rate above (numpy's loadtxt, frame by frame) "
            "and held in memory whole (8 bytes per value: 250 kB per frame of 1475 balls x 21 "
            "columns): a 30 s run of the paper's 3D mill dumped at 1 kHz (30,000 frames, about "
            "7 GB of text) takes 150 times the 200-frame time and 7.5 GB of memory; dump only "
            "the columns the reader uses, less often, or import it in parts.",
        ]
    )
    print(md)
    return md


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    main(ap.parse_args().quick)
