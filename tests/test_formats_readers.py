"""Readers of other tools' files, each on a file written by the format's own library.

LAMMPS: tests/data/lammps/drum.dump.gz, written by LAMMPS itself (tests/data/lammps/in.drum);
UFF58 by pyuff, TDMS by npTDMS, .mat by scipy.io.savemat.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io
from click.testing import CliRunner
from formats_gen import dump_frame, write_uff58_frf, write_uff58_time
from numpy.testing import assert_allclose

from millacoustic.cli import main
from millacoustic.formats.hits import HitSettings, split_hits
from millacoustic.formats.lammps import MillGeometry, convert_dump, read_dump
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.schema import read_bank, read_hammer, read_sim_events, read_sim_meta
from millacoustic.tf.stage import fit_bank, fit_tf, load_hammer

DATA = Path(__file__).parent / "data" / "lammps"
DUMP = DATA / "drum.dump.gz"
FS = 25600.0
PHIS = [0.0, 60.0, 120.0, 180.0]


def run(*args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


# ----------------------------------------------------------------------------- LAMMPS
def naive_shell_load(path, n_bins, rpm, dt):
    """Frame by frame, atom by atom: the radial load per mill-frame bin (axis -z)."""
    rows = []
    with gzip.open(path, "rt") as fh:
        lines = fh.read().splitlines()
    i = 0
    while i < len(lines):
        assert lines[i] == "ITEM: TIMESTEP"
        step = int(lines[i + 1])
        n = int(lines[i + 3])
        cols = lines[i + 8].split()[2:]
        load = np.zeros(n_bins)
        for line in lines[i + 9 : i + 9 + n]:
            v = dict(zip(cols, map(float, line.split()), strict=True))
            if v["f_shell[1]"] == 0:
                continue
            # lab frame of the reader with axis -z, up y: x' = -x, y' = y
            cx, cy = -v["f_shell[5]"], v["f_shell[6]"]
            fx, fy = v["f_shell[2]"], v["f_shell[3]"]  # wall on atom, dump frame
            radial = -((-fx) * cx + fy * cy) / np.hypot(cx, cy)
            lab = np.degrees(np.arctan2(cx, -cy))
            theta = (lab - 6 * rpm * step * dt) % 360
            load[int(theta // (360 / n_bins))] += radial
        rows.append(load)
        i += 9 + n
    return np.array(rows)


def test_lammps_dump_written_by_lammps_becomes_a_sim_file(tmp_path):
    out = tmp_path / "sim.h5"
    r = run(
        "import", "lammps", DUMP, "-o", out, "--mill-speed-rpm", 30, "--mill-diameter-m", 0.2,
        "--axis", "-z", "--dt-s", 1e-5, "--shell-bins", 36,
    )  # fmt: skip
    assert "frames: 101" in r.output
    meta = read_sim_meta(out)
    assert meta.sample_rate_hz == pytest.approx(1000.0)
    assert meta.mill_speed_rpm == 30 and meta.n_samples == 101
    with h5py.File(out) as f:
        load = f["shell/load"][...]
        assert f["snapshots/position_m"].shape == (101, 12, 3)
        assert_allclose(f["balls/radius_m"][...], 0.01)
        power = f["mill/power_w"][...]
    assert_allclose(load, naive_shell_load(DUMP, 36, 30.0, 1e-5), rtol=1e-5, atol=1e-6)
    # the balls rest on the shell: its radial load is about their weight (12 x 0.1027 N)
    assert 1.0 < load.sum(axis=1).mean() < 1.8
    # the charge lifted by a drum turning about -z resists it: positive power
    assert power.mean() > 0
    ev = read_sim_events(out)
    assert ev.fields["t_s"].size > 0 and np.all(ev.fields["kind"] == 1)


def test_liggghts_store_force_dump_with_time(tmp_path):
    # store_force's f_force_w[1..3] only (no contact point), with ITEM: UNITS and ITEM: TIME
    # before ITEM: TIMESTEP, the order in which LAMMPS writes them (dump_modify units yes
    # time yes)
    cols = "id type x y z radius f_force_w[1] f_force_w[2] f_force_w[3]".split()
    # atom 2 listed first: rows are sorted by id
    rows = np.array(
        [[2, 1, 0.0, 0.5, 0.5, 0.01, 0, 0, 0], [1, 1, 0.0, -0.99, 0.5, 0.01, 0, 2.0, 0]]
    )
    frames = [dump_frame(1000 * k, cols, rows, time_s=1e-3 * k, units="si") for k in range(4)]
    p = tmp_path / "w.dump"
    p.write_text("".join(frames))
    fr = read_dump(p)
    assert_allclose(fr.time_s, [0, 1e-3, 2e-3, 3e-3])
    assert fr.ids.tolist() == [1, 2]
    sim = convert_dump(fr, MillGeometry(speed_rpm=0.0, diameter_m=2.0), n_bins=4)
    # the wall pushes atom 1 up with 2 N: the shell takes 2 N outward at the bottom bin
    assert_allclose(sim.load[:, 0], 2.0)
    assert_allclose(sim.load[:, 1:], 0.0)


def test_a_bad_dump_is_a_one_line_error(tmp_path):
    p = tmp_path / "x.dump"
    p.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS\n0 1\n0 1\n0 1\n"
                 "ITEM: ATOMS id x y z\n1 0 0 0\n")  # fmt: skip
    r = CliRunner().invoke(main, ["import", "lammps", str(p), "-o", str(tmp_path / "s.h5"),
                                  "--mill-speed-rpm", "20", "--mill-diameter-m", "1"])  # fmt: skip
    assert r.exit_code != 0 and "truncated dump" in r.output


def test_lammps_generated_by_lammps_if_installed(tmp_path):
    pytest.importorskip("lammps")
    from millacoustic.engines.lammps.runner import open_lammps

    try:  # with the MPI library of the mpich wheel loaded first, as the engine does
        lmp = open_lammps(("-log", "none", "-screen", "none"))
    except OSError as exc:  # the package without its MPI library
        pytest.skip(f"lammps cannot start: {exc}")
    text = (DATA / "in.drum").read_text().replace("drum.dump", str(tmp_path / "d.dump"))
    text = text.replace("run             50000", "run             5000")
    for line in text.replace("&\n", " ").splitlines():
        if line.strip() and not line.startswith("#"):
            lmp.command(line)
    lmp.close()
    fr = read_dump(tmp_path / "d.dump")
    sim = convert_dump(fr, MillGeometry(speed_rpm=30, diameter_m=0.2, axis="-z"), dt_s=1e-5)
    assert sim.load.shape == (101, 72)


# ----------------------------------------------------------------------- hammer tests
@pytest.fixture(scope="module")
def hammer():
    return simulate_hammer_test(
        ShellModel(), PHIS, 3, snr_db=40.0, duration_s=0.25, rng=np.random.default_rng(3)
    )


def continuous(h):
    """The 3 hits of each angle one after another: one long record per position."""
    out = []
    for a in range(len(PHIS)):
        rows = slice(3 * a, 3 * a + 3)
        out.append((PHIS[a], h.force_n[rows].ravel(), h.pressure_pa[rows].ravel()))
    return out


def test_hits_are_found_in_a_continuous_record(hammer):
    phi, f, p = continuous(hammer)[1]
    F, P = split_hits(f, p, FS, HitSettings())
    assert F.shape[0] == 3
    n = hammer.force_n.shape[1]
    # each window holds its hit's pulse after the pre-trigger
    for k in range(3):
        i = int(np.argmax(F[k]))
        assert 0.015 * FS < i < 0.03 * FS
        assert_allclose(F[k].max(), hammer.force_n[3 + k].max(), rtol=1e-4)  # less its baseline
    assert F.shape[1] < n


def test_double_hit_stays_in_its_window_and_is_gated():
    h = simulate_hammer_test(
        ShellModel(), [30.0], 4, double_hit=[2], snr_db=40.0, duration_s=0.25,
        rng=np.random.default_rng(5),
    )  # fmt: skip
    F, P = split_hits(h.force_n.ravel(), h.pressure_pa.ravel(), FS)
    assert F.shape[0] == 4
    from millacoustic.tf.gating import gate_hits

    g = gate_hits(F, P, FS)
    assert g.used.tolist() == [True, True, False, True]
    assert g.reasons[2].startswith("double hit")


def assert_bank_as_good(h, reference):
    """The bank of ``h`` is as close to the true response as that of the original hits
    (both are band-limited: about 30 % from the full response)."""
    ref = fit_bank(reference, ir_length_s=0.05)
    new = fit_bank(h, ir_length_s=0.05)
    true = ShellModel().impulse_response(ref.phi_deg, FS, ref.ir.shape[1])
    assert_allclose(new.phi_deg, ref.phi_deg)

    def err(b):
        return np.linalg.norm(b.ir - true) / np.linalg.norm(true)

    assert err(new) < err(ref) + 0.02
    assert np.linalg.norm(new.ir - ref.ir) / np.linalg.norm(ref.ir) < 0.2


def test_uff58_time_records_written_by_pyuff(tmp_path, hammer):
    path = tmp_path / "hammer.uff"
    write_uff58_time(path, continuous(hammer), FS)
    run("import", "uff", path, "-o", tmp_path / "h.h5")
    h = read_hammer(tmp_path / "h.h5")
    assert h.phi_deg.tolist() == [p for p in PHIS for _ in range(3)]
    assert h.sample_rate_hz == FS
    assert_bank_as_good(h, hammer)
    # fit-tf takes the .uff directly (picked by its suffix)
    fit_tf(path, tmp_path / "bank.h5")
    assert read_bank(tmp_path / "bank.h5").phi_deg.size >= len(PHIS)


def test_uff58_frfs_become_a_bank(tmp_path):
    model = ShellModel()
    fs, n = 8192.0, 4096
    h_true = model.impulse_response(np.array(PHIS), fs, n)
    H = np.fft.rfft(h_true, axis=1) / fs  # Pa/N, the continuous-time FRF
    f = np.fft.rfftfreq(n, 1 / fs)
    write_uff58_frf(tmp_path / "frf.uff", PHIS, H, f)  # from df, as an analyser gives it
    run(
        "import", "uff-frf", tmp_path / "frf.uff", "-o", tmp_path / "bank.h5", "--band-hz", 20, 3000
    )
    b = read_bank(tmp_path / "bank.h5")
    assert_allclose(b.band_hz, [20, 3000])
    assert b.sample_rate_hz == fs and b.ir.shape == (4, n)
    # the same band-limiting applied to the true response
    from millacoustic.formats.uff import frf_to_ir

    ref, _ = frf_to_ir(f[1:], H[:, 1:], (20, 3000))
    assert_allclose(b.ir, ref, atol=1e-9 * np.abs(ref).max())
    band = (f > 200) & (f < 2800)  # inside the tapers (5 % of the band at each edge)
    G = np.fft.rfft(b.ir, axis=1) / fs
    assert_allclose(G[:, band], H[:, band], rtol=1e-6, atol=1e-9 * np.abs(H).max())


def test_tdms_hammer_and_recording_written_by_nptdms(tmp_path, hammer):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    s_f = 2.25  # mV/N: the force channel in volts
    with TdmsWriter(tmp_path / "h.tdms") as w:
        for phi, f, p in continuous(hammer):
            g = f"pos{int(phi):03d}"
            w.write_segment(
                [
                    GroupObject(g, properties={"phi_deg": phi}),
                    ChannelObject(
                        g,
                        "Hammer",
                        f * s_f / 1e3,
                        properties={"wf_increment": 1 / FS, "unit_string": "V"},
                    ),
                    ChannelObject(
                        g, "Mic", p, properties={"wf_increment": 1 / FS, "unit_string": "Pa"}
                    ),
                ]  # fmt: skip
            )
    run(
        "import", "tdms-hammer", tmp_path / "h.tdms", "-o", tmp_path / "h.h5",
        "--force-channel", "Hammer", "--pressure-channel", "Mic", "--force-mv-per-n", s_f,
    )  # fmt: skip
    h = read_hammer(tmp_path / "h.h5")
    assert h.phi_deg.size == 12
    assert_bank_as_good(h, hammer)
    r = CliRunner().invoke(
        main, ["import", "tdms-hammer", str(tmp_path / "h.tdms"), "-o", str(tmp_path / "x.h5")]
    )
    assert r.exit_code != 0 and "Hammer" in r.output  # names the channels the file has
    # a mill recording: two microphones, one chosen by name
    rng = np.random.default_rng(1)
    mic = rng.normal(size=4096)
    with TdmsWriter(tmp_path / "rec.tdms") as w:
        w.write_segment(
            [
                ChannelObject("mill", "mic_a", mic, properties={"wf_increment": 1 / 8000}),
                ChannelObject("mill", "mic_b", 2 * mic, properties={"wf_increment": 1 / 8000}),
            ]
        )
    run(
        "import", "tdms-recording", tmp_path / "rec.tdms", "-o", tmp_path / "rec.h5",
        "--channel", "mic_b", "--mill-speed-rpm", 24, "--lifters", 12,
    )  # fmt: skip
    from millacoustic.schema import read_signal

    s = read_signal(tmp_path / "rec.h5")
    assert s.sample_rate_hz == pytest.approx(8000) and s.lifter_count == 12
    assert_allclose(s.pressure_pa[0], 2 * mic, rtol=1e-6)


def test_mat_hammer_and_recording_written_by_scipy(tmp_path, hammer):
    recs = continuous(hammer)
    scipy.io.savemat(
        tmp_path / "h.mat",
        {
            "test": {
                "F": np.stack([r[1] for r in recs]).T,  # (n_samples, n_positions)
                "P": np.stack([r[2] for r in recs]).T,
            },
            "phi_deg": np.array(PHIS),
            "fs": FS,
        },
    )
    run(
        "import", "mat-hammer", tmp_path / "h.mat", "-o", tmp_path / "h.h5",
        "--force-channel", "test.F", "--pressure-channel", "test.P",
    )  # fmt: skip
    h = read_hammer(tmp_path / "h.h5")
    assert h.phi_deg.size == 12
    assert_bank_as_good(h, hammer)
    # fit-tf's suffix dispatch: default names force / pressure
    scipy.io.savemat(
        tmp_path / "d.mat",
        {"force": recs[0][1], "pressure": recs[0][2], "phi_deg": 0.0, "sample_rate_hz": FS},
    )
    assert load_hammer(tmp_path / "d.mat").phi_deg.tolist() == [0.0, 0.0, 0.0]


def test_compare_reads_mat_and_tdms_recordings(tmp_path):
    from millacoustic.analysis.stage import load_record

    fs = 4000.0
    t = np.arange(int(20 * fs)) / fs
    x = np.sin(2 * np.pi * 100 * t) * (1 + 0.5 * np.sin(2 * np.pi * 0.4 * t))
    scipy.io.savemat(tmp_path / "r.mat", {"mic1": x, "mic2": 2 * x, "fs": fs})
    rec = load_record(tmp_path / "r.mat", mic=1, mill_speed_rpm=24, lifter_count=12)
    assert rec.sample_rate_hz == fs and rec.kind == "mat"
    assert_allclose(rec.pressure_pa, 2 * x)


def test_dump_events_against_a_loop():
    """The vectorised events equal a frame-by-frame loop over each atom's contacts."""
    from millacoustic.formats.dump_events import contact_events as _events

    rng = np.random.default_rng(2)
    n_f, n_a = 40, 5
    touching = rng.random((n_f, n_a)) < 0.6
    radial = np.where(touching, rng.uniform(-0.1, 3, (n_f, n_a)), 0.0)
    theta = rng.uniform(0, 360, (n_f, n_a))
    vel = rng.normal(size=(n_f, n_a, 3))
    rhat = rng.normal(size=(n_f, n_a, 2))
    t = 0.5 + 1e-3 * np.arange(n_f)
    ev, ball = _events(t, touching, radial, theta, vel, rhat)
    rows = []
    for j in range(n_a):
        k = 0
        while k < n_f:
            if not touching[k, j]:
                k += 1
                continue
            a = k
            while k < n_f and touching[k, j]:
                k += 1
            f = np.maximum(radial[a:k, j], 0)
            pk = a + int(np.argmax(f))
            v = max(0.0, float(vel[a, j, :2] @ rhat[a, j]))
            rows.append((t[pk], theta[pk, j], f.sum() * 1e-3, f.max(), (k - a) * 1e-3, v, j))
    rows.sort(key=lambda r: r[0])
    want = np.array(rows)
    got = np.column_stack(
        [ev[c] for c in ("t_s", "theta_deg", "impulse_n_s", "peak_force_n", "duration_s",
                         "normal_speed_m_s")] + [ball]
    )  # fmt: skip
    assert got.shape == want.shape

    def by_time_and_ball(a):
        return a[np.lexsort((a[:, 6], a[:, 0]))]

    assert_allclose(by_time_and_ball(got), by_time_and_ball(want))


def test_an_imported_dump_goes_through_synth(tmp_path):
    """What the LAMMPS reader writes, synth accepts: the load field and the events."""
    from millacoustic import schema

    sim = tmp_path / "sim.h5"
    run("import", "lammps", DUMP, "-o", sim, "--mill-speed-rpm", 30, "--mill-diameter-m", 0.2,
        "--axis", "-z", "--dt-s", 1e-5)  # fmt: skip
    phi = np.arange(0.0, 360.0, 30.0)
    ir = np.zeros((phi.size, 128))
    ir[:, 1] = 8000.0
    schema.write_bank(tmp_path / "bank.h5", ir, phi, [5.0, 2000.0], 8000.0,
                      quality={k: np.zeros(phi.size) for k in schema.QUALITY_FIELDS})  # fmt: skip
    for pulse in ("load", "impulse"):
        out = tmp_path / f"s_{pulse}.h5"
        run("synth", sim, tmp_path / "bank.h5", "-o", out, "--mic-theta-deg", 0, "--pulse", pulse)
        s = schema.read_signal(out)
        assert s.sample_rate_hz == 8000.0 and s.mill_speed_rpm == 30
        assert np.all(np.isfinite(s.pressure_pa)) and np.abs(s.pressure_pa).max() > 0
