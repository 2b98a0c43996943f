"""Optional fastest exact engine: CHOLMOD's rank-one up/downdates of the factor itself.

Needs scikit-sparse 0.4.16 built against the system SuiteSparse (Debian: ``apt-get install
libsuitesparse-dev`` then ``pip install scikit-sparse==0.4.16``; 0.5.0 does not build against
Debian 12's SuiteSparse 5.12). A crack removes k_n b b^T from K. Per crack, one solve with the
current factor gives s = A^-1 b, hence the denominator 1 - k_n b^T s: where it vanishes the crack
leaves a mechanism with mode s, and a ground spring at the DOF where s is largest is added to the
factor first (an update; it does no work, mechanisms.py), so the factor is never downdated to a
singular matrix. The factor is then downdated in place with the column sqrt(k_n) b (about a
fifth of a solve here) and the solution follows by Sherman-Morrison (no second solve). Particles
that left change the free DOFs: then it factorizes afresh, mechanisms found afresh. Every state
is checked by the engine; a failed check re-solves with the factor, then starts afresh.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix

from ..errors import RigidintError
from .capture import quiet
from .linalg import full_field, pinned_solve
from .lowrank import DENOM_TOL

try:
    from sksparse.cholmod import CholmodError, cholesky

    AVAILABLE = True
except ImportError:
    AVAILABLE = False


class _Factor:
    """CHOLMOD simplicial factor with the fast engine's solve() interface (messages captured)."""

    def __init__(self, A: csc_matrix):
        with quiet():
            self.F = cholesky(A.tocsc(), mode="simplicial")

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self.F(b)


def _cholmod_factor(A):
    try:
        return _Factor(A)
    except CholmodError as e:
        raise RuntimeError(str(e)) from None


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
        self.pins_added = 0
        self._factor: Any = None  # the CHOLMOD factor, updated in place
        self._pins = None
        self._pin_free: np.ndarray | None = None
        self.extra: list[tuple[int, float]] = []
        self.free: np.ndarray | None = None

    @property
    def pinned(self) -> int:
        return (0 if self._pins is None else len(self._pins.dofs)) + len(self.extra)

    def _rhs(self, k: np.ndarray) -> np.ndarray:
        return -(self.Bt_top @ (k[self.top_rows] * self.Bu0[self.top_rows]))[self.f]

    def _refactor(self, k: np.ndarray, free: np.ndarray) -> np.ndarray:
        self.factorizations += 1
        f = np.flatnonzero(free)
        same = self._pin_free is not None and np.array_equal(self._pin_free, free)
        pins = self._pins.with_extra(self.extra) if same and self._pins is not None else None
        self.f, self.free = f, free.copy()
        self.Bf = self.B[:, f].tocsr()
        self.diag = np.asarray(self.Bf.multiply(self.Bf).T @ k)  # K_FF's diagonal
        self.k = k.copy()
        u, pins, fac = pinned_solve(self.B, self.Bt, self.u0, k, free, pins, factor=_cholmod_factor)
        self._factor, self._pins, self._pin_free, self.extra = fac, pins, free.copy(), []
        self.x = u[f]
        return self.x

    def _crack(self, row: int, delta: float) -> bool:
        """Apply k[row] += delta (delta < 0: a crack) to the factor and the solution."""
        Bf, F = self.Bf, self._factor.F
        lo, hi = Bf.indptr[row], Bf.indptr[row + 1]
        pf, vf = Bf.indices[lo:hi], Bf.data[lo:hi]
        b = np.zeros(len(self.f))
        b[pf] = vf
        s = F(b)
        bs = float(vf @ s[pf])
        if 1.0 + delta * bs < DENOM_TOL:
            # a mechanism with mode s: pin it first (an update: the factor stays definite)
            d = int(np.argmax(np.abs(s) * np.sqrt(self.diag)))
            kappa = float(self.diag[d])
            e = np.zeros(len(self.f))
            e[d] = 1.0
            sd = F(e)
            c = kappa / (1.0 + kappa * sd[d])
            self.x -= sd * (c * self.x[d])
            F.update_inplace(csc_matrix(([np.sqrt(kappa)], ([d], [0])), shape=(len(e), 1)))
            self.extra.append((d, kappa))
            self.pins_added += 1
            s = F(b)
            bs = float(vf @ s[pf])
            if 1.0 + delta * bs < DENOM_TOL:
                return False
        beta = -float(self.Bu0[row]) if self.Bu0[row] else 0.0
        c = delta / (1.0 + delta * bs)
        bx = float(vf @ self.x[pf])
        db = delta * beta
        self.x += s * (db - c * (bx + db * bs))
        o = np.argsort(pf)
        C = csc_matrix(
            (vf[o] * np.sqrt(abs(delta)), pf[o], np.array([0, len(pf)])), shape=(len(self.f), 1)
        )
        F.update_inplace(C, subtract=delta < 0)
        self.updates += 1
        return True

    def resolve(self) -> np.ndarray:
        """The current state again from the factor (after a failed check of an updated one)."""
        self.x = self._factor.solve(self._rhs(self.k))
        return full_field(self.u0, self.f, self.x)

    def solve(self, k: np.ndarray, free: np.ndarray, changed: np.ndarray | None) -> np.ndarray:
        # a changed free set always comes with changed=None (the engine's contract)
        fresh = changed is None or self._factor is None
        if not fresh:
            assert changed is not None
            rows = np.unique(changed)
            rows = rows[k[rows] != self.k[rows]]
            try:
                for row in rows:
                    if not self._crack(int(row), float(k[row] - self.k[row])):
                        fresh = True
                        break
                    self.k[row] = k[row]
            except CholmodError:
                fresh = True
            if not fresh and not np.all(np.isfinite(self.x)):
                fresh = True
        x = self._refactor(k, free) if fresh else self.x
        return full_field(self.u0, self.f, x)
