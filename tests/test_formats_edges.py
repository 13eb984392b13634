"""No silent wrong answer from other tools' files (issue 25, the readers).

Every file here is written by the format's own library (tests/formats_gen.py: pyuff,
npTDMS, scipy.io) or as LAMMPS and LIGGGHTS write it; each case of docs/formats.md that
once gave a wrong result with exit 0, or an internal error, is either read right or
refused on one line that names the file (exit 1 or 2, never 70).
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from click.testing import CliRunner
from formats_gen import (
    MIC_NODE,
    bad_files,
    truncate,
    write_gz,
    write_lammps_dump,
    write_liggghts_dumps,
    write_mat_struct_array,
    write_tdms_hammer,
    write_tdms_recording,
    write_uff58_frf,
    write_uff58_time,
)
from numpy.testing import assert_allclose

from millacoustic.cli import main
from millacoustic.formats import load_hammer, load_recording_channels
from millacoustic.formats.lammps import MillGeometry, convert_dump, read_dump
from millacoustic.schema import read_bank, read_hammer

FS = 4000.0
PHIS = [0.0, 90.0, 180.0, 270.0]
LAMMPS = ["--mill-speed-rpm", "0", "--mill-diameter-m", "2"]


def records(n: int = 4, seed: int = 0):
    """Per position one record of 3 hits; each position's pressure is its own (a decaying
    tone at its own frequency), so that a pressure paired with the wrong force shows."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(0.8 * FS)) / FS
    out = []
    for a in range(n):
        f = np.zeros(t.size)
        p = 1e-3 * rng.standard_normal(t.size)
        for t0 in (0.05, 0.25, 0.45):
            k = int(t0 * FS)
            f[k : k + 8] += (100 + 10 * a) * np.sin(np.pi * np.arange(1, 9) / 9)
            tt = t[: t.size - k]
            p[k:] += np.exp(-tt / 0.01) * np.sin(2 * np.pi * (200 + 100 * a) * tt)
        out.append((PHIS[a], f, p))
    return out


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def ok(*args):
    r = cli(*args)
    assert r.exit_code == 0, r.output
    return r


def refused(path, *args, expect: str):
    """The command exits 1 or 2 (not 70), on one line naming ``path`` and ``expect``."""
    r = cli(*args)
    assert r.exit_code in (1, 2), r.output
    msg = r.output.strip()
    assert "internal error" not in msg and "Traceback" not in msg
    assert str(path) in msg, msg
    assert re.search(expect, msg), msg
    return msg


# ------------------------------------------------------------------------------ UFF58
def test_uff_pressures_in_another_order_pair_by_node(tmp_path):
    recs = records()
    write_uff58_time(tmp_path / "a.uff", recs, FS)
    write_uff58_time(tmp_path / "b.uff", recs, FS, order=[2, 0, 3, 1])
    ok("import", "uff", tmp_path / "a.uff", "-o", tmp_path / "a.h5")
    ok("import", "uff", tmp_path / "b.uff", "-o", tmp_path / "b.h5")
    a, b = read_hammer(tmp_path / "a.h5"), read_hammer(tmp_path / "b.h5")
    assert b.phi_deg.tolist() == [p for p in PHIS for _ in range(3)]
    assert_allclose(b.pressure_pa, a.pressure_pa)
    assert_allclose(b.force_n, a.force_n)
    # and each hit holds its own position's tone: 200 + 100 a Hz
    for i, phi in enumerate(b.phi_deg):
        spec = np.abs(np.fft.rfft(b.pressure_pa[i]))
        f_peak = np.fft.rfftfreq(b.pressure_pa.shape[1], 1 / FS)[np.argmax(spec)]
        assert abs(f_peak - (200 + 100 * PHIS.index(phi))) < 20


