"""fit-tf as a stage: bank.h5, the command line, manifests, interpolation and gating."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import scipy.io.wavfile
import yaml
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from naive_tf import interpolate, time_domain_ls
from numpy.testing import assert_allclose

from millacoustic.cli import main
from millacoustic.errors import ConfigError, SchemaError
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test, write_example_hammer
from millacoustic.schema import read_bank, read_hammer, sha256_file, write_hammer
from millacoustic.tf.deconv import solve
from millacoustic.tf.gating import gate_hits
from millacoustic.tf.manifest import read_manifest
from millacoustic.tf.stage import fit_bank, fit_tf, interpolate_bank

FS = 25600.0
MODEL = ShellModel()


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    return write_example_hammer(tmp_path_factory.mktemp("data") / "hammer.h5")


def test_cli_fits_the_example_and_reports_the_gating(example, tmp_path):
    out = tmp_path / "bank.h5"
    png = tmp_path / "bank.png"
    r = CliRunner().invoke(main, ["fit-tf", str(example), "-o", str(out), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    assert "1 clipped force, 1 double hit" in r.output
    assert "band_hz" in r.output and "mean validation error" in r.output
    assert png.stat().st_size > 10_000
    bank = read_bank(out)
    assert_allclose(bank.phi_deg, np.arange(0, 360, 15.0))  # the paper's grid
    assert bank.model is not None  # the modal model of the whole test
    assert "symmetry" in r.output and "agree" in r.output  # the mirrored pairs, tested
    assert "leave-one-angle-out" in r.output
    assert bank.sample_rate_hz == FS and np.all(np.isfinite(bank.ir))
    with h5py.File(out) as f:
        assert f.attrs["stage"] == "fit-tf"
        assert json.loads(f.attrs["inputs"]) == {"hammer.h5": sha256_file(example)}
        q = f["quality"]
        for k in (
            "n_hits_used",
            "n_hits_rejected",
            "snr_db",
            "validation_error",
            "coherence",
            "coherence_freq_hz",
            "acausal_energy_fraction",
            "mirror_asymmetry",
            "hit_reason",
            "hit_used",
        ):
            assert k in q, k
        reasons = [x.decode() for x in q["hit_reason"][:] if x]
        assert sorted(r.split(" (")[0] for r in reasons) == ["clipped force", "double hit"]
        assert f.attrs["fit_regularisation"] == "auto"
        assert q["coherence"].shape == (24, q["coherence_freq_hz"].shape[0])
        assert q["loo_angle_error"].shape == (24,)
        assert np.all(q["validation_error"][:] < 0.02)
    # refuses to overwrite; one-line error
    r2 = CliRunner().invoke(main, ["fit-tf", str(example), "-o", str(out)])
    assert r2.exit_code != 0 and "--force" in r2.output and r2.output.count("\n") <= 2
    r3 = CliRunner().invoke(
        main,
        [
            "fit-tf",
            str(example),
            "-o",
            str(out),
            "--force",
            "--regularisation",
            "fixed",
            "--ir-length-s",
            "0.1",
        ],
    )
    assert r3.exit_code == 0, r3.output
    assert read_bank(out).ir.shape == (24, 2560)


def test_cli_bad_file_is_a_one_line_error(tmp_path, rng):
    d = simulate_hammer_test(MODEL, [0.0, 90.0], 1, rng=rng)
    bad = tmp_path / "nan.h5"
    write_hammer(bad, d.force_n, d.pressure_pa, d.phi_deg, FS)
    with h5py.File(bad, "a") as f:  # the writer refuses NaN (tests/test_safety.py)
        f["hits/pressure_pa"][0, 5] = np.nan
    r = CliRunner().invoke(main, ["fit-tf", str(bad), "-o", str(tmp_path / "b.h5")])
    assert r.exit_code == 2 and "NaN" in r.output and "pressure_pa" in r.output
    with pytest.raises(SchemaError, match="NaN"):
        read_hammer(bad)
    r = CliRunner().invoke(
        main, ["fit-tf", str(tmp_path / "none.h5"), "-o", str(tmp_path / "b.h5")]
    )
    assert r.exit_code == 2 and "no such file" in r.output


def test_manifest_of_wav_and_csv_files(tmp_path, rng):
    d = simulate_hammer_test(MODEL, [0.0, 120.0, 240.0], 2, snr_db=40.0, rng=rng)
    s_f, s_p = 2.25, 50.0  # mV/N, mV/Pa
    recs = []
    for i in range(d.phi_deg.size):
        volts = np.stack([d.pressure_pa[i] * s_p / 1e3, d.force_n[i] * s_f / 1e3], axis=1)
        if i % 3 == 0:  # float WAV, pressure first
            name = f"h{i}.wav"
            scipy.io.wavfile.write(tmp_path / name, int(FS), volts.astype(np.float32))
        elif i % 3 == 1:  # 32-bit PCM WAV, full scale 2 V
            name = f"h{i}.wav"
            scipy.io.wavfile.write(
                tmp_path / name, int(FS), np.round(volts / 2.0 * 2**31).astype(np.int32)
            )
        else:  # CSV with a header and a time column
            name = f"h{i}.csv"
            t = np.arange(volts.shape[0]) / FS
            np.savetxt(
                tmp_path / name,
                np.column_stack([t, volts]),
                delimiter=",",
                header="t_s,pressure_v,force_v",
                comments="",
                fmt="%.10g",
            )
        recs.append({"file": name, "phi_deg": float(d.phi_deg[i])})
    recs[2]["time_column"] = True
    recs[5]["time_column"] = True
    man = {
        "sample_rate_hz": FS,
        "channels": ["pressure", "force"],
        "force_sensitivity_mv_per_n": s_f,
        "pressure_sensitivity_mv_per_pa": s_p,
        "full_scale_v": 2.0,
        "recordings": recs,
    }
    mp = tmp_path / "hammer.yaml"
    mp.write_text(yaml.safe_dump(man))
    h = read_manifest(mp)
    assert h.sample_rate_hz == FS
    assert_allclose(h.phi_deg, d.phi_deg)
    assert_allclose(h.force_n, d.force_n, rtol=1e-5, atol=1e-4)
    assert_allclose(h.pressure_pa, d.pressure_pa, rtol=1e-5, atol=1e-5)
    summary = fit_tf(mp, tmp_path / "bank.h5")
    assert summary["hits used"] == 6
    # errors: unknown key, wrong sample rate, missing file
    bad = dict(man, sample_rate=1)
    (tmp_path / "b1.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match="unknown key"):
        read_manifest(tmp_path / "b1.yaml")
    bad = dict(man, sample_rate_hz=48000.0)
    (tmp_path / "b2.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match="differs from the manifest"):
        read_manifest(tmp_path / "b2.yaml")
    bad = dict(man, recordings=[{"file": "nope.wav", "phi_deg": 0}])
    (tmp_path / "b3.yaml").write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match="does not exist"):
        read_manifest(tmp_path / "b3.yaml")


def test_interpolation_is_linear_and_periodic(rng):
    ir = rng.normal(size=(5, 7))
    phi = np.array([10.0, 80.0, 150.0, 200.0, 300.0])
    q = np.array([10.0, 45.0, 299.0, 330.0, 359.9, 0.0, 5.0, 370.0, -20.0, 300.0])
    got = interpolate_bank(ir, phi, q)
    want = np.stack([interpolate(ir, phi, x) for x in q])
    assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert_allclose(interpolate_bank(ir, phi, phi), ir, atol=1e-12)
    assert_allclose(interpolate_bank(ir[:1], phi[:1], [0.0, 200.0]), np.repeat(ir[:1], 2, 0))


def test_h1_equals_time_domain_least_squares(rng):
    """Unregularised multi-hit H1 == least squares on the convolution matrices (no noise)."""
    n, taps = 120, 16
    h = rng.normal(size=taps)
    fs = 1000.0
    forces = [np.concatenate([rng.normal(size=20), np.zeros(n - 20)]) for _ in range(3)]
    press = [np.convolve(f, h)[:n] / fs for f in forces]
    n_fft = 2 * n
    F = np.fft.rfft(np.array(forces), n_fft)
    P = np.fft.rfft(np.array(press), n_fft)
    H = solve(np.sum(np.conj(F) * P, 0), np.sum(np.abs(F) ** 2, 0), 0.0, fs)
    h_fd = np.fft.irfft(H, n_fft)
    h_td = time_domain_ls(forces, press, taps, fs)
    assert_allclose(h_td, h, atol=1e-9)
    assert_allclose(h_fd[:taps], h_td, atol=1e-9)
    assert_allclose(h_fd[taps:], 0.0, atol=1e-9)  # nothing wraps, nothing acausal


def test_gate_finds_missing_double_and_clipped_pulses(rng):
    n = 4000
    t = np.arange(n) / FS
    pulse = np.where((t > 0.02) & (t < 0.021), 300 * np.sin(np.pi * (t - 0.02) / 1e-3), 0.0)
    noise = rng.normal(0, 0.05, (5, n))
    f = (
        np.stack(
            [
                pulse,
                pulse * 0,
                pulse + np.roll(pulse, 120) * 0.4,
                np.minimum(pulse, 200.0),
                pulse + np.roll(pulse, 22) * 0.8,
            ]
        )
        + noise
    )
    f[3] = np.minimum(f[3], 200.0)
    f[0] += 7.0  # DC offset
    p = rng.normal(0, 0.01, (5, n)) + 3.0
    g = gate_hits(f, p, FS)
    assert g.reasons[0] == ""
    assert g.reasons[1].startswith("missing pulse")
    assert g.reasons[2].startswith("double hit (second pulse")
    assert g.reasons[3].startswith("clipped force")
    assert g.reasons[4].startswith("double hit (force dips")
    assert_allclose(g.force_n[0, :400].mean(), 0.0, atol=0.02)  # DC removed, window zero
    assert_allclose(g.pressure_pa[0].mean(), 0.0, atol=0.01)
    assert_allclose(g.force_n[0].max(), f[0].max() - 7.0, rtol=1e-3)  # never rescaled


def test_fit_bank_on_hammer_file_data(example):
    fit = fit_bank(read_hammer(example))
    # the whole circle measured (24 positions): the pairs agree, the symmetry pools them
    assert fit.ir.shape[0] == 24 and fit.attrs["measured_angles"] == 24
    assert fit.attrs["symmetric"] and fit.symmetry.n_pairs == 11
    asym = fit.quality["mirror_asymmetry"]
    assert np.all(np.isnan(asym[[0, 12]])) and np.all(np.isfinite(np.delete(asym, [0, 12])))
    assert_allclose(fit.ir[1], fit.ir[23])  # G(15) = G(345)


@settings(max_examples=40, deadline=None)
@given(
    phi=st.lists(st.floats(0, 359.9), min_size=2, max_size=8, unique=True),
    q=st.floats(-720, 720),
)
def test_interpolation_postconditions(phi, q):
    """Between its two bracketing rows, periodic, exact at the nodes."""
    phi = np.sort(np.asarray(phi))
    if np.any(np.diff(phi) < 1e-3):
        return
    ir = np.arange(phi.size, dtype=float)[:, None] * np.ones((1, 3)) + 1.0
    got = interpolate_bank(ir, phi, [q, q + 360.0])
    assert_allclose(got[0], got[1], rtol=1e-9, atol=1e-9)
    assert np.all(got >= 1.0 - 1e-12) and np.all(got <= phi.size + 1e-12)
    assert_allclose(got[0], interpolate(ir, phi, q), rtol=1e-9, atol=1e-9)


def test_fit_tf_start_imports_neither_numba_nor_scipy_io():
    """`millac fit-tf` uses no numba kernel and reads no WAV: the command line's import and
    a bank's provenance stamp import neither numba nor scipy.io (0.5-0.7 s and 0.3-0.5 s of
    each start), and the stamp still names their versions."""
    import subprocess
    import sys

    code = (
        "import sys, json\n"
        "import millacoustic.cli\n"
        "from millacoustic.schema._core import software_versions\n"
        "v = software_versions()\n"
        "print(json.dumps([v['numba'], v['scipy'], 'numba' in sys.modules, "
        "'scipy.io' in sys.modules]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    import json

    import numba
    import scipy

    numba_v, scipy_v, numba_loaded, scipy_io_loaded = json.loads(
        out.stdout.strip().splitlines()[-1]
    )
    assert (numba_v, scipy_v) == (numba.__version__, scipy.__version__)
    assert not numba_loaded and not scipy_io_loaded
