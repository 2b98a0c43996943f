"""Kinematic matrix B and stiffness K = B^T diag(k) B (paper Eqs. 3-6, restated in docs/model.md).

DOF 3p + 0, 1, 2 of particle p: u_x, u_y, omega. Row 2e of B gives the opening v_n of interface e,
row 2e + 1 its sliding v_t:
    v_n = n . (u_j - u_i) + s * (omega_i - omega_j)
    v_t = t . (u_j - u_i) - a_i * omega_i - a_j * omega_j
with c = x_i + a_i n + s t the interface center: s = 0 for the paper's chords (c on the center
line); a power facet's midpoint may lie off it (model/network.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix, diags

from ..model.specimen import Specimen
from .assembly3d import DOF_3D, ROWS_3D, kinematic_matrix3d

#: DOFs per particle in 2D (u_x, u_y, omega) and rows of B per interface (opening, sliding)
DOF_PER_PARTICLE = 3
ROWS_PER_INTERFACE = 2


@dataclass(frozen=True)
class Kinematics:
    """What the engine needs of the geometry: B, its transpose, the prescribed unit field and
    the layout (a 3D geometry has 6 DOFs per particle and 3 rows per interface)."""

    B: csr_matrix  # (rows * m, dof * N) kinematic matrix
    Bt: csr_matrix  # (dof * N, rows * m)
    u0: np.ndarray  # (dof * N,) in: the prescribed field for w = 1
    dof: int  # DOFs per particle
    rows: int  # rows of B per interface: the normal first, then the shear components

    @classmethod
    def of(cls, spec: Specimen) -> Kinematics:
        """B of the specimen's geometry: 3 DOFs and 2 rows in 2D, 6 and 3 in 3D (assembly3d)."""
        if spec.dim == 3:
            net, nid = spec.network, spec.network_id
            B = kinematic_matrix3d(
                spec.packing.x, spec.i, spec.j, net.c[nid], net.n[nid], spec.packing.n
            )
            return cls(B, B.T.tocsr(), spec.unit_displacement(), DOF_3D, ROWS_3D)
        B = kinematic_matrix(spec)
        return cls(B, B.T.tocsr(), spec.unit_displacement(), DOF_PER_PARTICLE, ROWS_PER_INTERFACE)

    def shear(self, q: np.ndarray) -> np.ndarray:
        """(m,) the shear of per-row values q (rows * m,): the one shear row in 2D (signed),
        the magnitude of the shear components in 3D."""
        if self.rows == 2:
            return q[1::2]
        return np.sqrt(np.sum(q.reshape(-1, self.rows)[:, 1:] ** 2, axis=1))

    def initial_rows(self, spec: Specimen) -> np.ndarray:
        """(rows * m,) lbf/in: k_n on the normal row, k_t on each shear row."""
        k = np.empty((spec.m, self.rows))
        k[:, 0] = spec.kn
        k[:, 1:] = spec.kt[:, None]
        return k.ravel()


def kinematic_matrix(spec: Specimen) -> csr_matrix:
    """(2m, 3N) B over the existing interfaces of ``spec``."""
    net = spec.network
    nid = spec.network_id
    i, j = net.i[nid], net.j[nid]
    n = net.n[nid]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    a_i, a_j, s = net.a_i[nid], net.a_j[nid], net.s[nid]
    m = len(nid)
    # each row has 6 entries: (u_x, u_y, omega) of i, then of j
    rows = np.repeat(np.arange(2 * m), 6)
    ci = 3 * i[:, None] + np.arange(3)
    cj = 3 * j[:, None] + np.arange(3)
    cols_e = np.hstack([ci, cj])  # (m, 6)
    cols = np.stack([cols_e, cols_e], axis=1).reshape(-1)
    normal = np.column_stack([-n[:, 0], -n[:, 1], s, n[:, 0], n[:, 1], -s])
    slide = np.column_stack([-t[:, 0], -t[:, 1], -a_i, t[:, 0], t[:, 1], -a_j])
    vals = np.stack([normal, slide], axis=1).reshape(-1)
    return csr_matrix((vals, (rows, cols)), shape=(2 * m, 3 * spec.packing.n))


def row_stiffness(spec: Specimen, cracked: np.ndarray, gone: np.ndarray) -> np.ndarray:
    """(2m,) lbf/in: [phi*k_n, k_t] per interface; zero for interfaces that left the system."""
    k = np.empty(2 * spec.m)
    k[0::2] = np.where(cracked, 0.0, spec.kn)
    k[1::2] = spec.kt
    k[np.repeat(gone, 2)] = 0.0
    return k


def stiffness(B: csr_matrix, k: np.ndarray) -> csr_matrix:
    """(3N, 3N) K = B^T diag(k) B, symmetric positive semi-definite."""
    return (B.T @ diags(k) @ B).tocsr()


def free_system(
    B: csr_matrix, Bt: csr_matrix, u0: np.ndarray, k: np.ndarray, free: np.ndarray
) -> tuple[np.ndarray, csr_matrix, np.ndarray]:
    """The linear system of the free DOFs for the prescribed field u0: (f, K_FF, b) with f the
    free DOF indices, K_FF = (B^T diag(k) B)[f, f] and b = -K_FP u_P = -(K u0)[f]. The one
    place where K_FF is assembled (the reference, the fresh factorizations of the fast engines
    and the regularized solve all come here)."""
    K = (Bt @ diags(k) @ B).tocsr()
    f = np.flatnonzero(free)
    return f, K[f][:, f].tocsr(), -(K[f] @ u0)
