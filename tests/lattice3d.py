"""3D packings and facet networks built in code, filling the 3D data contract's Network fields
(docs/model3d.md), for tests with exact answers: a simple cubic lattice with square facets (its
power cells are the cubes) and jittered lattices with the chords' circular facets."""

from __future__ import annotations

import numpy as np

from rigidint.model.network import EdgeFacets, Network
from rigidint.model.packing import Packing

FACE_AXIS = ((1, 0), (1, 1), (0, 0), (0, 1), (2, 0), (2, 1))  # (axis, low 0 / high 1) per face


def cubic_packing(nx: int, ny: int, nz: int, spacing: float = 1.0, radius: float = 0.45):
    """Spheres at the centres of the cubes of an nx x ny x nz grid of side ``spacing``."""
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1)
    x = (g.reshape(-1, 3) + 0.5) * spacing
    return Packing(
        x=x.astype(float),
        r=np.full(len(x), radius),
        width=nx * spacing,
        height=ny * spacing,
        class_edges=np.array([2 * radius, 2 * radius]),
        depth=nz * spacing,
    )


def cubic_network(p: Packing, spacing: float = 1.0, beta: float = 1.2) -> Network:
    """The cubes' facets: every pair of face neighbours, a square of area spacing^2 at the
    midpoint; the cubes' faces on the prism's faces as EdgeFacets (squares too)."""
    x = p.x
    key = np.rint(x / spacing - 0.5).astype(np.int64)
    index = {tuple(k): q for q, k in enumerate(key.tolist())}
    ii, jj = [], []
    for q, k in enumerate(key.tolist()):
        for ax in range(3):
            nb = list(k)
            nb[ax] += 1
            o = index.get(tuple(nb))
            if o is not None:
                ii.append(min(q, o))
                jj.append(max(q, o))
    i, j = np.array(ii), np.array(jj)
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    d = x[j] - x[i]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    m = len(i)
    half = np.full(m, spacing / 2)
    size = (p.width, p.height, p.depth)
    disc, face, cs = [], [], []
    for f, (ax, hi) in enumerate(FACE_AXIS):
        on = np.flatnonzero(np.isclose(x[:, ax], (size[ax] - spacing / 2) if hi else spacing / 2))
        c = x[on].copy()
        c[:, ax] = size[ax] if hi else 0.0
        disc.append(on)
        face.append(np.full(len(on), f))
        cs.append(c)
    return Network(
        beta=beta,
        i=i,
        j=j,
        c=x[i] + half[:, None] * n,
        n=n,
        a_i=half,
        a_j=half.copy(),
        A=np.full(m, spacing**2),
        h=np.linalg.norm(d, axis=1) - p.r[i] - p.r[j],
        s=np.zeros((m, 2)),
        geometry="power",
        edges=EdgeFacets(
            disc=np.concatenate(disc).astype(np.int64),
            edge=np.concatenate(face).astype(np.int64),
            c=np.vstack(cs),
            A=np.full(sum(len(o) for o in disc), spacing**2),
        ),
    )


def jittered_packing(
    nx: int, ny: int, nz: int, seed: int = 0, jitter: float = 0.12, spacing: float = 1.0
) -> Packing:
    """A cubic lattice with each centre moved by up to ``jitter`` spacings and the radii drawn in
    [0.3, 0.38] spacings: random normals, lever arms and areas, no two spheres touching."""
    rng = np.random.default_rng(seed)
    p = cubic_packing(nx, ny, nz, spacing)
    x = p.x + rng.uniform(-jitter, jitter, p.x.shape) * spacing
    r = rng.uniform(0.3, 0.38, p.n) * spacing
    return Packing(
        x=x, r=r, width=p.width, height=p.height, class_edges=np.array([0.6, 0.76]), depth=p.depth
    )


def chord_network3d(p: Packing, beta: float) -> Network:
    """The chords in 3D: every pair whose influence spheres (R = beta r) cross, the facet the
    circle where they meet (radius sqrt(R_i^2 - a_i^2), area pi (R_i^2 - a_i^2)) on the radical
    plane, its centre on the centre line."""
    x, r = p.x, p.r
    R = beta * r
    ii, jj = np.triu_indices(p.n, k=1)
    d = np.linalg.norm(x[jj] - x[ii], axis=1)
    ok = (d < R[ii] + R[jj]) & (d > np.abs(R[ii] - R[jj]))
    ii, jj, d = ii[ok], jj[ok], d[ok]
    n = (x[jj] - x[ii]) / d[:, None]
    a_i = (d * d + R[ii] ** 2 - R[jj] ** 2) / (2 * d)
    return Network(
        beta=float(beta),
        i=ii.astype(np.int64),
        j=jj.astype(np.int64),
        c=x[ii] + a_i[:, None] * n,
        n=n,
        a_i=a_i,
        a_j=d - a_i,
        A=np.pi * (R[ii] ** 2 - a_i**2),
        h=d - r[ii] - r[jj],
        s=np.zeros((len(ii), 2)),
    )