def test_uff_pressures_without_reference_pair_by_load_case(tmp_path):
    recs = records()
    write_uff58_time(tmp_path / "a.uff", recs, FS)
    write_uff58_time(tmp_path / "lc.uff", recs, FS, order=[3, 1, 0, 2], by_load_case=True)
    a, b = load_hammer(tmp_path / "a.uff"), load_hammer(tmp_path / "lc.uff")
    assert_allclose(b.pressure_pa, a.pressure_pa)
    assert b.phi_deg.tolist() == a.phi_deg.tolist()


def test_uff_records_that_cannot_be_paired_are_refused(tmp_path):
    import pyuff
    from formats_gen import _uff58

    recs = records(2)
    p = write_uff58_time(tmp_path / "lone.uff", recs, FS)
    # one more pressure record, of a hit at node 45 that has no force record
    pyuff.UFF(str(p)).write_sets(
        _uff58(func_type=1, rsp_node=MIC_NODE, ref_node=45, id1="mic", num_pts=10,
               abscissa_min=0.0, abscissa_inc=1 / FS, abscissa_spec_data_type=17,
               ordinate_spec_data_type=15, data=np.zeros(10), x=np.arange(10) / FS),
        "add",
    )  # fmt: skip
    refused(p, "import", "uff", p, "-o", tmp_path / "o.h5", expect=r"cannot pair.*\(45, 0\)")
    # two hits at one node and load case: which pressure is whose is not in the file
    q = write_uff58_time(tmp_path / "twice.uff", [recs[0], recs[0]], FS)
    refused(q, "import", "uff", q, "-o", tmp_path / "o.h5", expect="load_case_id")


def test_uff_two_microphones_are_refused_or_chosen(tmp_path):
    recs = records(2)
    p = write_uff58_time(tmp_path / "two.uff", recs, FS, mic_nodes=(MIC_NODE, MIC_NODE + 1))
    refused(p, "import", "uff", p, "-o", tmp_path / "o.h5", expect="--response-node")
    ok("import", "uff", p, "-o", tmp_path / "m2.h5", "--response-node", MIC_NODE + 1)
    write_uff58_time(tmp_path / "one.uff", recs, FS)
    ok("import", "uff", tmp_path / "one.uff", "-o", tmp_path / "m1.h5")
    m1, m2 = read_hammer(tmp_path / "m1.h5"), read_hammer(tmp_path / "m2.h5")
    assert_allclose(m2.pressure_pa, 2 * m1.pressure_pa)  # the second mic's records


@pytest.mark.parametrize("binary", [1, 0])
@pytest.mark.parametrize("fraction", [0.3, 0.55, 0.9, 0.999])
def test_a_truncated_uff_file_is_refused(tmp_path, fraction, binary):
    p = write_uff58_time(tmp_path / "h.uff", records(3), FS, binary=binary)
    t = truncate(p, tmp_path / "cut.uff", fraction)
    refused(t, "import", "uff", t, "-o", tmp_path / "o.h5", expect="cut off")


def test_files_that_are_not_uff_are_refused(tmp_path):
    for kind, p in bad_files(tmp_path, ".uff").items():
        want = "is empty" if kind == "empty" else "not a UFF file"
        refused(p, "import", "uff", p, "-o", tmp_path / "o.h5", expect=want)
        refused(p, "import", "uff-frf", p, "-o", tmp_path / "o.h5", expect=want)


@pytest.fixture(scope="module")
def frf():
    fs, n = 2048.0, 256
    t = np.arange(n) / fs
    h = np.stack([np.exp(-t / 0.01) * np.sin(2 * np.pi * (100 + 50 * a) * t) for a in range(3)])
    return np.fft.rfft(h, axis=1) / fs, np.fft.rfftfreq(n, 1 / fs)


