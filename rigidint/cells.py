"""Drawable geometry: particle cells, force segments and wavy crack lines (paper Figs. 2, 4-8).

A particle's cell is its influence disk (radius R = beta r) cut by the chord line of every pair
whose influence circles cross (notch-cut pairs too). Each chord lies on the radical axis of the two
circles, so cells never overlap; where a particle has no neighbor the cell keeps its arc.
"""

from __future__ import annotations

import numpy as np

from .specimen import Specimen

ARC_POINTS = 48  # polygon resolution of a full influence circle


def particle_cells(spec: Specimen, particles: np.ndarray | None = None) -> list[np.ndarray]:
    """Convex polygons (K, 2), counter-clockwise, one per particle (all, or ``particles``)."""
    p, net = spec.packing, spec.network
    R = net.beta * p.r
    ids = np.arange(p.n) if particles is None else np.asarray(particles)
    # half-planes of each particle: (x - x_i) . n <= a_i for i, (x - x_j) . (-n) <= a_j for j
    owner = np.concatenate([net.i, net.j])
    normal = np.concatenate([net.n, -net.n])
    offset = np.concatenate([net.a_i, net.a_j])
    order = np.argsort(owner, kind="stable")
    ptr = np.concatenate([[0], np.cumsum(np.bincount(owner, minlength=p.n))])
    owner, normal, offset = owner[order], normal[order], offset[order]
    theta = np.linspace(0, 2 * np.pi, ARC_POINTS, endpoint=False)
    unit = np.column_stack([np.cos(theta), np.sin(theta)])
    out = []
    for k in ids.tolist():
        poly = unit * R[k]
        for e in range(ptr[k], ptr[k + 1]):
            poly = _clip(poly, normal[e], offset[e])
            if len(poly) < 3:
                break
        out.append(poly + p.x[k])
    return out


def _clip(poly: np.ndarray, n: np.ndarray, a: float) -> np.ndarray:
    """Sutherland-Hodgman: keep the part of a convex polygon with x . n <= a."""
    s = poly @ n - a
    inside = s <= 0
    if inside.all():
        return poly
    if not inside.any():
        return poly[:0]
    pts = []
    m = len(poly)
    for q in range(m):
        p0, p1, s0, s1 = poly[q], poly[(q + 1) % m], s[q], s[(q + 1) % m]
        if s0 <= 0:
            pts.append(p0)
        if (s0 <= 0) != (s1 <= 0):
            pts.append(p0 + (p1 - p0) * (s0 / (s0 - s1)))
    return np.array(pts)


def chord_ends(spec: Specimen, ids: np.ndarray) -> np.ndarray:
    """(n, 2, 2): the two ends of each interface's chord (its drawn "area")."""
    nid = spec.network_id[ids]
    c, n, A = spec.network.c[nid], spec.network.n[nid], spec.network.A[nid]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    half = (A / 2)[:, None] * t
    return np.stack([c - half, c + half], axis=1)


def center_segments(spec: Specimen, ids: np.ndarray) -> np.ndarray:
    """(n, 2, 2): center-to-center segments x_i -> x_j, how the paper draws interface forces."""
    x = spec.packing.x
    return np.stack([x[spec.i[ids]], x[spec.j[ids]]], axis=1)


def crack_lines(
    spec: Specimen, ids: np.ndarray, points: int = 13, waves: float = 1.5, amplitude: float = 0.12
) -> np.ndarray:
    """(n, points, 2): a wavy polyline along each cracked interface's chord (paper's symbol)."""
    ends = chord_ends(spec, ids)
    nid = spec.network_id[ids]
    n = spec.network.n[nid]
    A = spec.network.A[nid]
    s = np.linspace(0.0, 1.0, points)
    base = ends[:, :1, :] + s[None, :, None] * (ends[:, 1:, :] - ends[:, :1, :])
    wave = amplitude * A[:, None] * np.sin(2 * np.pi * waves * s)[None, :]
    return base + wave[:, :, None] * n[:, None, :]


def polyline_segments(lines: np.ndarray) -> np.ndarray:
    """(n, K, 2) polylines -> (n*(K-1), 2, 2) segments."""
    if lines.size == 0:
        return np.zeros((0, 2, 2))
    return np.stack([lines[:, :-1], lines[:, 1:]], axis=2).reshape(-1, 2, 2)


FORCE_LEVELS = (0.4, 0.6, 0.8)  # paper: dotted > 40 %, dashed > 60 %, solid > 80 % of strength


def force_levels(ratio: np.ndarray, cracked: np.ndarray, gone: np.ndarray) -> list[np.ndarray]:
    """Interface ids in each band [0.4, 0.6), [0.6, 0.8), [0.8, inf) of Qn / R_v."""
    ok = ~(cracked | gone)
    lv = FORCE_LEVELS
    return [
        np.flatnonzero(ok & (ratio >= lv[0]) & (ratio < lv[1])),
        np.flatnonzero(ok & (ratio >= lv[1]) & (ratio < lv[2])),
        np.flatnonzero(ok & (ratio >= lv[2])),
    ]
