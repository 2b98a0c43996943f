"""The power (Laguerre, radical) diagram of the discs, clipped to the specimen.

The weight of disc i is w_i = R_i^2 with R_i = beta r_i, so the cell of i is the set of points
p of [0, W] x [0, H] where the power |p - x_i|^2 - w_i is the smallest over all discs. The cell
boundary between i and j lies on the radical axis of the two influence circles, the line that
carries the paper's chord: it is perpendicular to x_j - x_i at the distance
a_i = (d^2 + w_i - w_j) / (2 d) from x_i (a_i may be negative: then x_i lies beyond it).

Method: clipping (power_clip.py, compiled): each disc's cell is the rectangle cut by the radical
line of every disc near enough to cut it, found ring by ring in a grid until no farther disc can
(the proof is in power_clip.py); the facets are the cells' edges, each inner one from its smaller
disc. It takes about a third of the chords' time at 1e5 discs (docs/power.md).

The cross-check and fallback (``hull_facets``, used where a cell has more vertices than the
clipping holds): lifting. The points (x_i, |x_i|^2 - w_i) in 3D; the lower faces of their convex
hull (scipy.spatial.ConvexHull, qhull) are the triangles of the regular triangulation, whose dual
is the power diagram: the vertex of a triangle is the point of equal power to its three discs; an
inner edge of the triangulation gives the segment between its two triangles' vertices, an edge on
the hull gives a ray going outward. Every segment and ray is clipped to the rectangle (the facet
between i and j is cell_i n cell_j n rectangle, so clipping the whole diagram's edge is exact).
The facets on the rectangle's edges come from the 1D power diagram along each edge: along the
edge p(s) = e0 + s u the power of disc k is s^2 + m_k s + b_k, so the owners are the lower
envelope of the lines m_k s + b_k, i.e. the lower convex hull of the points (m_k, b_k). The two
give the same pairs in the same order, and the same facets to about 1e-14 of the specimen's size
(tests/test_power.py).

A disc that is no vertex of the lower hull has an empty cell (a small disc beside a much larger
one: with R = beta r that needs a size ratio above (beta^2 + 1) / (beta^2 - 1)); it has no facet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import RigidintError

#: facets shorter than this times the specimen's size are dropped (a diagram vertex on an edge
#: or four discs of equal power at one point: a facet of zero length)
MIN_FACET = 1e-12
#: a hull face is a lower one when its unit normal's z is below -LOWER
LOWER = 1e-12


@dataclass(frozen=True)
class PowerFacets:
    """The clipped power diagram: its inner facets and its facets on the specimen's edges."""

    i: np.ndarray  # (M,) int64: first disc (i < j), lexicographic (i, j) order
    j: np.ndarray  # (M,) int64: second disc
    ends: np.ndarray  # (M, 2, 2) float64, in: the facet's two end points
    edge_disc: np.ndarray  # (nb,) int64: the disc whose cell touches the edge
    edge: np.ndarray  # (nb,) int64: which edge (0 bottom, 1 top, 2 left, 3 right)
    edge_ends: np.ndarray  # (nb, 2, 2) float64, in: the facet's two end points, on the edge


#: each edge as (start point as a fraction of (W, H), unit direction); order of boundary.EDGES
_EDGE_LINES = (
    ((0.0, 0.0), (1.0, 0.0)),  # bottom
    ((0.0, 1.0), (1.0, 0.0)),  # top
    ((0.0, 0.0), (0.0, 1.0)),  # left
    ((1.0, 0.0), (0.0, 1.0)),  # right
)


def power_facets(x: np.ndarray, w: np.ndarray, width: float, height: float) -> PowerFacets:
    """The power diagram of the points x (N, 2) with weights w (N,) in^2, clipped to
    [0, width] x [0, height] (every point inside it): each cell by clipping (power_clip.py,
    compiled), or the lifted hull (``hull_facets``) where a cell has more vertices than the
    clipping holds. The two give the same facets (tests/test_power.py)."""
    if len(x) < 3 or np.linalg.matrix_rank(x[1:] - x[0]) < 2:
        return hull_facets(x, w, width, height)  # its error message
    from .power_clip import clip_cells  # numba: loaded with the first power network

    scale = max(width, height)
    # about two discs per grid cell; margin: the rounding of the stopping test
    h = max(float(np.sqrt(2.0 * width * height / len(x))), 1e-9 * scale)
    disc, lab, ends, ok = clip_cells(
        np.ascontiguousarray(x, np.float64), np.ascontiguousarray(w, np.float64),
        float(width), float(height), h, 1e-10 * scale * scale,
    )  # fmt: skip
    if not ok:
        return hull_facets(x, w, width, height)
    ends = ends.reshape(-1, 2, 2)
    length = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
    keep = length > MIN_FACET * scale
    disc, lab, ends = disc[keep], lab[keep], ends[keep]
    inner = lab >= 0
    i, j, inner_ends = disc[inner], lab[inner], ends[inner]
    order = np.argsort(i * len(x) + j, kind="stable")
    edge = -lab[~inner] - 1
    edge_ends = ends[~inner]
    # along each edge by increasing coordinate (the cells run counter-clockwise: the top and
    # left edges backwards)
    back = (edge == 1) | (edge == 2)
    edge_ends[back] = edge_ends[back][:, ::-1]
    along = np.where(edge < 2, edge_ends[:, 0, 0], edge_ends[:, 0, 1])
    eorder = np.lexsort((along, edge))
    return PowerFacets(
        i=i[order],
        j=j[order],
        ends=inner_ends[order],
        edge_disc=disc[~inner][eorder],
        edge=edge[eorder],
        edge_ends=edge_ends[eorder],
    )


