"""The modal bank: the response between hammer positions, its file layout, synth with it,
and the symmetry test."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose

from millacoustic import bankmodels, schema
from millacoustic.errors import SchemaError
from millacoustic.lab.shellmodel import (
    EXAMPLE_SHELLS,
    EXAMPLE_TIPS,
    ShellModel,
    simulate_hammer_test,
)
from millacoustic.synthesis.stage import synth
from millacoustic.tf.modal_fit import grid_steps
from millacoustic.tf.quality import band_error
from millacoustic.tf.stage import fit_bank, fit_tf, modal_data
from millacoustic.tf.vecfit import vector_fit

FS = 25600.0


def _fit(shell: str, phi, rng, symmetric="on", hits=5, modal=True):
    model = EXAMPLE_SHELLS[shell] if isinstance(shell, str) else shell
    tip = EXAMPLE_TIPS[shell] if isinstance(shell, str) else "soft"
    d = simulate_hammer_test(model, phi, hits, tip=tip, snr_db=40.0, rng=rng)
    return model, fit_bank(d, symmetric=symmetric, modal=modal)


def _between_errors(model, fit, q):
    n = 2 * fit.ir.shape[1]
    truth = model.impulse_response(q, FS, n)
    got = bankmodels.get(_bankdata(fit), "modal").response(q)
    lin = bankmodels.get(_bankdata(fit), "linear").response(q)
    return (
        band_error(got, truth, FS, fit.band_hz, n),
        band_error(lin, truth, FS, fit.band_hz, n),
    )


def _bankdata(fit):
    return schema.BankData(
        fit.ir, fit.phi_deg, fit.band_hz, fit.sample_rate_hz, model=modal_data(fit.model)
    )


@pytest.mark.parametrize(
    ("shell", "max_err", "mean_err"),
    [("damped", 0.15, 0.07), ("light", 0.20, 0.06)],
)
def test_modal_bank_reproduces_held_out_angles(shell, max_err, mean_err, rng):
    """Fitted on the paper's grid (0-180 deg every 15 deg, mirrored), the modal model holds
    halfway between the positions, where linear interpolation fails (measured: damped
    shell max 11 %, mean 6 %; light shell max 14 %, mean 4 %; linear 50-100 %)."""
    model, fit = _fit(shell, np.arange(0.0, 181.0, 15.0), rng)
    assert fit.model is not None and fit.model.grid_steps == 24
    # exactly the bank at the bank's angles
    m = bankmodels.get(_bankdata(fit), "modal")
    assert_allclose(m.response(fit.phi_deg), fit.ir, rtol=0, atol=1e-9 * np.abs(fit.ir).max())
    q = np.arange(7.5, 360.0, 15.0)  # halfway: never measured
    e_modal, e_lin = _between_errors(model, fit, q)
    assert e_modal.max() < max_err and e_modal.mean() < mean_err, e_modal
    assert e_lin.mean() > 3 * e_modal.mean()  # the test can tell
    # the modes found are the shell's flexural modes with their orders
    n, omega, _, _ = model.modes()
    f_true = dict(zip(n.tolist(), (omega / (2 * np.pi)).tolist(), strict=True))
    strong = fit.model.pole_damping > 0.01
    top = max(k for k, f in f_true.items() if f < 0.9 * fit.band_hz[1])
    assert top >= 16
    for order in (4, 12, 13, top):  # below, at and above the grid's Nyquist order 12
        got = fit.model.pole_hz[strong & (fit.model.pole_order == order)]
        assert got.size >= 1 and np.min(np.abs(got / f_true[order] - 1)) < 0.03, (order, got)
    # the held-out angle error says how well the response between positions is known
    loo = fit.quality["loo_angle_error"]
    assert np.all(np.isfinite(loo))
    assert np.nanmean(loo) < np.nanmean(fit.quality["loo_angle_error_linear"]) / 2


def test_symmetry_auto_detects_an_asymmetric_shell(rng):
    phi = np.arange(0.0, 360.0, 15.0)
    asym = ShellModel(pair_split=0.06, split_angle_deg=20.0)
    h = asym.impulse_response([30.0, 330.0], FS, 4000)
    assert np.linalg.norm(h[0] - h[1]) > 0.1 * np.linalg.norm(h[0])  # really asymmetric
    _, fit = _fit(asym, phi, rng, symmetric="auto", hits=3)
    assert not fit.attrs["symmetric"]
    assert fit.symmetry.n_pairs == 11 and fit.symmetry.ratio > 10, fit.symmetry
    assert "differ" in fit.summary()["symmetry"] and fit.summary()["symmetry"].startswith("off")
    # without the symmetry the model has sin terms and holds between the positions
    assert np.any(fit.model.kind == 1)
    e_modal, e_lin = _between_errors(asym, fit, np.arange(7.5, 360.0, 15.0))
    assert e_modal.mean() < 0.10 and e_lin.mean() > 3 * e_modal.mean()
    # the same test of a symmetric shell keeps the symmetry
    _, fit_s = _fit("damped", phi, rng, symmetric="auto", hits=3, modal=False)
    assert fit_s.attrs["symmetric"] and fit_s.symmetry.ratio < 4
    assert "agree" in fit_s.summary()["symmetry"]
    # half circle: nothing to test, the symmetry is assumed and said so
    _, fit_h = _fit(
        "damped", np.arange(0.0, 181.0, 30.0), rng, symmetric="auto", hits=2, modal=False
    )
    assert fit_h.attrs["symmetric"] and "cannot be tested" in fit_h.summary()["symmetry"]
    # on: applied as asked, the test's verdict still said
    _, fit_o = _fit(asym, phi[::2], rng, symmetric="on", hits=2, modal=False)
    assert fit_o.attrs["symmetric"] and "differ" in fit_o.summary()["symmetry"]


def _write_sim(path, load, bins, fs):
    with h5py.File(path, "w") as f:
        f.attrs.update(stage="simulate", schema=1, mill_speed_rpm=24.0, lifter_count=12)
        f["shell/load"] = load.astype(np.float32)
        f["shell/load"].attrs.update(sample_rate_hz=fs, t0_s=0.0)
        f["shell/bin_deg"] = bins


def test_unit_impulse_through_synth_equals_the_model_response(tmp_path, rng):
    """1 N s in one sample of one bin: synth's pressure is the modal model's response at
    that bin's exact relative angle (not a bank angle), by default and with --interp modal."""
    phi_bank = np.arange(0.0, 360.0, 30.0)
    n_taps = 200
    order = np.array([0, 2, 3, 5, 7, 9])
    kind = np.zeros(order.size, np.uint8)
    g = rng.standard_normal((order.size, n_taps)) * np.exp(-np.arange(n_taps) / 40.0)
    model = schema.ModalData(order, kind, g, attrs={"method": "modal"})
    ir = model.order_ir.T @ np.cos(np.deg2rad(np.outer(order, phi_bank)))
    q = {k: np.zeros(phi_bank.size) for k in schema.QUALITY_FIELDS}
    bank = tmp_path / "bank.h5"
    fs = 8000.0
    schema.write_bank(bank, ir.T, phi_bank, [0.0, 3000.0], fs, quality=q, model=model)
    bins = np.arange(72) * 5.0 + 2.5
    load = np.zeros((1000, 72))
    j, k0 = 11, 100  # bin at 57.5 deg
    load[k0, j] = fs  # 1 N s
    sim = tmp_path / "sim.h5"
    _write_sim(sim, load, bins, fs)
    mic = 10.0
    expect = bankmodels.get(schema.read_bank(bank), "modal").response([bins[j] - mic])[0]
    for interp in (None, "modal"):
        out = tmp_path / f"s_{interp}.h5"
        s = synth(sim, bank, out, mic_theta_deg=[mic], interp=interp)
        assert s["interp"] == "modal"
        p = schema.read_signal(out).pressure_pa[0].astype(np.float64)
        assert_allclose(p[k0 : k0 + n_taps], expect, rtol=0, atol=1e-5 * np.abs(expect).max())
        assert np.abs(p[:k0]).max() < 1e-6 * np.abs(expect).max()
    # linear interpolation differs there (47.5 deg is between bank angles 30 and 60)
    out = tmp_path / "lin.h5"
    synth(sim, bank, out, mic_theta_deg=[mic], interp="linear")
    p_lin = schema.read_signal(out).pressure_pa[0][k0 : k0 + n_taps]
    assert np.linalg.norm(p_lin - expect) > 0.05 * np.linalg.norm(expect)


