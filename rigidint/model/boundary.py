"""Boundary interfaces: the paper's second way of prescribing the boundary conditions.

Zubelewicz & Bazant (1987), the paragraph before the algorithm: the displacements may be
prescribed "at the centers of the particles located at the boundary" (``boundary = "particles"``,
docs/model.md) or "at the interface centers located at the boundary of the body"
(``boundary = "interfaces"``, this module).

Where the influence circle of disc i (center x_i, radius r_i, R_i = beta r_i) crosses a loaded or
supported edge, at distance d_i < R_i from its center, there is a **boundary interface**:

- its center c lies on the edge, at the foot of the perpendicular from x_i (the middle of the
  chord the edge cuts from the influence circle); n is the unit outward normal of the edge
  (from x_i to c);
- A = 2 sqrt(R_i^2 - d_i^2) (the chord), h = d_i - r_i (from the disc's surface to the edge);
- k_n, k_t and R_v follow the same rules as any interface (E A t / h, G A t / h, f_t A t), R_v
  times ``boundary_strength``.

With ``geometry = "power"`` the boundary interfaces are the power cells' facets on the edge
instead (network.EdgeFacets): c is the facet's midpoint, A its length, n the edge's outward normal,
d the distance of x_i from the edge (a_i) and s = (c - x_i) . t the midpoint's offset along the
tangent t (n rotated by +90 degrees; the chords' boundary interfaces have s = 0). Every cell that
touches the edge has one, whether or not its influence circle crosses the edge, and together they
cover the edge exactly. Their stiffness length (specimen.py) is h = d - r_i for
``stiffness = "gap"``, and l = a_i + a_j = d for ``stiffness = "length"``, as for any interface
(docs/power.md: that makes the patch test exact).

The displacement is prescribed at c. To keep one kinematics for every interface, c is a
**point particle** of its own (radius 0, its center at c; power: at the foot x_i + d n on the
edge, c - s t): the boundary interface is the pair
(i, point) with a_i = d_i and a_j = 0, so the point's rotation enters no row; its u_x and u_y are
prescribed as the support says (or free), its rotation is held at 0 (it acts on nothing). The
points get the ids N, N + 1, ... after the N discs, edge by edge in the order bottom, top, left,
right, and by disc id within an edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network import EdgeFacets, FacetPolygons, Network, facet_frame
from .packing import Packing

EDGES = ("bottom", "top", "left", "right")
#: the prism's six faces in 3D (docs/model3d.md), in the order of ``EdgeFacets.edge``: the four
#: edges of 2D become the faces y = 0, y = H, x = 0, x = W; then z = 0 (front) and z = D (back)
FACES = (*EDGES, "front", "back")


@dataclass(frozen=True)
class BoundaryInterfaces:
    """One row per boundary interface, in point-id order (edge by edge, disc id within)."""

    disc: np.ndarray  # (nb,) int64: the disc whose influence circle crosses the edge
    edge: np.ndarray  # (nb,) int64: index into EDGES
    c: np.ndarray  # (nb, 2) float64, in: center, on the edge
    n: np.ndarray  # (nb, 2) float64: unit outward normal of the edge (disc -> center)
    d: np.ndarray  # (nb,) float64, in: distance of the disc's center from the edge (a_i)
    A: np.ndarray  # (nb,) float64, in: chord the edge cuts from the influence circle
    h: np.ndarray  # (nb,) float64, in: distance from the disc's surface to the edge
    s: np.ndarray  # (nb,) float64, in: offset of c along t from the foot of x_i (chords: 0)
    #: 3D power: the facets' polygons on the faces (None: chords, whose facet is a circle)
    polygons: FacetPolygons | None = None

    @property
    def m(self) -> int:
        return len(self.disc)


def edge_distance(
    x: np.ndarray, edge: str, width: float, height: float, depth: float = 0.0
) -> np.ndarray:
    """(N,) in: distance of the points x (N, 2) from the edge's line, or of x (N, 3) from the
    face's plane (signed: > 0 inside)."""
    if edge == "front":
        return x[:, 2]
    if edge == "back":
        return depth - x[:, 2]
    return {
        "bottom": x[:, 1],
        "top": height - x[:, 1],
        "left": x[:, 0],
        "right": width - x[:, 0],
    }[edge]


