"""A resource guard: estimate a run's memory and time from the particle count before building.

The particle count comes from the scene before anything is packed: the paper's gradation has 264
discs; a Fuller gradation fills ``aggregate_fraction`` (about 0.8 when "auto") of the specimen
with discs whose mean area follows from the grading curve; a particle file has one per row. The
cost per particle is measured (issue 10's runs and ``rigidint bench``): about 15 kB of memory per
particle at the peak (the network, B, the factor of K_FF with its fill after ordering, and the
per-event vectors; 1e6 discs took 12.3 GB) and, per event, about one solve with the factor.
A run whose estimate exceeds the memory the machine has available is refused before anything is
built, unless forced.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from ..errors import RigidintError

#: bytes per particle at the peak of a run (measured: 1e6 discs 12.3 GB; 1e5 Fuller ~1.3 GB)
BYTES_PER_PARTICLE = 15_000
#: seconds per particle to build and factorize (packing, network, ordering, factor), measured
BUILD_S_PER_PARTICLE = 4e-5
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
    n = particle_count(scene)
    return Estimate(n, BYTES_PER_PARTICLE * n, BUILD_S_PER_PARTICLE * n)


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
