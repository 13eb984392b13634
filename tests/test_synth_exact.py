"""Eq. 17 at exact angles (circumferential orders), the pulse models on one DEM scene,
the quasi-static cut-off and files of the earlier layout."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.signal
import yaml
from naive_synth import naive_contact_synth
from numpy.testing import assert_allclose
from test_synth_files import make_bank, make_sim

from millacoustic import bankmodels, schema
from millacoustic.bankmodels.base import BankModel
from millacoustic.config import load_config
from millacoustic.dem.stage import simulate
from millacoustic.errors import SchemaError
from millacoustic.synthesis.blocks import synthesize_exact
from millacoustic.synthesis.orders import bank_orders, order_vectors, order_weights
from millacoustic.synthesis.stage import synth

FS = 8000.0
CONFIG = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


class TrigModel(BankModel):
    """A bank whose response is a trigonometric polynomial of order ``n0`` in phi."""

    def __init__(self, rng, n0=5, n_taps=160, fs=FS):
        t = np.arange(n_taps) / fs
        self.A = np.stack(
            [
                np.exp(-t / 3e-3) * np.sin(2 * np.pi * rng.uniform(200, 2500) * t)
                for _ in range(n0 + 1)
            ]
        )
        self.B = np.stack(
            [
                np.exp(-t / 2e-3) * np.cos(2 * np.pi * rng.uniform(200, 2500) * t)
                for _ in range(n0 + 1)
            ]
        )
        self.B[0] = 0.0
        self.n0 = n0
        self.sample_rate_hz, self.n_taps, self.band_hz = fs, n_taps, np.array([0.0, 3000.0])

    @classmethod
    def from_bank(cls, bank):  # pragma: no cover - not built from files
        raise NotImplementedError

    def response(self, phi_deg):
        p = np.radians(np.atleast_1d(np.asarray(phi_deg, dtype=np.float64)))
        n = np.arange(self.n0 + 1)
        return np.cos(p[:, None] * n) @ self.A + np.sin(p[:, None] * n) @ self.B


def contacts(rng, n_samples=300, n_contacts=250, n_max=8):
    k = rng.integers(0, n_samples, n_contacts)
    theta = rng.uniform(-30.0, 400.0, n_contacts)  # any real angle
    f = rng.uniform(-2.0, 10.0, n_contacts)
    orders = np.zeros((n_samples, 2, n_max + 1))
    v = order_vectors(theta, n_max)
    np.add.at(orders, k, (f[:, None] * v).reshape(n_contacts, 2, n_max + 1))
    return k, theta, f, orders


def test_exact_angle_synthesis_equals_the_per_contact_sum(rng):
    model = TrigModel(rng)
    k, theta, f, orders = contacts(rng)
    mics = [7.5, 100.0, 333.3]
    p = synthesize_exact(orders, FS, model, mics)
    ref = naive_contact_synth(k, theta, f, lambda phi: model.response([phi])[0], FS, mics, 300)
    assert np.linalg.norm(p - ref) / np.linalg.norm(ref) < 1e-6
    assert_allclose(p, ref, rtol=0, atol=1e-6 * np.abs(ref).max())


def test_bank_orders_of_a_trig_bank_are_exact_and_report_truncation(rng):
    model = TrigModel(rng, n0=5)
    kern, left = bank_orders(model, 8)
    assert_allclose(kern[0], model.A[0], atol=1e-12)
    assert_allclose(kern[1:9][:5], model.A[1:6], atol=1e-12)
    assert_allclose(kern[9:][:5], model.B[1:6], atol=1e-12)
    assert np.abs(kern[6:9]).max() < 1e-12 and left < 1e-20
    _, left3 = bank_orders(model, 3)
    assert 0.01 < left3 < 0.9  # orders 4 and 5 are left out and said so


def test_order_weights_rotate_with_the_microphone():
    w = order_weights(3, [0.0, 90.0])
    assert w.shape == (2, 8, 7)
    x = order_vectors([30.0], 3)[0]  # a unit force at theta = 30
    for m, mic in enumerate([0.0, 90.0]):
        y = x @ w[m]  # kernel inputs: cos n phi (a_n), sin n phi (b_n) with phi = 30 - mic
        n = np.arange(1, 4)
        phi = np.radians(30.0 - mic)
        assert_allclose(y, np.concatenate([[1.0], np.cos(n * phi), np.sin(n * phi)]), atol=1e-12)


def test_exact_angles_beat_bins_for_a_linear_bank(rng):
    # the contract's linear bank: exact orders converge to the per-contact sum; 72 bins do not
    n_ang, n_taps = 24, 120
    taps = np.arange(n_taps) / FS
    ph = np.arange(n_ang) * 15.0
    ir = np.stack(
        [
            np.exp(-taps / 4e-3) * np.sin(2 * np.pi * 900 * (taps - 1e-3 * min(p, 360 - p) / 180))
            for p in ph
        ]
    )
    model = bankmodels.LinearModel(ir, ph, FS, [0.0, 3000.0])
    k, theta, f, orders = contacts(rng, n_max=120)
    ref = naive_contact_synth(k, theta, f, lambda p: model.response([p])[0], FS, [7.5], 300)
    err = {}
    for n_max in (12, 60, 120):
        p = synthesize_exact(orders[:, :, : n_max + 1], FS, model, [7.5])
        err[n_max] = np.linalg.norm(p - ref) / np.linalg.norm(ref)
    assert err[120] < err[60] < err[12] and err[120] < 0.01


def _scene_config(tmp_path, **over):
    """A 2D scene: three balls dropped on the bare shell (collisions, then rest)."""
    cfg = load_config(
        CONFIG,
        [
            "charge.positions_m=[[0.0, -0.6], [0.3, -0.55], [-0.25, -0.62]]",
            "mill.lifters.count=0",
            "mill.speed_rpm=1",
            "simulation.settle_s=0",
            "simulation.duration_s=1.2",
            "output.snapshot_rate_hz=0",
            *(f"{k}={v}" for k, v in over.items()),
        ],
    )
    return cfg


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scene")
    sim = tmp / "sim.h5"
    simulate(_scene_config(tmp), sim, progress=False)
    rng = np.random.default_rng(7)
    bank, _, _ = make_bank(tmp / "bank.h5", rng, fs=25600.0, n_taps=400, n_angles=24)
    return tmp, sim, bank


def test_load_and_hertz_pulses_align_within_one_sample(scene_files):
    tmp, sim, bank = scene_files
    sig = {}
    for pulse in ("load", "hertz", "impulse"):
        out = tmp / f"{pulse}.h5"
        synth(sim, bank, out, pulse=pulse, mic_theta_deg=[0.0], force=True)
        sig[pulse] = schema.read_signal(out)
    fs = sig["load"].sample_rate_hz
    assert sig["load"].attrs["angles"] == "exact"
    assert sig["load"].t0_s == sig["hertz"].t0_s
    # where both models carry the same force (well below the roll-off of the DEM's 6 ms
    # contacts) they agree; a half load sample (5 samples here) would show as a lag
    sos = scipy.signal.butter(4, [5.0, 60.0], "bandpass", fs=fs, output="sos")
    a = scipy.signal.sosfiltfilt(sos, sig["load"].pressure_pa[0].astype(np.float64))
    b = scipy.signal.sosfiltfilt(sos, sig["hertz"].pressure_pa[0].astype(np.float64))
    xc = scipy.signal.correlate(a, b, mode="full")
    lags = scipy.signal.correlation_lags(a.size, b.size, mode="full")
    i = int(np.argmax(xc))
    y0, y1, y2 = xc[i - 1 : i + 2]
    lag = lags[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)  # parabolic peak
    assert abs(lag) < 1.0
    assert np.corrcoef(a, b)[0, 1] > 0.99


def test_the_pulse_models_share_the_impulse_of_each_collision(scene_files):
    tmp, sim, bank = scene_files
    ev = schema.read_sim_collisions(sim)
    # the scene: collisions, then balls at rest (the sustained part is the larger)
    assert 0.0 < ev["collision_impulse_n_s"].sum() < ev["impulse_n_s"].sum()
    assert np.all(ev["collision_duration_s"] > 0)
    s = synth(sim, bank, tmp / "imp.h5", pulse="impulse", mic_theta_deg=[0.0], force=True)
    assert s["events_collisions_shell"] == int(np.count_nonzero(ev["kind"] == 1))
    assert 0.0 < s["collision_impulse_share"] < 1.0
    # collisions, at exact angles, are expanded beyond the recorded orders as the bank needs
    assert 36 <= s["shell_orders"] <= 72
    assert synth(sim, bank, tmp / "l.h5", mic_theta_deg=[0.0], force=True)["shell_orders"] == 36


def test_quasi_static_remove_cuts_above_the_lifter_order(tmp_path, rng):
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, extras=False)  # 12 lifters at 24 rpm
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng, band=(4.0, 3000.0))
    synth(sim, bank, tmp_path / "s.h5", quasi_static="remove")
    a = schema.read_signal(tmp_path / "s.h5").attrs
    assert a["quasi_static_highpass_hz"] == pytest.approx(2 * 12 * 24 / 60)
    assert a["quasi_static_gain_lifter_order"] < 1e-3  # the lifter order (4.8 Hz) is gone
    assert a["load_time_offset_s"] == pytest.approx(0.5 / 800.0)


def test_a_file_of_the_earlier_layout_is_synthesised_from_its_bins(tmp_path, rng):
    # hand-made, docs/schema.md only: no orders, no lifter channels, no collision fields
    sim, _, _ = make_sim(tmp_path / "sim.h5", rng, extras=False)
    bank, _, _ = make_bank(tmp_path / "bank.h5", rng)
    with h5py.File(sim) as f:
        assert "shell/orders_n" not in f and "events/collision_t_s" not in f
    for pulse in ("load", "impulse", "hertz"):
        out = tmp_path / f"{pulse}.h5"
        if pulse == "hertz":
            with h5py.File(sim, "a") as f:
                f.attrs["config"] = yaml.safe_dump({"materials": {}})
        synth(sim, bank, out, pulse=pulse)
        s = schema.read_signal(out)
        assert s.attrs["angles"] == "binned" and np.abs(s.pressure_pa).max() > 0
    with pytest.raises(SchemaError, match="shell/orders_n"):
        synth(sim, bank, tmp_path / "x.h5", angles="exact")


def test_exact_file_path_equals_the_array_path(scene_files):
    tmp, sim, bank = scene_files
    out = tmp / "exact.h5"
    synth(sim, bank, out, mic_theta_deg=[45.0], force=True)
    got = schema.read_signal(out).pressure_pa[0]
    with h5py.File(sim) as f:
        orders = np.asarray(f["shell/orders_n"], np.float64)
        fs_load = float(f["shell/orders_n"].attrs["sample_rate_hz"])
    model = bankmodels.get(schema.read_bank(bank), "linear")
    ref = synthesize_exact(orders, fs_load, model, [45.0])[0]
    assert_allclose(got, ref, atol=1e-5 * np.abs(ref).max())