def test_bank_without_model_reads_and_falls_back_to_linear(tmp_path, rng):
    phi = np.arange(0.0, 360.0, 45.0)
    ir = rng.standard_normal((phi.size, 50))
    q = {k: np.zeros(phi.size) for k in schema.QUALITY_FIELDS}
    bank = tmp_path / "old.h5"
    schema.write_bank(bank, ir, phi, [0.0, 3000.0], 8000.0, quality=q)
    b = schema.read_bank(bank)
    assert b.model is None and bankmodels.best(b) == "linear"
    with pytest.raises(SchemaError, match="no modal model.*fit-tf"):
        bankmodels.get(b, "modal")
    sim = tmp_path / "sim.h5"
    _write_sim(sim, rng.standard_normal((300, 8)), phi + 10.0, 8000.0)
    s = synth(sim, bank, tmp_path / "s.h5", mic_theta_deg=[0.0])
    assert s["interp"] == "linear"
    with pytest.raises(SchemaError, match="no modal model"):
        synth(sim, bank, tmp_path / "s2.h5", mic_theta_deg=[0.0], interp="modal")


def test_model_round_trip_and_malformed_model(tmp_path, rng):
    model, fit = _fit("damped", np.arange(0.0, 181.0, 30.0), rng)
    d = tmp_path / "hammer.h5"
    data = simulate_hammer_test(model, np.arange(0.0, 181.0, 30.0), 2, rng=rng)
    schema.write_hammer(d, data.force_n, data.pressure_pa, data.phi_deg, FS)
    out = tmp_path / "bank.h5"
    summary = fit_tf(d, out)
    assert "modal model" in summary["between positions"]
    b = schema.read_bank(out)
    assert b.model is not None and b.model.order_ir.shape[1] == b.ir.shape[1]
    assert b.model.attrs["grid_steps"] == 12
    assert "leave-one-angle-out" in b.attrs["fit_between_summary"]
    with h5py.File(out, "a") as f:
        del f["model/kind"]
    with pytest.raises(SchemaError, match="model/kind"):
        schema.read_bank(out)


