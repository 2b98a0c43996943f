"""Compiled helpers of the per-event path on a few rows of B (numba).

An event changes a handful of rows; done with numpy, each of these steps is a dozen calls on
arrays of a few entries, whose fixed cost (about a microsecond a call) is most of a small
specimen's event. Same results as the numpy they replace, element by element (tested).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def set_rows(k, inv_k, no_normal, no_rows, gone, rows, values, per):
    """k[rows] = values where they differ, with 1/k (0 where k = 0) and the masks of the
    changed interfaces (``per`` rows each: no_normal, the normal row is 0; no_rows, gone or
    every row 0); returns (rows, values) of the rows that changed, in their order."""
    n = len(rows)
    keep = np.empty(n, np.bool_)
    c = 0
    for t in range(n):
        keep[t] = k[rows[t]] != values[t]
        if keep[t]:
            c += 1
    out_r = np.empty(c, rows.dtype)
    out_v = np.empty(c, values.dtype)
    c = 0
    for t in range(n):
        if keep[t]:
            out_r[c] = rows[t]
            out_v[c] = values[t]
            c += 1
    for t in range(c):
        r, v = out_r[t], out_v[t]
        k[r] = v
        inv_k[r] = 1.0 / v if v > 0 else 0.0
    for t in range(c):
        e = out_r[t] // per
        any_row = False
        for q in range(per):
            if k[per * e + q] != 0:
                any_row = True
        no_normal[e] = k[per * e] == 0
        no_rows[e] = gone[e] or not any_row
    return out_r, out_v


@njit(cache=True)
def changed_rows(rows, k, k_old):
    """The sorted distinct ``rows`` whose k differs from ``k_old`` (np.unique, then the test)."""
    u = np.unique(rows)
    c = 0
    out = np.empty(len(u), u.dtype)
    for r in u:
        if k[r] != k_old[r]:
            out[c] = r
            c += 1
    return out[:c]


@njit(cache=True)
def row_on_free(indptr, indices, data, pos, u0, row):
    """(free positions, values, beta) of row ``row`` of a CSR B: its entries on free DOFs
    (``pos`` >= 0) and beta = -(its entries on prescribed DOFs) . u0."""
    lo, hi = indptr[row], indptr[row + 1]
    c = 0
    for p in range(lo, hi):
        if pos[indices[p]] >= 0:
            c += 1
    pf = np.empty(c, np.int64)
    vf = np.empty(c)
    beta = 0.0
    c = 0
    for p in range(lo, hi):
        d = indices[p]
        if pos[d] >= 0:
            pf[c] = pos[d]
            vf[c] = data[p]
            c += 1
        else:
            beta -= data[p] * u0[d]
    return pf, vf, beta


@njit(cache=True)
def all_finite(x):
    for v in x:
        if not np.isfinite(v):
            return False
    return True
