"""Dense random packing of non-overlapping spheres in a prism, by construction (the 3D specimen).

The prism is [0, W] x [0, H] x [0, D] (x width, y height: the loading axis, z depth). The method
is the 2D advancing front (packing.py) with one more contact: spheres are placed one at a time,
each tangent, up to a random gap of ``gap[0]..gap[1]`` times the smaller radius, to three placed
spheres, or to two and a wall, or to one and two walls (front3d.py, compiled). The front advances
from the face x = 0: the anchor is the placed sphere of smallest (x, y, z) that still has room, and
the new sphere goes to the free candidate position around it of smallest (x, y, z). Every gap
(sphere-sphere and sphere-wall) is at least ``gap[0]`` times the smaller radius. The size classes
are drawn with the 2D front's balance weights, by volume.

Gradations (gradation.py) by volume: "fuller" draws diameters with the volume grading
P(d) = (d^q - d_min^q) / (d_max^q - d_min^q), i.e. a number density ~ d^(q - 4), filling
``aggregate_fraction`` of the prism's volume, or the whole prism ("auto"); "paper1987" fills the
prism with the paper's three classes in the paper's proportions by number (84 : 148 : 32,
diameters uniform within each class).

A sphere is *held* at a given beta when at least ``MIN_HOLDS`` of its interfaces exist: other
spheres whose influence spheres (R = beta r) cross its own (|R_i - R_j| < d < R_i + R_j) plus the
prism's faces that its influence sphere crosses. With ``beta`` given, ``pack_spheres`` removes,
repeatedly, every sphere that is not held (removing one can unhold a neighbour).
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from scipy.spatial import cKDTree

from ..errors import RigidintError
from .gradation import PAPER1987_CLASSES, Gradation
from .packing import BALANCE, FULL_SHORTFALL, N_BINS, Packing, interruptible, size_classes

#: the fewest interfaces (crossing neighbours plus crossed faces) that hold a sphere in 3D:
#: three contacts fix a sphere's translation only with a fourth against the plane they span
MIN_HOLDS = 4
#: the volume fraction the radii are drawn for when the packing fills the prism
FILL_FRACTION = 0.95
#: how far (in units of sqrt(N_c) + 1 spheres) a class may be ahead of its share and still fill a
#: hole; the 2D front's 0 starves the last layer before the far face in 3D (Fuller, 12 x 8 x 8 in,
#: seed 0: the last inch of x at 0.09 volume fraction, 0.539 overall; with 1: 0.597, even in x)
FILL_SLACK_3D = 1.0


def sphere_radii(gradation: Gradation, rng: np.random.Generator, volume: float) -> np.ndarray:
    """Radii (in) in placement order, shape (N,), for a prism of ``volume`` in^3."""
    if gradation.kind == "paper1987":
        counts = np.array([c for c, _, _ in PAPER1987_CLASSES], float)
        share = counts / counts.sum()
        # mean sphere volume of the mix: E[d^3] of d uniform on [lo, hi] = (hi^4 - lo^4)/4/(hi - lo)
        mean_v = sum(
            s * np.pi / 6 * (hi**4 - lo**4) / (4 * (hi - lo))
            for s, (_, lo, hi) in zip(share, PAPER1987_CLASSES, strict=True)
        )
        n = int(math.ceil(FILL_FRACTION * volume / mean_v))
        k = np.floor(share * n).astype(int)
        d = np.concatenate(
            [rng.uniform(lo, hi, c) for c, (_, lo, hi) in zip(k, PAPER1987_CLASSES, strict=True)]
        )
        return rng.permutation(d) / 2
    target = (gradation.aggregate_fraction or FILL_FRACTION) * volume
    dmin, dmax, p = gradation.d_min, gradation.d_max, gradation.q - 3.0  # p < 0: q < 2
    out: list[np.ndarray] = []
    total = 0.0
    mean_v = np.pi / 6 * dmin * dmin * dmax
    while total < target:
        n = int(1.2 * (target - total) / mean_v) + 16
        u = rng.random(n)
        d = (dmin**p + u * (dmax**p - dmin**p)) ** (1 / p)
        v = np.cumsum(np.pi / 6 * d**3)
        k = int(np.searchsorted(v, target - total)) + 1
        out.append(d[:k])
        total += v[min(k, n) - 1]
        mean_v = v[-1] / n
    return np.concatenate(out) / 2


def pack_spheres(
    width: float,
    height: float,
    depth: float,
    gradation: Gradation,
    seed: int,
    gap: tuple[float, float] = (0.02, 0.1),
    beta: float | None = None,
) -> Packing:
    """Pack the spheres of ``gradation`` into the prism [0, width] x [0, height] x [0, depth].

    ``beta`` given: every sphere that is not held at that beta (``holds`` < MIN_HOLDS) is removed,
    repeatedly. The same seed gives the same packing. Raises RigidintError naming the parameter
    when the input is bad or the spheres do not fit.
    """
    g_lo, g_hi = gap
    if not (0 < g_lo <= g_hi < 0.5):
        raise RigidintError(f"particles.gap: need 0 < gap[0] <= gap[1] < 0.5, got {list(gap)}")
    for name, v in (("width", width), ("height", height), ("depth", depth)):
        if not (isinstance(v, numbers.Real) and math.isfinite(v) and v > 0):
            raise RigidintError(f"specimen.{name}: must be a number > 0, got {v}")
    if beta is not None and not (math.isfinite(beta) and beta > 1):
        raise RigidintError(f"interfaces.beta: must be > 1, got {beta}")
    width, height, depth = float(width), float(height), float(depth)
    rng = np.random.default_rng(seed)
    volume = width * height * depth
    radii = sphere_radii(gradation, rng, volume)
    if len(radii) == 0:
        raise RigidintError("particles: the gradation gives no spheres for this specimen")
    if 2 * radii.max() * (1 + g_lo) > min(width, height, depth):
        raise RigidintError(
            f"particles: the largest sphere (d = {2 * radii.max():.3g} in) does not fit in the "
            f"prism ({width:g} x {height:g} x {depth:g} in)"
        )
    x, r = place_spheres(radii, width, height, depth, gap, rng)
    fill = gradation.kind == "paper1987" or gradation.aggregate_fraction is None
    short = 1.0 - float(np.sum(r**3) / np.sum(radii**3))
    if not fill and short > FULL_SHORTFALL:
        need = np.pi / 6 * np.sum((2 * radii) ** 3)
        got = np.pi / 6 * np.sum((2 * r) ** 3)
        raise RigidintError(
            f"particles.aggregate_fraction: the spheres do not fit: {len(radii)} spheres "
            f"({need:.4g} in^3) requested, only {len(r)} ({got:.4g} in^3) fit in the "
            f"{width:g} x {height:g} x {depth:g} in prism at gap = {list(gap)}; lower the "
            "fraction or enlarge the prism"
        )
    empty = width - float(np.max(x[:, 0] + r))
    if not fill and empty > 2 * gradation.largest_diameter:
        dense = float(np.sum(r**3) * 4 / 3 * np.pi / ((width - empty) * height * depth))
        raise RigidintError(
            f"particles.aggregate_fraction: {gradation.aggregate_fraction} is below the dense "
            f"fraction of this gradation in 3D (about {dense:.2f} at gap = {list(gap)}): the "
            f'packing would leave the far {empty:.3g} in of the prism empty; use "auto" (fill '
            "the prism) or a higher fraction"
        )
    packing = Packing(
        x=x,
        r=r,
        width=float(width),
        height=float(height),
        depth=float(depth),
        class_edges=gradation.class_edges(),
    )
    if beta is not None:
        packing = keep_held(packing, beta)
    return packing


def place_spheres(
    radii: np.ndarray,
    width: float,
    height: float,
    depth: float,
    gap: tuple[float, float],
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(x (n, 3), r (n,)) of the spheres of ``radii`` that the front places, in placement order."""
    from . import front3d  # numba: loaded with the first packing

    idx = size_classes(radii)
    order = np.argsort(idx, kind="stable")
    start = np.zeros(N_BINS + 1, np.int64)
    start[1:] = np.cumsum(np.bincount(idx, minlength=N_BINS))
    return interruptible(
        front3d.place,
        np.ascontiguousarray(radii[order], dtype=np.float64),
        start,
        float(np.sum(radii**3)),
        float(width),
        float(height),
        float(depth),
        float(gap[0]),
        float(gap[1]),
        float(BALANCE),
        float(FILL_SLACK_3D),
        rng,
    )