def test_grid_detection():
    assert grid_steps(np.arange(0.0, 360.0, 15.0)) == 24
    assert grid_steps(np.r_[np.arange(0.0, 180.0, 15.0), np.arange(195.0, 360.0, 15.0)]) == 24
    assert grid_steps(np.array([0.0, 10.0, 25.0, 200.0])) is None  # not a regular grid


def test_vector_fit_recovers_known_poles(rng):
    w = 2 * np.pi * np.linspace(5.0, 2500.0, 300)
    s = 1j * w
    poles = 2 * np.pi * np.array([-30.0 + 300j, -150.0 + 1500j])
    res = np.array([[3.0 + 1.0j, 10.0 - 2.0j]]) * 2 * np.pi
    F = (
        res[:, :, None] / (s - poles[:, None])
        + np.conj(res)[:, :, None] / (s - np.conj(poles)[:, None])
    ).sum(1)
    fit = vector_fit(s, F, 2)
    assert_allclose(fit.poles, poles, rtol=1e-6)
    assert_allclose(fit.residues, res, rtol=1e-6)
    assert_allclose(fit(s), F, rtol=0, atol=1e-9 * np.abs(F).max())


def test_fine_grid_dispersion_ignores_classes_without_a_mode():
    """On a 5 deg grid (72 steps, 37 classes) of the damped shell, the classes above the
    band's highest order hold only noise and tails; their strongest poles must not anchor
    the dispersion law. The draw is the one of the bank benchmark (its 15 deg test first),
    whose band ends at 1355 Hz: there, before the fix, 17 such classes tilted the law to
    beta = 0.59 (a ring: 1), the modes above order 16 were given aliases 49-70, and the
    response halfway between the positions was off by 15-40 %."""
    rng = np.random.default_rng(11)
    _fit("damped", np.arange(0.0, 181.0, 15.0), rng, modal=False)  # the benchmark's order
    model, fit = _fit("damped", np.arange(0.0, 181.0, 5.0), rng)
    assert fit.model is not None and fit.model.grid_steps == 72
    alpha, beta = fit.model.dispersion
    assert 0.9 < beta < 1.15, fit.model.dispersion
    # no pole given an alias above the grid's own orders (the band holds orders up to 17)
    n, omega, _, _ = model.modes()
    f_true = dict(zip(n.tolist(), (omega / (2 * np.pi)).tolist(), strict=True))
    strong = fit.model.pole_damping < 0.3
    assert np.all(fit.model.pole_order[strong] <= 36), np.unique(fit.model.pole_order[strong])
    for order in (4, 12, 16):
        got = fit.model.pole_hz[strong & (fit.model.pole_order == order)]
        assert got.size >= 1 and np.min(np.abs(got / f_true[order] - 1)) < 0.03, (order, got)
    e_modal, _ = _between_errors(model, fit, np.arange(2.5, 180.0, 5.0))
    assert e_modal.max() < 0.12 and e_modal.mean() < 0.05, e_modal