def hull_facets(x: np.ndarray, w: np.ndarray, width: float, height: float) -> PowerFacets:
    """``power_facets`` by lifting to a convex hull (qhull): the method in the module's text."""
    scale = max(width, height)
    # centred coordinates keep the lifted heights small (qhull's precision is relative)
    o = np.array([width / 2, height / 2])
    y = x - o
    lift = np.einsum("ij,ij->i", y, y) - w
    i, j, ends = _inner_facets(y, lift, width, height, scale)
    ends = ends + o
    tol = 1e-9 * scale
    owners, edge, edge_ends = [], [], []
    for k, (start, u) in enumerate(_EDGE_LINES):
        e0 = np.array([start[0] * width, start[1] * height])
        du = np.array(u)
        length = width if u[0] else height
        # the owners along the edge: those of the facets that end on it and of its two ends
        # (a cell that touches the edge does so between two such points)
        axis = 1 if u[0] else 0
        on = np.any(np.abs(ends[:, :, axis] - e0[axis]) <= tol, axis=1)
        e1 = e0 + length * du
        corner = [int(np.argmin(np.sum((x - e) ** 2, axis=1) - w)) for e in (e0, e1)]
        cand = np.unique(np.concatenate([i[on], j[on], corner]))
        d = x[cand] - e0
        m = -2 * d @ du
        b = np.einsum("ij,ij->i", d, d) - w[cand]
        own, s0, s1 = _lower_envelope(m, b, length, scale)
        own = cand[own]
        owners.append(own)
        edge.append(np.full(len(own), k, np.int64))
        edge_ends.append(np.stack([e0 + s0[:, None] * du, e0 + s1[:, None] * du], axis=1))
    return PowerFacets(
        i=i,
        j=j,
        ends=ends,
        edge_disc=np.concatenate(owners).astype(np.int64),
        edge=np.concatenate(edge),
        edge_ends=np.concatenate(edge_ends),
    )


