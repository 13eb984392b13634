"""Hammer manifests at their edges: CSV time columns, truncated WAVs, unequal record lengths."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io.wavfile
import yaml
from numpy.testing import assert_allclose

from millacoustic.errors import ConfigError
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.tf.manifest import rate_from_time_column, read_manifest
from millacoustic.tf.stage import fit_bank

FS = 25600.0
S_F, S_P = 2.25, 50.0  # mV/N, mV/Pa


@pytest.fixture(scope="module")
def hits():
    rng = np.random.default_rng(7)
    return simulate_hammer_test(
        ShellModel(), [0.0, 90.0, 180.0], 2, snr_db=40.0, duration_s=0.25, rng=rng
    )


def _write(tmp_path, d, *, lengths=None, csv_decimals=None, fs_manifest=FS, csv_rate=FS):
    recs = []
    for i in range(d.phi_deg.size):
        n = d.force_n.shape[1] if lengths is None else lengths[i]
        volts = np.stack([d.force_n[i, :n] * S_F / 1e3, d.pressure_pa[i, :n] * S_P / 1e3], 1)
        if csv_decimals is not None:
            name = f"h{i}.csv"
            t = np.round(np.arange(n) / csv_rate, csv_decimals)
            np.savetxt(tmp_path / name, np.column_stack([t, volts]), delimiter=",", fmt="%.12g")
            recs.append({"file": name, "phi_deg": float(d.phi_deg[i]), "time_column": True})
        else:
            name = f"h{i}.wav"
            scipy.io.wavfile.write(tmp_path / name, int(FS), volts.astype(np.float32))
            recs.append({"file": name, "phi_deg": float(d.phi_deg[i])})
    man = {
        "force_sensitivity_mv_per_n": S_F,
        "pressure_sensitivity_mv_per_pa": S_P,
        "recordings": recs,
    }
    if fs_manifest is not None:
        man["sample_rate_hz"] = fs_manifest
    mp = tmp_path / "hammer.yaml"
    mp.write_text(yaml.safe_dump(man))
    return mp


def test_csv_times_to_six_decimals_give_the_exact_rate(tmp_path, hits):
    # 1 / median(dt) of times rounded to 1 us gives 25,641.03 Hz; the slope gives 25,600
    t = np.round(np.arange(4096) / FS, 6)
    assert abs(1 / np.median(np.diff(t)) - FS) > 40
    assert rate_from_time_column("x.csv", t, None) == FS
    assert rate_from_time_column("x.csv", t, FS) == FS
    mp = _write(tmp_path, hits, csv_decimals=6, fs_manifest=None)
    assert read_manifest(mp).sample_rate_hz == FS
    mp = _write(tmp_path, hits, csv_decimals=6, fs_manifest=FS)
    assert read_manifest(mp).sample_rate_hz == FS


def test_time_column_that_disagrees_with_the_manifest_is_an_error(tmp_path, hits):
    mp = _write(tmp_path, hits, csv_decimals=9, csv_rate=25000.0, fs_manifest=FS)
    with pytest.raises(ConfigError, match=r"h0\.csv.*drifts.*sample_rate_hz=25600"):
        read_manifest(mp)


def test_a_truncated_wav_is_an_error(tmp_path, hits):
    mp = _write(tmp_path, hits)
    b = (tmp_path / "h3.wav").read_bytes()
    (tmp_path / "h3.wav").write_bytes(b[: len(b) // 2])
    with pytest.raises(ConfigError, match=r"h3\.wav.*truncated"):
        read_manifest(mp)


def test_a_record_too_short_is_an_error(tmp_path, hits):
    n = hits.force_n.shape[1]
    mp = _write(tmp_path, hits, lengths=[n, n, 100, n, n, n])
    with pytest.raises(ConfigError, match=r"h2\.wav: holds 100 samples"):
        read_manifest(mp)


def test_a_short_record_does_not_cut_the_others(tmp_path, hits):
    n = hits.force_n.shape[1]
    full = read_manifest(_write(tmp_path, hits))
    # one record stops at 60 % (its response has died away by then)
    lengths = [n, n, n, int(0.6 * n), n, n]
    h = read_manifest(_write(tmp_path, hits, lengths=lengths))
    assert h.force_n.shape == (6, n)
    assert h.attrs["record_samples"] == lengths
    keep = [0, 1, 2, 4, 5]
    assert_allclose(h.force_n[keep], full.force_n[keep])
    assert_allclose(h.pressure_pa[keep], full.pressure_pa[keep])
    assert_allclose(h.pressure_pa[3, : lengths[3]], full.pressure_pa[3, : lengths[3]])
    # the bank is nearly that of the full records (cutting all to 60 % changes it more)
    b_full = fit_bank(full, ir_length_s=0.05)
    b_pad = fit_bank(h, ir_length_s=0.05)
    err = np.linalg.norm(b_pad.ir - b_full.ir) / np.linalg.norm(b_full.ir)
    assert err < 0.03


def test_a_short_record_that_still_rings_is_an_error(tmp_path, hits):
    n = hits.force_n.shape[1]
    mp = _write(tmp_path, hits, lengths=[n, 1500, n, n, n, n])
    with pytest.raises(ConfigError, match=r"h1\.wav.*still rings"):
        read_manifest(mp)