def test_dispersion_law_through_stray_anchors():
    """Anchors on a ring's law (beta = 1) and fewer strays below it: the law is found
    from those on it, not tilted by the strays (a first straight line through all of them
    gave beta = 0.5, the bound, and kept the strays)."""
    from millacoustic.tf.modal_fit import _fit_dispersion, _ring_shape

    good = [(c, float(np.exp(1.5) * _ring_shape(c))) for c in range(2, 17)]
    stray = [(c, 800.0 + 25.0 * ((7 * c) % 11)) for c in range(19, 37, 2)]
    alpha, beta = _fit_dispersion(good + stray)
    assert abs(beta - 1.0) < 0.02 and abs(alpha - 1.5) < 0.05, (alpha, beta)


def _order_context(rng, symmetric: bool):
    """A small random modal fit (6 grid steps, 3 pole pairs per class) to build orders from."""
    from millacoustic.tf.modal_base import _classes
    from millacoustic.tf.modal_orders import OrderContext
    from millacoustic.tf.vecfit import RationalFit

    m, fs, n_taps, n_fft = 6, 1000.0, 64, 128
    classes = _classes(m, symmetric)
    groups: dict[int, list[int]] = {}
    for i, (c, _) in enumerate(classes):
        groups.setdefault(c, []).append(i)
    freq = np.fft.rfftfreq(n_fft, 1 / fs)
    fits = {}
    for c, idx in groups.items():
        f = rng.uniform(20, 450, 3)
        poles = 2 * np.pi * (-rng.uniform(0.01, 0.1, 3) * f + 1j * f)
        res = rng.standard_normal((len(idx), 3)) + 1j * rng.standard_normal((len(idx), 3))
        fits[c] = RationalFit(poles, 100 * res, rng.standard_normal(len(idx)))
    Bf = rng.standard_normal((len(classes), freq.size)) + 1j * rng.standard_normal(
        (len(classes), freq.size)
    )
    rot = np.exp(-2j * np.pi * freq * 1e-4)
    cls_k = np.array([k for _, k in classes])
    return OrderContext(fits, groups, cls_k, Bf, freq, rot, m, 4 * m, n_taps, n_fft), fs


@pytest.mark.parametrize("symmetric", [True, False])
def test_order_responses_kept_per_class_equal_a_build_from_scratch(symmetric):
    """tf/modal_orders.py keeps each class's order responses per assignment of its poles:
    after building one assignment, another (one pole at another alias, one pole left to
    the remainder) must equal the naive one-pass build (tests/naive_tf.py) and a fresh
    context's; its in-band spectrum between the positions (band_response) must equal the
    FFT of the model's response there."""
    from naive_tf import order_responses

    from millacoustic.tf.modal_base import COS, _aliases
    from millacoustic.tf.modal_orders import build_orders

    rng = np.random.default_rng(3)
    ctx, fs = _order_context(rng, symmetric)
    first = {(c, k): _aliases(c, COS, ctx.m, ctx.n_max)[k][0] for c in ctx.groups for k in range(3)}
    other = dict(first)
    other[(2, 1)] = _aliases(2, COS, ctx.m, ctx.n_max)[2][0]  # another alias
    del other[(1, 0)]  # not a mode: left to the remainder
    build_orders(ctx, first, (1.0, 450.0), 1e-4, (0.0, 1.0), {})
    for assign in (other, first):
        got = build_orders(ctx, assign, (1.0, 450.0), 1e-4, (0.0, 1.0), {})
        fresh = build_orders(_order_context(np.random.default_rng(3), symmetric)[0], assign,
                             (1.0, 450.0), 1e-4, (0.0, 1.0), {})  # fmt: skip
        order, kind, g, p_hz, p_order = order_responses(ctx, assign)
        np.testing.assert_array_equal(got.order, order)
        np.testing.assert_array_equal(got.kind, kind)
        assert_allclose(got.order_ir, g, rtol=0, atol=1e-12 * np.abs(g).max())
        np.testing.assert_array_equal(got.order_ir, fresh.order_ir)
        assert_allclose(got.pole_hz, p_hz)
        np.testing.assert_array_equal(got.pole_order, p_order)
        phi = np.array([7.0, 33.0, 100.0, 275.0])
        band = (30.0, 400.0)
        mask = (np.fft.rfftfreq(ctx.n_taps, 1 / fs) >= band[0]) & (
            np.fft.rfftfreq(ctx.n_taps, 1 / fs) <= band[1]
        )
        want = np.fft.rfft(got.response(phi), ctx.n_taps, axis=1)[:, mask]
        assert_allclose(ctx.band_response(assign, phi, band, fs), want, rtol=1e-10, atol=1e-12)


