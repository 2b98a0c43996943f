"""A resource guard: estimate a run's memory and time from the particle count before building,
and from the factor's fill after ordering before the first factorization.

The particle count comes from the scene before anything is packed: the paper's gradation has 264
discs; a Fuller gradation fills ``aggregate_fraction`` (about 0.8 when "auto") of the specimen
with discs whose mean area follows from the grading curve; a particle file has one per row. The
memory is the model below (BASE_BYTES + PER_PARTICLE N + PER_ENTRY nnz) with the factor's entries
predicted from the count, nnz = FILL_COEF N^FILL_EXP, the fit to the measured fill of random
packings after ordering (``bench.guard_table``: 89, 113, 144 and 179 entries per particle at 3k,
10k, 30k and 100k discs; the fit gives 89, 113, 141, 180). A square lattice has about 1.5 times
that; the check after ordering below measures it exactly. A run whose estimate exceeds the
memory the machine has available is refused before anything is built, unless forced.

Once the specimen is built (before any numeric factorization), ``check_factor`` estimates the
factor itself: CHOLMOD's fill-reducing ordering of the particle graph (N nodes: nine times
cheaper than the DOF graph) and the elimination tree's column counts (ldlt.symbolic) give the
entries of L without computing any; a particle column with c entries below the diagonal is 3
DOF columns with 3c + 2, 3c + 1 and 3c (nnz = 9 sum c + 3 N), and the flops of the
factorization are about the sum of their squares. The cholmod engine orders its factor the
same way (ldlt.block_order), so the estimate is its factor to a few per cent. Memory =
BASE_BYTES + PER_PARTICLE * N + PER_ENTRY * nnz, all measured (``bench.guard_table``: peak
resident memory of the default engine's setup). A run whose factor would not fit is refused
with one line (exit 2) unless ``--force`` (``forced()``, which the command line sets).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from ..errors import RigidintError

#: entries of L below the diagonal (DOF level) predicted from the particle count N, before
#: anything is built: FILL_COEF N^FILL_EXP (fitted to random packings, see above)
FILL_COEF = 18.0
FILL_EXP = 1.2
#: seconds to build and set up N particles (packing, network, ordering, factor; measured:
#: 2.8 s at 24k discs, 9 s at 63k for the packing, 11 s more to set up 1e5):
#: BUILD_S_1E4 (N / 1e4)^BUILD_EXP
BUILD_S_1E4 = 1.0
BUILD_EXP = 1.4
#: fraction of the available memory a run may plan to use
MEMORY_FRACTION = 0.8
#: dense fill of "auto" Fuller packings (measured area fraction of the packed discs)
AUTO_FILL = 0.8


@dataclass(frozen=True)
class Estimate:
    particles: int
    memory_bytes: float
    build_s: float

    def describe(self) -> str:
        return (
            f"about {self.particles:,} particles, {self.memory_bytes / 1e9:.3g} GB and "
            f"{self.build_s:.2g} s to build"
        )


def particle_count(scene) -> int:
    """Particles the scene will generate (before pruning), estimated without packing them."""
    s, p = scene["specimen"], scene["particles"]
    if p["file"]:
        try:
            with open(p["file"], "rb") as fh:
                return max(sum(1 for _ in fh) - 1, 0)
        except OSError:
            return 0  # the particle reader names the file
    if p["gradation"] == "paper1987":
        return 264
    width = s["width"] if s["width"] != "auto" else s["height"]
    area = float(width) * float(s["height"])
    frac = AUTO_FILL if p["aggregate_fraction"] == "auto" else float(p["aggregate_fraction"])
    return int(math.ceil(frac * area / mean_disc_area(p["d_min"], p["d_max"], p["q"])))


def mean_disc_area(d_min: float, d_max: float, q: float) -> float:
    """in^2: mean of pi d^2 / 4 under the Fuller number density ~ d^(q - 3) on [d_min, d_max]."""

    def moment(k: float) -> float:  # integral of d^(k) over [d_min, d_max]
        if abs(k + 1) < 1e-12:
            return math.log(d_max / d_min)
        return (d_max ** (k + 1) - d_min ** (k + 1)) / (k + 1)

    return math.pi / 4 * moment(q - 1) / moment(q - 3)


def available_memory() -> float:
    """Bytes of memory available now (MemAvailable; the physical memory where unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return float("inf")


def estimate(scene) -> Estimate:
    """Memory and build time of the scene's run, from its particle count alone."""
    n = particle_count(scene)
    return Estimate(n, count_memory(n), BUILD_S_1E4 * (n / 1e4) ** BUILD_EXP)


def count_memory(n: int) -> float:
    """Bytes at the peak of a run of n particles, the factor's fill predicted from n."""
    if n <= 0:
        return BASE_BYTES
    return BASE_BYTES + PER_PARTICLE * n + PER_ENTRY * FILL_COEF * float(n) ** FILL_EXP


def check_resources(scene, force: bool = False, available: float | None = None) -> Estimate:
    """Refuse (one line) a run whose estimated memory exceeds what is available, unless forced."""
    est = estimate(scene)
    avail = available_memory() if available is None else available
    if not force and est.memory_bytes > MEMORY_FRACTION * avail:
        raise RigidintError(
            f"specimen: too large for this machine: {est.describe()}, but only "
            f"{avail / 1e9:.3g} GB of memory are available; make the specimen smaller or "
            "d_min larger, or pass --force to try anyway"
        )
    return est


# -- the factor's fill after ordering -----------------------------------------------------------

#: bytes per particle besides the factor (packing, network, B, K, the per-event vectors), and per
#: entry of L at the peak (the factor, CHOLMOD's while it is taken over, the one of the first
#: attempt that the mechanism search keeps), measured: docs/bench.md, "Resource guard"
PER_PARTICLE = 6_000
PER_ENTRY = 48
#: the interpreter with numpy, scipy, numba and CHOLMOD loaded (measured: 0.2 GB)
BASE_BYTES = 200e6
#: the reference engine factorizes with SuperLU: L and U
REFERENCE_ENTRY = 2 * PER_ENTRY
#: seconds per flop of the factorization (the whole setup: assembly, the mechanism search and
#: the factorization; measured 17 s at 1e5 particles) and per entry of L and pass of a solve
FLOP_S = 3e-9
ENTRY_S = 1.0e-9
#: specimens with fewer particles than this are not analyzed (their factor is a few MB)
ANALYZE_ABOVE = 20_000

_FORCED: ContextVar[bool] = ContextVar("rigidint_guard_forced", default=False)


@contextmanager
def forced(on: bool = True) -> Iterator[None]:
    """Within this block ``check_factor`` reports but never refuses (``--force``)."""
    token = _FORCED.set(on)
    try:
        yield
    finally:
        _FORCED.reset(token)


@dataclass(frozen=True)
class FactorEstimate:
    particles: int
    entries: int  # entries of L below the diagonal, DOF level
    memory_bytes: float
    factor_s: float
    solve_s: float  # one solve (forward and backward)

    def describe(self) -> str:
        return (
            f"{self.particles:,} particles, a factor of {self.entries / 1e6:.3g} M entries: "
            f"about {self.memory_bytes / 1e9:.3g} GB, {self.factor_s:.2g} s to set up and "
            f"{1e3 * self.solve_s:.2g} ms per solve"
        )


def particle_fill(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """(n,) entries below the diagonal of each column of the Cholesky factor of the particle
    graph (edges i-j), in the engine's fill-reducing order (ordering.py)."""
    from scipy.sparse import coo_matrix, identity

    from .ldlt import graph_order, symbolic

    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsc()
    g = (g + g.T + identity(n, format="csc")).tocsc()
    P = graph_order(g)
    Pinv = np.empty(n, np.int64)
    Pinv[P] = np.arange(n)
    _, Lp = symbolic(n, g.indptr.astype(np.int64), g.indices.astype(np.int64), P, Pinv)
    return np.diff(Lp)


def factor_estimate(spec, engine: str = "auto") -> FactorEstimate:
    """Memory and time of a run on the built specimen, from its factor's fill after ordering."""
    keep = np.flatnonzero(spec.kept)
    pos = np.full(spec.packing.n, -1, np.int64)
    pos[keep] = np.arange(len(keep))
    live = spec.kept[spec.i] & spec.kept[spec.j]
    c = particle_fill(pos[spec.i[live]], pos[spec.j[live]], len(keep)).astype(float)
    d = spec.dof  # DOFs per particle: each particle's block is d x d
    entries = int(d * d * c.sum() + d * len(keep))
    flops = float(np.sum(sum((d * c + k) ** 2 for k in range(d - 1, -1, -1))))
    per_entry = REFERENCE_ENTRY if engine == "reference" else PER_ENTRY
    return FactorEstimate(
        len(keep),
        entries,
        BASE_BYTES + PER_PARTICLE * len(keep) + per_entry * entries,
        FLOP_S * flops,
        2 * ENTRY_S * entries,
    )


def check_factor(
    spec, engine: str = "auto", available: float | None = None, above: int | None = None
):
    """Refuse (one line) a built specimen whose factor would not fit in the memory available,
    unless forced (``forced()``); returns the estimate (None below ``above`` particles,
    default ANALYZE_ABOVE)."""
    if spec.n_kept < (ANALYZE_ABOVE if above is None else above):
        return None
    est = factor_estimate(spec, engine)
    avail = available_memory() if available is None else available
    if not _FORCED.get() and est.memory_bytes > MEMORY_FRACTION * avail:
        raise RigidintError(
            f"specimen: too large for this machine: {est.describe()}, but only "
            f"{avail / 1e9:.3g} GB of memory are available; make the specimen smaller or "
            "d_min larger, or pass --force to try anyway"
        )
    return est
