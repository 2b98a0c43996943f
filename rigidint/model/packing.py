"""Dense random packing of non-overlapping discs in a rectangle, by construction.

Method (a gap-controlled advancing front, in the spirit of Feng, Han & Owen 2003): discs are placed
one at a time, each tangent *up to a random gap* to two already placed discs (or to one disc and a
wall). The front advances from the left edge: the placed disc with the smallest x that still has
room is the anchor, and the new disc goes to the candidate position around it with the smallest x.
The next size is drawn at random from the remaining pool, each size class weighted by how far it
lags behind its share of the packing so far (see _Pool), so the gradation stays uniform across the
specimen; when it does not fit around the anchor, the largest remaining size class that fits is
used (holes are filled by small discs), and an anchor around which not even the smallest remaining
disc fits is retired. Every new disc thus touches two
neighbors within a gap of ``gap[0]..gap[1]`` times the smaller radius, which keeps the interface
network connected at small beta, and every gap (disc-disc and disc-wall) is at least ``gap[0]``
times the smaller radius. Work per disc is bounded (a fixed neighborhood in a cell grid), so the
whole packing is linear in the number of discs. Above ``COMPILED_ABOVE`` discs the same method runs
compiled (front.py), with numba's own random stream. Up to ``COMPILED_ABOVE`` discs pack() runs
``_place``, in Python and numpy, or, in a process that asked for it with
``use_compiled_front()``, ``_place_compiled`` (small_front.py, numba): the same packing bit for
bit (tests/test_packing_fast.py), 4-5 ms instead of 150-550 ms, but importing numba and loading
its cached code costs a process 0.3 s once (5-7 s the first time ever: compiling). A process
that packs once (``rigidint run``: 1.44 s in all with numpy, 1.78 s with numba, medians of 5)
is faster without it; the explorer, which packs again on every gradation, d_max, q or seed
change, asks for it.
"""

from __future__ import annotations

import heapq
import math
import threading
from dataclasses import dataclass, field

import numpy as np

from ..errors import RigidintError
from .gradation import Gradation

_N_BINS = 12
FILL_SLACK = 0.0
#: packings of more discs than this use the compiled front (front.py, numba): 10^5 discs
#: in about 1.3 s
COMPILED_ABOVE = 2000


@dataclass(frozen=True)
class Packing:
    """Discs in the specimen [0, width] x [0, height]."""

    x: np.ndarray  # (N, 2) float64, in: disc centers
    r: np.ndarray  # (N,) float64, in: disc radii
    width: float  # in
    height: float  # in
    class_edges: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K+1,) in, diameters

    @property
    def n(self) -> int:
        return len(self.r)

    def area_fractions(self) -> dict[str, float]:
        """Measured disc area over specimen area, per size class and in all."""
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
    if 2 * radii.max() * (1 + g_lo) > height or (
        width is not None and 2 * radii.max() * (1 + g_lo) > width
    ):
        raise RigidintError(
            f"particles: the largest disc (d = {2 * radii.max():.3g} in) does not fit in the "
            f"specimen ({'auto' if width is None else f'{width:g}'} x {height:g} in)"
        )
    if len(radii) > COMPILED_ABOVE:
        from .front import place

        W = width if width is not None else 4 * float(np.sum(radii**2)) / height + 8 * radii.max()
        x, y, r = interruptible(
            place, radii, float(W), float(height), g_lo, g_hi, int(rng.integers(2**31))
        )
    else:
        place_small = _place_compiled if _compiled["small"] else _place
        x, y, r = place_small(radii, width, height, g_lo, g_hi, rng)
    placed = len(r)
    fill = gradation.kind == "fuller" and gradation.aggregate_fraction is None
    # a fixed fraction near the dense one: the specimen is full when the last few discs come
    # (seed 1 of fuller_large: 9524 of 9525 placed); the packing is then the specimen filled,
    # as with "auto", short of FULL_SHORTFALL of the requested area at most
    short = 1.0 - float(np.sum(r**2) / np.sum(radii**2)) if placed < len(radii) else 0.0
    if gradation.kind == "fuller" and 0.0 < short <= FULL_SHORTFALL:
        fill = True
    if placed < len(radii) and not fill:
        need = np.pi * np.sum(radii**2)
        got = np.pi * np.sum(r**2)
        what = (
            "particles.aggregate_fraction"
            if gradation.kind == "fuller"
            else "specimen.width/specimen.height"
        )
        raise RigidintError(
            f"{what}: the discs do not fit: {len(radii)} discs ({need:.4g} in^2) requested, only "
            f"{placed} ({got:.4g} in^2) fit in the {width} x {height} in specimen at "
            f"gap = {list(gap)}; lower the fraction or enlarge the specimen"
        )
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


def _size_classes(radii: np.ndarray) -> np.ndarray:
    """(N,) int: the size class of each radius, of _N_BINS geometric classes."""
    lo, hi = radii.min(), radii.max()
    edges = np.geomspace(lo, hi * (1 + 1e-12), _N_BINS + 1) if hi > lo else None
    idx = np.zeros(len(radii), int) if edges is None else np.searchsorted(edges, radii) - 1
    return np.clip(idx, 0, _N_BINS - 1)


