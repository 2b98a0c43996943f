"""One fused pass over the interfaces for the engine's per-event forces (numba).

For large specimens the two sparse products of ``Engine._forces`` (q = k B u, r = B^T q) and the
right-hand side's norm cost more than the Python around them; this loop reads the interface
geometry once and gives the interface forces, the nodal forces r (reactions on prescribed DOFs,
the equilibrium residual on free ones) and the nodal forces r0 of the prescribed field alone
(f = -r0 on the free DOFs). Same formulas as assembly.py; tested equal to the sparse products.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def interface_forces(u, u0, i, j, nx, ny, ai, aj, kn, kt):
    """(Qn, Qt, r, r0): (m,), (m,), (3N,), (3N,) for the displacement u and the prescribed u0."""
    m = i.shape[0]
    n3 = u.shape[0]
    qn = np.empty(m)
    qt = np.empty(m)
    r = np.zeros(n3)
    r0 = np.zeros(n3)
    for e in range(m):
        di = 3 * i[e]
        dj = 3 * j[e]
        cx, cy = nx[e], ny[e]
        tx, ty = -cy, cx
        for which in range(2):
            v = u if which == 0 else u0
            dux = v[dj] - v[di]
            duy = v[dj + 1] - v[di + 1]
            vn = cx * dux + cy * duy
            vt = tx * dux + ty * duy - ai[e] * v[di + 2] - aj[e] * v[dj + 2]
            a = kn[e] * vn
            b = kt[e] * vt
            fx = cx * a + tx * b
            fy = cy * a + ty * b
            out = r if which == 0 else r0
            out[di] -= fx
            out[di + 1] -= fy
            out[di + 2] -= ai[e] * b
            out[dj] += fx
            out[dj + 1] += fy
            out[dj + 2] -= aj[e] * b
            if which == 0:
                qn[e] = a
                qt[e] = b
    return qn, qt, r, r0
