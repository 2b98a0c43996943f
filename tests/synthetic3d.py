"""3D data made here for the 3D explorer's tests, in the shape of the 3D data contract
(docs/explorer3d.md): a simple cubic lattice of spheres with square facets (the lattice's
power cells are cubes), and a stand-in simulation whose events crack the facets in a fixed
order of synthetic ratios. Nothing here is mechanics: the tests check what is drawn against
these arrays, whichever engine made them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rigidint.model.network import Network
from rigidint.model.packing import Packing
from rigidint.model.specimen import Material, Notch, Specimen
from rigidint.solve.engine import State
from rigidint.solve.events import Event


@dataclass(frozen=True)
class Polygons:
    offsets: np.ndarray  # (M+1,) int64
    vertices: np.ndarray  # (V, 3) float64


@dataclass(frozen=True)
class Packing3(Packing):
    depth: float = 0.0


@dataclass(frozen=True)
class Network3(Network):
    polygons: Polygons | None = None


def lattice_specimen(
    nx: int, ny: int, nz: int, spacing: float = 1.0, r: float = 0.45, polygons: bool = True
) -> Specimen:
    """nx x ny x nz spheres of radius r at spacing ``spacing`` (the prism
    [0, nx s] x [0, ny s] x [0, nz s]); interfaces between axis neighbours, square facets of
    side ``spacing`` (``polygons``) or chords (beta from the facet area: pi rho^2 = s^2)."""
    s = spacing
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    x = (g + 0.5) * s
    idx = np.arange(len(g)).reshape(nx, ny, nz)
    pairs = []
    for axis in range(3):
        a = np.moveaxis(idx, axis, 0)
        pairs.append(np.stack([a[:-1].ravel(), a[1:].ravel()], 1))
    ij = np.concatenate(pairs)
    ij = ij[np.lexsort((ij[:, 1], ij[:, 0]))]
    i, j = ij[:, 0], ij[:, 1]
    n = x[j] - x[i]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    c = (x[i] + x[j]) / 2
    m = len(i)
    # beta so that the chord circle's area is the square's: R^2 - (s/2)^2 = s^2 / pi
    beta = float(np.sqrt(s**2 / np.pi + (s / 2) ** 2) / r)
    polys = None
    if polygons:
        from rigidint_app.meshes3d import tangent_frame

        t1, t2 = tangent_frame(n)
        h = s / 2
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * h  # ccw about n
        v = (
            c[:, None, :]
            + corners[None, :, 0, None] * t1[:, None]
            + corners[None, :, 1, None] * t2[:, None]
        )
        polys = Polygons(np.arange(m + 1, dtype=np.int64) * 4, v.reshape(-1, 3))
    net = Network3(
        beta=beta,
        i=i.astype(np.int64),
        j=j.astype(np.int64),
        c=c,
        n=n,
        a_i=np.full(m, s / 2),
        a_j=np.full(m, s / 2),
        A=np.full(m, s * s),
        h=np.full(m, s - 2 * r),
        s=np.zeros((m, 2)),
        geometry="power" if polygons else "chords",
        polygons=polys,
    )
    packing = Packing3(x=x, r=np.full(len(x), r), width=nx * s, height=ny * s, depth=nz * s)
    kept = np.ones(len(x), bool)
    A = net.A
    return Specimen(
        packing=packing,
        network=net,
        material=Material(),
        notch=Notch(depth=s, y=ny * s / 2),
        thickness=1.0,
        cut=np.zeros(m, bool),
        kept=kept,
        network_id=np.arange(m, dtype=np.int64),
        kn=2.84e6 * A / (s - 2 * r),
        kt=1.42e6 * A / (s - 2 * r),
        strength=355.0 * A,
        bottom=np.flatnonzero(g[:, 1] == 0),
        top=np.flatnonzero(g[:, 1] == ny - 1),
        anchor=0,
        fixed_dofs=np.zeros(0, np.int64),
        loaded_dofs=np.zeros(0, np.int64),
        load_sign=np.zeros(0),
    )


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
        self.specimen = lattice_specimen(*self.shape, polygons=self.polygons)
        self.engine = _Engine()
        self.base = synthetic_ratios(self.specimen)
        self.timings: dict[str, float] = {"run_s": 0.0}
        self.order = np.argsort(-self.base, kind="stable")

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
            Qt=np.column_stack([0.1 * ratio * spec.strength, -0.2 * ratio * spec.strength]),
            ratio=ratio,
            opening=np.zeros(spec.m),
            slip=np.zeros((spec.m, 2)),
        )


def scene3d(scene):
    """``scene`` marked as a 3D one (``specimen.dimension = 3``), without validation."""
    values = {**scene.values, "specimen": {**scene.values["specimen"], "dimension": 3}}
    return dataclasses.replace(scene, values=values)
