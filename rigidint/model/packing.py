"""Dense random packing of non-overlapping discs in a rectangle, by construction.

Method (a gap-controlled advancing front, in the spirit of Feng, Han & Owen 2003): discs are placed
one at a time, each tangent *up to a random gap* to two already placed discs (or to one disc and a
wall). The front advances from the left edge: the placed disc with the smallest x that still has
room is the anchor, and the new disc goes to the candidate position around it with the smallest x.
Every new disc thus touches two neighbors within a gap of ``gap[0]..gap[1]`` times the smaller
radius, which keeps the interface network connected at small beta, and every gap (disc-disc and
disc-wall) is at least ``gap[0]`` times the smaller radius.

Which size comes next (the size-class balance): the remaining radii sit in ``N_BINS`` geometric
size classes. Holes in the front are filled by small discs, which would use up the small classes
early and leave the far side of the specimen coarse. So the next preferred size class is drawn
from the remaining discs with each class weighted by how far it lags behind its share of the
packing so far, weight = remaining * exp(BALANCE * (N_c t - placed_c) / (sqrt(N_c) + 1)), with t
the fraction of the discs' area placed. When the preferred size does not fit around the anchor,
the largest smaller class that fits is used (found by bisection), but a class may fill a hole only
while it is not ahead of its share (the hole then stays a gap); an anchor around which not even
the smallest remaining disc fits is retired. On the paper's gradation over 20 seeds, discs under
0.8 in make 35 / 32 / 28 % of the discs in the left / middle / right third of the specimen (32 %
overall), against 45 / 31 / 9 % without the balance, at the same area fraction (0.75).

Work per disc is bounded (a fixed neighborhood in a cell grid), so the whole packing is linear in
the number of discs. One implementation runs at every size: ``front.place``, compiled (numba),
about 5 ms for the paper's specimen and 0.5 s for 10^4 discs; tests/front_reference.py is its
oracle in Python and numpy (the same packing bit for bit, about 50x slower).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import numpy as np

from ..errors import RigidintError
from .gradation import Gradation

#: number of geometric size classes the remaining radii are drawn from
N_BINS = 12
#: the size-class balance: how strongly a class that lags behind its share is preferred
BALANCE = 30.0
#: how far (in units of sqrt(N_c) + 1 discs) a class may be ahead of its share and still fill a hole
FILL_SLACK = 0.0


@dataclass(frozen=True)
class Packing:
    """Discs in the specimen [0, width] x [0, height], or spheres in the prism
    [0, width] x [0, height] x [0, depth] (packing3d.py)."""

    x: np.ndarray  # (N, 2) or (N, 3) float64, in: particle centers
    r: np.ndarray  # (N,) float64, in: particle radii
    width: float  # in
    height: float  # in
    class_edges: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K+1,) in, diameters
    depth: float = 0.0  # in: the prism's depth (z); 0 for a 2D specimen

    @property
    def n(self) -> int:
        return len(self.r)

    @property
    def dim(self) -> int:
        """2 (discs) or 3 (spheres), from the shape of x."""
        return int(self.x.shape[1])

    def area_fractions(self) -> dict[str, float]:
        """Measured disc area over specimen area (3D: sphere volume over prism volume), per size
        class and in all."""
        if self.dim == 3:
            area = 4.0 / 3.0 * np.pi * self.r**3
            total = self.width * self.height * self.depth
        else:
            area = np.pi * self.r**2
            total = self.width * self.height
        out: dict[str, float] = {}
        edges = self.class_edges
        d = 2 * self.r
        for k in range(len(edges) - 1):
            last = k == len(edges) - 2
            sel = (d >= edges[k]) & ((d <= edges[k + 1]) if last else (d < edges[k + 1]))
            out[f"{edges[k]:.3g}-{edges[k + 1]:.3g}"] = float(area[sel].sum() / total)
        out["all"] = float(area.sum() / total)
        return out


FULL_SHORTFALL = 0.005  # area fraction of a Fuller grading that may stay unplaced (see pack)


def pack(
    gradation: Gradation,
    width: float | None,
    height: float,
    seed: int,
    gap: tuple[float, float] = (0.02, 0.1),
) -> Packing:
    """Pack the discs of ``gradation`` into the specimen.

    ``width=None`` (count-based gradations only): the specimen is as wide as the packing needs,
    closed at ``gap[0]`` beyond the rightmost disc. Raises RigidintError naming the parameter when
    the discs do not fit.
    """
    g_lo, g_hi = gap
    if not (0 < g_lo <= g_hi < 0.5):
        raise RigidintError(f"particles.gap: need 0 < gap[0] <= gap[1] < 0.5, got {list(gap)}")
    if not (math.isfinite(height) and height > 0):
        raise RigidintError(f"specimen.height: must be > 0, got {height}")
    if width is not None and not (math.isfinite(width) and width > 0):
        raise RigidintError(f"specimen.width: must be > 0, got {width}")
    if width is None and gradation.kind == "fuller":
        raise RigidintError(
            "specimen.width: 'auto' needs a gradation with fixed counts (paper1987)"
        )
    rng = np.random.default_rng(seed)
    radii = gradation.radii(rng, (width or 0.0) * height)
    if len(radii) == 0:
        raise RigidintError("particles: the gradation gives no discs for this specimen")
    # the side the gradation's largest disc needs, whether or not this seed draws one that large
    # (so that a size is refused for every seed or for none)
    largest = max(gradation.largest_diameter, 2 * float(radii.max())) * (1 + g_lo)
    for side, value in (("height", height), ("width", width)):
        if value is not None and largest > value:
            raise RigidintError(_too_small(side, value, gradation, g_lo))
    x, y, r = place_discs(radii, width, height, gap, rng)
    placed = len(r)
    fill = gradation.kind == "fuller" and gradation.aggregate_fraction is None
    # a fixed fraction near the dense one: the specimen is full when the last few discs come
    # (seed 1 of fuller_large: 9524 of 9525 placed); the packing is then the specimen filled,
    # as with "auto", short of FULL_SHORTFALL of the requested area at most
    short = 1.0 - float(np.sum(r**2) / np.sum(radii**2)) if placed < len(radii) else 0.0
    if gradation.kind == "fuller" and 0.0 < short <= FULL_SHORTFALL:
        fill = True
    if placed < len(radii) and not fill:
        raise RigidintError(_too_many(gradation, radii, r, x, width, height, gap))
    if width is None:
        width = float(np.max(x + r * (1 + g_lo)))
    empty = width - float(np.max(x + r))
    if not fill and gradation.kind == "fuller" and empty > 2 * gradation.largest_diameter:
        dense = np.pi * np.sum(r**2) / ((width - empty) * height)
        raise RigidintError(
            f"particles.aggregate_fraction: {gradation.aggregate_fraction} is below the dense "
            f"fraction of this gradation (about {dense:.2f} at gap = {list(gap)}): the packing "
            f'would leave the right {empty:.3g} in of the specimen empty; use "auto" (fill '
            "the specimen) or a higher fraction"
        )
    return Packing(
        x=np.column_stack([x, y]),
        r=r,
        width=float(width),
        height=float(height),
        class_edges=gradation.class_edges(),
    )


def _up(x: float) -> str:
    """``x`` rounded up to 3 significant digits: a size that is enough (at least ``x``)."""
    return _round(x, math.ceil, 1)


def _down(x: float) -> str:
    """``x`` rounded down to 3 significant digits: a size that is small enough (at most ``x``)."""
    return _round(x, math.floor, -1)


def _round(x: float, to, step: int) -> str:
    if not (math.isfinite(x) and x > 0):
        return f"{x:g}"
    e = math.floor(math.log10(x)) - 2
    k = to(x / 10**e)
    while (round(k * 10**e, -e) - x) * step < 0:  # (the rounding to decimals: one unit more)
        k += step
    return f"{round(k * 10**e, -e):g}"


def _too_small(side: str, value: float, gradation: Gradation, g_lo: float) -> str:
    """The message for a specimen side that the gradation's largest disc does not fit: it names
    the side, and what would fit (the side, and for a Fuller gradation d_max)."""
    d = gradation.largest_diameter
    need = d * (1 + g_lo)  # (every disc keeps a gap of gap[0] times its radius to the walls)
    text = (
        f"specimen.{side}: {value:g} in is too small for the discs: the largest "
        f"(d = {d:g} in, {gradation.kind} gradation) does not fit; specimen.{side} must be at "
        f"least {_up(need)} in"
    )
    fit = value / (1 + g_lo)
    if gradation.kind == "fuller" and fit > gradation.d_min:
        text += f", or particles.d_max at most {_down(fit)} in"
    elif gradation.kind == "fuller":
        text += f" (or particles.d_max and particles.d_min below {_down(fit)} in)"
    return text


def _too_many(gradation, radii, r, x, width, height, gap) -> str:
    """The message for a gradation whose discs do not all fit: a Fuller fraction names
    particles.aggregate_fraction; fixed counts name the specimen's width (or height), with the
    size that would hold them at the density the packing reached."""
    need = np.pi * float(np.sum(radii**2))
    got = np.pi * float(np.sum(r**2))
    where = f"the {'auto' if width is None else f'{width:g}'} x {height:g} in specimen"
    head = (
        f"the discs do not fit: {len(radii)} discs ({need:.4g} in^2) requested, only {len(r)} "
        f"({got:.4g} in^2) fit in {where} at gap = {list(gap)}"
    )
    if gradation.kind == "fuller":
        return f"particles.aggregate_fraction: {head}; lower the fraction or enlarge the specimen"
    # fixed counts: the area they need at the density reached where they were placed
    used = float(np.max(x + r)) if len(r) else 0.0
    density = got / (used * height) if used > 0 else 0.75
    need_w = need / (max(density, 1e-3) * height)
    return (
        f"specimen.width: {head}; specimen.width must be about {_up(need_w)} in or more at this "
        f'height (or "auto", as wide as the discs need)'
    )


def interruptible(fn, *args):
    """``fn(*args)`` for a compiled function that releases the GIL (``nogil``): in the main
    thread it runs in a worker thread while the main thread waits in short joins, so that a
    signal (SIGINT, SIGTERM) stops a packing of minutes at once instead of when it is done (the
    worker, a daemon, is abandoned with its arrays); elsewhere it is a plain call."""
    if threading.current_thread() is not threading.main_thread():
        return fn(*args)
    out: dict[str, object] = {}

    def work() -> None:
        try:
            out["value"] = fn(*args)
        except BaseException as e:  # pragma: no cover - the compiled code raises nothing
            out["error"] = e

    worker = threading.Thread(target=work, name="rigidint-packing", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.05)
    if "error" in out:  # pragma: no cover
        raise out["error"]
    return out["value"]


def size_classes(radii: np.ndarray) -> np.ndarray:
    """(N,) int: the size class of each radius, of N_BINS geometric classes."""
    lo, hi = radii.min(), radii.max()
    edges = np.geomspace(lo, hi * (1 + 1e-12), N_BINS + 1) if hi > lo else None
    idx = np.zeros(len(radii), int) if edges is None else np.searchsorted(edges, radii) - 1
    return np.clip(idx, 0, N_BINS - 1)


def place_discs(radii, width, height, gap, rng, exp_margin=1e-9):
    """(x, y, r) of the discs of ``radii`` (in placement order) that the advancing front places in
    the specimen ``width`` (None: unbounded) x ``height``, drawing from ``rng`` (left in the same
    state as the oracle leaves it). A size class whose draw falls within ``exp_margin`` of a class
    boundary is drawn with numpy's exp (1 = every draw; see front.py)."""
    from . import front  # numba: loaded with the first packing

    idx = size_classes(radii)
    order = np.argsort(idx, kind="stable")
    start = np.zeros(N_BINS + 1, np.int64)
    start[1:] = np.cumsum(np.bincount(idx, minlength=N_BINS))
    return interruptible(
        front.place,
        np.ascontiguousarray(radii[order], dtype=np.float64),
        start,
        float(np.sum(radii**2)),
        math.inf if width is None else float(width),
        float(height),
        float(gap[0]),
        float(gap[1]),
        float(BALANCE),
        float(FILL_SLACK),
        float(exp_margin),
        2.0,  # the exponent of pow, not a constant to the compiler (see front.py)
        rng,
    )
