"""Which order each pole of a regular hammer grid belongs to, on shells built to break
the assumptions of the modal fit (issue 24), and what the bank says when it cannot tell."""

from __future__ import annotations

import logging
import re

import numpy as np
import pytest
from naive_synth import naive_contact_synth
from numpy.testing import assert_allclose
from shell_family import (
    ambiguous_shell,
    between_angles,
    family,
    hammer_test,
    issue_shell,
    midpoints,
    ring_hz,
    thin_ring,
)

from millacoustic.bankmodels.modal import ModalModel
from millacoustic.synthesis.blocks import synthesize_exact
from millacoustic.synthesis.orders import bank_orders, order_vectors
from millacoustic.tf.aliases import resolve
from millacoustic.tf.modal_fit import split_grid
from millacoustic.tf.quality import band_error
from millacoustic.tf.stage import fit_bank

FS = 25600.0


def _matched(fit, shell, tol=0.01):
    """(pole, true order, true kind, mode) of each in-band pole within
    ``max(tol, zeta)`` (log frequency) of a mode of damping ratio ``zeta``, nearest first."""
    m = fit.model
    out = []
    width = np.maximum(tol, shell.zeta_eff)
    for i, (f, z) in enumerate(zip(m.pole_hz, m.pole_damping, strict=True)):
        if z > 0.3 or f > fit.band_hz[1]:
            continue
        d = np.abs(np.log(f / shell.f_hz)) / width
        j = int(np.argmin(d))
        if d[j] < 1:
            out.append((i, int(shell.order[j]), int(shell.kind[j]), j))
    return out


@pytest.fixture(scope="module")
def issue_fit():
    shell = issue_shell()
    data = hammer_test(shell, 15.0, rng=np.random.default_rng(0))
    return shell, data, fit_bank(data)


def test_issue_case_every_pole_gets_its_true_order(issue_fit):
    """24 positions every 15 deg, 5 hits, 40 dB, hard tip, amplitudes rising with the
    order and damping falling with frequency: the strongest pole of a class is its alias.
    Every pole is given its true order (orders 13-18 and 24 are no longer 11-6 and 0), and
    the model holds between the positions, where linear interpolation is 100 % off."""
    shell, data, fit = issue_fit
    matched = _matched(fit, shell)
    orders = {n for _, n, _, _ in matched}
    assert set(range(3, 41)) <= orders  # every mode in the band was found
    wrong = [(fit.model.pole_hz[i], fit.model.pole_order[i], n) for i, n, _, _ in matched]
    wrong = [w for w in wrong if w[1] != w[2]]
    assert not wrong, wrong
    mid = midpoints(15.0)
    truth = shell.impulse_response(mid, FS, fit.ir.shape[1])
    e = band_error(fit.model.response(mid), truth, FS, fit.band_hz)
    assert np.sqrt(np.mean(e**2)) < 0.12, e
    assert not fit.attrs["alias_ambiguous"]
    # the method before issue 24 (the strongest pole per class anchors the law) fails here
    old = fit_bank(data, alias_method="strongest")
    bad = {
        n: int(old.model.pole_order[i])
        for i, n, _, _ in _matched(old, shell)
        if old.model.pole_order[i] != n
    }
    assert {13, 14, 15, 24} <= set(bad), bad
    e_old = band_error(old.model.response(mid), truth, FS, old.band_hz)
    assert np.sqrt(np.mean(e_old**2)) > 3 * np.sqrt(np.mean(e**2))


