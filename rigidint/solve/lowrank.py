"""The fast exact engine: one cached factorization, cracks applied as rank-one updates.

A crack removes the normal spring of one interface: K_new = K + delta * b b^T with b the normal
row of B and delta = -k_n. With A_0 = K_FF factorized at the last restart, the product form

    A_k^{-1} = A_0^{-1} - sum_l c_l s_l s_l^T,   s_l = A_{l-1}^{-1} b_l,
    c_l = delta_l / (1 + delta_l b_l^T s_l)

needs, per cracked interface, one solve with the cached factor (A_0^{-1} b_k), a product with
the stored s vectors (b_k has 6 entries, so s_l^T b_k is a gather) and an O(n) update of the
solution. A vanishing denominator means the crack leaves a mechanism whose mode is s itself
(A_new s = b * denom = 0): a ground spring at the DOF where s is largest is added first, as one
more rank-one term; it does no work (mechanisms.py), and the crack's update then has a healthy
denominator, so the factor survives. A change of the free DOFs (particles that left) or
``restart`` updates since the last factorization start over from a fresh factorization, with the
mechanisms found afresh (the engine checks every state and asks for a fresh start when a check
fails). The result is the reference engine's to rounding.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import csr_matrix

from .factor import fast_factorize
from .linalg import full_field, pinned_solve
from .mechanisms import DENOM_TOL
from .rowops import all_finite, changed_rows, row_on_free
from .solver import SolverBase


class LowRankSolver(SolverBase):
    """Cached factor + rank-one product-form updates; exact (checked by the engine)."""

    name = "lowrank"

    def __init__(self, B: csr_matrix, u0: np.ndarray, dof: int = 3, restart: int = 120):
        super().__init__(B, u0, dof)
        self.restart = restart
        self._lu: Any = None  # the cached factorization (fast_factorize)

    # -- a fresh start -----------------------------------------------------------------------
    def _refactor(self, k: np.ndarray, free: np.ndarray) -> np.ndarray:
        self.factorizations += 1
        f = np.flatnonzero(free)
        # the mechanisms pinned since the last fresh start are still mechanisms
        pins = self.book.carried(free)
        u, pins, lu = pinned_solve(self.B, self.Bt, self.u0, k, free, pins, factor=fast_factorize)
        self.book.reset(pins, free)
        self.f = f
        self.free = free.copy()
        self.pos = np.full(len(free), -1, np.int64)
        self.pos[f] = np.arange(len(f))
        self._lu = lu
        self.k = k.copy()
        self.x = u[f]
        self.diag = np.asarray(self.Bt.multiply(self.Bt) @ k)[f]  # K_FF's diagonal
        self.S = np.empty((len(f), self.restart), order="F")
        self.c = np.empty(self.restart)
        self.n_up = 0
        return self.x

    # -- one rank-one change -----------------------------------------------------------------
    def _apply_inverse(self, pf: np.ndarray, vf: np.ndarray) -> np.ndarray:
        """s = A_k^-1 b for the sparse vector b (values vf at free positions pf)."""
        rhs = np.zeros(len(self.f))
        rhs[pf] = vf
        s = self._lu.solve(rhs)
        k = self.n_up
        if k:
            S = self.S[:, :k]
            s -= S @ (self.c[:k] * (S[pf].T @ vf))
        return s

    def _push(self, pf, vf, s, delta: float, beta: float) -> bool:
        """Add delta * b b^T (b: vf at pf; b_P . u_P = -beta) given s = A^-1 b."""
        if self.n_up >= self.restart:
            return False
        bs = float(vf @ s[pf])
        denom = 1.0 + delta * bs
        c = delta / denom
        bx = float(vf @ self.x[pf])
        db = delta * beta
        self.x += s * (db - c * (bx + db * bs))
        self.S[:, self.n_up] = s
        self.c[self.n_up] = c
        self.n_up += 1
        self.updates += 1
        return True

    def _update(self, row: int, delta: float) -> bool:
        B = self.B
        # b_P . u_P enters the right-hand side
        pf, vf, beta = row_on_free(B.indptr, B.indices, B.data, self.pos, self.u0, row)
        s = self._apply_inverse(pf, vf)
        if 1.0 + delta * float(vf @ s[pf]) < DENOM_TOL:
            # the crack leaves a mechanism with mode s: pin it first (no work, no force)
            d = int(np.argmax(np.abs(s) * np.sqrt(self.diag)))
            kappa = float(self.diag[d])
            one = np.array([d])
            e_d = np.ones(1)
            if not self._push(one, e_d, self._apply_inverse(one, e_d), kappa, 0.0):
                return False
            self.book.add(d, kappa, by_crack=True)
            s = self._apply_inverse(pf, vf)
            if 1.0 + delta * float(vf @ s[pf]) < DENOM_TOL:
                return False
        return self._push(pf, vf, s, delta, beta)

    def resolve(self) -> np.ndarray:
        """The current state again from the factor and the stored updates (no refactoring)."""
        rhs = -(self.Bt[self.f] @ (self.k * (self.B @ self.u0)))
        x = self._lu.solve(rhs)
        if self.n_up:
            S = self.S[:, : self.n_up]
            x -= S @ (self.c[: self.n_up] * (S.T @ rhs))
        self.x = x
        return full_field(self.u0, self.f, x)

    def factorize(self, k: np.ndarray, free: np.ndarray) -> np.ndarray:
        x = self._refactor(k, free)
        return full_field(self.u0, self.f, x)

    def update(self, k: np.ndarray, free: np.ndarray, rows: np.ndarray) -> np.ndarray:
        if self._lu is None:
            return self.factorize(k, free)
        if self.n_up + 2 * len(rows) > self.restart:
            # restart at the last solved state (its pins are complete: every crack since the
            # last fresh start went through the denominator test), then update as usual
            self._refactor(self.k, self.free)
        for row in changed_rows(np.asarray(rows, np.int64), k, self.k).tolist():
            if not self._update(row, float(k[row] - self.k[row])):
                return self.factorize(k, free)
            self.k[row] = k[row]
        if not all_finite(self.x):
            return self.factorize(k, free)
        return full_field(self.u0, self.f, self.x)