def crossing_pairs(x: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j), i < j, lexicographic: the pairs whose spheres of radii R cross,
    |R_i - R_j| < d < R_i + R_j."""
    if len(R) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    tree = cKDTree(x)
    pairs = tree.query_pairs(2 * float(R.max()), output_type="ndarray").astype(np.int64)
    ii, jj = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    d = np.linalg.norm(x[jj] - x[ii], axis=1)
    ok = (d < R[ii] + R[jj]) & (d > np.abs(R[ii] - R[jj]))
    ii, jj = ii[ok], jj[ok]
    order = np.lexsort((jj, ii))
    return ii[order], jj[order]


def faces_crossed(packing: Packing, R: np.ndarray) -> np.ndarray:
    """(N,) int64: how many of the prism's six faces each influence sphere (radius R) crosses."""
    L = np.array([packing.width, packing.height, packing.depth])
    x = packing.x
    return np.sum(x - R[:, None] < 0, axis=1) + np.sum(x + R[:, None] > L, axis=1)


def holds(packing: Packing, beta: float) -> np.ndarray:
    """(N,) int64: each sphere's interfaces at ``beta``: the spheres whose influence spheres
    cross its own, plus the prism faces its influence sphere crosses."""
    R = beta * packing.r
    ii, jj = crossing_pairs(packing.x, R)
    deg = np.bincount(ii, minlength=packing.n) + np.bincount(jj, minlength=packing.n)
    return deg + faces_crossed(packing, R)


