"""The power cells by clipping, compiled (numba): each disc's cell is the specimen's rectangle cut
by the radical line of every disc near enough to matter.

The cell of disc i is the set of points y (relative to x_i) of the rectangle where
|y|^2 - w_i <= |y - d_k|^2 - w_k for every other disc k (d_k = x_k - x_i), i.e. the half-plane
y . n_k <= a_k with n_k = d_k / |d_k| and a_k = (|d_k|^2 + w_i - w_k) / (2 |d_k|). The discs are
binned in a square grid; the cell is cut by the discs of the grid cells in rings about x_i, the
nearest ring first, until no disc beyond can cut it:

- every disc not yet met lies at least ``reach`` from x_i (the distance from x_i to the visited
  block's sides that have grid cells beyond them);
- every point y of the cell so far lies within rho of x_i (its farthest vertex: it is convex);
- for such a disc k and such a point, |y - d_k| >= reach - rho, so the power of k at y is at least
  (reach - rho)^2 - w_max; once that exceeds rho^2 - w_i (the largest power of i in the cell), k's
  half-plane holds the whole cell and cutting by it changes nothing.

The cell so far holds the true cell (it is cut by fewer half-planes), so when the test passes it is
the true cell: no neighbour is missed, whatever the packing (a gap in it only makes the search go
one ring further). A half-plane is skipped when a_k >= rho (it cannot reach the cell).

Every vertex is computed as the crossing of its two edges' lines (never by interpolation along an
edge), so it does not depend on the order of the cuts; each edge keeps its label: the disc across
it, or -(e + 1) for the specimen's edge e (0 bottom, 1 top, 2 left, 3 right).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: vertices of one cell at most while it is cut (a cell has about 6; the caller falls back to the
#: hull construction if one has more, or if the cells have more edges than EDGES_PER_DISC times
#: the discs: a planar diagram has fewer than 3 per disc, besides those on the specimen's edges)
MAXV = 96
EDGES_PER_DISC = 6


@njit(cache=True)
def _grid(x, h, nx, ny):
    """CSR of the discs by grid cell: (start (nx * ny + 1,), items, cell of each disc)."""
    n = x.shape[0]
    cell = np.empty(n, np.int64)
    count = np.zeros(nx * ny + 1, np.int64)
    for k in range(n):
        cx = min(max(int(x[k, 0] / h), 0), nx - 1)
        cy = min(max(int(x[k, 1] / h), 0), ny - 1)
        cell[k] = cy * nx + cx
        count[cell[k] + 1] += 1
    start = count
    for g in range(nx * ny):
        start[g + 1] += start[g]
    fill = np.empty(nx * ny, np.int64)
    for g in range(nx * ny):
        fill[g] = start[g]
    items = np.empty(n, np.int64)
    for k in range(n):
        items[fill[cell[k]]] = k
        fill[cell[k]] += 1
    return start, items, cell


@njit(cache=True)
def _cut(P, L, nv, c, label, Q, M):
    """Cut the convex polygon P[:nv] (rows: vertex x, y and the line y . (nx, ny) = a of the edge
    from it to the next vertex; L its label) by y . (c[0], c[1]) <= c[2], into Q, M. Returns the
    number of vertices left (0: nothing; -1: more than MAXV)."""
    m = 0
    for k in range(nv):
        k1 = k + 1 if k + 1 < nv else 0
        ina = P[k, 0] * c[0] + P[k, 1] * c[1] <= c[2]
        inb = P[k1, 0] * c[0] + P[k1, 1] * c[1] <= c[2]
        if ina:
            if m >= MAXV:
                return -1
            for f in range(5):
                Q[m, f] = P[k, f]
            M[m] = L[k]
            m += 1
        if ina != inb:
            # the crossing of this edge's line with the cut
            det = P[k, 2] * c[1] - P[k, 3] * c[0]
            if det == 0.0:
                continue
            if m >= MAXV:
                return -1
            Q[m, 0] = (P[k, 4] * c[1] - c[2] * P[k, 3]) / det
            Q[m, 1] = (P[k, 2] * c[2] - c[0] * P[k, 4]) / det
            if ina:  # leaving: the edge from here runs along the cut
                Q[m, 2], Q[m, 3], Q[m, 4] = c[0], c[1], c[2]
                M[m] = label
            else:  # entering: the edge from here runs on along the old edge
                Q[m, 2], Q[m, 3], Q[m, 4] = P[k, 2], P[k, 3], P[k, 4]
                M[m] = L[k]
            m += 1
    return m


@njit(cache=True)
def _reach(xi, yi, ci, cj, ring, h, nx, ny):
    """The distance from (xi, yi) to the sides of the block of grid cells within ``ring`` of
    (ci, cj) that have grid cells beyond them (inf: the block holds the grid)."""
    reach = np.inf
    if ci - ring > 0:
        reach = min(reach, xi - (ci - ring) * h)
    if ci + ring < nx - 1:
        reach = min(reach, (ci + ring + 1) * h - xi)
    if cj - ring > 0:
        reach = min(reach, yi - (cj - ring) * h)
    if cj + ring < ny - 1:
        reach = min(reach, (cj + ring + 1) * h - yi)
    return reach


@njit(cache=True)
def _cell(i, x, w, width, height, h, nx, ny, start, items, cell, wmax, margin, B, BL):
    """Disc i's cell into B[cur, :nv], BL[cur, :nv]; returns (nv, cur), nv = -1: too many
    vertices."""
    xi, yi, wi = x[i, 0], x[i, 1], w[i]
    # the rectangle, counter-clockwise from its lower left corner: bottom, right, top, left
    for k in range(4):
        B[0, k, 0] = width - xi if k == 1 or k == 2 else -xi
        B[0, k, 1] = height - yi if k >= 2 else -yi
        B[0, k, 2] = 1.0 if k == 1 else (-1.0 if k == 3 else 0.0)
        B[0, k, 3] = 1.0 if k == 2 else (-1.0 if k == 0 else 0.0)
    B[0, 0, 4], B[0, 1, 4], B[0, 2, 4], B[0, 3, 4] = yi, width - xi, height - yi, xi
    BL[0, 0], BL[0, 1], BL[0, 2], BL[0, 3] = -1, -4, -2, -3
    nv, cur = 4, 0
    rho2 = 0.0
    for k in range(4):
        rho2 = max(rho2, B[0, k, 0] ** 2 + B[0, k, 1] ** 2)
    c = np.empty(3)
    ci, cj = cell[i] % nx, cell[i] // nx
    ring = 0
    while True:
        for dy in range(-ring, ring + 1):
            gy = cj + dy
            if gy < 0 or gy >= ny:
                continue
            step = 1 if (dy == -ring or dy == ring) else 2 * ring
            for dx in range(-ring, ring + 1, step):
                gx = ci + dx
                if gx < 0 or gx >= nx:
                    continue
                g = gy * nx + gx
                for q in range(start[g], start[g + 1]):
                    k = items[q]
                    if k == i:
                        continue
                    ddx, ddy = x[k, 0] - xi, x[k, 1] - yi
                    d2 = ddx * ddx + ddy * ddy
                    num = d2 + wi - w[k]
                    if num > 0.0 and num * num >= 4.0 * d2 * rho2:
                        continue  # a_k >= rho: the line misses the cell
                    d = math.sqrt(d2)
                    c[0], c[1], c[2] = ddx / d, ddy / d, num / (2.0 * d)
                    outside = False
                    for v in range(nv):
                        if B[cur, v, 0] * c[0] + B[cur, v, 1] * c[1] > c[2]:
                            outside = True
                            break
                    if not outside:
                        continue
                    nv = _cut(B[cur], BL[cur], nv, c, k, B[1 - cur], BL[1 - cur])
                    cur = 1 - cur
                    if nv <= 0:
                        return nv, cur
                    rho2 = 0.0
                    for v in range(nv):
                        rho2 = max(rho2, B[cur, v, 0] ** 2 + B[cur, v, 1] ** 2)
        reach = _reach(xi, yi, ci, cj, ring, h, nx, ny)
        if reach == np.inf:
            return nv, cur  # every disc met
        rho = math.sqrt(rho2)
        if reach > rho and (reach - rho) ** 2 - wmax > rho2 - wi + margin:
            return nv, cur
        ring += 1


@njit(cache=True)
def clip_cells(x, w, width, height, h, margin):
    """Every disc's power cell. Returns (disc, label, ends (K, 4): x0, y0, x1, y1, ok): the
    cells' edges whose label is a larger disc or an edge of the specimen (each inner facet once,
    from its smaller disc), in global coordinates and in disc order; ok is False if a cell had
    more than MAXV vertices or the edges more room than they were given (then the rest is not
    valid)."""
    n = x.shape[0]
    nx = max(int(math.ceil(width / h)), 1)
    ny = max(int(math.ceil(height / h)), 1)
    start, items, cell = _grid(x, h, nx, ny)
    wmax = w.max()
    cap = EDGES_PER_DISC * n + 64
    o_disc = np.empty(cap, np.int64)
    o_lab = np.empty(cap, np.int64)
    o_ends = np.empty((cap, 4))
    m = 0
    # two polygon buffers, swapped after each cut
    B = np.empty((2, MAXV, 5))
    BL = np.empty((2, MAXV), np.int64)
    for i in range(n):
        nv, cur = _cell(i, x, w, width, height, h, nx, ny, start, items, cell, wmax, margin, B, BL)
        if nv < 0:
            return o_disc[:m], o_lab[:m], o_ends[:m], False
        # the edges this disc reports: to a larger disc, or on the specimen's edge
        for v in range(nv):
            lab = BL[cur, v]
            if lab >= 0 and lab < i:
                continue
            if m >= cap:
                return o_disc[:m], o_lab[:m], o_ends[:m], False
            v1 = v + 1 if v + 1 < nv else 0
            o_disc[m] = i
            o_lab[m] = lab
            o_ends[m, 0] = B[cur, v, 0] + x[i, 0]
            o_ends[m, 1] = B[cur, v, 1] + x[i, 1]
            o_ends[m, 2] = B[cur, v1, 0] + x[i, 0]
            o_ends[m, 3] = B[cur, v1, 1] + x[i, 1]
            m += 1
    return o_disc[:m], o_lab[:m], o_ends[:m], True