def _inner_facets(
    y: np.ndarray, lift: np.ndarray, width: float, height: float, scale: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, ends) of the clipped inner facets, in centred coordinates."""
    n = len(y)
    try:
        hull = ConvexHull(np.column_stack([y, lift]))
    except QhullError:
        raise RigidintError(
            'interfaces.geometry: "power" needs at least 3 discs, not all on one line'
        ) from None
    # the lower faces; vertical ones (three discs on one line on the hull, as in a lattice's
    # edge row) have a normal of z about 0 and no vertex
    lower = np.flatnonzero(hull.equations[:, 2] < -LOWER)
    tri = hull.simplices[lower].astype(np.int64)
    va = _vertices(y, lift, tri)
    ok = np.all(np.isfinite(va), axis=1)
    index = np.full(len(hull.simplices), -1, np.int64)  # simplex -> lower triangle, or -1
    index[lower[ok]] = np.flatnonzero(ok)
    # edge k of a triangle is opposite its corner k; qhull's neighbours[t, k] is across it
    nb = np.where(ok[:, None], index[hull.neighbors[lower]], -2)
    t = np.arange(len(tri))[:, None]
    ray_e = nb == -1  # no lower triangle across: an edge on the hull
    inner_e = nb > t  # each inner edge once
    take = (ray_e | inner_e) & ok[:, None]
    tk, kk = np.nonzero(take)
    a_ = tri[tk, (kk + 1) % 3]
    b_ = tri[tk, (kk + 2) % 3]
    third = tri[tk, kk]
    ii, jj = np.minimum(a_, b_), np.maximum(a_, b_)
    ray = ray_e[tk, kk]
    p0 = va[tk]
    p1 = va[np.where(ray, tk, nb[tk, kk])]
    # a ray for an edge on the hull: perpendicular to x_j - x_i, away from the third corner
    dvec = y[jj] - y[ii]
    perp = np.column_stack([-dvec[:, 1], dvec[:, 0]])
    out = np.einsum("ij,ij->i", perp, y[third] - y[ii]) > 0
    perp = np.where(out[:, None], -perp, perp)
    direction = np.where(ray[:, None], perp, p1 - p0)
    lo, hi = _clip(p0, direction, ray, width / 2, height / 2)
    q0 = p0 + lo[:, None] * direction
    q1 = p0 + hi[:, None] * direction
    length = np.linalg.norm(q1 - q0, axis=1)
    keep = (hi > lo) & (length > MIN_FACET * scale)
    ii, jj, q0, q1 = ii[keep], jj[keep], q0[keep], q1[keep]
    order = np.argsort(ii * n + jj)
    ii, jj = ii[order], jj[order]
    ends = np.stack([q0[order], q1[order]], axis=1)
    return ii.astype(np.int64), jj.astype(np.int64), ends


def _vertices(y: np.ndarray, lift: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(T, 2) the point of equal power to the three discs of each triangle:
    2 (x_b - x_a) . v = lift_b - lift_a (+ |x|^2 terms cancel), for b, c."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    e1, e2 = y[b] - y[a], y[c] - y[a]
    r1, r2 = (lift[b] - lift[a]) / 2, (lift[c] - lift[a]) / 2
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    det = np.where(det == 0, np.nan, det)
    vx = (r1 * e2[:, 1] - r2 * e1[:, 1]) / det
    vy = (e1[:, 0] * r2 - e2[:, 0] * r1) / det
    return np.column_stack([vx, vy])


def _clip(
    p0: np.ndarray, direction: np.ndarray, ray: np.ndarray, hx: float, hy: float
) -> tuple[np.ndarray, np.ndarray]:
    """Liang-Barsky: the parameters [lo, hi] of p0 + u d inside [-hx, hx] x [-hy, hy], u in
    [0, 1] (segments) or [0, inf) (rays)."""
    lo = np.zeros(len(p0))
    hi = np.where(ray, np.inf, 1.0)
    for axis, h in ((0, hx), (1, hy)):
        d = direction[:, axis]
        p = p0[:, axis]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-h - p) / d
            t2 = (h - p) / d
        flat = d == 0
        inside = (p >= -h) & (p <= h)
        tmin = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
        tmax = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
        lo = np.maximum(lo, tmin)
        hi = np.minimum(hi, tmax)
    return lo, hi


def _lower_envelope(
    m: np.ndarray, b: np.ndarray, length: float, scale: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Owners of [0, length] under min_k (m_k s + b_k): (owner, s0, s1) in order of s."""
    n = len(m)
    if n == 1:
        return np.zeros(1, np.int64), np.zeros(1), np.full(1, length)
    pts = np.column_stack([m, b])
    if n == 2:
        verts = np.arange(2)
    else:
        try:
            verts = ConvexHull(pts).vertices
        except Exception:  # all on one line: every point is on the hull
            verts = np.arange(n)
    # the lower hull, by slope m ascending: the owner for large s first
    v = verts[np.lexsort((pts[verts, 1], pts[verts, 0]))]
    # keep the lower chain (monotone chain over the few hull vertices)
    chain: list[int] = []
    for k in v.tolist():
        if chain and m[chain[-1]] == m[k]:
            continue  # same slope, higher or equal intercept (sorted by b within m)
        while len(chain) >= 2:
            a, c = chain[-2], chain[-1]
            cross = (m[c] - m[a]) * (b[k] - b[a]) - (b[c] - b[a]) * (m[k] - m[a])
            if cross <= 0:
                chain.pop()
            else:
                break
        chain.append(k)
    own = np.array(chain, np.int64)
    # breakpoint between consecutive owners: m_k s + b_k = m_{k+1} s + b_{k+1}
    sb = (b[own[1:]] - b[own[:-1]]) / (m[own[:-1]] - m[own[1:]])
    upper = np.concatenate([[np.inf], sb])  # owner k holds s in [sb_k, upper_k]
    lower = np.concatenate([sb, [-np.inf]])
    s0 = np.clip(lower, 0.0, length)
    s1 = np.clip(upper, 0.0, length)
    keep = s1 - s0 > MIN_FACET * scale
    own, s0, s1 = own[keep][::-1], s0[keep][::-1], s1[keep][::-1]
    return own, s0, s1
