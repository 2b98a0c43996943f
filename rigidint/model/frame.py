"""The shear frame of a 3D facet (the data contract of docs/model3d.md)."""

from __future__ import annotations

import numpy as np


def facet_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((M, 3), (M, 3)) the frame (t1, t2) of unit normals n (M, 3): t1 = unit(n x e_k), e_k the
    coordinate axis of the smallest |n_k| (the lowest k on a tie), t2 = n x t1; (n, t1, t2) is
    right-handed and orthonormal."""
    n = np.asarray(n, dtype=float).reshape(-1, 3)
    k = np.argmin(np.abs(n), axis=1)  # argmin takes the lowest index on a tie
    e = np.zeros_like(n)
    e[np.arange(len(n)), k] = 1.0
    t1 = np.cross(n, e)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)