def keep_held(packing: Packing, beta: float, min_holds: int = MIN_HOLDS) -> Packing:
    """The packing without, repeatedly, every sphere with fewer than ``min_holds`` holds."""
    R = beta * packing.r
    ii, jj = crossing_pairs(packing.x, R)
    n = packing.n
    deg = np.bincount(ii, minlength=n) + np.bincount(jj, minlength=n)
    deg = deg + faces_crossed(packing, R)
    alive = np.ones(n, bool)
    while True:
        drop = alive & (deg < min_holds)
        if not drop.any():
            break
        alive &= ~drop
        gone = drop[ii] | drop[jj]
        # the pairs that lose a partner this round, counted once per survivor
        deg -= np.bincount(ii[gone & alive[ii]], minlength=n)
        deg -= np.bincount(jj[gone & alive[jj]], minlength=n)
        ii, jj = ii[~gone], jj[~gone]
    keep = np.flatnonzero(alive)
    return Packing(
        x=packing.x[keep],
        r=packing.r[keep],
        width=packing.width,
        height=packing.height,
        depth=packing.depth,
        class_edges=packing.class_edges,
    )


def lattice_packing3d(nx: int, ny: int, nz: int, spacing: float, r: float) -> Packing:
    """A simple cubic lattice of nx * ny * nz spheres of radius r, centres at
    spacing * (i + 1/2, j + 1/2, k + 1/2) in the prism nx spacing x ny spacing x nz spacing;
    ordered with z fastest, then y, then x."""
    if not (min(nx, ny, nz) >= 1):
        raise RigidintError(f"lattice: need nx, ny, nz >= 1, got {nx}, {ny}, {nz}")
    if not (0 < r < spacing / 2):
        raise RigidintError(f"lattice: need 0 < r < spacing / 2, got r = {r}, spacing {spacing}")
    g = np.stack(
        np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1
    ).reshape(-1, 3)
    return Packing(
        x=(g + 0.5) * float(spacing),
        r=np.full(len(g), float(r)),
        width=nx * float(spacing),
        height=ny * float(spacing),
        depth=nz * float(spacing),
        class_edges=np.array([2 * r, 2 * r]),
    )