def test_uff_frf_units_are_checked_and_converted(tmp_path, frf):
    H, f = frf
    phis = PHIS[:3]
    write_uff58_frf(tmp_path / "pa.uff", phis, H, f)
    ok("import", "uff-frf", tmp_path / "pa.uff", "-o", tmp_path / "pa.h5")
    # the same FRFs in kPa/N: the bank is the same, in Pa/(N s)
    write_uff58_frf(tmp_path / "kpa.uff", phis, H / 1e3, f, unit="kPa")
    ok("import", "uff-frf", tmp_path / "kpa.uff", "-o", tmp_path / "kpa.h5")
    a, b = read_bank(tmp_path / "pa.h5"), read_bank(tmp_path / "kpa.h5")
    assert_allclose(b.ir, a.ir, rtol=1e-5, atol=1e-9 * np.abs(a.ir).max())
    # an accelerance (acceleration per force) makes no Pa/N bank
    acc = write_uff58_frf(tmp_path / "acc.uff", phis, H, f, numerator=12, unit="m/s^2")
    refused(acc, "import", "uff-frf", acc, "-o", tmp_path / "o.h5", expect="accelerance")
    # a unit the reader does not know is refused, not taken as Pa/N
    g = write_uff58_frf(tmp_path / "g.uff", phis, H, f, unit="psi")
    refused(g, "import", "uff-frf", g, "-o", tmp_path / "o.h5", expect="psi")


def test_uff_frfs_of_two_microphones_are_not_averaged(tmp_path, frf):
    H, f = frf
    p = write_uff58_frf(tmp_path / "two.uff", PHIS[:3], H, f, mic_nodes=(MIC_NODE, MIC_NODE + 1))
    refused(p, "import", "uff-frf", p, "-o", tmp_path / "o.h5", expect="--response-node")
    ok("import", "uff-frf", p, "-o", tmp_path / "m1.h5", "--response-node", MIC_NODE)
    ok("import", "uff-frf", p, "-o", tmp_path / "m2.h5", "--response-node", MIC_NODE + 1)
    m1, m2 = read_bank(tmp_path / "m1.h5"), read_bank(tmp_path / "m2.h5")
    assert_allclose(m2.ir, 2 * m1.ir, atol=1e-12)


# ------------------------------------------------------------------------ LAMMPS dumps
def test_lammps_time_yes_header_order(tmp_path):
    p = write_lammps_dump(tmp_path / "t.dump", time_yes=True, units=True)
    assert p.read_text().startswith("ITEM: UNITS\nsi\nITEM: TIME\n")
    fr = read_dump(p)
    assert_allclose(fr.time_s, np.arange(6) * 100 * 1e-5)
    assert fr.timestep.tolist() == [0, 100, 200, 300, 400, 500]
    # no --dt-s needed: the shell pushes atom 1 up with 2 N at the bottom
    sim = convert_dump(fr, MillGeometry(speed_rpm=0.0, diameter_m=2.0), n_bins=4)
    assert_allclose(sim.load[:, 0], 2.0)
    assert_allclose(sim.load[:, 1:], 0.0)
    assert sim.attrs["sample_rate_hz"] == pytest.approx(1000.0)


def test_lammps_nan_in_a_used_column_is_refused(tmp_path):
    p = write_lammps_dump(tmp_path / "nan.dump")
    lines = p.read_text().splitlines()
    last = lines[-1].split()
    last[4] = "nan"  # x of atom 3 in the last frame
    p.write_text("\n".join(lines[:-1] + [" ".join(last)]) + "\n")
    refused(p, "import", "lammps", p, "-o", tmp_path / "o.h5", *LAMMPS,
            expect="column x holds NaN.*timestep 500")  # fmt: skip


def test_lammps_units_other_than_si_are_refused(tmp_path):
    p = write_lammps_dump(tmp_path / "lj.dump")
    p.write_text(p.read_text().replace("ITEM: UNITS\nsi\n", "ITEM: UNITS\nlj\n"))
    refused(p, "import", "lammps", p, "-o", tmp_path / "o.h5", *LAMMPS, expect="units si")


