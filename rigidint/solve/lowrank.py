"""The fast exact engine: one cached factorization, cracks applied as rank-one updates.

A crack removes the normal spring of one interface: K_new = K + delta * b b^T with b the normal
row of B and delta = -k_n. With A_0 = K_FF factorized at the last restart, the product form

    A_k^{-1} = A_0^{-1} - sum_l c_l s_l s_l^T,   s_l = A_{l-1}^{-1} b_l,
    c_l = delta_l / (1 + delta_l b_l^T s_l)

needs, per cracked interface, one solve with the cached factor (A_0^{-1} b_k), a product with
the stored s vectors (b_k has 6 entries, so s_l^T b_k is a gather) and an O(n) update of the
solution. A vanishing denominator (a crack that would make K singular), a change of the free
DOFs (particles that left) or ``restart`` updates since the last factorization start over from a
fresh factorization (the engine checks the residual of every state and asks for a fresh start
when it fails). The result is the reference engine's to rounding.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix, diags

from .linalg import fast_factorize, robust_solve

DENOM_TOL = 1e-10


class LowRankSolver:
    """Cached factor + rank-one product-form updates; exact (checked by the residual)."""

    name = "lowrank"

    def __init__(self, B: csr_matrix, u0: np.ndarray, restart: int = 120):
        self.B = B.tocsr()
        self.Bt = self.B.T.tocsr()
        self.u0 = u0
        self.restart = restart
        self.regularized_solves = 0
        self.factorizations = 0
        self.updates = 0
        self._lu = None

    # -- a fresh start -----------------------------------------------------------------------
    def _refactor(self, k: np.ndarray, free: np.ndarray) -> np.ndarray:
        self.factorizations += 1
        K = (self.Bt @ diags(k) @ self.B).tocsr()
        f = np.flatnonzero(free)
        self.f = f
        self.free = free.copy()
        self.pos = np.full(len(free), -1, np.int64)
        self.pos[f] = np.arange(len(f))
        Kff = K[f][:, f].tocsr()
        b = -(K[f] @ self.u0)
        try:
            lu = fast_factorize(Kff) if len(f) else None
        except RuntimeError:
            lu = None
        x, reg = robust_solve(Kff, b, lu) if len(f) else (np.zeros(0), False)
        self.regularized_solves += reg
        # a regularized system cannot be updated: keep no factor, so the next call starts over
        self._lu = None if (reg or lu is None) else lu
        self.k = k.copy()
        self.x = x
        self.S = np.empty((len(f), self.restart), order="F")
        self.c = np.empty(self.restart)
        self.n_up = 0
        return x

    # -- one rank-one change -----------------------------------------------------------------
    def _update(self, row: int, delta: float) -> bool:
        B = self.B
        lo, hi = B.indptr[row], B.indptr[row + 1]
        cols, vals = B.indices[lo:hi], B.data[lo:hi]
        p = self.pos[cols]
        onF = p >= 0
        pf, vf = p[onF], vals[onF]
        beta = -float(vals[~onF] @ self.u0[cols[~onF]])  # b_P . u_P enters the right-hand side
        rhs = np.zeros(len(self.f))
        rhs[pf] = vf
        s = self._lu.solve(rhs)
        k = self.n_up
        if k:
            S = self.S[:, :k]
            s -= S @ (self.c[:k] * (S[pf].T @ vf))
        bs = float(vf @ s[pf])
        denom = 1.0 + delta * bs
        if abs(denom) < DENOM_TOL:
            return False
        c = delta / denom
        bx = float(vf @ self.x[pf])
        db = delta * beta
        self.x += s * (db - c * (bx + db * bs))
        self.S[:, k] = s
        self.c[k] = c
        self.n_up += 1
        self.updates += 1
        return True

    def solve(self, k: np.ndarray, free: np.ndarray, changed: np.ndarray | None) -> np.ndarray:
        fresh = changed is None or self._lu is None or self.n_up + len(changed) > self.restart
        if not fresh:
            assert changed is not None
            rows = np.unique(changed)
            rows = rows[k[rows] != self.k[rows]]
            for row in rows:
                if not self._update(int(row), float(k[row] - self.k[row])):
                    fresh = True
                    break
                self.k[row] = k[row]
            if not fresh and not np.all(np.isfinite(self.x)):
                fresh = True
        x = self._refactor(k, free) if fresh else self.x
        u = self.u0.copy()
        u[self.f] = x
        return u