def test_residues_of_many_responses_in_one_solve_equal_one_by_one(rng):
    """vecfit.fit_residues solves all responses with one factorisation: the same residues
    and constants as fitting each response alone, and as numpy's lstsq."""
    from millacoustic.tf.vecfit import fit_residues

    s = 2j * np.pi * np.linspace(5.0, 2500.0, 200)
    poles = 2 * np.pi * np.array([-30.0 + 300j, -150.0 + 1500j, -40 + 2100j])
    F = rng.standard_normal((3, s.size)) + 1j * rng.standard_normal((3, s.size))
    w = rng.uniform(0.5, 2.0, s.size)
    all_ = fit_residues(s, F, poles, weight=w)
    for r in range(3):
        one = fit_residues(s, F[r], poles, weight=w)
        assert_allclose(all_.residues[r], one.residues[0], rtol=1e-10)
        assert_allclose(all_.const[r], one.const[0], rtol=1e-10)
    # the weighted least squares of the real-coefficient basis, by numpy's lstsq
    z, p = s / np.abs(s).max(), poles / np.abs(s).max()
    d1, d2 = 1 / (z[:, None] - p), 1 / (z[:, None] - np.conj(p))
    A = np.concatenate([d1 + d2, 1j * (d1 - d2), np.ones((z.size, 1))], axis=1) * w[:, None]
    M = np.concatenate([A.real, A.imag])
    for r in range(3):
        b = F[r] * w
        x = np.linalg.lstsq(M, np.concatenate([b.real, b.imag]), rcond=None)[0]
        res = (x[:3] + 1j * x[3:6]) * np.abs(s).max()
        assert_allclose(all_.residues[r], res, rtol=1e-8)
        assert_allclose(all_.const[r], x[6], rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("symmetric", [True, False])
def test_leave_one_angle_out_equals_angle_by_angle(symmetric):
    """tf/modal_loo.py forms the prior covariance of all bank angles once and takes its
    rows for each angle left out: the same errors as forming it per angle and per
    frequency (tests/naive_tf.loo_modal_errors)."""
    from naive_tf import loo_modal_errors

    from millacoustic.tf.modal_fit import ModalFit, mirror_fold
    from millacoustic.tf.modal_loo import loo_angle_errors

    rng = np.random.default_rng(11)
    order = np.array([0, 2, 3, 5, 7, 9] + ([] if symmetric else [2, 3, 5]))
    kind = np.array([0] * 6 + ([] if symmetric else [1, 1, 1]), np.uint8)
    g = rng.standard_normal((order.size, 200)) * np.exp(-np.arange(200) / 40.0)
    fit = ModalFit(order, kind, g, *([np.zeros(0)] * 4), 12, 0.0, (0.0, 1.0))
    phi = np.arange(0.0, 360.0, 30.0)
    ir = fit.response(phi) + 0.05 * rng.standard_normal((phi.size, 200))
    band = (50.0, 4000.0)
    got, _ = loo_angle_errors(fit, ir, phi, FS, band, symmetric=symmetric)
    key = np.round(mirror_fold(phi) if symmetric else phi, 6)
    assert_allclose(got, loo_modal_errors(fit, ir, phi, FS, band, key), rtol=1e-8)
