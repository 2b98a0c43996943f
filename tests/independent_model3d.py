"""Independent dense implementation of the 3D model of docs/model3d.md (the brittle law).

Written only from docs/model3d.md, as an oracle for the engine: dense matrices, a fresh assembly
and solve at every event, no import from rigidint. The facets are those of the "chords" rule
(built here) or given (e.g. a lattice's squares). Boundary conditions: the tension specimen with
``boundary = "particles"``. The run stops at the first event that leaves a sphere loose.

Units: inches, lbf, psi. Sphere ids are the indices of the input arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

TIE_REL = 1e-9
SINGULAR_TOL = 1e-10
RANK_TOL = 1e-10


@dataclass(frozen=True)
class Ev:
    """One event, the fields assert_same_events reads."""

    index: int
    w: float
    P_peak: float
    P_after: float
    cracked: tuple  # (i, j) pairs of the facets cracked
    W_f: float
    left: tuple = ()


def chords(x, r, beta):
    """Facets where the influence spheres cross: dict of i, j, c, n, A, h, ai, aj."""
    R = beta * r
    ii, jj = np.triu_indices(len(r), k=1)
    d = np.linalg.norm(x[jj] - x[ii], axis=1)
    ok = (np.abs(R[ii] - R[jj]) < d) & (d < R[ii] + R[jj])
    ii, jj, d = ii[ok], jj[ok], d[ok]
    n = (x[jj] - x[ii]) / d[:, None]
    ai = (d**2 + R[ii] ** 2 - R[jj] ** 2) / (2 * d)
    return {
        "i": ii,
        "j": jj,
        "c": x[ii] + ai[:, None] * n,
        "n": n,
        "A": np.pi * (R[ii] ** 2 - ai**2),
        "h": d - r[ii] - r[jj],
        "ai": ai,
        "aj": d - ai,
    }


def frame(n):
    t1 = np.zeros_like(n)
    for e in range(len(n)):
        k = int(np.argmin(np.abs(n[e])))  # lowest axis on a tie
        ek = np.zeros(3)
        ek[k] = 1.0
        v = np.cross(n[e], ek)
        t1[e] = v / np.linalg.norm(v)
    return t1, np.cross(n, t1)


def element_rows(x, f):
    """(M, 3, 12): rows n, t1, t2 over (u_i, w_i, u_j, w_j)."""
    t1, t2 = frame(f["n"])
    out = np.zeros((len(f["i"]), 3, 12))
    for e in range(len(f["i"])):
        ri = f["c"][e] - x[f["i"][e]]
        rj = f["c"][e] - x[f["j"][e]]
        for k, d in enumerate((f["n"][e], t1[e], t2[e])):
            out[e, k, 0:3] = -d
            out[e, k, 3:6] = -np.cross(ri, d)
            out[e, k, 6:9] = d
            out[e, k, 9:12] = np.cross(rj, d)
    return out


def dofs_of(f):
    i, j = f["i"], f["j"]
    return np.hstack([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)])


def assemble(rows, dofs, k, ndof):
    """K = sum over rows of k b b^T (dense)."""
    ke = np.einsum("es,esa,esb->eab", k, rows, rows)
    K = np.zeros((ndof, ndof))
    np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), ke)
    return K


def solve(K, fixed, values):
    n = K.shape[0]
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[fixed] = values
    Kff = K[np.ix_(free, free)]
    rhs = -K[np.ix_(free, fixed)] @ u[fixed]
    diag = np.diag(Kff)
    if np.any(diag <= 0):
        return None
    s = 1 / np.sqrt(diag)
    try:
        L = np.linalg.cholesky(Kff * s[:, None] * s[None, :])
    except np.linalg.LinAlgError:
        return None
    if np.min(np.diag(L)) ** 2 < SINGULAR_TOL:
        return None
    u[free] = s * scipy.linalg.cho_solve((L, True), s * rhs)
    return u


def loose(x, r, f, cracked, fixed, n_sph):
    """Spheres whose intact constraint rows on (u, w r) have rank < 6 and are independent."""
    t1, t2 = frame(f["n"])
    gram = np.zeros((n_sph, 6, 6))
    count = np.zeros(n_sph, int)
    for p_key in ("i", "j"):
        p = f[p_key]
        arm = f["c"] - x[p]
        for k, d in enumerate((f["n"], t1, t2)):
            w = (~cracked).astype(float) if k == 0 else np.ones(len(p))
            row = np.hstack([d, np.cross(arm, d) / r[p][:, None]])
            np.add.at(gram, p, w[:, None, None] * row[:, :, None] * row[:, None, :])
            np.add.at(count, p, w.astype(int))
    for dof in fixed:
        gram[dof // 6, dof % 6, dof % 6] += 1.0
        count[dof // 6] += 1
    lam = np.linalg.eigvalsh(gram)
    rank = np.sum(lam > RANK_TOL * np.maximum(lam[:, -1:], 1e-300), axis=1)
    return list(np.flatnonzero((rank < 6) & (rank == count)))


def run(
    x,
    r,
    *,
    W,
    H,
    D,
    beta,
    E,
    G,
    ft,
    stiffness="gap",
    notch_depth=0.0,
    notch_y=None,
    facets=None,
    max_events=100,
):
    """The brittle event loop on the tension prism; returns (events, stopped_because)."""
    x, r = np.asarray(x, float), np.asarray(r, float)
    N = len(r)
    R = beta * r
    f = chords(x, r, beta) if facets is None else dict(facets)
    # the notch: the plane y = y_n from x = 0 to x = depth, all z
    if notch_depth > 0:
        yn = H / 2 if notch_y is None else notch_y
        xi, xj = x[f["i"]], x[f["j"]]
        cross = (xi[:, 1] - yn) * (xj[:, 1] - yn) < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = xi[:, 0] + (yn - xi[:, 1]) / (xj[:, 1] - xi[:, 1]) * (xj[:, 0] - xi[:, 0])
        keep = ~(cross & (xc >= 0) & (xc <= notch_depth))
        f = {k: v[keep] for k, v in f.items()}
    # pruning: fewer than 2 facets
    alive = np.ones(N, bool)
    while True:
        live = alive[f["i"]] & alive[f["j"]]
        deg = np.bincount(f["i"][live], minlength=N) + np.bincount(f["j"][live], minlength=N)
        drop = alive & (deg < 2)
        if not drop.any():
            break
        alive &= ~drop
    f = {k: v[alive[f["i"]] & alive[f["j"]]] for k, v in f.items()}
    bottom = alive & (x[:, 1] - R < 0)
    top = alive & (x[:, 1] + R > H)
    cand = np.flatnonzero(bottom)
    anchor = int(cand[np.lexsort((cand, x[cand, 0]))[0]])
    # the anchor's component (union-find)
    parent = list(range(N))

    def root(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in zip(f["i"], f["j"], strict=True):
        parent[root(int(a))] = root(int(b))
    comp = np.array([root(p) == root(anchor) for p in range(N)]) & alive
    f = {k: v[comp[f["i"]] & comp[f["j"]]] for k, v in f.items()}
    bottom &= comp
    top &= comp
    bs = np.flatnonzero(bottom)
    dx = np.abs(x[bs, 0] - x[anchor, 0])
    twist = int(bs[np.lexsort((bs, -dx))[0]])
    length = f["h"] if stiffness == "gap" else f["ai"] + f["aj"]
    kn = E * f["A"] / length
    kt = G / E * kn
    Rv = ft * f["A"]
    fixed = sorted(set([6 * anchor, 6 * anchor + 2, 6 * twist + 2] + list(6 * bs + 1)))
    loaded = list(6 * np.flatnonzero(top) + 1)
    # spheres outside the component: every DOF held (they carry nothing)
    out = [6 * p + c for p in range(N) if not comp[p] for c in range(6)]
    held = np.array(sorted(set(fixed) | set(out)) + loaded)
    values = np.concatenate([np.zeros(len(held) - len(loaded)), np.ones(len(loaded))])
    rows = element_rows(x, f)
    dofs = dofs_of(f)

    def state(cracked):
        if any(comp[p] for p in loose(x, r, f, cracked, fixed + loaded, N)):
            return None
        k = np.column_stack([np.where(cracked, 0.0, kn), kt, kt])
        K = assemble(rows, dofs, k, 6 * N)
        u = solve(K, held, values)
        if u is None:
            return None
        v = np.einsum("esk,ek->es", rows, u[dofs])
        return v[:, 0] * k[:, 0], float(np.sum((K @ u)[loaded]))

    cracked = np.zeros(len(f["i"]), bool)
    cur = state(cracked)
    events: list[Ev] = []
    W_f = 0.0
    if cur is None:
        return events, "loose", f
    while len(events) < max_events:
        Qn, Pbar = cur
        s = np.where(cracked, -np.inf, Qn / Rv)
        Y = s.max()
        if not Y > 0:
            return events, "no_tension", f
        wc = 1 / Y
        new = s >= Y * (1 - TIE_REL)
        cracked = cracked | new
        W_f += float(np.sum(Rv[new] ** 2 / (2 * kn[new])))
        cur = state(cracked)
        pairs = tuple(
            sorted((int(a), int(b)) for a, b in zip(f["i"][new], f["j"][new], strict=True))
        )
        events.append(
            Ev(len(events) + 1, wc, Pbar * wc, np.nan if cur is None else cur[1] * wc, pairs, W_f)
        )
        if cur is None:
            return events, "loose", f
    return events, "max_events", f
