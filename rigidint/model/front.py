"""The packing's advancing front, compiled (numba): the one placement every packing runs.

``packing.pack`` calls ``place`` for every specimen, small or large. The method is described in
packing.py; here it is one loop over plain arrays: a cell grid kept as linked lists, a binary heap
of anchors ordered by (x, y, id), and the remaining radii in 12 size classes. The oracle in the
tests (tests/front_reference.py, Python and numpy) gives the same x, y, r bit for bit
(tests/test_packing_fast.py), so everything that decides the packing is done as there, in the
same floating-point order:

- the random stream is the packing's own ``numpy.random.Generator``, passed in (numba reads the
  same bit generator, whose state thus moves on as in the oracle), and every draw is a double:
  ``rng.uniform(lo, hi)`` and ``rng.uniform(lo, hi, n)`` are ``lo + (hi - lo) * rng.random()``
  each, in the same order (the anchor, then every other neighbor in the grid's order, then the
  walls), and ``rng.choice(12, p=w / w.sum())`` is one ``rng.random()`` looked up with
  ``searchsorted(cdf, u, side="right")`` on ``cdf = p.cumsum(); cdf /= cdf[-1]``;
- ``w.sum()`` is numpy's sum of 12 values (eight partial sums, paired, then the last four added);
- neighbors are met cell by cell in the same order, and in a cell in the order placed;
- ``(a - b) ** 2`` of the wall intersections is the C library's ``pow(a - b, 2.0)`` as in numpy
  and CPython (not ``a * a``, which differs in the last bit in about one case in 1200); the
  exponent ``two`` comes in as an argument so that the compiler cannot turn pow into a product;
- the position kept is the smallest (x, y), the first one met on ties, as ``lexsort`` gives it.

``np.exp`` is the C library's ``exp`` where numpy has no SIMD exp of its own for float64 (AVX2, no
AVX-512); with AVX-512 numpy uses its own, and a weight that differs in the last bit changes a
drawn size class only if the uniform draw falls within about 1e-16 of a class boundary; such a
draw (within ``margin``, 1e-9) is decided by numpy itself (``_preferred_numpy``), so that the
packing is the same there too.

Compiling takes seconds once; numba's on-disk cache (``cache=True``, in ``__pycache__``) keeps the
code for later processes, whose first packing then loads it (a few tenths of a second).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, objmode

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
def uniform(rng, lo, hi):
    return lo + (hi - lo) * rng.random()


@njit(cache=True)
def behind(ptr, start, total, placed, t, fill_slack, b, below):
    """The size classes before ``b`` that have discs left and are at most ``fill_slack`` units
    (sqrt(total) + 1) ahead of their share ``t`` of the placed amount, into ``below``, in
    order: those that may fill a hole class ``b`` does not fit. Returns how many."""
    n = 0
    for c in range(b):
        if ptr[c] < start[c + 1] and placed[c] - total[c] * t <= fill_slack * (
            math.sqrt(total[c]) + 1
        ):
            below[n] = c
            n += 1
    return n


def _preferred_numpy(remaining, total, placed, t, balance, u):
    """The preferred size class in numpy, its own exp included, given the uniform draw ``u``."""
    lag = (total * t - placed) / (np.sqrt(total) + 1)
    w = remaining * np.exp(balance * np.clip(lag, -10, 10))
    cdf = (w / w.sum()).cumsum()
    cdf /= cdf[-1]
    return int(cdf.searchsorted(u, side="right"))


@njit(cache=True)
def _preferred(ptr, start, total, placed, area_placed, area_total, balance, margin, rng, w):
    """The size class of the next disc to try, drawn with the balance weights (packing.py).
    Where the draw is within ``margin`` of a class boundary, numpy decides (its exp may differ
    from the C library's in the last bit: see the module docstring)."""
    t = area_placed / area_total
    for b in range(N_BINS):
        lag = (total[b] * t - placed[b]) / (math.sqrt(total[b]) + 1)
        lag = min(max(lag, -10.0), 10.0)
        w[b] = float(start[b + 1] - ptr[b]) * math.exp(balance * lag)
    # numpy's sum of 12 values: eight partial sums, paired, then the rest one by one
    s = ((w[0] + w[1]) + (w[2] + w[3])) + ((w[4] + w[5]) + (w[6] + w[7]))
    for b in range(8, N_BINS):
        s += w[b]
    acc = 0.0
    for b in range(N_BINS):
        acc = w[b] / s if b == 0 else acc + w[b] / s
        w[b] = acc  # the cumulative sum, in place
    last = w[N_BINS - 1]
    u = rng.random()
    k = 0
    while k < N_BINS and w[k] / last <= u:
        k += 1
    if (k > 0 and u - w[k - 1] / last <= margin) or (k < N_BINS and w[k] / last - u <= margin):
        remaining = np.empty(N_BINS)
        for b in range(N_BINS):
            remaining[b] = float(start[b + 1] - ptr[b])
        with objmode(k="int64"):
            k = _preferred_numpy(remaining, total, placed, t, balance, u)
    return k


@njit(cache=True)
def _free(x, y, rr, m, nb, X, Y, R, g_lo):
    for a in range(m):
        q = nb[a]
        need = (rr + R[q] + g_lo * min(rr, R[q])) * (1 - 1e-12)
        ddx, ddy = x - X[q], y - Y[q]
        if not (ddx * ddx + ddy * ddy >= need * need):
            return False
    return True


@njit(cache=True)
def _consider(x, y, found, bx, by, lim, rr, m, nb, X, Y, R, W, H, g_lo):
    """(found, bx, by) after candidate (x, y): taken if it is inside the walls' limit, before the
    best so far (smallest x, then y) and free of the neighbours."""
    if not (x >= lim and y >= lim and y <= H - lim and x <= W - lim):
        return found, bx, by
    if found and not (x < bx or (x == bx and y < by)):
        return found, bx, by
    if _free(x, y, rr, m, nb, X, Y, R, g_lo):
        return True, x, y
    return found, bx, by


@njit(cache=True)
def _fits(p, rr, rng, ctx):
    """Smallest-x valid position around disc p for radius rr: (ok, x, y). ``ctx`` holds the
    packing's arrays and constants: (X, Y, R, head, nxt, ncx, ncy, cell, r_max, W, H, g_lo, g_hi,
    two, nb, cand)."""
    X, Y, R, head, nxt, ncx, ncy, cell, r_max, W, H, g_lo, g_hi, two, nb, cand = ctx
    xp, yp, rp = X[p], Y[p], R[p]
    reach = rp + 2 * rr * (1 + g_hi) + r_max * (1 + g_hi)
    m = gather(xp, yp, reach, head, nxt, ncx, ncy, cell, nb)
    rho_p = rp + rr + uniform(rng, g_lo, g_hi) * min(rr, rp)
    # circle-circle intersections: cand[0, :nc] the first of each pair, cand[1, :nc] the second
    nc = 0
    for a in range(m):
        q = nb[a]
        if q == p:
            continue
        rq = R[q]
        rho_q = rq + rr + uniform(rng, g_lo, g_hi) * min(rr, rq)
        ok, x1, y1, x2, y2 = meet(xp, yp, rho_p, X[q], Y[q], rho_q)
        if not ok:
            continue
        cand[0, nc], cand[1, nc] = x1, y1
        cand[2, nc], cand[3, nc] = x2, y2
        nc += 1
    wall = rr * (1 + uniform(rng, g_lo, g_hi))
    lim = rr * (1 + g_lo) * (1 - 1e-12)
    found, bx, by = False, 0.0, 0.0
    # candidates in the oracle's order: first points, second points, then the walls'
    for half in range(2):
        for c in range(nc):
            x, y = cand[2 * half, c], cand[2 * half + 1, c]
            found, bx, by = _consider(x, y, found, bx, by, lim, rr, m, nb, X, Y, R, W, H, g_lo)
    for side in range(4):
        vertical = side >= 2
        line = wall if side % 2 == 0 else (W if vertical else H) - wall
        if vertical and not math.isfinite(line):
            continue
        s = rho_p * rho_p - (line - (xp if vertical else yp)) ** two
        if not s >= 0:
            continue
        s = math.sqrt(s)
        for sign in (-1.0, 1.0):
            if vertical:
                x, y = line, yp + sign * s
            else:
                x, y = xp + sign * s, line
            found, bx, by = _consider(x, y, found, bx, by, lim, rr, m, nb, X, Y, R, W, H, g_lo)
    return found, bx, by


@njit(cache=True, nogil=True)  # nogil: the main thread can take a signal
def place(vals, start, area_total, W, H, g_lo, g_hi, balance, fill_slack, margin, two, rng):
    """The advancing front on the radii sorted into size classes: class b holds
    ``vals[start[b]:start[b + 1]]`` in placement order (float64, in). ``W`` is inf for "auto".
    Returns (X, Y, R) of the discs placed, in order."""
    n = vals.shape[0]
    r_max = vals.max()
    cell = 2 * r_max * (1 + g_hi)
    # every disc is within one cell of an earlier one, the first within one cell of the corner
    ncx = min(int(min(W, (n + 2) * cell) // cell), n + 2) + 2
    ncy = min(int(H // cell), n + 2) + 2
    head = np.full(ncx * ncy, -1, np.int64)
    tail = np.full(ncx * ncy, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    X = np.empty(n)
    Y = np.empty(n)
    R = np.empty(n)
    hx = np.empty(n)
    hy = np.empty(n)
    hi = np.empty(n, np.int64)
    nb = np.empty(n, np.int64)
    cand = np.empty((4, n))
    w = np.empty(N_BINS)
    below = np.empty(N_BINS, np.int64)
    ptr = start[:N_BINS].copy()
    total = np.empty(N_BINS)
    for b in range(N_BINS):
        total[b] = float(start[b + 1] - start[b])
    placed = np.zeros(N_BINS)
    area_placed = 0.0
    ctx = (X, Y, R, head, nxt, ncx, ncy, cell, r_max, W, H, g_lo, g_hi, two, nb, cand)
    n_placed = 0
    hsize = 0
    left = n
    b_used = _preferred(ptr, start, total, placed, area_placed, area_total, balance, margin, rng, w)
    px, py = 0.0, 0.0
    first = True
    while True:
        # take a disc of class b_used and add it at (px, py) (the first in the corner)
        rr = vals[ptr[b_used]]
        ptr[b_used] += 1
        placed[b_used] += 1
        area_placed += rr * rr
        left -= 1
        if first:
            g0 = 1 + uniform(rng, g_lo, g_hi)
            px, py = rr * g0, rr * g0
            first = False
        X[n_placed], Y[n_placed], R[n_placed] = px, py, rr
        cx, cy = int(px // cell), int(py // cell)
        if cx >= ncx or cy >= ncy:
            raise AssertionError("front.place: a disc outside the cell grid")
        c = cx * ncy + cy
        if head[c] < 0:
            head[c] = n_placed
        else:
            nxt[tail[c]] = n_placed
        tail[c] = n_placed
        hsize = _heap_push(hx, hy, hi, hsize, px, py, n_placed)
        n_placed += 1
        # the next disc: around the leftmost anchor, or retire it
        ok = False
        while left > 0 and hsize > 0:
            p = hi[0]
            b = _preferred(
                ptr, start, total, placed, area_placed, area_total, balance, margin, rng, w
            )
            ok, px, py = _fits(p, vals[ptr[b]], rng, ctx)
            b_used = b
            if ok:
                break
            t = area_placed / area_total
            nbelow = behind(ptr, start, total, placed, t, fill_slack, b, below)
            if nbelow > 0:
                ok, px, py = _fits(p, vals[ptr[below[0]]], rng, ctx)
            if not ok:
                hsize = _heap_pop(hx, hy, hi, hsize)  # retired
                continue
            lo, hi_b = 0, nbelow  # below[lo] fits, below[hi_b] (or b) does not
            while hi_b - lo > 1:
                mid = (lo + hi_b) // 2
                ok2, tx, ty = _fits(p, vals[ptr[below[mid]]], rng, ctx)
                if ok2:
                    lo, px, py = mid, tx, ty
                else:
                    hi_b = mid
            b_used = below[lo]
            break
        if not ok:
            break
    return X[:n_placed].copy(), Y[:n_placed].copy(), R[:n_placed].copy()
