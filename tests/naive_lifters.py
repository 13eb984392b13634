"""Brute-force twin of the lifter geometry (millacoustic.dem.geometry.lifter_gap): the
profile's outline drawn densely from its description (faces, top, fillets constructed
on the corner's bisector), the distance to the nearest drawn point, and inside-or-out by
ray casting. Obviously correct and slow."""

from __future__ import annotations

import numpy as np


def _arc(centre, radius, a_from, a_to, step):
    n = max(2, int(np.ceil(abs(a_to - a_from) * radius / step)) + 1)
    a = np.linspace(a_from, a_to, n)
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)


def _line(p, q, step):
    p, q = np.asarray(p, float), np.asarray(q, float)
    n = max(2, int(np.ceil(np.hypot(*(q - p)) / step)) + 1)
    u = np.linspace(0.0, 1.0, n)[:, None]
    return p + u * (q - p)


def _fillet(corner, d1, d2, rt):
    """Fillet of radius rt in the corner between the edges leaving ``corner`` along the
    unit vectors d1, d2: centre on the bisector at rt / sin(half angle), tangent points
    the centre's feet on the two edges."""
    corner, d1, d2 = (np.asarray(v, float) for v in (corner, d1, d2))
    half = 0.5 * np.arccos(np.clip(d1 @ d2, -1.0, 1.0))
    bis = (d1 + d2) / np.hypot(*(d1 + d2))
    c = corner + bis * rt / np.sin(half)
    t1 = corner + d1 * ((c - corner) @ d1)
    t2 = corner + d2 * ((c - corner) @ d2)
    return c, t1, t2


def outline_local(profile, height, thickness, angle_deg, top_r, step=2e-5):
    """Closed outline in the lifter's (s, q) frame (s along the axis from the foot centre,
    q across) as ``(points, face)``: ``face`` False on the foot below the shell."""
    if profile == "round":
        rb = 0.5 * height
        pts = _arc((rb, 0.0), rb, 0.0, 2 * np.pi, step)
        return pts, np.ones(len(pts), bool)
    a = np.radians(angle_deg)
    hw = 0.5 * thickness
    if profile == "rectangular":
        s_top = height / np.sin(a)
        half_bot = hw
        face_dir = np.array([-1.0, 0.0])  # down the face from the top corner (q > 0 side)
    else:  # trapezoid: radial, top hw at height, faces at angle a to the tangent
        s_top = height
        half_bot = hw + (height + thickness) / np.tan(a)
        face_dir = np.array([-np.sin(a), np.cos(a)])
    s_bot = -thickness
    corner = np.array([s_top, hw])
    parts, faces = [], []

    def add(p, face=True):
        parts.append(p)
        faces.append(np.full(len(p), face))

    top_dir = np.array([0.0, -1.0])
    if top_r > 0:
        c, t_top, t_face = _fillet(corner, top_dir, face_dir, top_r)
        a_top = np.arctan2(*(t_top - c)[::-1])
        a_face = np.arctan2(*(t_face - c)[::-1])
        arc = _arc(c, top_r, a_face, a_top, step)
    else:
        t_top = t_face = corner
        arc = corner[None, :]
    foot = np.array([s_bot, half_bot]) if profile == "trapezoid" else np.array([s_bot, hw])
    # right half (q >= 0): foot corner, face, fillet, top to the centre line; then mirror
    right = [_line(foot, t_face, step), arc, _line(t_top, (s_top, 0), step)]
    for p in right:
        add(p)
    for p in right[::-1]:
        add(p[::-1] * np.array([1.0, -1.0]))
    add(_line(foot * np.array([1.0, -1.0]), foot, step), face=False)
    return np.concatenate(parts), np.concatenate(faces)


def _inside(poly, x):
    """Ray casting: is the point x inside the closed polygon ``poly`` (n, 2)?"""
    p0, p1 = poly, np.roll(poly, -1, axis=0)
    crosses = (p0[:, 1] > x[1]) != (p1[:, 1] > x[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = p0[:, 0] + (x[1] - p0[:, 1]) * (p1[:, 0] - p0[:, 0]) / (p1[:, 1] - p0[:, 1])
    return bool(np.count_nonzero(crosses & (xs > x[0])) % 2)


def lifter_frame(R, theta, profile, angle_deg):
    """Foot centre, axis and across unit vectors (mill frame) of the lifter at ``theta``."""
    er = np.array([np.sin(theta), -np.cos(theta)])  # outward radial
    tan = np.array([np.cos(theta), np.sin(theta)])
    a = np.radians(angle_deg) if profile == "rectangular" else 0.5 * np.pi
    axis = np.cos(a) * tan - np.sin(a) * er
    return R * er, axis, np.array([-axis[1], axis[0]])


def gap(x, r, R, theta, profile, height, thickness, angle_deg, top_r, outline=None):
    """``(gap, normal, contact point, on_face)`` of a ball at x (mill frame) by brute
    force (the distance to the drawn outline as a polyline); ``on_face`` False where the nearest outline point is the foot under the
    shell."""
    pts_l, face = (
        outline
        if outline is not None
        else outline_local(profile, height, thickness, angle_deg, top_r)
    )
    b, ax, ac = lifter_frame(R, theta, profile, angle_deg)
    pts = b + pts_l[:, :1] * ax + pts_l[:, 1:] * ac
    # the nearest point of each segment of the closed polyline, then the nearest of all
    p0, p1 = pts, np.roll(pts, -1, axis=0)
    e = p1 - p0
    u = np.clip(
        np.einsum("ij,ij->i", x - p0, e) / np.maximum(np.einsum("ij,ij->i", e, e), 1e-30), 0, 1
    )
    near = p0 + u[:, None] * e
    d = np.hypot(*(x - near).T)
    k = int(np.argmin(d))
    inside = _inside(pts, x)
    n = (x - near[k]) / d[k] * (-1.0 if inside else 1.0)
    return (-d[k] if inside else d[k]) - r, n, near[k], bool(face[k] and face[(k + 1) % len(face)])
