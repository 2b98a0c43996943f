"""The packing's advancing front, compiled (numba) for large packings.

Same method as ``packing._place`` (see packing.py), written as one loop over plain arrays: a cell
grid kept as linked lists, a binary heap of anchors ordered by (x, y, id), and the remaining sizes
in 12 size classes. numba's own random stream is seeded from the packing's generator, so a seed
gives the same packing every time (not the same as the pure-Python path, which small packings
use: the path is chosen by the number of discs, itself fixed by the scene).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

N_BINS = 12


@njit(cache=True)
def _heap_less(hx, hy, hi, a, b):
    if hx[a] != hx[b]:
        return hx[a] < hx[b]
    if hy[a] != hy[b]:
        return hy[a] < hy[b]
    return hi[a] < hi[b]


@njit(cache=True)
def _heap_swap(hx, hy, hi, a, b):
    hx[a], hx[b] = hx[b], hx[a]
    hy[a], hy[b] = hy[b], hy[a]
    hi[a], hi[b] = hi[b], hi[a]


@njit(cache=True)
def _heap_push(hx, hy, hi, size, x, y, i):
    k = size
    hx[k], hy[k], hi[k] = x, y, i
    while k > 0:
        parent = (k - 1) // 2
        if _heap_less(hx, hy, hi, k, parent):
            _heap_swap(hx, hy, hi, k, parent)
            k = parent
        else:
            break
    return size + 1


@njit(cache=True)
def _heap_pop(hx, hy, hi, size):
    size -= 1
    _heap_swap(hx, hy, hi, 0, size)
    k = 0
    while True:
        left, right, best = 2 * k + 1, 2 * k + 2, k
        if left < size and _heap_less(hx, hy, hi, left, best):
            best = left
        if right < size and _heap_less(hx, hy, hi, right, best):
            best = right
        if best == k:
            break
        _heap_swap(hx, hy, hi, k, best)
        k = best
    return size


@njit(cache=True)
def gather(xp, yp, reach, head, nxt, ncx, ncy, cell, nb):
    """The discs of the grid cells within ``reach`` of (xp, yp) (cells of side ``cell``, lists
    ``head``/``nxt``), in the order of the cells, into ``nb``; returns how many."""
    k = int(math.ceil(reach / cell))
    cx0, cy0 = int(xp // cell), int(yp // cell)
    m = 0
    for ix in range(max(cx0 - k, 0), min(cx0 + k, ncx - 1) + 1):
        for iy in range(max(cy0 - k, 0), min(cy0 + k, ncy - 1) + 1):
            q = head[ix * ncy + iy]
            while q >= 0:
                nb[m] = q
                m += 1
                q = nxt[q]
    return m


@njit(cache=True)
def meet(xp, yp, rho_p, xq, yq, rho_q):
    """Where the circles (xp, yp, rho_p) and (xq, yq, rho_q) cross: (ok, x1, y1, x2, y2)."""
    dx, dy = xq - xp, yq - yp
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    if not (d < rho_p + rho_q and d > abs(rho_p - rho_q)):
        return False, 0.0, 0.0, 0.0, 0.0
    aa = (rho_p * rho_p - rho_q * rho_q + d2) / (2 * d)
    hh = math.sqrt(max(rho_p * rho_p - aa * aa, 0.0))
    mx, my = xp + aa * dx / d, yp + aa * dy / d
    return True, mx - hh * dy / d, my + hh * dx / d, mx + hh * dy / d, my - hh * dx / d


@njit(cache=True)
def _fits(p, rr, ctx):
    """Smallest-x valid position around disc p for radius rr: (ok, x, y). ``ctx`` holds the
    packing's arrays and constants: (X, Y, R, head, nxt, ncx, ncy, cell, r_max, W, H, g_lo, g_hi,
    nb, cxs, cys)."""
    X, Y, R, head, nxt, ncx, ncy, cell, r_max, W, H, g_lo, g_hi, nb, cxs, cys = ctx
    xp, yp, rp = X[p], Y[p], R[p]
    reach = rp + 2 * rr * (1 + g_hi) + r_max * (1 + g_hi)
    m = gather(xp, yp, reach, head, nxt, ncx, ncy, cell, nb)
    rho_p = rp + rr + np.random.uniform(g_lo, g_hi) * min(rr, rp)
    nc = 0
    for a in range(m):
        q = nb[a]
        if q == p:
            continue
        rho_q = R[q] + rr + np.random.uniform(g_lo, g_hi) * min(rr, R[q])
        ok, x1, y1, x2, y2 = meet(xp, yp, rho_p, X[q], Y[q], rho_q)
        if not ok:
            continue
        cxs[nc], cys[nc] = x1, y1
        cxs[nc + 1], cys[nc + 1] = x2, y2
        nc += 2
    wall = rr * (1 + np.random.uniform(g_lo, g_hi))
    for line_y in (wall, H - wall):
        s = rho_p * rho_p - (line_y - yp) ** 2
        if s >= 0:
            s = math.sqrt(s)
            cxs[nc], cys[nc] = xp - s, line_y
            cxs[nc + 1], cys[nc + 1] = xp + s, line_y
            nc += 2
    for line_x in (wall, W - wall):
        s = rho_p * rho_p - (line_x - xp) ** 2
        if s >= 0:
            s = math.sqrt(s)
            cxs[nc], cys[nc] = line_x, yp - s
            cxs[nc + 1], cys[nc + 1] = line_x, yp + s
            nc += 2
    lim = rr * (1 + g_lo) * (1 - 1e-12)
    best_x, best_y, found = 0.0, 0.0, False
    for c in range(nc):
        x, y = cxs[c], cys[c]
        if x < lim or y < lim or y > H - lim or x > W - lim:
            continue
        if found and (x > best_x or (x == best_x and y >= best_y)):
            continue
        free = True
        for a in range(m):
            q = nb[a]
            need = (rr + R[q] + g_lo * min(rr, R[q])) * (1 - 1e-12)
            ddx, ddy = x - X[q], y - Y[q]
            if ddx * ddx + ddy * ddy < need * need:
                free = False
                break
        if free:
            best_x, best_y, found = x, y, True
    return found, best_x, best_y


@njit(cache=True, nogil=True)  # nogil: the main thread stays free to handle a signal (packing)
def place(radii, W, H, g_lo, g_hi, seed):
    """Place discs of ``radii`` (in placement order); returns (X, Y, R) of those placed."""
    np.random.seed(seed)
    n = radii.shape[0]
    r_max = radii.max()
    r_min = radii.min()
    cell = 2 * r_max * (1 + g_hi)
    ncx = int(W // cell) + 2
    ncy = int(H // cell) + 2
    head = np.full(ncx * ncy, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    X = np.empty(n)
    Y = np.empty(n)
    R = np.empty(n)
    # size classes: geometric bins; each a stack holding its radii in reversed placement order
    if r_max > r_min:
        edges = np.exp(np.linspace(math.log(r_min), math.log(r_max * (1 + 1e-12)), N_BINS + 1))
    else:
        edges = np.full(N_BINS + 1, r_max * 2)
    order = np.empty(n, np.int64)
    for i in range(n):
        b = 0
        if r_max > r_min:
            b = np.searchsorted(edges, radii[i]) - 1
            b = min(max(b, 0), N_BINS - 1)
        order[i] = b
    count = np.zeros(N_BINS, np.int64)
    for i in range(n):
        count[order[i]] += 1
    start = np.zeros(N_BINS + 1, np.int64)
    for b in range(N_BINS):
        start[b + 1] = start[b] + count[b]
    vals = np.empty(n)
    top = np.zeros(N_BINS, np.int64)
    for i in range(n - 1, -1, -1):
        b = order[i]
        vals[start[b] + top[b]] = radii[i]
        top[b] += 1
    hx = np.empty(n)
    hy = np.empty(n)
    hi = np.empty(n, np.int64)
    hsize = 0
    nb = np.empty(n, np.int64)
    cxs = np.empty(2 * n + 8)
    cys = np.empty(2 * n + 8)
    ctx = (X, Y, R, head, nxt, ncx, ncy, cell, r_max, W, H, g_lo, g_hi, nb, cxs, cys)
    placed = 0
    nxt_draw = 0
    # the first disc in the bottom-left corner
    b0 = order[0]
    r0 = vals[start[b0] + top[b0] - 1]
    top[b0] -= 1
    nxt_draw = 1
    g0 = 1 + np.random.uniform(g_lo, g_hi)
    X[0], Y[0], R[0] = r0 * g0, r0 * g0, r0
    cidx = int(X[0] // cell) * ncy + int(Y[0] // cell)
    nxt[0] = head[cidx]
    head[cidx] = 0
    hsize = _heap_push(hx, hy, hi, hsize, X[0], Y[0], 0)
    placed = 1
    left = n - 1
    while left > 0 and hsize > 0:
        p = hi[0]
        b = order[nxt_draw]
        rr = vals[start[b] + top[b] - 1]
        ok, px, py = _fits(p, rr, ctx)
        b_used = b
        if not ok:
            nbelow = 0
            below = np.empty(N_BINS, np.int64)
            for c in range(b):
                if top[c] > 0:
                    below[nbelow] = c
                    nbelow += 1
            if nbelow == 0:
                hsize = _heap_pop(hx, hy, hi, hsize)
                continue
            ok, px, py = _fits(p, vals[start[below[0]] + top[below[0]] - 1], ctx)
            if not ok:
                hsize = _heap_pop(hx, hy, hi, hsize)
                continue
            lo, hi_b = 0, nbelow
            while hi_b - lo > 1:
                mid = (lo + hi_b) // 2
                c = below[mid]
                ok2, tx, ty = _fits(p, vals[start[c] + top[c] - 1], ctx)
                if ok2:
                    lo, px, py = mid, tx, ty
                else:
                    hi_b = mid
            b_used = below[lo]
            j = nxt_draw
            while order[j] != b_used:
                j += 1
            order[j] = b
        nxt_draw += 1
        left -= 1
        r_new = vals[start[b_used] + top[b_used] - 1]
        top[b_used] -= 1
        X[placed], Y[placed], R[placed] = px, py, r_new
        cidx = int(px // cell) * ncy + int(py // cell)
        nxt[placed] = head[cidx]
        head[cidx] = placed
        hsize = _heap_push(hx, hy, hi, hsize, px, py, placed)
        placed += 1
    return X[:placed].copy(), Y[:placed].copy(), R[:placed].copy()