def test_two_wall_fixes_are_named_not_guessed(tmp_path):
    p = write_lammps_dump(tmp_path / "two.dump", walls=("ends", "shell"))
    msg = refused(p, "import", "lammps", p, "-o", tmp_path / "o.h5", *LAMMPS,
                  expect="--wall-fix")  # fmt: skip
    assert "ends (f_ends[1..8])" in msg and "shell (f_shell[1..8])" in msg
    ok("import", "lammps", p, "-o", tmp_path / "s.h5", *LAMMPS, "--wall-fix", "shell")
    import h5py

    with h5py.File(tmp_path / "s.h5") as f:
        assert_allclose(f["shell/load"][:, 0], 2.0)
        assert f.attrs["wall_fix"] == "shell"
    # the end walls' fix pushes along the axis: not a shell
    refused(p, "import", "lammps", p, "-o", tmp_path / "e.h5", *LAMMPS, "--wall-fix", "ends",
            expect="along the mill's axis")  # fmt: skip


def test_a_per_atom_3_vector_is_not_a_wall_force(tmp_path):
    p = write_lammps_dump(tmp_path / "v.dump", walls=(), extra_vector="avgv")
    refused(p, "import", "lammps", p, "-o", tmp_path / "o.h5", *LAMMPS,
            expect=r"f_avgv\[1\.\.3\].*--wall-fix")  # fmt: skip
    # beside a wall fix, it is no candidate
    q = write_lammps_dump(tmp_path / "w.dump", walls=("shell",), extra_vector="avgv")
    sim = convert_dump(read_dump(q), MillGeometry(speed_rpm=0.0, diameter_m=2.0), n_bins=4)
    assert sim.attrs["wall_fix"] == "shell"
    assert_allclose(sim.load[:, 0], 2.0)


def test_liggghts_files_per_timestep_sorted_by_timestep(tmp_path):
    files = write_liggghts_dumps(tmp_path)
    shell_order = sorted(str(f) for f in files)  # dump0, dump1000, dump10000, dump11000, ...
    assert shell_order != [str(f) for f in files]
    out = tmp_path / "s.h5"
    args = ["import", "lammps", *shell_order, "-o", out, *LAMMPS, "--wall-fix", "shell"]
    # no ITEM: TIME in a LIGGGHTS dump: --dt-s is needed, and the message says so
    refused(files[0], *args, expect="--dt-s.*|LIGGGHTS.*--dt-s")
    ok(*args, "--dt-s", 1e-5)
    import h5py

    with h5py.File(out) as f:
        assert_allclose(f["snapshots/t_s"][...], np.arange(12) * 1000 * 1e-5)
        assert_allclose(f["shell/load"][:, 0], 2.0)
    # a quoted glob is expanded and sorted the same way
    ok("import", "lammps", tmp_path / "dump*.liggghts", "-o", out, "--force", *LAMMPS,
       "--wall-fix", "shell", "--dt-s", 1e-5)  # fmt: skip


def test_liggghts_one_wall_fix_for_all_meshes_is_refused(tmp_path):
    files = write_liggghts_dumps(tmp_path, one_fix_for_all=True, n_frames=3)
    refused(files[0], "import", "lammps", *files, "-o", tmp_path / "o.h5", *LAMMPS,
            "--dt-s", 1e-5, expect="one fix wall/gran per mesh")  # fmt: skip