def test_falling_damping_and_amplitude_on_a_30_deg_grid_is_right_or_warned(caplog):
    """Damping and amplitudes falling with the order, 12 positions every 30 deg (Nyquist
    order 6, in-band orders up to 40: 6-7 aliases per class). The strong, sharp low modes
    of orders 7, 8 and 10 (152-315 Hz, among the few fit bins below 300 Hz) were once left
    unfound: their class's remainder went to the class's own orders 5, 4 and 2, and the
    bank reported 4.7 % between positions, orders sure, where the truth was 85 %. Either
    every mode in the band has a pole at its true order and the bank's claim (the reported
    error, or without off-grid hits the top of its range) is at least a third of the true
    error, or the bank warns and claims at least that."""
    shell = family()["damping falling, amplitude falling"]
    with caplog.at_level(logging.WARNING, logger="millac"):
        fit = fit_bank(hammer_test(shell, 30.0, rng=np.random.default_rng(0)))
    ang = between_angles(30.0)
    truth = shell.impulse_response(ang, FS, fit.ir.shape[1])
    e = band_error(fit.model.response(ang), truth, FS, fit.band_hz)
    true_between = float(np.sqrt(np.mean(e**2)))
    reported = float(fit.attrs["between_error"])
    if not np.isfinite(reported):  # not measured without off-grid hits: the range's top
        reported = float(fit.attrs["between_error_range"][1])
    if fit.attrs["alias_ambiguous"]:
        assert "in doubt" in caplog.text
        assert reported >= true_between / 3, (reported, true_between)
        return
    matched = _matched(fit, shell)
    found = {n for _, n, _, _ in matched}
    in_band = {int(n) for n, z in zip(shell.order, shell.zeta_eff, strict=True) if z < 0.3}
    assert in_band <= found, sorted(in_band - found)  # orders 7, 8 and 10 among them
    wrong = [(fit.model.pole_hz[i], fit.model.pole_order[i], n) for i, n, _, _ in matched]
    assert not [w for w in wrong if w[1] != w[2]], wrong
    assert true_between <= 3 * reported, (true_between, reported)
    assert true_between < 0.1, true_between


def test_two_equal_assignments_warn_and_off_grid_hits_decide(caplog):
    """A mode of order 13 pulled halfway between the law's orders 11 and 13 (orders 11 and
    13 otherwise absent): the 15 deg grid cannot tell which. The bank warns, naming the
    frequency and both orders and asking for hits at given angles; with hits there, the
    true order is chosen and the between-position error is measured on them."""
    shell = ambiguous_shell()
    f_x = float(np.sqrt(ring_hz(11) * ring_hz(13)))
    with caplog.at_level(logging.WARNING, logger="millac"):
        fit = fit_bank(hammer_test(shell, 15.0, rng=np.random.default_rng(1)))
    assert fit.attrs["alias_ambiguous"]
    text = caplog.text
    assert "in doubt" in text, text
    named = [float(x) for x in re.findall(r"(\d+) Hz \(order", text)]
    assert any(abs(x / f_x - 1) < 0.01 for x in named), (named, f_x)
    assert ("order 11 or 13" in text) or ("order 13 or 11" in text), text
    asked = list(fit.attrs["alias_suggested_angles_deg"])
    assert len(asked) >= 2 and all(np.mod(a, 15.0) not in (0.0,) for a in asked)
    assert fit.attrs["alias_spread"] > 0.05  # the two orders differ between the positions
    # not measured: no number, a range that reaches the alias spread
    assert np.isnan(fit.attrs["between_error"])
    assert fit.attrs["between_error_range"][1] >= fit.attrs["alias_spread"]
    assert "hits each as on the grid" in text, text

    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="millac"):
        fit2 = fit_bank(hammer_test(shell, 15.0, off_grid_deg=asked, rng=np.random.default_rng(2)))
    assert "in doubt" not in caplog.text
    m = fit2.model
    i = int(np.argmin(np.abs(m.pole_hz - f_x)))
    assert abs(m.pole_hz[i] / f_x - 1) < 0.01 and m.pole_order[i] == 13, m.pole_order[i]
    assert not fit2.attrs["alias_ambiguous"]
    assert "off-grid" in fit2.attrs["alias_decided_by"]  # the hits were asked, not luck
    # the first fit named both orders of the pole in doubt
    first = int(fit.quality["alias_doubt_order"][0])
    assert {first, int(fit.quality["alias_doubt_alternative"][0])} == {11, 13}
    assert "off-grid" in fit2.attrs["between_error_source"]
    assert fit2.model.grid_steps == 24 and fit2.phi_deg.size == 24  # held out of the bank
    assert fit2.quality["off_grid_error"].size == 2 * len(asked)  # and their mirrors
    mid = midpoints(15.0)
    e = band_error(
        m.response(mid), shell.impulse_response(mid, FS, fit2.ir.shape[1]), FS, fit2.band_hz
    )
    true_between = float(np.sqrt(np.mean(e**2)))
    assert true_between < 0.1 < fit.attrs["alias_spread"]
    # what the off-grid hits measure: the model's true error at their angles
    q = fit2.quality["off_grid_phi_deg"]
    e_q = band_error(
        m.response(q), shell.impulse_response(q, FS, fit2.ir.shape[1]), FS, fit2.band_hz
    )
    assert 1 / 1.5 < fit2.attrs["between_error_off_grid"] / np.sqrt(np.mean(e_q**2)) < 1.5
    lo, hi = fit2.attrs["between_error_range"]
    assert lo <= true_between <= hi


