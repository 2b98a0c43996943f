"""The kinematic matrix B in 3D (docs/model3d.md): 6 DOFs per sphere, 3 rows per facet.

DOF 6p + 0..5 of sphere p: u_x, u_y, u_z, w_x, w_y, w_z. Facet e (spheres i < j, centre c, unit
normal n from x_i to x_j, frame t1, t2) owns rows 3e + 0, 1, 2: the relative displacement at c,

    delta = (u_j + w_j x (c - x_j)) - (u_i + w_i x (c - x_i)),

projected on n (the opening, positive apart), t1 and t2. For a direction d the row reads
-d . u_i - (r_i x d) . w_i + d . u_j + (r_j x d) . w_j with the lever arms r = c - x: the 2D rows
(assembly.py) are this with w along z.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix

from ..model.network import facet_frame

#: DOFs per sphere in 3D (u_x, u_y, u_z, w_x, w_y, w_z) and rows of B per facet (n, t1, t2)
DOF_3D = 6
ROWS_3D = 3


def row_blocks(
    x: np.ndarray, i: np.ndarray, j: np.ndarray, c: np.ndarray, n: np.ndarray
) -> np.ndarray:
    """(M, 3, 12) the rows of B per facet over (u_i, w_i, u_j, w_j): normal, t1, t2."""
    t1, t2 = facet_frame(n)
    d = np.stack([n, t1, t2], axis=1)  # (M, 3 rows, 3)
    ri = (c - x[i])[:, None, :]
    rj = (c - x[j])[:, None, :]
    return np.concatenate([-d, -np.cross(ri, d), d, np.cross(rj, d)], axis=2)


def kinematic_matrix3d(
    x: np.ndarray, i: np.ndarray, j: np.ndarray, c: np.ndarray, n: np.ndarray, N: int
) -> csr_matrix:
    """(3M, 6N) B over the facets (i, j, c, n) of N spheres at x (N, 3)."""
    m = len(i)
    vals = row_blocks(x, i, j, c, n).reshape(-1)
    rows = np.repeat(np.arange(3 * m), 12)
    ci = 6 * i[:, None] + np.arange(6)
    cj = 6 * j[:, None] + np.arange(6)
    cols_e = np.hstack([ci, cj])  # (M, 12)
    cols = np.repeat(cols_e[:, None, :], 3, axis=1).reshape(-1)
    return csr_matrix((vals, (rows, cols)), shape=(3 * m, 6 * N))