def test_damaged_dumps_are_one_line_errors(tmp_path):
    good = write_lammps_dump(tmp_path / "g.dump")
    gz = write_gz(good, tmp_path / "g.dump.gz")
    cut = truncate(gz, tmp_path / "cut.dump.gz", 0.5)
    refused(cut, "import", "lammps", cut, "-o", tmp_path / "o.h5", *LAMMPS, expect="cut off")
    notgz = tmp_path / "plain.dump.gz"
    notgz.write_bytes(good.read_bytes())
    refused(notgz, "import", "lammps", notgz, "-o", tmp_path / "o.h5", *LAMMPS,
            expect="not gzip")  # fmt: skip
    binary = tmp_path / "b.dump"
    binary.write_bytes(b"ITEM: TIMESTEP\n" + bytes(range(128, 256)) * 20)
    refused(binary, "import", "lammps", binary, "-o", tmp_path / "o.h5", *LAMMPS,
            expect="binary")  # fmt: skip
    for _kind, p in bad_files(tmp_path, ".dump").items():
        refused(p, "import", "lammps", p, "-o", tmp_path / "o.h5", *LAMMPS, expect="dump")
    half = tmp_path / "half.dump"
    text = good.read_text()
    half.write_text(text[: text.rindex("ITEM: NUMBER OF ATOMS")])
    refused(half, "import", "lammps", half, "-o", tmp_path / "o.h5", *LAMMPS,
            expect="truncated")  # fmt: skip


def test_lammps_writes_time_yes_and_the_reader_takes_it(tmp_path):
    """A dump written by LAMMPS itself with ``dump_modify units yes time yes``."""
    pytest.importorskip("lammps")
    from millacoustic.engines.lammps.runner import open_lammps

    try:
        lmp = open_lammps(("-log", "none", "-screen", "none"))
    except OSError as exc:  # the package without its MPI library
        pytest.skip(f"lammps cannot start: {exc}")
    data = Path(__file__).parent / "data" / "lammps" / "in.drum"
    text = data.read_text().replace("drum.dump", str(tmp_path / "d.dump"))
    text = text.replace("run             50000", "run             2000")
    text = text.replace("run             10000", "run             1000")
    text = text.replace("format float %.6g", "format float %.6g units yes time yes")
    for line in text.replace("&\n", " ").splitlines():
        if line.strip() and not line.startswith("#"):
            lmp.command(line)
    lmp.close()
    head = (tmp_path / "d.dump").read_text().splitlines()[:6]
    assert head[0] == "ITEM: UNITS" and head[2] == "ITEM: TIME" and head[4] == "ITEM: TIMESTEP"
    fr = read_dump(tmp_path / "d.dump")
    assert fr.time_s is not None
    assert_allclose(fr.time_s, fr.timestep * 1e-5, rtol=1e-9)
    sim = convert_dump(fr, MillGeometry(speed_rpm=30, diameter_m=0.2, axis="-z"))
    assert sim.load.shape == (11, 72) and sim.attrs["wall_fix"] == "shell"


# ------------------------------------------------------------------------------- TDMS
def test_tdms_long_unit_names_and_volts(tmp_path):
    recs = records(2)
    write_tdms_hammer(tmp_path / "si.tdms", recs, FS)
    write_tdms_hammer(tmp_path / "long.tdms", recs, FS, units=("Newtons", "Pascals"))
    write_tdms_hammer(tmp_path / "v.tdms", recs, FS, units=("V", "mV"), scale=(2e-3, 50.0))
    a = load_hammer(tmp_path / "si.tdms")
    b = load_hammer(tmp_path / "long.tdms")
    assert_allclose(b.force_n, a.force_n)
    assert_allclose(b.pressure_pa, a.pressure_pa)
    # 2 mV/N; 50 mV/Pa
    c = load_hammer(tmp_path / "v.tdms", force_mv_per_n=2.0, pressure_mv_per_pa=50.0)
    assert_allclose(c.force_n, a.force_n, rtol=1e-9, atol=1e-9)
    assert_allclose(c.pressure_pa, a.pressure_pa, rtol=1e-9, atol=1e-12)
    v = tmp_path / "v.tdms"
    refused(v, "import", "tdms-hammer", v, "-o", tmp_path / "o.h5", "--force-mv-per-n", 2,
            expect="--pressure-mv-per-pa")  # fmt: skip
    # a sensitivity for a channel in N is refused, not applied
    s = tmp_path / "si.tdms"
    refused(s, "import", "tdms-hammer", s, "-o", tmp_path / "o.h5", "--force-mv-per-n", 2,
            expect="leave it out")  # fmt: skip


