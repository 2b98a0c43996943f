"""Interfaces between particles whose influence circles cross (paper Fig. 1, Eqs. 6-8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import RigidintError
from .packing import Packing


@dataclass(frozen=True)
class Network:
    """Every pair i < j with |R_i - R_j| < d < R_i + R_j, R = beta * r, in lexicographic order.

    Geometry only: material and notch come in the Specimen stage.
    """

    beta: float
    i: np.ndarray  # (M,) int64, first particle (i < j)
    j: np.ndarray  # (M,) int64, second particle
    c: np.ndarray  # (M, 2) float64, in: interface center (chord on the center line)
    n: np.ndarray  # (M, 2) float64: unit normal, from x_i to x_j
    a_i: np.ndarray  # (M,) float64, in: distance x_i -> chord
    a_j: np.ndarray  # (M,) float64, in: distance x_j -> chord
    A: np.ndarray  # (M,) float64, in: chord length ("area" per unit thickness)
    h: np.ndarray  # (M,) float64, in: gap between the discs

    @property
    def m(self) -> int:
        return len(self.i)

    @property
    def t(self) -> np.ndarray:
        """(M, 2) unit tangent, n rotated by +90 degrees."""
        return np.column_stack([-self.n[:, 1], self.n[:, 0]])


def build_network(packing: Packing, beta: float) -> Network:
    if not (np.isfinite(beta) and beta > 1):
        raise RigidintError(f"interfaces.beta: must be > 1, got {beta}")
    x, r = packing.x, packing.r
    R = beta * r
    tree = cKDTree(x)
    # every crossing pair has d < R_i + R_j <= R_i + R_max: query each disc with its own reach
    nbrs = tree.query_ball_point(x, R + R.max(), return_sorted=True)
    counts = np.fromiter((len(v) for v in nbrs), np.int64, len(nbrs))
    ii = np.repeat(np.arange(len(r)), counts)
    jj = np.fromiter((k for v in nbrs for k in v), np.int64, int(counts.sum()))
    keep = jj > ii
    ii, jj = ii[keep], jj[keep]
    dvec = x[jj] - x[ii]
    d = np.hypot(dvec[:, 0], dvec[:, 1])
    ok = (d < R[ii] + R[jj]) & (d > np.abs(R[ii] - R[jj]))
    ii, jj, dvec, d = ii[ok], jj[ok], dvec[ok], d[ok]
    order = np.lexsort((jj, ii))
    ii, jj, dvec, d = ii[order], jj[order], dvec[order], d[order]
    n = dvec / d[:, None]
    Ri, Rj = R[ii], R[jj]
    a_i = (d * d + Ri * Ri - Rj * Rj) / (2 * d)
    A = 2 * np.sqrt(np.maximum(Ri * Ri - a_i * a_i, 0.0))
    h = d - r[ii] - r[jj]
    if np.any(h <= 0):
        k = int(np.argmax(h <= 0))
        raise RigidintError(
            f"particles: discs {ii[k]} and {jj[k]} overlap or touch (gap {h[k]:.3g} in); "
            "every gap must be positive"
        )
    return Network(
        beta=float(beta),
        i=ii,
        j=jj,
        c=x[ii] + a_i[:, None] * n,
        n=n,
        a_i=a_i,
        a_j=d - a_i,
        A=A,
        h=h,
    )
