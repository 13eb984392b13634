"""Lifter profiles (``mill.lifters.profile``): the closed-form contact geometry against a
brute-force distance to the densely drawn outline (tests/naive_lifters.py), a ball
against each face, the top and the rounded edge, and a ball at rest on them in the DEM."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dem_helpers import PAPER_CONTACT
from naive_lifters import gap as naive_gap
from naive_lifters import lifter_frame, outline_local

from millacoustic.config import from_dict
from millacoustic.dem.engine import Engine, Scene
from millacoustic.dem.geometry import PROFILES, lifter_gap
from millacoustic.errors import ConfigError

R, RB = 0.762, 0.0253

CASES = [  # profile, height, thickness, angle_deg, top_radius
    ("rectangular", 0.05, 0.05, 90.0, 0.0),
    ("rectangular", 0.05, 0.012, 75.0, 0.004),
    ("rectangular", 0.05, 0.05, 90.0, 0.025),
    ("round", 0.05, 0.012, 90.0, 0.0),
    ("trapezoid", 0.05, 0.02, 60.0, 0.008),
    ("trapezoid", 0.06, 0.03, 75.0, 0.0),
]


def _kernel(x, r, theta, profile, h, w, ang, top):
    a = math.radians(ang)
    g, n0, n1, c0, c1 = lifter_gap(
        x[0], x[1], r, R, math.sin(theta), math.cos(theta), math.cos(a), math.sin(a),
        h, w, float(PROFILES[profile]), top,
    )  # fmt: skip
    return g, np.array([n0, n1]), np.array([c0, c1])


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[3]:g}-{c[4]:g}")
def test_gap_normal_and_point_match_the_brute_force_outline(case, rng):
    prof, h, w, ang, top = case
    theta = math.radians(33.0)
    outline = outline_local(prof, h, w, ang, top)
    b, ax, ac = lifter_frame(R, theta, prof, ang)
    n_in = n_out = 0
    for _ in range(300):
        x = b + ax * rng.uniform(-0.01, h + 0.04) + ac * rng.uniform(-0.07, 0.07)
        if np.hypot(*x) > R - 1e-3:  # ball centres stay inside the shell
            continue
        g0, n_ref, c_ref, on_face = naive_gap(x, RB, R, theta, prof, h, w, ang, top, outline)
        if not on_face:
            continue
        g, n, c = _kernel(x, RB, theta, prof, h, w, ang, top)
        # the outline's chords of 2e-5 m sag 6e-9 m on the smallest fillet and turn by
        # 2.5e-3 rad from one to the next
        np.testing.assert_allclose(g, g0, atol=2e-8)
        np.testing.assert_allclose(c, c_ref, atol=2e-5)
        if abs(g0 + RB) > 1e-3:
            np.testing.assert_allclose(n, n_ref, atol=3e-3)
        n_in += g0 < -RB
        n_out += g0 > -RB
    assert n_in > 10 and n_out > 100  # both sides of the outline were tried


def test_sharp_rectangle_is_the_old_kernel_bit_for_bit(rng):
    """profile rectangular with top_radius 0 (the default) reproduces the bar kernel
    as it was before profiles (an independent clamp to the bar's box)."""
    theta, h, w, ang = 0.4, 0.05, 0.012, 75.0
    a = math.radians(ang)
    b, ax, ac = lifter_frame(R, theta, "rectangular", ang)
    for _ in range(200):
        x = b + ax * rng.uniform(-0.01, 0.09) + ac * rng.uniform(-0.05, 0.05)
        s, q = (x - b) @ ax, (x - b) @ ac
        sc, qc = np.clip(s, -w, h / math.sin(a)), np.clip(q, -w / 2, w / 2)
        if sc == s and qc == q:
            continue
        c = b + sc * ax + qc * ac
        g, n, cc = _kernel(x, RB, theta, "rectangular", h, w, ang, 0.0)
        np.testing.assert_allclose(g, np.hypot(*(x - c)) - RB, rtol=0, atol=1e-15)
        np.testing.assert_allclose(cc, c, rtol=0, atol=1e-15)


def _faces(prof, h, w, ang, top):
    """Closed-form surface points of a lifter standing at the bottom (theta = 0; foot at
    (0, -R), axis +y): ``name -> (point on the surface, outward normal)``."""
    a = math.radians(ang)
    if prof == "round":
        rb = 0.5 * h
        c = np.array([0.0, -R + rb])
        out = {}
        for name, phi in (("top", 90.0), ("shoulder", 30.0), ("flank", -20.0)):
            nrm = np.array([math.cos(math.radians(phi)), math.sin(math.radians(phi))])
            out[name] = (c + rb * nrm, nrm)
        return out
    ta = math.tan(0.5 * a)  # the fillet's tangent point is top * tan(a / 2) from the corner
    # the trapezoid's (and radial bar's) right face: outward normal (sin a, cos a) in (x, y)
    face_n = np.array([math.sin(a), math.cos(a)])
    y_top = -R + h
    corner = np.array([0.5 * w, y_top])
    y_mid = -R + 0.7 * h  # a ball on it stays clear of the shell
    out = {
        "top": (np.array([0.25 * w - 0.5 * top * ta, y_top]), np.array([0.0, 1.0])),
        "face": (
            corner + (y_top - y_mid) / math.sin(a) * np.array([math.cos(a), -math.sin(a)]),
            face_n,
        ),
    }
    if top > 0:
        # fillet centre: top below the top line, top from the face; its edge at mid-arc
        centre = np.array([0.5 * w - top * ta, y_top - top])
        mid = np.array([math.sin(0.5 * a), math.cos(0.5 * a)])
        out["edge"] = (centre + top * mid, mid)
    return out


@pytest.mark.parametrize(
    "case",
    [
        ("rectangular", 0.05, 0.05, 90.0, 0.0),
        ("rectangular", 0.05, 0.05, 90.0, 0.01),
        ("trapezoid", 0.05, 0.02, 60.0, 0.008),
        ("round", 0.05, 0.012, 90.0, 0.0),
    ],
    ids=lambda c: f"{c[0]}-{c[4]:g}",
)
@pytest.mark.parametrize("overlap", [0.0, 1e-4, 2e-3])
def test_a_ball_against_each_face_top_and_edge_has_the_closed_form(case, overlap):
    prof, h, w, ang, top = case
    for name, (point, nrm) in _faces(prof, h, w, ang, top).items():
        x = point + (RB - overlap) * nrm
        g, n, c = _kernel(x, RB, 0.0, prof, h, w, ang, top)
        np.testing.assert_allclose(g, -overlap, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(n, nrm, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(c, point, atol=1e-12, err_msg=name)


def _resting(prof, h, w, ang, top, where, dt=5e-5):
    """One frictionless ball (k_n 1e4) laid on a lifter's ``where`` surface turned to face up, with its
    static overlap m g / k_n; returns (displacement after 0.2 s, overlap, normal)."""
    m = 490.0 * 4.0 / 3.0 * math.pi * RB**3
    point, nrm = _faces(prof, h, w, ang, top)[where]
    tilt = math.atan2(nrm[0], nrm[1])  # turn the lifter by this about the axis: nrm -> up
    c, s = math.cos(tilt), math.sin(tilt)
    rot = np.array([[c, -s], [s, c]])
    delta = m * 9.81 / 1e4
    x = rot @ (point + (RB - delta) * nrm)
    scene = Scene(
        radius=np.full(1, RB), mass=np.full(1, m), R=R, length=0.3, dims=2, omega=0.0,
        gravity=(0.0, -9.81, 0.0), k_n=1e4, k_t=2e4, zeta_n=0.3, zeta_t=0.4, mu=0.0,
        clamp=True, dt=dt, lifters=(1, h, w, ang, math.degrees(tilt)),
        lifter_profile=prof, lifter_top_radius=top,
    )  # fmt: skip
    eng = Engine(scene, np.array([[x[0], x[1], 0.0]]))
    eng.step(4000)
    p = eng.pos[0, :2]
    g, n, _ = _kernel(rot.T @ p, RB, 0.0, prof, h, w, ang, top)
    return np.hypot(*(p - x)), -g, rot @ n, delta


@pytest.mark.parametrize(
    "case, where",
    [
        (("rectangular", 0.05, 0.05, 90.0, 0.0), "top"),
        (("rectangular", 0.05, 0.05, 90.0, 0.0), "face"),
        (("rectangular", 0.05, 0.05, 90.0, 0.01), "edge"),
        (("trapezoid", 0.05, 0.02, 60.0, 0.008), "face"),
        (("trapezoid", 0.05, 0.02, 60.0, 0.008), "edge"),
        (("round", 0.05, 0.012, 90.0, 0.0), "top"),
    ],
    ids=lambda c: c if isinstance(c, str) else c[0],
)
def test_a_ball_at_rest_on_each_surface_stays_with_the_static_overlap(case, where):
    moved, overlap, n, delta = _resting(*case, where)
    assert moved < 1e-6
    np.testing.assert_allclose(overlap, delta, rtol=1e-3)
    np.testing.assert_allclose(n, [0.0, 1.0], atol=1e-6)


BASE = {
    "mill": {"diameter_m": 1.524, "length_m": 0.305, "speed_rpm": 24.0},
    "charge": {"count": 10, "ball_diameter_m": 0.0506, "ball_density_kg_m3": 490.0},
    "contact": PAPER_CONTACT,
    "simulation": {"duration_s": 1.0},
}


def _cfg(**lifters):
    d = {k: dict(v) for k, v in BASE.items()}
    d["mill"]["lifters"] = {"count": 12, "height_m": 0.05, "thickness_m": 0.05, **lifters}
    return from_dict(d, source="t.yaml")


def test_profile_keys_reach_the_scene():
    cfg = _cfg(profile="trapezoid", angle_deg=70.0, thickness_m=0.02, top_radius_m=0.005)
    lf = cfg.mill.lifters
    assert (lf.profile, lf.top_radius_m, lf.angle_deg) == ("trapezoid", 0.005, 70.0)
    assert _cfg().mill.lifters.profile == "rectangular"


@pytest.mark.parametrize(
    "lifters, words",
    [
        ({"profile": "hexagon"}, ["mill.lifters.profile", "hexagon", "round"]),
        ({"profile": "round", "angle_deg": 70.0}, ["angle_deg = 70.0", "round bar", "90"]),
        ({"profile": "round", "top_radius_m": 0.01}, ["top_radius_m = 0.01", "height_m / 2"]),
        ({"profile": "trapezoid", "angle_deg": 120.0}, ["angle_deg = 120.0", "[15, 90]"]),
        ({"profile": "trapezoid", "angle_deg": 20.0, "height_m": 0.2}, ["foot", "pitch"]),
        ({"top_radius_m": 0.03}, ["top_radius_m = 0.03", "allowed [0, 0.025]"]),
        (
            {"profile": "trapezoid", "thickness_m": 0.02, "angle_deg": 60.0, "top_radius_m": 0.02},
            ["top_radius_m = 0.02", "allowed [0, 0.01732]"],
        ),
        ({"top_radius_m": -0.01}, ["top_radius_m", "-0.01"]),
    ],
)
def test_bad_profiles_are_refused_with_the_key_value_and_range(lifters, words):
    with pytest.raises(ConfigError) as e:
        _cfg(**lifters)
    msg = str(e.value)
    assert "t.yaml" in msg
    for word in words:
        assert word in msg
