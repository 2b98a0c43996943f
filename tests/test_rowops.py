"""The compiled helpers of the per-event path (solve/rowops.py) give what the numpy they
replace gives, element by element."""

from __future__ import annotations

import numpy as np
from scipy.sparse import random as sparse_random

from rigidint.solve import rowops


def _numpy_set_rows(k, inv_k, no_normal, no_rows, gone, rows, values, per):
    diff = k[rows] != values
    rows, values = rows[diff], values[diff]
    k[rows] = values
    inv_k[rows] = np.divide(1.0, values, out=np.zeros(len(values)), where=values > 0)
    es = rows // per
    kr = k.reshape(-1, per)[es]
    no_normal[es] = kr[:, 0] == 0
    no_rows[es] = gone[es] | ~np.logical_or.reduce(kr != 0, axis=1)
    return rows, values


def test_set_rows_equals_numpy():
    rng = np.random.default_rng(100)
    m, per = 40, 2
    for _ in range(50):
        k = rng.choice([0.0, 1.0, 2.5], size=per * m)
        inv_k = np.divide(1.0, k, out=np.zeros(len(k)), where=k > 0)
        gone = rng.random(m) < 0.2
        nn, nr = k[0::per] == 0, gone | (k.reshape(m, per) == 0).all(axis=1)
        rows = rng.choice(per * m, size=rng.integers(0, 8), replace=False).astype(np.int64)
        values = rng.choice([0.0, 1.0, 3.0], size=len(rows))
        a = [x.copy() for x in (k, inv_k, nn, nr)]
        b = [x.copy() for x in (k, inv_k, nn, nr)]
        ra, va = _numpy_set_rows(*a, gone, rows, values, per)
        rb, vb = rowops.set_rows(*b, gone, rows, values, per)
        assert np.array_equal(ra, rb) and np.array_equal(va, vb)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)


def test_changed_rows_and_row_on_free_equal_numpy():
    rng = np.random.default_rng(101)
    B = sparse_random(30, 20, density=0.3, random_state=101, format="csr")
    u0 = rng.normal(size=20)
    free = rng.random(20) < 0.6
    pos = np.full(20, -1, np.int64)
    pos[free] = np.arange(int(free.sum()))
    for row in range(30):
        lo, hi = B.indptr[row], B.indptr[row + 1]
        cols, vals = B.indices[lo:hi], B.data[lo:hi]
        p = pos[cols]
        on = p >= 0
        pf, vf, beta = rowops.row_on_free(B.indptr, B.indices, B.data, pos, u0, row)
        assert np.array_equal(pf, p[on]) and np.array_equal(vf, vals[on])
        assert np.isclose(beta, -float(vals[~on] @ u0[cols[~on]]), rtol=1e-14, atol=1e-300)
    k, k_old = rng.choice([0.0, 1.0], 30), rng.choice([0.0, 1.0], 30)
    rows = rng.integers(0, 30, 25)
    u = np.unique(rows)
    assert np.array_equal(rowops.changed_rows(rows, k, k_old), u[k[u] != k_old[u]])
    x = rng.normal(size=10)
    assert rowops.all_finite(x)
    x[3] = np.nan
    assert not rowops.all_finite(x)
    x[3] = np.inf
    assert not rowops.all_finite(x)
