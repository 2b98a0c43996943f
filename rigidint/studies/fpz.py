"""The fracture process zone: how wide the band of cracked interfaces is (paper Fig. 8).

Definition (used by the report and the docs):

1. The **mean crack path** is the least-squares line through the centers ``c`` of the cracked
   interfaces, fitted as the offset across the crack against the position along it:
   ``y = a + b x`` for a crack that runs along x (the tension specimens, load along y).
2. Each cracked interface has its **offset**: its signed distance from that line, measured
   perpendicular to the line.
3. The **width** is the shortest interval of offsets that holds ``fraction`` (default 90 %) of the
   cracked interfaces, i.e. ``ceil(0.9 n)`` of them, in inches and in units of ``d_max`` (the
   largest aggregate size). The 10 % left out are the isolated cracks far from the band.

The paper reports about 3 d_max at its instant 5 (w about 6x the displacement at peak load).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

from ..model.pipeline import gradation
from ..model.specimen import Specimen
from ..scene import Scene
from ..solve.engine import Engine
from .instants import Instant, pick_instants

FRACTION = 0.9
MIN_CRACKS = 10  # fewer cracked interfaces: no meaningful mean path, no width (NaN)


@dataclass(frozen=True)
class ProcessZone:
    """The band of cracked interfaces at one instant; NaN fields when there are too few cracks."""

    n: int  # cracked interfaces measured
    width: float  # in: shortest offset interval holding ``fraction`` of them
    d_max: float  # in: largest aggregate size (the unit of ``width_dmax``)
    fraction: float
    point: np.ndarray  # (2,) in: a point of the mean crack path
    direction: np.ndarray  # (2,) unit vector along the mean crack path
    band: tuple[float, float]  # in: signed offsets of the band's two edges from the line

    @property
    def width_dmax(self) -> float:
        return self.width / self.d_max

    def edges(self, s0: float, s1: float) -> np.ndarray:
        """(2, 2, 2): the band's two edge lines, from along-coordinate s0 to s1 (for drawing)."""
        nrm = np.array([-self.direction[1], self.direction[0]])
        out = []
        for off in self.band:
            a = self.point + s0 * self.direction + off * nrm
            b = self.point + s1 * self.direction + off * nrm
            out.append([a, b])
        return np.array(out)


def process_zone(
    centers: np.ndarray,
    d_max: float,
    along: tuple[float, float] = (1.0, 0.0),
    fraction: float = FRACTION,
) -> ProcessZone:
    """Width of the band around the mean crack path that holds ``fraction`` of ``centers``.

    centers: (n, 2) in, the cracked interfaces' centers. along: the direction the crack runs in
    (the fit is offset-across against position-along, so a crack along x needs no rotation).
    """
    c = np.asarray(centers, float).reshape(-1, 2)
    n = len(c)
    e = np.asarray(along, float)
    e = e / np.hypot(*e)
    perp = np.array([-e[1], e[0]])
    if n < MIN_CRACKS:
        nan = np.full(2, np.nan)
        return ProcessZone(n, math.nan, d_max, fraction, nan, nan, (math.nan, math.nan))
    s, q = c @ e, c @ perp  # along and across
    if np.ptp(s) > 0:
        slope, icpt = np.polyfit(s, q, 1)
    else:  # all centers on one line across the crack: the path is the line q = mean
        slope, icpt = 0.0, float(q.mean())
    direction = e + slope * perp
    direction /= np.hypot(*direction)
    point = icpt * perp
    nrm = np.array([-direction[1], direction[0]])
    off = np.sort((c - point) @ nrm)
    k = max(1, math.ceil(fraction * n - 1e-9))
    spans = off[k - 1 :] - off[: n - k + 1]
    lo = int(np.argmin(spans))
    return ProcessZone(
        n=n,
        width=float(spans[lo]),
        d_max=float(d_max),
        fraction=fraction,
        point=point,
        direction=direction,
        band=(float(off[lo]), float(off[lo + k - 1])),
    )


def crack_direction(spec: Specimen) -> tuple[float, float]:
    """The direction the mean crack path runs in: up from a bottom-edge notch (a beam in
    bending), else across the specimen along x (the tension specimens)."""
    return (0.0, 1.0) if spec.notch.edge == "bottom" else (1.0, 0.0)


def cracked_centers(spec: Specimen, cracked: np.ndarray) -> np.ndarray:
    """(n, 2) in: centers of the interfaces flagged in ``cracked`` (an (m,) bool mask)."""
    return spec.network.c[spec.network_id[np.flatnonzero(cracked)]]


def cracks_to_separate(spec: Specimen, cracked: np.ndarray, gone: np.ndarray) -> int:
    """The fewest intact interfaces whose cracking would split the top from the bottom.

    A minimum cut (max-flow, one unit per intact interface) between the bottom and the top
    particles: 0 means a continuous crack already separates the specimen; a positive number means
    the cracks have not joined into one, however many there are.
    """
    N = spec.packing.n
    ok = ~(cracked | gone)
    i, j = spec.i[ok], spec.j[ok]
    src, snk = N, N + 1
    big = len(i) + 1
    rows = np.concatenate([i, j, np.full(len(spec.bottom), src), spec.top])
    cols = np.concatenate([j, i, spec.bottom, np.full(len(spec.top), snk)])
    cap = np.concatenate(
        [np.ones(2 * len(i)), np.full(len(spec.bottom), big), np.full(len(spec.top), big)]
    ).astype(np.int32)
    both = np.intersect1d(spec.bottom, spec.top)
    if len(both):
        return big  # a particle touches both edges: no cut exists (the specimen rejects this)
    g = csr_matrix((cap, (rows, cols)), shape=(N + 2, N + 2))
    g.sum_duplicates()
    return int(maximum_flow(g, src, snk).flow_value)