class _Pool:
    """Remaining radii in size classes, drawn so that every class keeps pace with the packing.

    Holes in the front are filled by small discs, which would use up the small classes early
    and leave the far side of the specimen coarse. So the next preferred size is drawn from the
    remaining discs with each class weighted by how far it lags behind its share of the packing
    so far: weight = remaining * exp(BALANCE * (N_c t - placed_c) / (sqrt(N_c) + 1)), with t the
    fraction of the discs' area placed, and a class may fill a hole only while it is not ahead of
    its share (``may_fill``; the hole then stays a gap). Measured on the paper's gradation over 20
    seeds: discs under 0.8 in make 35 / 32 / 28 % of the discs in the left / middle / right third
    of the specimen (32 % overall), against 45 / 31 / 9 % without this balance, at the same area
    fraction (0.75).
    """

    BALANCE = 30.0

    def __init__(self, radii: np.ndarray, rng: np.random.Generator):
        idx = _size_classes(radii)
        self.bins: list[list[float]] = [[] for _ in range(_N_BINS)]
        for rr, b in zip(radii[::-1].tolist(), idx[::-1].tolist(), strict=True):
            self.bins[b].append(rr)  # reversed, so that pop() yields the original order
        self.total = np.bincount(idx, minlength=_N_BINS).astype(float)
        self.placed = np.zeros(_N_BINS)
        self.area_total = float(np.sum(radii**2))
        self.area_placed = 0.0
        self.rng = rng
        self.left = len(radii)

    def nonempty(self) -> list[int]:
        return [b for b in range(_N_BINS) if self.bins[b]]

    def preferred(self) -> int:
        """The size class of the next disc to try, drawn as described above."""
        remaining = np.array([len(b) for b in self.bins], float)
        t = self.area_placed / self.area_total
        lag = (self.total * t - self.placed) / (np.sqrt(self.total) + 1)
        w = remaining * np.exp(self.BALANCE * np.clip(lag, -10, 10))
        return int(self.rng.choice(_N_BINS, p=w / w.sum()))

    def may_fill(self, b: int) -> bool:
        """Whether class b may fill a hole: not when it is already ahead of its share (the hole
        then stays a gap, and that class is kept for the rest of the specimen)."""
        t = self.area_placed / self.area_total
        return bool(self.placed[b] - self.total[b] * t <= FILL_SLACK * (np.sqrt(self.total[b]) + 1))

    def take(self, b: int) -> float:
        rr = self.bins[b].pop()
        self.placed[b] += 1
        self.area_placed += rr * rr
        self.left -= 1
        return rr


_compiled = {"small": False}  # whether pack() runs _place_compiled (see use_compiled_front)


def use_compiled_front() -> None:
    """From now on in this process, small packings go through the compiled front (the same
    packings; see the module's docstring); its code is loaded (or compiled) here, not at the
    first packing."""
    _place_compiled(np.array([0.5, 0.4]), 4.0, 4.0, 0.02, 0.1, np.random.default_rng(0))
    _compiled["small"] = True


def _place_compiled(radii, width, height, g_lo, g_hi, rng, exp_margin=1e-9):
    """``_place``, compiled (small_front.py): the same x, y, r, and rng left in the same state.
    A size class whose draw falls within ``exp_margin`` of a class boundary is drawn with
    numpy's exp (1 = every draw, as the tests check)."""
    from . import small_front

    assert small_front.N_BINS == _N_BINS
    idx = _size_classes(radii)
    order = np.argsort(idx, kind="stable")
    start = np.zeros(_N_BINS + 1, np.int64)
    start[1:] = np.cumsum(np.bincount(idx, minlength=_N_BINS))
    return small_front.place(
        np.ascontiguousarray(radii[order], dtype=np.float64),
        start,
        float(np.sum(radii**2)),
        math.inf if width is None else float(width),
        float(height),
        float(g_lo),
        float(g_hi),
        float(_Pool.BALANCE),
        float(FILL_SLACK),
        float(exp_margin),
        2.0,  # the exponent of pow, not a constant to the compiler (see small_front)
        rng,
    )