#: the outward unit normal of each face in 3D, in FACES order
FACE_NORMALS = np.array(
    [[0, -1, 0], [0, 1, 0], [-1, 0, 0], [1, 0, 0], [0, 0, -1], [0, 0, 1]], dtype=float
)


_NORMAL = {"bottom": (0.0, -1.0), "top": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}


def boundary_interfaces(
    packing: Packing, network: Network, edges: tuple[str, ...]
) -> BoundaryInterfaces:
    """The boundary interfaces on ``edges``: of the discs whose influence circle crosses one
    (chords), or the power cells' facets on them (power)."""
    if packing.dim == 3:
        return _boundary3d(packing, network, edges)
    if network.edges is not None:
        return _power_boundary(packing, network.edges, edges)
    x, r = packing.x, packing.r
    R = network.beta * r
    parts = []
    for k, name in enumerate(EDGES):
        if name not in edges:
            continue
        d = edge_distance(x, name, packing.width, packing.height)
        ids = np.flatnonzero(d < R)
        nrm = np.tile(np.array(_NORMAL[name]), (len(ids), 1))
        parts.append((ids, np.full(len(ids), k), nrm, d[ids]))
    if not parts:
        z = np.zeros(0)
        return BoundaryInterfaces(
            np.zeros(0, np.int64), np.zeros(0, np.int64), z.reshape(0, 2), z.reshape(0, 2), z, z, z,
            z,
        )  # fmt: skip
    disc = np.concatenate([p[0] for p in parts]).astype(np.int64)
    edge = np.concatenate([p[1] for p in parts]).astype(np.int64)
    n = np.concatenate([p[2] for p in parts])
    d = np.concatenate([p[3] for p in parts])
    Rd = R[disc]
    return BoundaryInterfaces(
        disc=disc,
        edge=edge,
        c=x[disc] + d[:, None] * n,
        n=n,
        d=d,
        A=2 * np.sqrt(np.maximum(Rd * Rd - d * d, 0.0)),
        h=d - r[disc],
        s=np.zeros(len(disc)),
    )


def _power_boundary(
    packing: Packing, facets: EdgeFacets, edges: tuple[str, ...]
) -> BoundaryInterfaces:
    """The power cells' facets on ``edges``, edge by edge in EDGES order, by disc id within."""
    want = np.isin(facets.edge, [EDGES.index(e) for e in edges])
    sel = np.flatnonzero(want)
    sel = sel[np.lexsort((facets.disc[sel], facets.edge[sel]))]
    disc, edge, c = facets.disc[sel], facets.edge[sel], facets.c[sel]
    n = np.array([_NORMAL[e] for e in EDGES])[edge].reshape(-1, 2)
    x = packing.x[disc]
    d = np.einsum("ij,ij->i", c - x, n)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    return BoundaryInterfaces(
        disc=disc.astype(np.int64),
        edge=edge.astype(np.int64),
        c=c,
        n=n,
        d=d,
        A=facets.A[sel],
        h=d - packing.r[disc],
        s=np.einsum("ij,ij->i", c - x, t),
    )


def _boundary3d(packing: Packing, network: Network, faces: tuple[str, ...]) -> BoundaryInterfaces:
    """The boundary facets on the prism's ``faces`` (docs/model3d.md): with chords, of the
    spheres whose influence sphere crosses a face at d < R (the circle of radius
    sqrt(R^2 - d^2) about the foot of x_i, area pi (R^2 - d^2)); with the network's own face
    facets (``network.edges``: power cells, a lattice's squares), those. Face by face in FACES
    order, by sphere id within; s (nb, 2) is the offset of c from the foot in the facet frame."""
    x, r = packing.x, packing.r
    W, H, D = packing.width, packing.height, packing.depth
    want = [FACES.index(f) for f in faces]
    if network.edges is not None:
        f = network.edges
        sel = np.flatnonzero(np.isin(f.edge, want))
        sel = sel[np.lexsort((f.disc[sel], f.edge[sel]))]
        disc, edge, c, A = (
            f.disc[sel].astype(np.int64),
            f.edge[sel].astype(np.int64),
            f.c[sel],
            f.A[sel],
        )
        n = FACE_NORMALS[edge]
        d = np.einsum("ij,ij->i", c - x[disc], n)
        polygons = None if f.polygons is None else _pick(f.polygons, sel)
    else:
        polygons = None
        R = network.beta * r
        parts = []
        for k in want:
            dist = edge_distance(x, FACES[k], W, H, D)
            ids = np.flatnonzero(dist < R)
            parts.append((ids, np.full(len(ids), k), dist[ids]))
        disc = np.concatenate([p[0] for p in parts] + [np.zeros(0, np.int64)]).astype(np.int64)
        edge = np.concatenate([p[1] for p in parts] + [np.zeros(0, np.int64)]).astype(np.int64)
        d = np.concatenate([p[2] for p in parts] + [np.zeros(0)])
        n = FACE_NORMALS[edge]
        c = x[disc] + d[:, None] * n
        Rd = R[disc]
        A = np.pi * np.maximum(Rd * Rd - d * d, 0.0)
    t1, t2 = facet_frame(n) if len(n) else (n.copy(), n.copy())
    off = c - x[disc] - d[:, None] * n
    return BoundaryInterfaces(
        disc=disc,
        edge=edge,
        c=c.reshape(-1, 3),
        n=n.reshape(-1, 3),
        d=d,
        A=A,
        h=d - r[disc],
        s=np.column_stack([np.einsum("ij,ij->i", off, t1), np.einsum("ij,ij->i", off, t2)]),
        polygons=polygons,
    )