def _true_between(fit, shell, step=15.0):
    """The true between-position error: the RMS at 1/4, 1/2 and 3/4 of each step."""
    q = between_angles(step)
    truth = shell.impulse_response(q, FS, fit.ir.shape[1])
    return float(np.sqrt(np.mean(band_error(fit.model.response(q), truth, FS, fit.band_hz) ** 2)))


@pytest.mark.parametrize("shell", ["flat", "breathing"])
def test_off_grid_hits_give_the_error_round_the_circle(shell):
    """Three hits off a 15 deg grid (44.5, 127.5 and 235.5 deg: one 0.03 step from a grid
    point, which measures the grid's error, not the error between). The error at those
    angles is 0.57-0.58 of the true RMS round the circle (the field is far from uniform):
    reported as it was before, it is off by more than 1.5x. Scaled round the circle by the
    grid's leave-one-angle-out profile, from the two angles between positions, it is within
    1.5x, and the true error lies in the reported range."""
    shell = thin_ring() if shell == "flat" else thin_ring(breathing_hz=1100.0)
    data = hammer_test(shell, 15.0, off_grid_deg=[44.5, 127.5, 235.5], rng=np.random.default_rng(1))
    fit = fit_bank(data)
    true = _true_between(fit, shell)
    a = fit.attrs
    assert not 1 / 1.5 < a["between_error_off_grid"] / true < 1.5  # what the old rule said
    assert 1 / 1.5 < a["between_error"] / true < 1.5, (a["between_error"], true)
    assert "off-grid angles" in a["between_error_source"]
    assert a["between_error_source"].startswith("4 off-grid")  # 44.5 and its mirror left out
    lo, hi = a["between_error_range"]
    assert lo <= true <= hi and lo < a["between_error"] < hi
    assert "at the off-grid angles" in a["between_summary"]


@pytest.mark.parametrize("name", ["damping falling, amplitude flat", "breathing 1.1 kHz"])
def test_the_nine_hits_the_bank_asks_for_measure_the_error_round_the_circle(name):
    """Fitted again with hits at the nine angles the first fit asks for (one in each 20 deg
    of the half circle), the reported error is within 1.5x of the true RMS round the circle
    (with the three default hits of before: 1.85x and 1.66x on these members) and the true
    error lies in the narrower range."""
    from shell_family import family

    shell = family()[name]
    first = fit_bank(hammer_test(shell, 15.0, rng=np.random.default_rng(0)))
    asked = [float(a) for a in first.attrs["between_suggested_angles_deg"]]
    assert len(asked) == 9
    fit = fit_bank(hammer_test(shell, 15.0, off_grid_deg=asked, rng=np.random.default_rng(0)))
    a = fit.attrs
    true = _true_between(fit, shell)
    assert 1 / 1.5 < a["between_error"] / true < 1.5, (a["between_error"], true)
    assert "spread round the circle" in a["between_error_source"]
    lo, hi = a["between_error_range"]
    assert lo <= true <= hi and hi / lo < 2.0


