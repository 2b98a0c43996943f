"""One fused pass over the 3D facets for the engine's per-event forces (numba).

The 3D counterpart of kernels.py: for the displacement u (6N,) and the row stiffnesses it gives
the facet forces (normal, and the shear's magnitude) and the nodal forces r = B^T q. The same
formulas as assembly3d.py (docs/model3d.md); tested equal to the sparse products.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def facet_forces(u, i, j, d, ri, rj, k):
    """(Qn, Qt, r): (m,), (m,) the normal force and the shear's magnitude, (6N,) r = B^T q.
    d (m, 3, 3): the rows' directions n, t1, t2; ri, rj (m, 3): lever arms c - x; k (3m,)."""
    m = i.shape[0]
    qn = np.empty(m)
    qt = np.empty(m)
    r = np.zeros(u.shape[0])
    for e in range(m):
        a = 6 * i[e]
        b = 6 * j[e]
        # delta = u_j + w_j x rj - u_i - w_i x ri
        wi0, wi1, wi2 = u[a + 3], u[a + 4], u[a + 5]
        wj0, wj1, wj2 = u[b + 3], u[b + 4], u[b + 5]
        ai0, ai1, ai2 = ri[e, 0], ri[e, 1], ri[e, 2]
        aj0, aj1, aj2 = rj[e, 0], rj[e, 1], rj[e, 2]
        dl0 = u[b] + wj1 * aj2 - wj2 * aj1 - u[a] - (wi1 * ai2 - wi2 * ai1)
        dl1 = u[b + 1] + wj2 * aj0 - wj0 * aj2 - u[a + 1] - (wi2 * ai0 - wi0 * ai2)
        dl2 = u[b + 2] + wj0 * aj1 - wj1 * aj0 - u[a + 2] - (wi0 * ai1 - wi1 * ai0)
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        q2 = 0.0
        for s in range(3):
            v = d[e, s, 0] * dl0 + d[e, s, 1] * dl1 + d[e, s, 2] * dl2
            q = k[3 * e + s] * v
            if s == 0:
                qn[e] = q
            else:
                q2 += q * q
            f0 += q * d[e, s, 0]
            f1 += q * d[e, s, 1]
            f2 += q * d[e, s, 2]
        qt[e] = np.sqrt(q2)
        # the force f acts on j at c, -f on i: moments r x f
        r[a] -= f0
        r[a + 1] -= f1
        r[a + 2] -= f2
        r[a + 3] -= ai1 * f2 - ai2 * f1
        r[a + 4] -= ai2 * f0 - ai0 * f2
        r[a + 5] -= ai0 * f1 - ai1 * f0
        r[b] += f0
        r[b + 1] += f1
        r[b + 2] += f2
        r[b + 3] += aj1 * f2 - aj2 * f1
        r[b + 4] += aj2 * f0 - aj0 * f2
        r[b + 5] += aj0 * f1 - aj1 * f0
    return qn, qt, r


@njit(cache=True)
def spring_energy3d(qn, qt, inv_k):
    """sum of q^2 / k over the live springs, the two shear rows sharing one stiffness: (m,)
    normal forces, (m,) shear magnitudes, inv_k (3m,) = 1/k (0 where k = 0)."""
    acc = 0.0
    for e in range(qn.shape[0]):
        acc += qn[e] * qn[e] * inv_k[3 * e] + qt[e] * qt[e] * inv_k[3 * e + 1]
    return acc