def _pick(p: FacetPolygons, sel: np.ndarray) -> FacetPolygons:
    """The polygons ``sel`` of ``p``, in that order."""
    cnt = np.diff(p.offsets)[sel]
    start = p.offsets[sel]
    idx = np.repeat(start - np.concatenate([[0], np.cumsum(cnt)[:-1]]), cnt) + np.arange(cnt.sum())
    return FacetPolygons(np.concatenate([[0], np.cumsum(cnt)]).astype(np.int64), p.vertices[idx])


def _joined(a: FacetPolygons, b: FacetPolygons, order: np.ndarray) -> FacetPolygons:
    """The polygons of a then b, taken in ``order``."""
    off = np.concatenate([a.offsets, a.offsets[-1] + b.offsets[1:]])
    return _pick(FacetPolygons(off, np.vstack([a.vertices, b.vertices])), order)


def with_boundary(
    packing: Packing, network: Network, bnd: BoundaryInterfaces
) -> tuple[Packing, Network]:
    """The packing with one point particle (radius 0) per boundary interface appended, and the
    network with the boundary interfaces merged in lexicographic (i, j) order."""
    if bnd.m == 0:
        return packing, network
    N = packing.n
    # the point lies at the foot of x_i on the edge, x_i + d n = c - s t, so that c = x_i + a_i n
    # + s t holds from both sides with one s (a_j = 0); its rotation is held, so it moves the
    # edge's piece like any point of it (chords: s = 0, the point is c)
    if packing.dim == 3:  # the foot of x_i on the face: c less its offset in the frame
        t1, t2 = facet_frame(bnd.n)
        pts = bnd.c - bnd.s[:, :1] * t1 - bnd.s[:, 1:] * t2
    else:
        t = np.column_stack([-bnd.n[:, 1], bnd.n[:, 0]])
        pts = bnd.c - bnd.s[:, None] * t
    ext = Packing(
        x=np.vstack([packing.x, pts]),
        r=np.concatenate([packing.r, np.zeros(bnd.m)]),
        width=packing.width,
        height=packing.height,
        class_edges=packing.class_edges,
        depth=packing.depth,
    )
    i = np.concatenate([network.i, bnd.disc])
    j = np.concatenate([network.j, N + np.arange(bnd.m)])
    order = np.lexsort((j, i))
    net = Network(
        beta=network.beta,
        i=i[order],
        j=j[order],
        c=np.vstack([network.c, bnd.c])[order],
        n=np.vstack([network.n, bnd.n])[order],
        a_i=np.concatenate([network.a_i, bnd.d])[order],
        a_j=np.concatenate([network.a_j, np.zeros(bnd.m)])[order],
        A=np.concatenate([network.A, bnd.A])[order],
        h=np.concatenate([network.h, bnd.h])[order],
        s=(np.concatenate if packing.dim == 2 else np.vstack)([network.s, bnd.s])[order],
        geometry=network.geometry,
        edges=network.edges,
        polygons=(
            _joined(network.polygons, bnd.polygons, order)
            if network.polygons is not None and bnd.polygons is not None
            else None
        ),
    )
    return ext, net
