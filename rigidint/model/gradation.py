"""Particle size distributions: which disc diameters a specimen is made of.

A gradation turns a random generator into a sequence of radii (in placement order) and names the
size classes in which the packing reports its measured area fractions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import RigidintError

#: The paper's specimen: (count, d_lo, d_hi) per class, diameters in inches (Zubelewicz & Bazant
#: 1987: 84 discs of diameter up to 0.8 in, 148 up to 1.2 in, 32 up to 1.6 in).
PAPER1987_CLASSES = ((84, 0.4, 0.8), (148, 0.8, 1.2), (32, 1.2, 1.6))


@dataclass(frozen=True)
class Gradation:
    """A size distribution.

    kind: "paper1987" (fixed counts per class, diameters uniform within each class) or "fuller"
    (Fuller-type grading by area, P(d) = (d^q - d_min^q) / (d_max^q - d_min^q), filling
    ``aggregate_fraction`` of the specimen area, or the whole specimen when it is None).
    """

    kind: str = "paper1987"
    d_min: float = 0.4  # in, smallest diameter
    d_max: float = 1.6  # in, largest diameter
    q: float = 0.5  # Fuller exponent
    #: target disc area / specimen area (fuller only); None ("auto"): fill the specimen
    aggregate_fraction: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("paper1987", "fuller"):
            raise RigidintError(
                f"particles.gradation: {self.kind!r} is not a gradation; "
                "use 'paper1987' or 'fuller'"
            )
        if self.kind == "fuller":
            if not (np.isfinite(self.d_min) and self.d_min > 0):
                raise RigidintError(f"particles.d_min: must be > 0, got {self.d_min}")
            if not (np.isfinite(self.d_max) and self.d_max > self.d_min):
                raise RigidintError(
                    f"particles.d_max: must be > d_min = {self.d_min}, got {self.d_max}"
                )
            if not (np.isfinite(self.q) and 0 < self.q < 2):
                raise RigidintError(f"particles.q: Fuller exponent must be in (0, 2), got {self.q}")
            if self.aggregate_fraction is not None and not (0 < self.aggregate_fraction < 0.9):
                raise RigidintError(
                    "particles.aggregate_fraction: must be in (0, 0.9), "
                    f"got {self.aggregate_fraction}"
                )

    @property
    def largest_diameter(self) -> float:
        if self.kind == "paper1987":
            return max(hi for _, _, hi in PAPER1987_CLASSES)
        return self.d_max

    def class_edges(self) -> np.ndarray:
        """Diameter edges (in) of the size classes the packing reports, shape (K+1,)."""
        if self.kind == "paper1987":
            return np.array([PAPER1987_CLASSES[0][1]] + [hi for _, _, hi in PAPER1987_CLASSES])
        return np.geomspace(self.d_min, self.d_max, 5)

    def radii(self, rng: np.random.Generator, area: float) -> np.ndarray:
        """Radii (in) in placement order, shape (N,). ``area`` is the specimen area (in^2)."""
        if self.kind == "paper1987":
            d = np.concatenate([rng.uniform(lo, hi, n) for n, lo, hi in PAPER1987_CLASSES])
            return rng.permutation(d) / 2
        # "auto": more than any dense packing holds; the packing stops when the specimen is full
        target = (self.aggregate_fraction or 0.95) * area
        dmin, dmax, p = self.d_min, self.d_max, self.q - 2.0
        # number density of diameters ~ d^(q-3) (area grading dP/dd ~ d^(q-1), area ~ d^2)
        out: list[np.ndarray] = []
        total = 0.0
        mean_area = np.pi / 4 * dmin * dmax  # rough first guess of the mean disc area
        while total < target:
            n = int(1.2 * (target - total) / mean_area) + 16
            u = rng.random(n)
            if abs(p) < 1e-12:
                d = dmin * (dmax / dmin) ** u
            else:
                d = (dmin**p + u * (dmax**p - dmin**p)) ** (1 / p)
            a = np.cumsum(np.pi / 4 * d**2)
            k = int(np.searchsorted(a, target - total)) + 1
            out.append(d[:k])
            total += a[min(k, n) - 1]
            mean_area = a[-1] / n
        return np.concatenate(out) / 2