def test_without_off_grid_hits_no_number_and_a_warning_names_angles(caplog):
    """A grid alone cannot tell the error between positions (its leave-one-angle-out error
    is 0.3-7.5 times the truth over the family's grids): no number is reported, the range
    holds the truth, and the warning names nine angles between positions (one in each
    20 deg of the half circle) and how to hit them."""
    shell = thin_ring(orders=range(2, 19))
    with caplog.at_level(logging.WARNING, logger="millac"):
        fit = fit_bank(hammer_test(shell, 15.0, rng=np.random.default_rng(4)))
    a = fit.attrs
    assert np.isnan(a["between_error"])
    assert a["between_error_source"] == "not measured (no off-grid hits)"
    assert "not measured" in a["between_summary"]
    lo, hi = a["between_error_range"]
    assert lo <= _true_between(fit, shell) <= hi
    text = caplog.text
    assert "error between hammer positions is not measured" in text, text
    asked = [float(x) for x in re.search(r"hit at phi = ([\d., ]+) deg", text).group(1).split(",")]
    assert len(asked) == 9 and asked[0] == 3.75  # one per 20 deg, from next to the mic
    u = np.mod(np.array(asked) / 15.0, 1.0)
    assert np.all((u > 0.2) & (u < 0.8)), asked
    assert np.unique((np.array(asked) // 20.0).astype(int)).size == 9
    assert "5 hits each as on the grid" in text
    assert_allclose(a["between_suggested_angles_deg"], asked)


def test_split_doublets_and_breathing_mode_keep_one_order_each():
    """Split pairs (1-2 %, off the microphone's axis: the full circle is fitted, cos and
    sin) and a breathing mode at 1.1 kHz among the flexural modes: every mode is found,
    both modes of a pair take their order, and the breathing mode order 0."""
    shell = thin_ring(
        orders=range(2, 19),
        split=(0.01, 0.02),
        split_axis_deg=20.0,
        breathing_hz=1100.0,
        zeta0=0.003,
        seed=3,
    )
    fit = fit_bank(hammer_test(shell, 15.0, rng=np.random.default_rng(3)))
    assert not fit.attrs["symmetric"]
    matched = _matched(fit, shell, tol=0.004)
    wrong = [
        (float(fit.model.pole_hz[i]), int(fit.model.pole_order[i]), n)
        for i, n, _, _ in matched
        if fit.model.pole_order[i] != n
    ]
    assert not wrong, wrong
    # every mode in the band is found (a pair narrower than its damping by one pole)
    seen = {j for *_, j in matched}
    by_pole = {}
    for i, _, _, j in matched:
        by_pole.setdefault(i, set()).add(j)
    # the modes the microphone hears: a mode about the axis a is heard as cos(n a) (its
    # cos mode) or sin(n a) (its sin mode): order 18 about 20 deg has no sin mode there
    na = np.deg2rad(shell.axis_deg * shell.order)
    heard = np.where(shell.kind == 1, np.abs(np.sin(na)), np.abs(np.cos(na))) > 0.3
    in_band = np.flatnonzero((shell.f_hz < fit.band_hz[1]) & (shell.f_hz > 20.0) & heard)
    partner = {}
    for j in in_band:
        same = np.flatnonzero((shell.order == shell.order[j]) & (np.arange(shell.order.size) != j))
        partner[j] = int(same[0]) if same.size else None
    found = set(seen)
    for j in in_band:
        p = partner[j]
        if j not in found and p is not None and p in found:
            sep = abs(np.log(shell.f_hz[j] / shell.f_hz[p]))
            if sep < 3 * shell.zeta_eff[j]:
                found.add(j)  # unresolved pair: one pole for both
    missing = sorted(set(in_band.tolist()) - found)
    assert not missing, [(int(shell.order[j]), float(shell.f_hz[j])) for j in missing]
    # both modes of a resolved pair (split > 3 x damping) take the pair's order
    resolved = [
        j
        for j in in_band
        if partner[j] is not None
        and abs(np.log(shell.f_hz[j] / shell.f_hz[partner[j]])) > 3 * shell.zeta_eff[j]
    ]
    assert len(resolved) >= 6
    assert all(j in seen for j in resolved)
    # the breathing mode: order 0
    j0 = int(np.flatnonzero(shell.order == 0)[0])
    assert any(j == j0 and fit.model.pole_order[i] == 0 for i, _, _, j in matched)


def test_exact_synthesis_through_the_modal_bank_equals_the_per_contact_sum(issue_fit, rng):
    """The issue shell's bank holds orders up to 40 and more (the grid's Nyquist order is
    12): Eq. 17 at exact angles through it, with enough load orders, equals the sum
    contact by contact with the model's own response, and fewer orders say what they
    leave out."""
    _, _, fit = issue_fit
    model = ModalModel(
        fit.model.order, fit.model.kind, fit.model.order_ir[:, :400], FS, fit.band_hz
    )
    n_max = int(model.order.max())
    assert n_max > 2 * 12
    n_s, n_c = 600, 60
    k = rng.integers(0, n_s, n_c)
    theta = rng.uniform(0.0, 360.0, n_c)
    f = rng.uniform(1.0, 10.0, n_c)
    orders = np.zeros((n_s, 2, n_max + 1))
    v = order_vectors(theta, n_max)
    np.add.at(orders, k, (f[:, None] * v).reshape(n_c, 2, n_max + 1))
    mics = [7.5, 100.0]
    p = synthesize_exact(orders, FS, model, mics)
    ref = naive_contact_synth(k, theta, f, lambda phi: model.response([phi])[0], FS, mics, n_s)
    assert_allclose(p, ref, rtol=0, atol=1e-6 * np.abs(ref).max())
    _, left_all = bank_orders(model, n_max)
    _, left_36 = bank_orders(model, 36)
    assert left_all < 1e-20 and left_36 > 1e-3  # orders 37-40 carry energy: said so


def test_resolve_prefers_the_consistent_law_over_the_strongest_poles():
    """Poles of orders 2-24 on a 24-step grid (classes 0-12), given as (frequency, class):
    each takes its true order, not the class's own."""
    n = np.arange(2, 25)
    f = ring_hz(n)
    cls = np.where(n <= 12, n, 24 - n)
    res = resolve(f, cls, np.ones(n.size, bool), 24, 96)
    assert_allclose(res.order, n)
    assert abs(res.law[1] - 1.0) < 0.02 and not res.doubt


def test_split_grid_finds_the_grid_and_the_hits_off_it():
    grid = np.arange(0.0, 360.0, 15.0)
    on = split_grid(np.sort(np.r_[grid, 40.0, 97.5, 158.0]))
    assert on.sum() == 24 and (~on).sum() == 3
    assert split_grid(grid).all()
    assert split_grid(np.array([0.0, 10.0, 25.0, 200.0, 311.0])) is None


def test_synth_says_which_method_and_repeats_the_doubt(tmp_path, rng, caplog):
    """synth's summary names the method between positions and the bank's own verdict; a
    bank whose orders are in doubt makes synth warn."""
    from test_modal_bank import _write_sim

    from millacoustic import schema
    from millacoustic.synthesis.stage import synth

    phi_bank = np.arange(0.0, 360.0, 30.0)
    order = np.array([0, 2, 3, 5])
    g = rng.standard_normal((order.size, 100)) * np.exp(-np.arange(100) / 20.0)
    model = schema.ModalData(order, np.zeros(order.size, np.uint8), g, attrs={"method": "modal"})
    ir = (g.T @ np.cos(np.deg2rad(np.outer(order, phi_bank)))).T
    q = {k: np.zeros(phi_bank.size) for k in schema.QUALITY_FIELDS}
    sim = tmp_path / "sim.h5"
    _write_sim(sim, rng.standard_normal((400, 12)), phi_bank + 15.0, 8000.0)
    for ambiguous in (False, True):
        bank = tmp_path / f"bank_{ambiguous}.h5"
        attrs = {
            "fit_alias_method": "joint",
            # a bank without off-grid hits reports no number, only the grid's range
            "fit_between_error": np.nan if ambiguous else 0.05,
            "fit_between_error_range": np.array([0.02, 0.4] if ambiguous else [0.03, 0.1]),
            "fit_between_error_source": "not measured (no off-grid hits)"
            if ambiguous
            else "6 off-grid angles",
            "fit_alias_ambiguous": ambiguous,
            "fit_alias_spread": 0.3 if ambiguous else 0.0,
            "fit_between_summary": "orders in doubt: 452 Hz (order 11 or 13)",
        }
        schema.write_bank(
            bank, ir, phi_bank, [0.0, 3000.0], 8000.0, quality=q, model=model, attrs=attrs
        )
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="millac"):
            s = synth(sim, bank, tmp_path / f"s_{ambiguous}.h5", mic_theta_deg=[0.0])
        assert s["interp"] == "modal"
        assert "modal model (joint order assignment)" in s["interp_quality"]
        assert ("in doubt" in s["interp_quality"]) == ambiguous
        assert ("in doubt" in caplog.text) == ambiguous
        if ambiguous:
            assert "between-position error not measured" in s["interp_quality"]
            assert "2-40 % from the grid alone" in s["interp_quality"]
            assert "nan" not in s["interp_quality"].lower()
        else:
            assert "between-position error 5 % (within 3-10 %" in s["interp_quality"]


def test_off_grid_estimate_scales_the_hits_by_the_profile():
    """The ratio estimator on made-up numbers: a flat profile gives the RMS of the hits
    between positions (the one next to a grid point left out); a profile twice as high at
    the hits' angles as elsewhere halves it; no hit between positions gives NaN."""
    from millacoustic.tf.between import off_grid_estimate

    phi_bank = np.arange(0.0, 360.0, 15.0)
    e = np.array([0.03, 0.04, 0.10])
    phi = np.array([22.5, 100.0, 120.5])  # u = 0.5, 0.67, 0.03
    est, n = off_grid_estimate(e, phi, np.full(24, 0.2), phi_bank, 15.0)
    assert n == 2
    assert_allclose(est, np.sqrt((0.03**2 + 0.04**2) / 2))
    loo = np.full(24, 0.1)
    loo[[1, 2, 6, 7]] = 0.2  # round 22.5 and 100 deg, within twice the median
    est2, _ = off_grid_estimate(e, phi, loo, phi_bank, 15.0)
    assert_allclose(est2, est / 0.2 * np.sqrt((20 * 0.1**2 + 4 * 0.2**2) / 24))
    est3, n3 = off_grid_estimate(e[2:], phi[2:], loo, phi_bank, 15.0)
    assert n3 == 0 and np.isnan(est3)


def test_the_family_benchmark_lists_a_confidently_wrong_bank():
    """The benchmark's check: far off with no warning is a failure; far off with a
    warning, or near the truth, is not."""
    from benchmarks.bench_bank_family import confidently_wrong

    row = {"true_between": 0.846, "reported": 0.047, "wave": 0.66, "ambiguous": False}
    assert confidently_wrong(row)  # the 30 deg case of issue 24 before the fix
    assert not confidently_wrong({**row, "ambiguous": True})
    assert confidently_wrong({**row, "true_between": 0.1, "reported": 0.1})  # waveform
    assert not confidently_wrong({**row, "true_between": 0.027, "reported": 0.045, "wave": 0.03})
    assert confidently_wrong({**row, "true_between": 0.031, "reported": 0.01, "wave": 0.03})
    # a measured error above BETWEEN_WARN warns: far off in waveform, but said
    assert not confidently_wrong({**row, "true_between": 0.37, "reported": 0.48, "wave": 0.36})


def test_vector_fit_started_from_given_poles_finds_them():
    """``init_poles``: the fit starts there (with no relocation it keeps them), and from
    near two known modes (one sharp and low) it converges to them; a start of the wrong
    size is refused."""
    from millacoustic.tf.vecfit import vector_fit

    f = np.linspace(4.0, 9000.0, 250)
    s = 2j * np.pi * f
    lam = [
        -z * 2 * np.pi * fk + 2j * np.pi * fk * np.sqrt(1 - z * z)
        for fk, z in ((152.0, 0.04), (3000.0, 0.01))
    ]
    F = sum(
        r / (s - p) + np.conj(r) / (s - np.conj(p)) for r, p in zip((3e3, 1e3), lam, strict=True)
    )
    start = np.array(
        [-0.02 * 2 * np.pi * 140 + 2j * np.pi * 140, -0.02 * 2 * np.pi * 2900 + 2j * np.pi * 2900]
    )
    # no relocation: the residues on the start itself (an even start would be 3 and 6 kHz)
    kept = vector_fit(s, F[None, :], 2, n_iter=0, init_poles=start).poles
    assert_allclose(kept[np.argsort(kept.imag)], start)
    fit = vector_fit(s, F[None, :], 2, init_poles=start)
    assert_allclose(np.sort(fit.poles.imag), np.sort(np.imag(lam)), rtol=1e-3)
    assert_allclose(fit(s)[0], F, rtol=1e-6, atol=1e-9 * np.abs(F).max())
    with pytest.raises(ValueError, match="init_poles"):
        vector_fit(s, F[None, :], 3, init_poles=start)


def test_split_grid_keeps_a_coarse_grid_with_many_hits_between_its_positions():
    """Nine validation hits between the 12 positions of a 30 deg grid (43 % of the angles,
    three of them on the 15 deg grid) are off the grid, not holes of a 15 deg grid."""
    grid = np.arange(0.0, 360.0, 30.0)
    hits = np.array([7.5, 15.0, 52.5, 67.5, 75.0, 112.5, 127.5, 135.0, 172.5])
    on = split_grid(np.r_[grid, hits])
    assert on[: grid.size].all() and not on[grid.size :].any()
    half = np.arange(0.0, 181.0, 15.0)  # a half-circle grid and two hits
    on = split_grid(np.r_[half, 40.0, 97.5])
    assert on.sum() == half.size and (~on).sum() == 2


def test_a_large_measured_error_between_positions_warns(caplog):
    """Off-grid hits that the model misses by more than BETWEEN_WARN: a warning names the
    worst angle and what to try."""
    from millacoustic.tf import between as bq

    model = type("M", (), {})()
    model.quality, model.grid_steps = {}, 24
    phi = np.arange(0.0, 360.0, 15.0)
    ir = np.zeros((phi.size, 64))
    ir[:, 0] = 1.0
    off_phi = np.array([22.5, 82.5])
    off_ir = np.zeros((2, 64))
    off_ir[:, 0] = 1.0
    model.response = lambda p: np.where(np.asarray(p)[:, None] > 50, 0.4, 1.0) * off_ir[:1]
    with caplog.at_level(logging.WARNING, logger="millac"):
        attrs, _ = bq.between_quality(
            model, ir, phi, 1000.0, (1.0, 400.0), off_phi, off_ir, np.full(24, 0.1), None, "x"
        )
    assert attrs["between_error"] > bq.BETWEEN_WARN
    assert "misses the off-grid hits" in caplog.text and "phi = 82.5 deg" in caplog.text


def test_a_low_mode_narrower_than_a_bin_is_refitted_when_lacking():
    """Order 2 at 8.6 Hz on a shell with damping rising and amplitudes falling (the family
    member, seed 5, the nine hits the bank asks for): the first class fit leaves it without
    a pole, and the window that looks for a lacking mode (+-3 % of 8.6 Hz) fell between
    bins 1.2 Hz apart, so it was never refitted: 115 % between positions. Now order 2 is in
    the model and the error is that of the other seeds."""
    from shell_family import family

    from millacoustic.tf.between import default_angles

    shell = family()["damping rising, amplitude falling"]
    data = hammer_test(shell, 15.0, off_grid_deg=default_angles(15.0), rng=np.random.default_rng(5))
    fit = fit_bank(data)
    assert 2 in set(int(n) for n in fit.model.order)
    assert _true_between(fit, shell) < 0.05