def test_a_tdms_channel_without_unit_is_warned_about(tmp_path, caplog):
    recs = records(1)
    write_tdms_hammer(tmp_path / "nou.tdms", recs, FS, units=("N", ""))
    with caplog.at_level(logging.WARNING, logger="millac"):
        load_hammer(tmp_path / "nou.tdms")
    msgs = [r.getMessage() for r in caplog.records]
    assert any("'pos000/pressure' has no unit; taken as Pa" in m for m in msgs), msgs


def test_tdms_recording_in_volts_needs_its_sensitivity(tmp_path):
    rng = np.random.default_rng(4)
    x = rng.standard_normal(2000)
    p = write_tdms_recording(tmp_path / "r.tdms", {"a": x * 0.05, "b": x * 0.1}, 8000.0,
                             units={"a": "V", "b": "V"})  # fmt: skip
    rec = ["--mill-speed-rpm", 24, "--lifters", 12]
    refused(p, "import", "tdms-recording", p, "-o", tmp_path / "o.h5", *rec,
            expect="--mic-mv-per-pa")  # fmt: skip
    chans = load_recording_channels(p, mic_mv_per_pa=(50.0, 100.0))
    assert_allclose(chans[0].data, x, rtol=1e-12)
    assert_allclose(chans[1].data, x, rtol=1e-12)
    ok("import", "tdms-recording", p, "-o", tmp_path / "r.h5", *rec, "--mic-mv-per-pa", 50,
       "--mic-mv-per-pa", 100)  # fmt: skip


def test_nptdms_warnings_are_logged_once(tmp_path, caplog, capfd):
    p = write_tdms_hammer(tmp_path / "h.tdms", records(2), FS)
    t = truncate(p, tmp_path / "cut.tdms", 0.8)
    with caplog.at_level(logging.WARNING):
        with pytest.raises(Exception):  # noqa: B017 - the channels' lengths differ
            load_hammer(t)
    npt = [r.getMessage() for r in caplog.records if "npTDMS" in r.getMessage()]
    assert npt and all(str(t) in m for m in npt)
    assert len(npt) == len(set(npt))
    assert not any(r.name.startswith("nptdms") for r in caplog.records)
    assert "[nptdms" not in capfd.readouterr().err  # npTDMS's own console handler was quiet


NPTDMS_DATA = Path(__import__("nptdms").__file__).parent / "test" / "data"


@pytest.mark.skipif(not NPTDMS_DATA.is_dir(), reason="npTDMS installed without its test data")
def test_nptdms_own_sample_files(tmp_path, caplog):
    """npTDMS's own files: a digital input line (uint8 0/1, no unit) is not taken as
    pascals; a float channel without a unit is, with a warning; channels in 'Volts' need a
    sensitivity."""
    d = NPTDMS_DATA / "Digital_Input.tdms"
    if d.is_file():
        g = "07/09/2012 06:58:23 PM - Digital Input - All Data"
        refused(d, "import", "tdms-recording", d, "-o", tmp_path / "o.h5", "--channel",
                f"{g}/Dev1_port3_line7 - line 0", "--mill-speed-rpm", 24, "--lifters", 12,
                expect="digital line")  # fmt: skip
    b = NPTDMS_DATA / "big_endian.tdms"
    if b.is_file():
        with caplog.at_level(logging.WARNING, logger="millac"):
            load_recording_channels(b)
        assert any("has no unit; taken as Pa" in r.getMessage() for r in caplog.records)
    r = NPTDMS_DATA / "raw1.tdms"
    if r.is_file():
        refused(r, "import", "tdms-recording", r, "-o", tmp_path / "o.h5", "--mill-speed-rpm",
                24, "--lifters", 12, expect="'Volts'.*--mic-mv-per-pa")  # fmt: skip


