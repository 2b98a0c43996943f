"""3D data made here for the 3D explorer's tests, in the shape of the 3D data contract
(docs/explorer3d.md): a simple cubic lattice of spheres with square facets (the lattice's
power cells are cubes), and a stand-in simulation whose events crack the facets in a fixed
order of synthetic ratios. Nothing here is mechanics: the tests check what is drawn against
these arrays, whichever engine made them."""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rigidint.model.network import Network
from rigidint.model.packing import Packing
from rigidint.model.specimen import Material, Notch, Specimen
from rigidint.solve.engine import State
from rigidint.solve.events import Event


def lattice_specimen(
    nx: int, ny: int, nz: int, spacing: float = 1.0, r: float = 0.45, polygons: bool = True
) -> Specimen:
    """nx x ny x nz spheres of radius r at ``spacing`` (the prism [0, nx s] x [0, ny s] x
    [0, nz s], geom3d's lattice_packing3d) and their network: the power geometry's square
    facets of side ``spacing`` (``polygons``) or chords, at the beta whose chord circle has the
    square's area (pi rho^2 = s^2); the specimen keeps every sphere and facet, its notch is
    ``spacing`` deep from the left face at mid-height."""
    from rigidint.model.network import build_network
    from rigidint.model.packing3d import lattice_packing3d

    s = spacing
    beta = float(np.sqrt(s**2 / np.pi + (s / 2) ** 2) / r)
    packing = lattice_packing3d(nx, ny, nz, s, r)
    spec = specimen_of(packing, build_network(packing, beta, "power" if polygons else "chords"))
    return dataclasses.replace(spec, notch=Notch(depth=s, y=ny * s / 2))


def synthetic_ratios(spec: Specimen, seed: int = 0) -> np.ndarray:
    """(m,) ratios Q_n / R_v per unit w: the vertical facets near mid-height are the highest,
    with a little noise (a crack band across the prism)."""
    rng = np.random.default_rng(seed)
    net = spec.network
    H = spec.packing.height
    vertical = np.abs(net.n[:, 1])
    near = 1.0 - np.abs(net.c[:, 1] - H / 2) / H
    return vertical * near + 0.05 * rng.random(spec.m)


@dataclass
class _Engine:
    history: list[Event] = field(default_factory=list)
    finished: bool = False
    stop_reason: str = ""


class FakeSimulation:
    """The Simulation's face that the explorer's session uses, over ``lattice_specimen``:
    event k cracks the uncracked facet of the highest synthetic ratio (w_c = 1 / ratio) and
    the run ends after ``events`` events."""

    events_max = 40
    shape = (6, 6, 6)
    polygons = True

    def __init__(self, scene: Any, pipeline: Any = None, **_: Any):
        self.scene = scene
        self.specimen = self.make_specimen()
        self.engine = _Engine()
        self.base = synthetic_ratios(self.specimen)
        self.timings: dict[str, float] = {"run_s": 0.0}
        self.order = np.argsort(-self.base, kind="stable")

    def make_specimen(self) -> Specimen:
        return lattice_specimen(*self.shape, polygons=self.polygons)

    @property
    def finished(self) -> bool:
        return self.engine.finished

    @property
    def stop_reason(self) -> str:
        return self.engine.stop_reason

    @property
    def peak(self) -> tuple[float, float]:
        """(P_peak, w) of the highest load so far."""
        h = self.engine.history
        best = max(h, key=lambda e: e.P_peak, default=None)
        return (best.P_peak, best.w) if best is not None else (0.0, 0.0)

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(self.engine.history)

    def _cracked(self, k: int) -> np.ndarray:
        out = np.zeros(self.specimen.m, bool)
        out[self.order[:k]] = True
        return out

    def step(self) -> Event | None:
        h = self.engine.history
        k = len(h)
        if k >= self.events_max:
            self.engine.finished, self.engine.stop_reason = True, "max_events"
            return None
        q = int(self.order[k])
        w = (1.0 + 0.02 * k) / self.base[q] * 1e-4
        P = 1000.0 * (1 - k / (2 * self.events_max))
        ev = Event(
            index=k + 1,
            w=w,
            P_peak=P,
            P_after=0.97 * P,
            cracked=(q,),
            W_f=0.01 * (k + 1),
            energy_released=0.008 * (k + 1),
        )
        h.append(ev)
        if len(h) >= self.events_max:
            self.engine.finished, self.engine.stop_reason = True, "max_events"
        return ev

    def state(self, k: int) -> State:
        spec = self.specimen
        cracked = self._cracked(k)
        h = self.engine.history
        w = h[k - 1].w if k else (h[0].w if h else 0.0)
        live = ~cracked
        top = self.base[live].max() if live.any() else 1.0
        ratio = np.where(cracked, 0.0, self.base / top)  # (the next to crack: 1)
        n = spec.packing.n
        return State(
            event=k,
            w=w,
            P=h[k - 1].P_after if k else (h[0].P_peak if h else 0.0),
            cracked=cracked,
            gone=np.zeros(spec.m, bool),
            active=np.ones(n, bool),
            u=np.zeros((n, 6)),
            Qn=ratio * spec.strength,
            Qt=0.1 * ratio * spec.strength,  # (the 3D engine's: the shear's magnitude)
            ratio=ratio,
            opening=np.zeros(spec.m),
            slip=np.zeros(spec.m),
        )


def scene3d(scene):
    """``scene`` marked as a 3D one (``specimen.dimension = 3``), without validation."""
    values = {**scene.values, "specimen": {**scene.values["specimen"], "dimension": 3}}
    return dataclasses.replace(scene, values=values)


def specimen_of(packing: Packing, network: Network) -> Specimen:
    """A Specimen of every sphere and facet of a 3D packing and network (no notch, no
    pruning): enough for the view, which draws a specimen's geometry and a state."""
    m = network.m
    A = network.A
    y, r = packing.x[:, 1], packing.r
    return Specimen(
        packing=packing,
        network=network,
        material=Material(),
        notch=Notch(),
        thickness=1.0,
        cut=np.zeros(m, bool),
        kept=np.ones(packing.n, bool),
        network_id=np.arange(m, dtype=np.int64),
        kn=2.84e6 * A / np.maximum(network.h, 1e-3),
        kt=1.42e6 * A / np.maximum(network.h, 1e-3),
        strength=355.0 * A,
        bottom=np.flatnonzero(y - network.beta * r <= 0),
        top=np.flatnonzero(y + network.beta * r >= packing.height),
        anchor=0,
        fixed_dofs=np.zeros(0, np.int64),
        loaded_dofs=np.zeros(0, np.int64),
        load_sign=np.zeros(0),
    )


@functools.lru_cache(maxsize=4)
def packed_specimen(side: float, geometry: str = "chords", seed: int = 0, beta: float = 1.2):
    """A real 3D packing (the Fuller grading) of a cube of ``side`` in and its network."""
    from rigidint.model.gradation import Gradation
    from rigidint.model.network import build_network
    from rigidint.model.packing3d import pack_spheres

    p = pack_spheres(side, side, side, Gradation("fuller"), seed, beta=beta)
    return specimen_of(p, build_network(p, beta, geometry))


class PackedSimulation(FakeSimulation):
    """FakeSimulation's events on a real packing (``side``, ``geometry``)."""

    side = 8.0
    geometry = "chords"

    def make_specimen(self) -> Specimen:
        return packed_specimen(self.side, self.geometry)