# -- over a run and over seeds ---------------------------------------------------------------


def largest_diameter(scene: Scene, spec: Specimen) -> float:
    """d_max (in): the gradation's nominal largest size, or the largest disc of a particle file."""
    p = scene["particles"]
    if p["file"]:
        return float(2 * spec.packing.r[spec.kept].max())
    return float(gradation(scene).largest_diameter)


@dataclass(frozen=True)
class InstantZone:
    """An instant of a run with its state summary and process zone."""

    instant: Instant
    cracked: int  # interfaces cracked so far (in this state)
    zone: ProcessZone
    to_separate: int  # cracks_to_separate of this state


def run_instants(spec: Specimen, eng: Engine, d_max: float) -> list[InstantZone]:
    """Process zone and separation margin at the five instants of a finished run."""
    out = []
    for ins in pick_instants(eng.history):
        cracked, gone, _ = eng.masks_at(ins.event, before=ins.before)
        out.append(
            InstantZone(
                instant=ins,
                cracked=int(cracked.sum()),
                zone=process_zone(
                    cracked_centers(spec, cracked), d_max, along=crack_direction(spec)
                ),
                to_separate=cracks_to_separate(spec, cracked, gone),
            )
        )
    return out


@dataclass(frozen=True)
class SeedStudy:
    """Process-zone widths over packings that differ only in their seed."""

    seeds: tuple[int, ...]
    width_dmax: np.ndarray  # (n_seeds, 5): width / d_max at instants 1..5 (NaN: too few cracks)
    P_peak: np.ndarray  # (n_seeds,) lbf
    P_final_ratio: np.ndarray  # (n_seeds,): P at instant 5 / P_max
    to_separate: np.ndarray  # (n_seeds,) int: cracks_to_separate at instant 5
    events: np.ndarray  # (n_seeds,) int
    final_by_fraction: dict[float, np.ndarray]  # band fraction -> (n_seeds,) width / d_max at 5
    w_over_peak: np.ndarray  # (n_seeds, 5): w at instants 1..5 / w at peak
    P_over_max: np.ndarray  # (n_seeds, 5): P at instants 1..5 / P_max

    def mean(self) -> np.ndarray:
        """(5,) mean width / d_max per instant over the seeds where it is defined."""
        return nan_stats(self.width_dmax)[0]

    def std(self) -> np.ndarray:
        """(5,) sample standard deviation (ddof = 1) of width / d_max per instant."""
        return nan_stats(self.width_dmax)[1]

    def count(self) -> np.ndarray:
        """(5,) int: seeds with a defined width (at least MIN_CRACKS cracks) per instant."""
        return np.sum(np.isfinite(self.width_dmax), axis=0)


def nan_stats(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and sample s.d. (ddof = 1) over axis 0, ignoring NaN; NaN where undefined."""
    a = np.asarray(a, float)
    ok = np.isfinite(a)
    n = ok.sum(axis=0)
    z = np.where(ok, a, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, z.sum(axis=0) / n, np.nan)
        dev = np.where(ok, a - mean, 0.0)
        std = np.where(n > 1, np.sqrt((dev**2).sum(axis=0) / (n - 1)), np.nan)
    return mean, std


def seed_study(
    scene: Scene, seeds: Sequence[int], fractions: Sequence[float] = (0.5, 0.8, 0.9)
) -> SeedStudy:
    """Run ``scene`` once per seed (particles.seed) and measure the process zone at each instant.

    ``fractions``: band fractions at which the instant-5 width is also measured.
    """
    from ..api import Simulation

    widths, peaks, finals, seps, nev, ws, Ps = [], [], [], [], [], [], []
    by_frac: dict[float, list[float]] = {float(f): [] for f in fractions}
    for s in seeds:
        sc = scene.with_values(**{"particles.seed": int(s)})
        sim = Simulation(sc)
        sim.run()
        spec, eng = sim.specimen, sim.engine
        d_max = largest_diameter(sc, spec)
        zs = run_instants(spec, eng, d_max)
        if zs:
            ins = zs[-1].instant
            c = cracked_centers(spec, eng.masks_at(ins.event, ins.before)[0])
        for f in by_frac:
            by_frac[f].append(
                process_zone(c, d_max, fraction=f, along=crack_direction(spec)).width_dmax
                if zs
                else math.nan
            )
        row = [z.zone.width_dmax for z in zs] + [math.nan] * (5 - len(zs))
        widths.append(row)
        peaks.append(eng.peak[0])
        finals.append(zs[-1].instant.P / eng.peak[0] if zs else math.nan)
        seps.append(zs[-1].to_separate if zs else -1)
        nev.append(len(eng.history))
        pad = [math.nan] * (5 - len(zs))
        ws.append([z.instant.w / eng.peak[1] for z in zs] + pad)
        Ps.append([z.instant.P / eng.peak[0] for z in zs] + pad)
    return SeedStudy(
        seeds=tuple(int(s) for s in seeds),
        width_dmax=np.array(widths, float).reshape(-1, 5),
        P_peak=np.array(peaks),
        P_final_ratio=np.array(finals),
        to_separate=np.array(seps, int),
        events=np.array(nev, int),
        final_by_fraction={f: np.array(v) for f, v in by_frac.items()},
        w_over_peak=np.array(ws, float).reshape(-1, 5),
        P_over_max=np.array(Ps, float).reshape(-1, 5),
    )
