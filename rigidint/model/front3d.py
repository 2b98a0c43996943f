"""The 3D packing's advancing front, compiled (numba): the one sphere placement (packing3d.py).

The 2D front (front.py) with spheres: each new sphere goes where it is tangent, up to a random gap,
to three placed spheres, or to two spheres and a wall, or to one sphere and two walls; around the
anchor (the placed sphere of smallest (x, y, z) that still has room), at the candidate position of
smallest (x, y, z) that is free. A cell grid kept as linked lists, a binary heap of anchors ordered
by (x, y, z, id), the remaining radii in N_BINS size classes drawn with the balance weights of the
2D front. The random stream is the packing's own ``numpy.random.Generator``: the same seed gives
the same packing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .front import behind, uniform

N_BINS = 12


@njit(cache=True)
def _less(hk, a, b):
    for c in range(3):
        if hk[a, c] != hk[b, c]:
            return hk[a, c] < hk[b, c]
    return hk[a, 3] < hk[b, 3]


@njit(cache=True)
def _swap(hk, a, b):
    for c in range(4):
        hk[a, c], hk[b, c] = hk[b, c], hk[a, c]


@njit(cache=True)
def _push(hk, size, x, y, z, i):
    k = size
    hk[k, 0], hk[k, 1], hk[k, 2], hk[k, 3] = x, y, z, float(i)
    while k > 0:
        parent = (k - 1) // 2
        if _less(hk, k, parent):
            _swap(hk, k, parent)
            k = parent
        else:
            break
    return size + 1


@njit(cache=True)
def _pop(hk, size):
    size -= 1
    _swap(hk, 0, size)
    k = 0
    while True:
        left, right, best = 2 * k + 1, 2 * k + 2, k
        if left < size and _less(hk, left, best):
            best = left
        if right < size and _less(hk, right, best):
            best = right
        if best == k:
            break
        _swap(hk, k, best)
        k = best
    return size


@njit(cache=True)
def _preferred(ptr, start, total, placed, area_placed, area_total, balance, rng, w):
    """The size class of the next sphere to try, drawn with the balance weights (packing.py)."""
    t = area_placed / area_total
    s = 0.0
    for b in range(N_BINS):
        lag = (total[b] * t - placed[b]) / (math.sqrt(total[b]) + 1)
        lag = min(max(lag, -10.0), 10.0)
        w[b] = float(start[b + 1] - ptr[b]) * math.exp(balance * lag)
        s += w[b]
    u = rng.random() * s
    acc = 0.0
    for b in range(N_BINS):
        acc += w[b]
        if u < acc and w[b] > 0:
            return b
    for b in range(N_BINS - 1, -1, -1):
        if w[b] > 0:
            return b
    return 0


@njit(cache=True)
def _better(x, y, z, found, best):
    if not found:
        return True
    if x != best[0]:
        return x < best[0]
    if y != best[1]:
        return y < best[1]
    return z < best[2]


@njit(cache=True)
def _consider(x, y, z, found, best, lim, L, rr, m, nb, P, R, g_lo):
    """Candidate (x, y, z): taken if inside the walls' limit, before the best so far in (x, y, z)
    order, and free of the neighbours ``nb[:m]`` (gap at least g_lo times the smaller radius)."""
    if not (x >= lim and y >= lim and z >= lim):
        return found
    if not (x <= L[0] - lim and y <= L[1] - lim and z <= L[2] - lim):
        return found
    if not _better(x, y, z, found, best):
        return found
    for a in range(m):
        q = nb[a]
        need = (rr + R[q] + g_lo * min(rr, R[q])) * (1 - 1e-12)
        dx, dy, dz = x - P[q, 0], y - P[q, 1], z - P[q, 2]
        if not (dx * dx + dy * dy + dz * dz >= need * need):
            return found
    best[0], best[1], best[2] = x, y, z
    return True


@njit(cache=True)
def _three_spheres(P, a, b, c, ra, rb, rc, pts):
    """The two points at distances ra, rb, rc from the centres P[a], P[b], P[c]
    (trilateration) into ``pts`` (2, 3): False if there are none."""
    ex0, ex1, ex2 = P[b, 0] - P[a, 0], P[b, 1] - P[a, 1], P[b, 2] - P[a, 2]
    d = math.sqrt(ex0 * ex0 + ex1 * ex1 + ex2 * ex2)
    if d == 0:
        return False
    ex0, ex1, ex2 = ex0 / d, ex1 / d, ex2 / d
    v0, v1, v2 = P[c, 0] - P[a, 0], P[c, 1] - P[a, 1], P[c, 2] - P[a, 2]
    i = ex0 * v0 + ex1 * v1 + ex2 * v2
    ey0, ey1, ey2 = v0 - i * ex0, v1 - i * ex1, v2 - i * ex2
    j = math.sqrt(ey0 * ey0 + ey1 * ey1 + ey2 * ey2)
    if j <= 1e-9 * d:
        return False
    ey0, ey1, ey2 = ey0 / j, ey1 / j, ey2 / j
    ez0 = ex1 * ey2 - ex2 * ey1
    ez1 = ex2 * ey0 - ex0 * ey2
    ez2 = ex0 * ey1 - ex1 * ey0
    u = (ra * ra - rb * rb + d * d) / (2 * d)
    w = (ra * ra - rc * rc + i * i + j * j) / (2 * j) - i * u / j
    h2 = ra * ra - u * u - w * w
    if not h2 >= 0:
        return False
    h = math.sqrt(h2)
    b0 = P[a, 0] + u * ex0 + w * ey0
    b1 = P[a, 1] + u * ex1 + w * ey1
    b2 = P[a, 2] + u * ex2 + w * ey2
    pts[0, 0], pts[0, 1], pts[0, 2] = b0 + h * ez0, b1 + h * ez1, b2 + h * ez2
    pts[1, 0], pts[1, 1], pts[1, 2] = b0 - h * ez0, b1 - h * ez1, b2 - h * ez2
    return True


@njit(cache=True)
def _point(ax, value, u_val, v_val):
    """(x, y, z) with coordinate ``ax`` = value, (ax + 1) % 3 = u_val, (ax + 2) % 3 = v_val."""
    if ax == 0:
        return value, u_val, v_val
    if ax == 1:
        return v_val, value, u_val
    return u_val, v_val, value


@njit(cache=True)
def _fits(p, rr, rng, P, R, head, nxt, nc, cell, r_max, L, g_lo, g_hi, nb, rho, ctc, pts):
    """Smallest-(x, y, z) valid position of a sphere of radius rr around sphere p:
    (ok, x, y, z)."""
    pp = P[p]  # a view: no copy
    rp = R[p]
    rho_p = rp + rr + uniform(rng, g_lo, g_hi) * min(rr, rp)
    # the spheres near p that can touch or block the new sphere
    reach = rho_p + rr + r_max * (1 + g_hi)
    k = int(math.ceil(reach / cell))
    c0 = int(pp[0] // cell)
    c1 = int(pp[1] // cell)
    c2 = int(pp[2] // cell)
    m = 0
    nctc = 0
    for ix in range(max(c0 - k, 0), min(c0 + k, nc[0] - 1) + 1):
        for iy in range(max(c1 - k, 0), min(c1 + k, nc[1] - 1) + 1):
            for iz in range(max(c2 - k, 0), min(c2 + k, nc[2] - 1) + 1):
                q = head[(ix * nc[1] + iy) * nc[2] + iz]
                while q >= 0:
                    if q != p:
                        dx = P[q, 0] - pp[0]
                        dy = P[q, 1] - pp[1]
                        dz = P[q, 2] - pp[2]
                        dd = math.sqrt(dx * dx + dy * dy + dz * dz)
                        if dd < rho_p + rr + R[q] * (1 + g_hi):
                            nb[m] = q
                            m += 1
                            rho_q = R[q] + rr + uniform(rng, g_lo, g_hi) * min(rr, R[q])
                            if dd < rho_p + rho_q and dd > abs(rho_p - rho_q):
                                ctc[nctc] = q
                                rho[nctc] = rho_q
                                nctc += 1
                    q = nxt[q]
    wall = rr * (1 + uniform(rng, g_lo, g_hi))
    lim = rr * (1 + g_lo) * (1 - 1e-12)
    best = np.empty(3)
    found = False
    # three spheres: p and two of its contacts
    for a in range(nctc):
        qa = ctc[a]
        for b in range(a + 1, nctc):
            qb = ctc[b]
            dx = P[qa, 0] - P[qb, 0]
            dy = P[qa, 1] - P[qb, 1]
            dz = P[qa, 2] - P[qb, 2]
            if dx * dx + dy * dy + dz * dz >= (rho[a] + rho[b]) ** 2:
                continue
            if _three_spheres(P, p, qa, qb, rho_p, rho[a], rho[b], pts):
                for s in range(2):
                    found = _consider(
                        pts[s, 0], pts[s, 1], pts[s, 2], found, best, lim, L, rr, m, nb, P, R, g_lo
                    )
    # two spheres and a wall: the circle of p and q on the wall's plane
    for ax in range(3):
        for side in range(2):
            line = wall if side == 0 else L[ax] - wall
            off_p = line - pp[ax]
            s_p = rho_p * rho_p - off_p * off_p
            if not s_p > 0:
                continue
            u, v = (ax + 1) % 3, (ax + 2) % 3
            for a in range(nctc):
                q = ctc[a]
                off_q = line - P[q, ax]
                s_q = rho[a] * rho[a] - off_q * off_q
                if not s_q > 0:
                    continue
                r1, r2 = math.sqrt(s_p), math.sqrt(s_q)
                du, dv = P[q, u] - pp[u], P[q, v] - pp[v]
                d = math.sqrt(du * du + dv * dv)
                if not (d < r1 + r2 and d > abs(r1 - r2)):
                    continue
                aa = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
                hh = math.sqrt(max(r1 * r1 - aa * aa, 0.0))
                mu, mv = pp[u] + aa * du / d, pp[v] + aa * dv / d
                for sign in (-1.0, 1.0):
                    x, y, z = _point(ax, line, mu - sign * hh * dv / d, mv + sign * hh * du / d)
                    found = _consider(x, y, z, found, best, lim, L, rr, m, nb, P, R, g_lo)
    # one sphere and two walls: the line where the two walls' planes meet
    for ax1 in range(3):
        for ax2 in range(ax1 + 1, 3):
            ax3 = 3 - ax1 - ax2
            for s1 in range(2):
                l1 = wall if s1 == 0 else L[ax1] - wall
                for s2 in range(2):
                    l2 = wall if s2 == 0 else L[ax2] - wall
                    s = rho_p * rho_p - (l1 - pp[ax1]) ** 2 - (l2 - pp[ax2]) ** 2
                    if not s >= 0:
                        continue
                    s = math.sqrt(s)
                    for sign in (-1.0, 1.0):
                        x3 = pp[ax3] + sign * s
                        # ax1 < ax2: (0, 1) -> z free, (0, 2) -> y free, (1, 2) -> x free
                        if ax3 == 2:
                            x, y, z = l1, l2, x3
                        elif ax3 == 1:
                            x, y, z = l1, x3, l2
                        else:
                            x, y, z = x3, l1, l2
                        found = _consider(x, y, z, found, best, lim, L, rr, m, nb, P, R, g_lo)
    return found, best[0], best[1], best[2]


@njit(cache=True, nogil=True)  # nogil: the main thread can take a signal
def place(vals, start, volume_total, W, H, D, g_lo, g_hi, balance, fill_slack, rng):
    """The advancing front on the radii sorted into size classes: class b holds
    ``vals[start[b]:start[b + 1]]`` in placement order (float64, in). Returns (P, R): the centres
    (n, 3) and radii (n,) of the spheres placed, in order."""
    n = vals.shape[0]
    r_max = vals.max()
    cell = r_max * (1 + g_hi)
    L = np.array([W, H, D])
    nc = np.empty(3, np.int64)
    for a in range(3):
        nc[a] = int(L[a] // cell) + 2
    head = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    tail = np.full(nc[0] * nc[1] * nc[2], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    P = np.empty((n, 3))
    R = np.empty(n)
    hk = np.empty((n, 4))
    nb = np.empty(n, np.int64)
    ctc = np.empty(n, np.int64)
    rho = np.empty(n)
    pts = np.empty((2, 3))
    w = np.empty(N_BINS)
    below = np.empty(N_BINS, np.int64)
    ptr = start[:N_BINS].copy()
    total = np.empty(N_BINS)
    for b in range(N_BINS):
        total[b] = float(start[b + 1] - start[b])
    placed = np.zeros(N_BINS)
    vol_placed = 0.0
    n_placed = 0
    hsize = 0
    left = n
    b_used = _preferred(ptr, start, total, placed, vol_placed, volume_total, balance, rng, w)
    px, py, pz = 0.0, 0.0, 0.0
    first = True
    while True:
        rr = vals[ptr[b_used]]
        ptr[b_used] += 1
        placed[b_used] += 1
        vol_placed += rr * rr * rr
        left -= 1
        if first:
            g0 = 1 + uniform(rng, g_lo, g_hi)
            px, py, pz = rr * g0, rr * g0, rr * g0
            first = False
        P[n_placed, 0], P[n_placed, 1], P[n_placed, 2] = px, py, pz
        R[n_placed] = rr
        c = (int(px // cell) * nc[1] + int(py // cell)) * nc[2] + int(pz // cell)
        if head[c] < 0:
            head[c] = n_placed
        else:
            nxt[tail[c]] = n_placed
        tail[c] = n_placed
        hsize = _push(hk, hsize, px, py, pz, n_placed)
        n_placed += 1
        ok = False
        while left > 0 and hsize > 0:
            p = int(hk[0, 3])
            b = _preferred(ptr, start, total, placed, vol_placed, volume_total, balance, rng, w)
            ok, px, py, pz = _fits(
                p,
                vals[ptr[b]],
                rng,
                P,
                R,
                head,
                nxt,
                nc,
                cell,
                r_max,
                L,
                g_lo,
                g_hi,
                nb,
                rho,
                ctc,
                pts,
            )
            b_used = b
            if ok:
                break
            t = vol_placed / volume_total
            nbelow = behind(ptr, start, total, placed, t, fill_slack, b, below)
            if nbelow > 0:
                ok, px, py, pz = _fits(
                    p,
                    vals[ptr[below[0]]],
                    rng,
                    P,
                    R,
                    head,
                    nxt,
                    nc,
                    cell,
                    r_max,
                    L,
                    g_lo,
                    g_hi,
                    nb,
                    rho,
                    ctc,
                    pts,
                )
            if not ok:
                hsize = _pop(hk, hsize)  # retired
                continue
            lo, hi_b = 0, nbelow  # below[lo] fits, below[hi_b] (or b) does not
            while hi_b - lo > 1:
                mid = (lo + hi_b) // 2
                ok2, tx, ty, tz = _fits(
                    p,
                    vals[ptr[below[mid]]],
                    rng,
                    P,
                    R,
                    head,
                    nxt,
                    nc,
                    cell,
                    r_max,
                    L,
                    g_lo,
                    g_hi,
                    nb,
                    rho,
                    ctc,
                    pts,
                )
                if ok2:
                    lo, px, py, pz = mid, tx, ty, tz
                else:
                    hi_b = mid
            b_used = below[lo]
            break
        if not ok:
            break
    return P[:n_placed].copy(), R[:n_placed].copy()
