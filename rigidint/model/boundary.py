"""Boundary interfaces: the paper's second way of prescribing the boundary conditions.

Zubelewicz & Bazant (1987), the paragraph before the algorithm: the displacements may be
prescribed "at the centers of the particles located at the boundary" (``boundary = "particles"``,
MODEL.md) or "at the interface centers located at the boundary of the body"
(``boundary = "interfaces"``, this module).

Where the influence circle of disc i (center x_i, radius r_i, R_i = beta r_i) crosses a loaded or
supported edge, at distance d_i < R_i from its center, there is a **boundary interface**:

- its center c lies on the edge, at the foot of the perpendicular from x_i (the middle of the
  chord the edge cuts from the influence circle); n is the unit outward normal of the edge
  (from x_i to c);
- A = 2 sqrt(R_i^2 - d_i^2) (the chord), h = d_i - r_i (from the disc's surface to the edge);
- k_n, k_t and R_v follow the same rules as any interface (E A t / h, G A t / h, f_t A t), R_v
  times ``boundary_strength``.

The displacement is prescribed at c. To keep one kinematics for every interface, c is a
**point particle** of its own (radius 0, its center at c): the boundary interface is the pair
(i, point) with a_i = d_i and a_j = 0, so the point's rotation enters no row; its u_x and u_y are
prescribed as the support says (or free), its rotation is held at 0 (it acts on nothing). The
points get the ids N, N + 1, ... after the N discs, edge by edge in the order bottom, top, left,
right, and by disc id within an edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network import Network
from .packing import Packing

EDGES = ("bottom", "top", "left", "right")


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

    @property
    def m(self) -> int:
        return len(self.disc)


def edge_distance(x: np.ndarray, edge: str, width: float, height: float) -> np.ndarray:
    """(N,) in: distance of the points x (N, 2) from the edge's line (signed: > 0 inside)."""
    return {
        "bottom": x[:, 1],
        "top": height - x[:, 1],
        "left": x[:, 0],
        "right": width - x[:, 0],
    }[edge]


_NORMAL = {"bottom": (0.0, -1.0), "top": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}


def boundary_interfaces(
    packing: Packing, beta: float, edges: tuple[str, ...]
) -> BoundaryInterfaces:
    """The boundary interfaces of the discs whose influence circle crosses one of ``edges``."""
    x, r = packing.x, packing.r
    R = beta * r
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
            np.zeros(0, np.int64), np.zeros(0, np.int64), z.reshape(0, 2), z.reshape(0, 2), z, z, z
        )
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
    )


def with_boundary(
    packing: Packing, network: Network, bnd: BoundaryInterfaces
) -> tuple[Packing, Network]:
    """The packing with one point particle (radius 0) per boundary interface appended, and the
    network with the boundary interfaces merged in lexicographic (i, j) order."""
    if bnd.m == 0:
        return packing, network
    N = packing.n
    pts = bnd.c.copy()
    ext = Packing(
        x=np.vstack([packing.x, pts]),
        r=np.concatenate([packing.r, np.zeros(bnd.m)]),
        width=packing.width,
        height=packing.height,
        class_edges=packing.class_edges,
    )
    i = np.concatenate([network.i, bnd.disc])
    j = np.concatenate([network.j, N + np.arange(bnd.m)])
    order = np.lexsort((j, i))
    net = Network(
        beta=network.beta,
        i=i[order],
        j=j[order],
        c=np.vstack([network.c, pts])[order],
        n=np.vstack([network.n, bnd.n])[order],
        a_i=np.concatenate([network.a_i, bnd.d])[order],
        a_j=np.concatenate([network.a_j, np.zeros(bnd.m)])[order],
        A=np.concatenate([network.A, bnd.A])[order],
        h=np.concatenate([network.h, bnd.h])[order],
    )
    return ext, net