def test_damaged_tdms_files_are_one_line_errors(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    txt = tmp_path / "text.tdms"
    with TdmsWriter(txt) as w:
        w.write_segment([ChannelObject("g", "s", np.array(["a", "b"]),
                                       properties={"wf_increment": 0.1})])  # fmt: skip
    refused(txt, "import", "tdms-recording", txt, "-o", tmp_path / "o.h5", "--mill-speed-rpm",
            24, "--lifters", 12, expect="not real samples")  # fmt: skip
    txt.unlink()
    for kind, p in bad_files(tmp_path, ".tdms").items():
        want = "is empty" if kind == "empty" else "not a TDMS file|holds no channel"
        refused(p, "import", "tdms-hammer", p, "-o", tmp_path / "o.h5", expect=want)


# -------------------------------------------------------------------------------- MAT
def test_mat_hammer_honours_sensitivities(tmp_path):
    recs = records(2)
    doc = {"force": np.stack([r[1] for r in recs]), "pressure": np.stack([r[2] for r in recs]),
           "phi_deg": np.array(PHIS[:2]), "fs": FS}  # fmt: skip
    scipy.io.savemat(tmp_path / "n.mat", doc)
    scipy.io.savemat(tmp_path / "v.mat", doc | {"force": doc["force"] * 2.25e-3})
    ok("import", "mat-hammer", tmp_path / "n.mat", "-o", tmp_path / "n.h5")
    ok("import", "mat-hammer", tmp_path / "v.mat", "-o", tmp_path / "v.h5",
       "--force-mv-per-n", 2.25, "--pressure-mv-per-pa", 1000)  # fmt: skip
    a, b = read_hammer(tmp_path / "n.h5"), read_hammer(tmp_path / "v.h5")
    assert_allclose(b.force_n, a.force_n, rtol=1e-5)
    assert_allclose(b.pressure_pa, a.pressure_pa, rtol=1e-5)


def test_a_struct_array_mat_is_read(tmp_path):
    recs = records(3)
    write_mat_struct_array(tmp_path / "s.mat", recs, FS)
    scipy.io.savemat(
        tmp_path / "plain.mat",
        {"force": np.stack([r[1] for r in recs]), "pressure": np.stack([r[2] for r in recs]),
         "phi_deg": np.array(PHIS[:3]), "fs": FS},
    )  # fmt: skip
    a, b = load_hammer(tmp_path / "plain.mat"), load_hammer(tmp_path / "s.mat")
    assert b.phi_deg.tolist() == a.phi_deg.tolist() == [p for p in PHIS[:3] for _ in range(3)]
    assert_allclose(b.force_n, a.force_n)
    assert_allclose(b.pressure_pa, a.pressure_pa)
    ok("import", "mat-hammer", tmp_path / "s.mat", "-o", tmp_path / "s.h5",
       "--force-channel", "test.force", "--pressure-channel", "test.pressure")  # fmt: skip
    # a recording saved as a struct: rec.mic1, rec.mic2, rec.fs
    x = np.random.default_rng(5).standard_normal(1000)
    scipy.io.savemat(tmp_path / "rec.mat", {"rec": {"mic1": x, "mic2": 2 * x, "fs": 2000.0}})
    chans = load_recording_channels(tmp_path / "rec.mat")
    assert [c.name for c in chans] == ["rec.mic1", "rec.mic2"]
    assert chans[0].sample_rate_hz == 2000.0
    assert_allclose(chans[1].data, 2 * x)


def test_damaged_or_odd_mat_files_are_one_line_errors(tmp_path):
    for kind, p in bad_files(tmp_path, ".mat").items():
        want = "is empty" if kind == "empty" else "not a MATLAB .mat file"
        refused(p, "import", "mat-hammer", p, "-o", tmp_path / "o.h5", expect=want)
        refused(p, "import", "mat-recording", p, "-o", tmp_path / "o.h5", "--mill-speed-rpm",
                24, "--lifters", 12, expect=want)  # fmt: skip
    m = tmp_path / "m.mat"
    scipy.io.savemat(m, {"force": np.ones((2, 4000)), "pressure": np.ones((2, 4000)),
                         "phi_deg": [0.0, 90.0], "fs": FS})  # fmt: skip
    for fraction in (0.1, 0.5, 0.95):
        t = truncate(m, tmp_path / "cut.mat", fraction)
        refused(t, "import", "mat-hammer", t, "-o", tmp_path / "o.h5", expect="cut off")
    c = tmp_path / "complex.mat"
    scipy.io.savemat(c, {"mic": np.ones(100) * (1 + 1j), "fs": 1000.0})
    refused(c, "import", "mat-recording", c, "-o", tmp_path / "o.h5", "--mill-speed-rpm", 24,
            "--lifters", 12, expect="complex")  # fmt: skip
    n = tmp_path / "norate.mat"
    scipy.io.savemat(n, {"force": np.ones(10), "pressure": np.ones(10), "phi_deg": 0.0})
    msg = refused(n, "import", "mat-hammer", n, "-o", tmp_path / "o.h5", expect="sample rate")
    assert "--rate-var" not in msg and "--sample-rate-hz" in msg


# ---------------------------------------------------------------------------- options
def _import_options() -> set[str]:
    cmd = main.commands["import"]
    return {o for p in cmd.params for o in getattr(p, "opts", ()) if o.startswith("--")}


def test_reader_messages_name_only_options_that_exist():
    """Every --option a reader's message names is an option of `millac import` (or of the
    stage that reads the file directly)."""
    import millacoustic.formats as pkg

    known = _import_options() | {"--help"}
    for cmd in main.commands.values():
        known |= {o for p in cmd.params for o in getattr(p, "opts", ()) if o.startswith("--")}
    named = set()
    for src in Path(pkg.__file__).parent.glob("*.py"):
        named |= set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]+", src.read_text()))
    assert "--phi" in named and "--wall-fix" in named  # the scan finds them
    assert named - known == set()