def _place(radii, width, height, g_lo, g_hi, rng):
    """The reference advancing front in Python and numpy; _place_compiled gives the same
    packing bit for bit (tests/test_packing_fast.py)."""
    n_max = len(radii)
    W = math.inf if width is None else float(width)
    H = float(height)
    r_max = float(radii.max())
    cell = 2 * r_max * (1 + g_hi)
    X = np.empty(n_max)
    Y = np.empty(n_max)
    R = np.empty(n_max)
    grid: dict[tuple[int, int], list[int]] = {}
    n = 0
    pool = _Pool(radii, rng)
    queue: list[tuple[float, float, int]] = []  # (x, y, id): anchors, leftmost first

    def add(px: float, py: float, pr: float) -> None:
        nonlocal n
        X[n], Y[n], R[n] = px, py, pr
        grid.setdefault((int(px // cell), int(py // cell)), []).append(n)
        heapq.heappush(queue, (px, py, n))
        n += 1

    def neighbors(px: float, py: float, reach: float) -> np.ndarray:
        k = int(math.ceil(reach / cell))
        cx, cy = int(px // cell), int(py // cell)
        ids: list[int] = []
        for ix in range(cx - k, cx + k + 1):
            for iy in range(cy - k, cy + k + 1):
                ids.extend(grid.get((ix, iy), ()))
        return np.array(ids, dtype=np.int64)

    def fits_around(p: int, rr: float) -> tuple[float, float] | None:
        """Smallest-x valid position of a disc of radius rr tangent (up to a gap) to disc p."""
        xp, yp, rp = X[p], Y[p], R[p]
        q = neighbors(xp, yp, rp + 2 * rr * (1 + g_hi) + r_max * (1 + g_hi))
        xq, yq, rq = X[q], Y[q], R[q]
        rho_p = rp + rr + rng.uniform(g_lo, g_hi) * min(rr, rp)
        others = q != p
        xo, yo, ro = xq[others], yq[others], rq[others]
        rho_q = ro + rr + rng.uniform(g_lo, g_hi, len(ro)) * np.minimum(rr, ro)
        # circle-circle intersections (two per neighbor)
        dx, dy = xo - xp, yo - yp
        d2 = dx * dx + dy * dy
        d = np.sqrt(d2)
        ok = (d < rho_p + rho_q) & (d > abs(rho_p - rho_q))
        dx, dy, d, d2, rq_ = dx[ok], dy[ok], d[ok], d2[ok], rho_q[ok]
        a = (rho_p * rho_p - rq_ * rq_ + d2) / (2 * d)
        hh = np.sqrt(np.maximum(rho_p * rho_p - a * a, 0.0))
        mx, my = xp + a * dx / d, yp + a * dy / d
        cx = np.concatenate([mx - hh * dy / d, mx + hh * dy / d])
        cy = np.concatenate([my + hh * dx / d, my - hh * dx / d])
        # circle-wall intersections: walls at distance rr*(1+gw) inside the box
        wall = rr * (1 + rng.uniform(g_lo, g_hi))
        wx: list[float] = []
        wy: list[float] = []
        for line_y in (wall, H - wall):
            s = rho_p * rho_p - (line_y - yp) ** 2
            if s >= 0:
                s = math.sqrt(s)
                wx += [xp - s, xp + s]
                wy += [line_y, line_y]
        for line_x in (wall, W - wall):
            s = rho_p * rho_p - (line_x - xp) ** 2
            if math.isfinite(line_x) and s >= 0:
                s = math.sqrt(s)
                wx += [line_x, line_x]
                wy += [yp - s, yp + s]
        cx = np.concatenate([cx, wx])
        cy = np.concatenate([cy, wy])
        lim = rr * (1 + g_lo) * (1 - 1e-12)
        inside = (cx >= lim) & (cy >= lim) & (cy <= H - lim) & (cx <= W - lim)
        cx, cy = cx[inside], cy[inside]
        if len(cx) == 0:
            return None
        need = (rr + rq + g_lo * np.minimum(rr, rq)) * (1 - 1e-12)
        ddx = cx[:, None] - xq[None, :]
        ddy = cy[:, None] - yq[None, :]
        free = np.all(ddx * ddx + ddy * ddy >= need * need, axis=1)
        if not free.any():
            return None
        cx, cy = cx[free], cy[free]
        k = int(np.lexsort((cy, cx))[0])
        return float(cx[k]), float(cy[k])

    # first disc in the bottom-left corner
    r0 = pool.take(pool.preferred())
    g0 = 1 + rng.uniform(g_lo, g_hi)
    add(r0 * g0, r0 * g0, r0)
    while pool.left and queue:
        _, _, p = queue[0]
        b = pool.preferred()
        pos = fits_around(p, pool.bins[b][-1])
        b_used = b
        if pos is None:
            # a smaller size class that fits, by bisection over the nonempty classes below b
            below = [c for c in pool.nonempty() if c < b and pool.may_fill(c)]
            if not below or (pos := fits_around(p, pool.bins[below[0]][-1])) is None:
                heapq.heappop(queue)  # retired: not even the smallest disc fits around it
                continue
            lo, hi = 0, len(below)  # below[lo] fits, below[hi] (or b) does not
            best = pos
            while hi - lo > 1:
                mid = (lo + hi) // 2
                trial = fits_around(p, pool.bins[below[mid]][-1])
                if trial is None:
                    hi = mid
                else:
                    lo, best = mid, trial
            b_used = below[lo]
            pos = best
        add(pos[0], pos[1], pool.take(b_used))
    return X[:n].copy(), Y[:n].copy(), R[:n].copy()
