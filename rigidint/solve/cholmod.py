"""Optional fastest exact engine: CHOLMOD's rank-one up/downdates of the factor itself.

Needs scikit-sparse 0.4.16 built against the system SuiteSparse (Debian: ``apt-get install
libsuitesparse-dev`` then ``pip install scikit-sparse==0.4.16``; 0.5.0 does not build against
Debian 12's SuiteSparse 5.12). A crack removes k_n b b^T from K: the factor is downdated in place
with the column sqrt(k_n) b (about a fifth of a solve here), then one solve gives the new state.
Particles that left change the free DOFs: then it factorizes afresh. Every state is checked by its
equilibrium residual; a failed check (e.g. a downdate that lost accuracy) also starts afresh.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix, diags

from ..errors import RigidintError
from .linalg import RESIDUAL_TOL, robust_solve

try:
    from sksparse.cholmod import CholmodError, cholesky

    AVAILABLE = True
except ImportError:
    AVAILABLE = False


class CholmodSolver:
    name = "cholmod"

    def __init__(self, B: csr_matrix, u0: np.ndarray):
        if not AVAILABLE:
            raise RigidintError(
                "run.engine: cholmod needs scikit-sparse 0.4.16 (apt-get install "
                "libsuitesparse-dev; pip install scikit-sparse==0.4.16), or use lowrank"
            )
        self.B = B.tocsr()
        self.Bt = self.B.T.tocsr()
        self.u0 = u0
        self.Bu0 = self.B @ u0  # (2m,): only rows that see the prescribed top displacement
        self.top_rows = np.flatnonzero(self.Bu0)
        self.Bt_top = self.Bt[:, self.top_rows].tocsr()
        self.regularized_solves = 0
        self.factorizations = 0
        self.updates = 0
        self._factor = None
        self.free: np.ndarray | None = None

    def _columns(self, rows: np.ndarray, scale: np.ndarray) -> csc_matrix:
        """(n_free, len(rows)) CSC: scale * B_F[row]^T, built straight from B_F's CSR arrays."""
        Bf = self.Bf
        lo, hi = Bf.indptr[rows], Bf.indptr[rows + 1]
        take = np.concatenate([np.arange(a, b) for a, b in zip(lo, hi, strict=True)])
        data = Bf.data[take] * np.repeat(scale, hi - lo)
        indptr = np.concatenate([[0], np.cumsum(hi - lo)])
        C = csc_matrix((data, Bf.indices[take], indptr), shape=(Bf.shape[1], len(rows)))
        C.has_sorted_indices = True
        return C

    def _rhs(self, k: np.ndarray) -> np.ndarray:
        return -(self.Bt_top @ (k[self.top_rows] * self.Bu0[self.top_rows]))[self.f]

    def _refactor(self, k: np.ndarray, free: np.ndarray) -> np.ndarray:
        self.factorizations += 1
        f = np.flatnonzero(free)
        self.f, self.free = f, free.copy()
        K = (self.Bt @ diags(k) @ self.B).tocsr()
        Kff = K[f][:, f].tocsc()
        self.Bf = self.B[:, f].tocsr()
        b = self._rhs(k)
        self.b_norm = float(np.linalg.norm(b)) or 1.0
        self.k = k.copy()
        try:
            self._factor = cholesky(Kff, mode="simplicial") if len(f) else None
            x = self._factor(b) if len(f) else np.zeros(0)
            if not self._ok(x, k, b):
                raise CholmodError("inaccurate")
        except CholmodError:
            self._factor = None
            x, reg = robust_solve(Kff.tocsr(), b)
            self.regularized_solves += reg
        return x

    def _ok(self, x: np.ndarray, k: np.ndarray, b: np.ndarray | None = None) -> bool:
        """Finite, and (after a fresh factorization) in equilibrium; after updates the engine
        checks the residual itself and asks for a fresh start when it fails."""
        if not np.all(np.isfinite(x)):
            return False
        if b is None:
            return True
        u = self.u0.copy()
        u[self.f] = x
        r = (self.Bt @ (k * (self.B @ u)))[self.f]
        return bool(np.linalg.norm(r) <= RESIDUAL_TOL * self.b_norm)

    def solve(self, k: np.ndarray, free: np.ndarray, changed: np.ndarray | None) -> np.ndarray:
        # a changed free set always comes with changed=None (the engine's contract)
        fresh = changed is None or self._factor is None
        x = None
        if not fresh:
            assert changed is not None
            rows = np.unique(changed)
            rows = rows[k[rows] != self.k[rows]]
            delta = k[rows] - self.k[rows]
            try:
                for sign in (1, -1):
                    sel = rows[np.sign(delta) == sign]
                    if len(sel):
                        self._factor.update_inplace(
                            self._columns(sel, np.sqrt(np.abs(k[sel] - self.k[sel]))),
                            subtract=sign < 0,
                        )
                        self.updates += len(sel)
                self.k[rows] = k[rows]
                x = self._factor(self._rhs(k))
                if not self._ok(x, k):
                    x = None
            except CholmodError:
                x = None
        if x is None:
            x = self._refactor(k, free)
        u = self.u0.copy()
        u[self.f] = x
        return u
