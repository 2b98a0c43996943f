"""Inspection by click: what lies under a point of the specimen, and its numbers at an event."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rigidint.model.cells import chord_ends
from rigidint.model.specimen import Specimen
from rigidint.solve.engine import State
from rigidint.solve.events import Event

from .units import Units

CHORD_PICK = 0.18  # a click this close to a chord (in particle radii) picks the interface


@dataclass(frozen=True)
class Pick:
    kind: str  # "particle" or "interface"
    id: int


def ray_to_plane(origin, direction) -> tuple[float, float] | None:
    """(x, y) where a click's ray meets the specimen's plane z = 0 (None: parallel to it)."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    if abs(d[2]) < 1e-12:
        return None
    t = -o[2] / d[2]
    return float(o[0] + t * d[0]), float(o[1] + t * d[1])


def _distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) distance from point p to the segments a -> b ((n, 2) each)."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0, 1)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


CENTRE_PICK = 0.4  # a click this close to a centre (in its particle's radii) picks the particle


def pick(
    spec: Specimen,
    xy: tuple[float, float],
    tol: float | None = None,
    bands: np.ndarray | None = None,
    moved=None,
) -> Pick | None:
    """The interface whose chord, or force band (centre to centre: ``bands``, the interface
    ids drawn as bands), passes within ``tol`` (in) of ``xy``, the nearest one; else the
    particle whose cell holds ``xy`` (power distance to the discs), always the particle near
    its centre, where its bands meet; None outside the specimen. ``tol`` None: CHORD_PICK of the
    particle's radius. ``moved``: the drawn deformation (a ``layers.Deformation``), whose moved
    centres, chords and bands are what the click is measured to."""
    x = spec.packing.x if moved is None else moved.centres
    r = spec.packing.r
    p = np.asarray(xy, float)
    W, H = spec.packing.width, spec.packing.height
    if not (-0.05 * W <= p[0] <= 1.05 * W and -0.05 * H <= p[1] <= 1.05 * H):
        return None
    d2 = np.sum((x - p) ** 2, axis=1)
    power = d2 - r**2
    k = int(np.argmin(power))
    far = d2[k] > (2.5 * r[k]) ** 2
    tol = CHORD_PICK * r[k] if tol is None else tol
    near = np.flatnonzero(d2 <= (2.5 * r.max() + tol) ** 2)  # (a band's ends lie this close)
    ids = np.flatnonzero(np.isin(spec.i, near) | np.isin(spec.j, near))
    if d2[k] <= (CENTRE_PICK * r[k]) ** 2:
        ids = ids[:0]
    if len(ids):
        ends = chord_ends(spec, ids) if moved is None else moved.chords(ids)  # (n, 2, 2)
        dist = _distance(p, ends[:, 0], ends[:, 1])
        if bands is not None and len(bands):
            band = np.isin(ids, bands)
            to_band = _distance(p, x[spec.i[ids]], x[spec.j[ids]])
            dist = np.where(band, np.minimum(dist, to_band), dist)
        q = int(np.argmin(dist))
        if dist[q] <= tol:
            return Pick("interface", int(ids[q]))
    return None if far else Pick("particle", k)


def cracked_at(history: tuple[Event, ...], iface: int) -> int:
    """The event at which ``iface`` cracked (0: not yet)."""
    for ev in history:
        if iface in ev.cracked:
            return ev.index
    return 0


def describe(spec: Specimen, state: State, history: tuple[Event, ...], sel: Pick, u: Units) -> str:
    """Markdown: the picked particle's or interface's numbers at the state's event."""
    k = state.event
    if sel.kind == "particle":
        p = sel.id
        x, y = spec.packing.x[p]
        r = spec.packing.r[p]
        ux, uy, om = state.u[p]
        ids = np.flatnonzero((spec.i == p) | (spec.j == p))
        cracked = [int(q) for q in ids if state.cracked[q]]
        status = "broke away" if not state.active[p] else "carries load"
        if not spec.kept[p]:
            status = "carries nothing (pruned)"
        lines = [
            f"**Particle {p}** at event {k} ({status})",
            f"radius {u.L(r)}, centre ({u.L(x)}, {u.L(y)})",
            f"displacement u_x = {u.W(ux)}, u_y = {u.W(uy)}, rotation {om:.4g} rad",
            f"{len(ids)} interfaces: "
            + ", ".join(str(int(q)) for q in ids[:24])
            + (" ..." if len(ids) > 24 else ""),
            f"cracked: {', '.join(map(str, cracked)) if cracked else 'none'}",
        ]
        return "  \n".join(lines)
    q = sel.id
    net = spec.network
    nid = spec.network_id[q]
    at = cracked_at(history[:k], q)
    Rv = spec.strength[q]
    lines = [
        f"**Interface {q}** between particles {spec.i[q]} and {spec.j[q]}, at event {k}",
        f"A = {u.L(net.A[nid])}, h = {u.L(net.h[nid])}",
        f"k_n = {spec.kn[q] * u.stiffness_f:.4g} {u.stiffness}, "
        f"k_t = {spec.kt[q] * u.stiffness_f:.4g} {u.stiffness}",
        f"R_v = {u.F(Rv)}",
        f"Q_n / R_v = {state.ratio[q]:.3f}, Q_n = {u.F(state.Qn[q])}, Q_t = {u.F(state.Qt[q])}",
        f"cracked at event {at}" if at else "not cracked",
    ]
    if state.gone[q] and not at:
        lines[-1] = "gone (a particle beside it broke away)"
    return "  \n".join(lines)