def test_an_option_for_another_kind_is_refused():
    r = cli("import", "uff", "x.uff", "-o", "o.h5", "--mic-mv-per-pa", 5)
    assert r.exit_code == 2 and "does not take --mic-mv-per-pa" in r.output
    r = cli("import", "tdms-hammer", "x.tdms", "-o", "o.h5", "--wall-fix", "shell")
    assert r.exit_code == 2 and "does not take --wall-fix" in r.output


KIND_SUFFIX = {
    "lammps": ".dump",
    "uff": ".uff",
    "uff-frf": ".unv",
    "tdms-hammer": ".tdms",
    "tdms-recording": ".tdms",
    "mat-hammer": ".mat",
    "mat-recording": ".mat",
}


@pytest.mark.parametrize("kind", sorted(KIND_SUFFIX))
def test_no_internal_error_on_a_bad_file_of_any_kind(tmp_path, kind):
    """Empty, text and random-byte files (and the same gzip-ed or cut off, for dumps):
    exit 1 or 2 with the file's name, for every reader."""
    extra = {"lammps": LAMMPS, "tdms-recording": ["--mill-speed-rpm", 24, "--lifters", 12],
             "mat-recording": ["--mill-speed-rpm", 24, "--lifters", 12]}.get(kind, [])  # fmt: skip
    files = list(bad_files(tmp_path, KIND_SUFFIX[kind]).values())
    if kind == "lammps":
        files += [write_gz(f, tmp_path / (f.name + ".gz")) for f in files]
    for p in files:
        refused(p, "import", kind, p, "-o", tmp_path / "o.h5", *extra, expect=".")
