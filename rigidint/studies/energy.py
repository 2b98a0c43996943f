"""Where a tension specimen's dissipated energy goes (docs/mechanics.md, 5a).

The energy released by a run (the work of P to separation, ``Event.energy_released``) splits
exactly into

- the **teeth**: what each interface's own springs released at the teeth it passed
  (``LawState.released_by``; brittle: ``R_v^2 / (2 k_n)`` per cracked interface); their sum is
  the run's ``W_f``;
- the **redistribution**: released minus ``W_f``, the elastic energy of the rest of the specimen
  let go at the sequentially linear jumps (a stiffness drop at fixed w: the specimen's energy
  falls by more than the springs that dropped held).

The teeth split further between the **crack path**, the cheapest set of damaged interfaces that
separates the top from the bottom (a minimum cut with each interface's tooth energy as its
capacity; intact interfaces cannot be cut), and the interfaces **off** it (microcracks beside
and branches). The path's interfaces have a total area ``sum A t``; over the ligament's area
``(W - a) t`` that is its **tortuosity** (1 for a straight crack along chords that all lie on the
ligament).

The chords are not a tiling: how much of a cut through the specimen their areas cover is the
network's **tiling ratio** ``tiling_ratio`` (``sum A d / 2`` over the interfaces inside the
specimen's interior, over that interior's area; 1 for cells that tile the plane, whose facets are
the chords: each cell's area is the sum over its facets of ``A a / 2``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

from ..model.specimen import Specimen
from ..solve.engine import Engine
from .fpz import cracks_to_separate, grip_distance

NEAR_GRIP = 2.0  # d_max: "the boundary": interfaces this close to a loaded or supported region
MAX_INTACT = 16  # intact interfaces a crack path may cross (hinges of a separated specimen)
SCALE = 2**20  # int32 capacities for the max-flow: energies as multiples of (total / SCALE)


@dataclass(frozen=True)
class EnergyBudget:
    """A run's dissipated energy split by where it went; energies in lbf in, areas in in^2."""

    released: float  # the work of P: sum over the events of w (P_peak - P_after) / 2
    teeth: float  # released by the interfaces' own springs (= W_f)
    on_path: float  # the teeth of the interfaces on the crack path
    path_area: float  # sum of A t over the crack path's interfaces
    ligament: float  # (W - a) t
    path_interfaces: int
    damaged: int  # interfaces that passed at least one tooth
    tiling: float = float("nan")  # the network's tiling ratio (tiling_ratio)
    near_grip: float = 0.0  # the teeth of the interfaces within NEAR_GRIP d_max of a grip
    regularized: float = 0.0  # the teeth of the too brittle interfaces (one tooth, strength
    # sqrt(2 G_F A t k_n): docs/mechanics.md, section 1)

    @property
    def off_path(self) -> float:
        return self.teeth - self.on_path

    @property
    def redistribution(self) -> float:
        return self.released - self.teeth

    @property
    def tortuosity(self) -> float:
        return self.path_area / self.ligament

    def shares(self, G_F: float) -> dict[str, float]:
        """Each part per unit ligament area over G_F: they add up to ``released``'s."""
        s = 1.0 / (G_F * self.ligament)
        return {
            "released": self.released * s,
            "on_path": self.on_path * s,
            "off_path": self.off_path * s,
            "redistribution": self.redistribution * s,
            "tortuosity": self.tortuosity,
            "tiling": self.tiling,
            "near_grip": self.near_grip * s,
            "regularized": self.regularized * s,
        }


def tooth_energy(eng: Engine) -> np.ndarray:
    """(m,) lbf in: the energy each interface's own springs released (brittle: R_v^2 / 2 k_n)."""
    return eng.law.released_by


def crack_path(spec: Specimen, energy: np.ndarray, broken: np.ndarray) -> np.ndarray:
    """(m,) bool: the cheapest set of ``broken`` interfaces (failed or gone; capacity ``energy``)
    that splits the top from the bottom, with the fewest intact ones (a separated specimen can
    still hang on a chain of hinges, intact interfaces that carry nothing). All False if more than
    MAX_INTACT intact interfaces would have to be cut."""
    N = spec.packing.n
    total = float(energy[broken].sum())
    if total <= 0 or cracks_to_separate(spec, broken, np.zeros(spec.m, bool)) > MAX_INTACT:
        return np.zeros(spec.m, bool)
    cap_e = np.where(broken, np.ceil(energy / total * SCALE), 64 * SCALE).astype(np.int32)
    big = np.int32(1024 * SCALE)
    src, snk = N, N + 1
    i, j = spec.i, spec.j
    rows = np.concatenate([i, j, np.full(len(spec.bottom), src), spec.top])
    cols = np.concatenate([j, i, spec.bottom, np.full(len(spec.top), snk)])
    cap = np.concatenate(
        [cap_e, cap_e, np.full(len(spec.bottom), big), np.full(len(spec.top), big)]
    )
    g = csr_matrix((cap, (rows, cols)), shape=(N + 2, N + 2))
    g.sum_duplicates()
    flow = maximum_flow(g, src, snk)
    # the source side of the minimum cut: nodes reachable in the residual graph
    res = (g - flow.flow).tocsr()
    res.data[res.data < 0] = 0
    res.eliminate_zeros()
    seen = np.zeros(N + 2, bool)
    seen[src] = True
    stack = [src]
    while stack:
        a = stack.pop()
        nb = res.indices[res.indptr[a] : res.indptr[a + 1]]
        nb = nb[~seen[nb]]
        seen[nb] = True
        stack.extend(nb.tolist())
    return seen[i] != seen[j]


def tiling_ratio(spec: Specimen, margin: float | None = None) -> float:
    """How much of the specimen's area the interfaces' chords stand for: ``sum A d / 2`` over the
    disc-disc interfaces (network geometry, notch-cut pairs too) whose centers lie at least
    ``margin`` in (default 1.5 d_max) inside every edge, over that window's area; d = a_i + a_j
    is the center distance. Cells that tile the plane with the chords as their facets give 1
    (a cell's area is the sum over its facets of ``A a / 2``); arcs (no neighbor) give less,
    chords that overlap more. A regular triangular lattice of spacing d: ``sqrt(3) A / d``."""
    net, p = spec.network, spec.packing
    n = spec.n_discs if spec.n_discs >= 0 else p.n
    m = 1.5 * 2 * float(p.r[:n].max()) if margin is None else margin
    x0, y0, x1, y1 = m, m, p.width - m, p.height - m
    if x1 <= x0 or y1 <= y0:
        return float("nan")
    c = net.c
    inside = (net.i < n) & (net.j < n) & (c[:, 0] > x0) & (c[:, 0] < x1)
    inside &= (c[:, 1] > y0) & (c[:, 1] < y1)
    d = net.a_i + net.a_j
    return float(np.sum(net.A[inside] * d[inside]) / 2 / ((x1 - x0) * (y1 - y0)))


def broken(eng: Engine) -> np.ndarray:
    """(m,) bool: the interfaces a crack path may cut: failed, or gone with a particle that left
    before the last event. The particles that leave at the last event go because the specimen
    separated (with grips that hold u_x, all of them: no load path is left); their interfaces did
    not break, and as broken ones of no energy they would make a cut of zero cost."""
    spec = eng.spec
    last = np.asarray(eng.history[-1].left if eng.history else (), np.int64)
    at_end = np.isin(spec.i, last) | np.isin(spec.j, last)
    return eng.cracked | (eng.gone & ~at_end)


def budget(eng: Engine) -> EnergyBudget:
    """The energy budget of a finished run (tension, a left-edge notch)."""
    spec = eng.spec
    e = tooth_energy(eng)
    damaged = e > 0
    on = crack_path(spec, e, broken(eng))
    area = spec.network.A[spec.network_id] * spec.thickness
    lig = (spec.packing.width - spec.notch.depth) * spec.thickness
    released = eng.history[-1].energy_released if eng.history else 0.0
    c = spec.network.c[spec.network_id]
    d_max = 2 * float(spec.packing.r[: spec.n_discs if spec.n_discs >= 0 else None].max())
    grip = grip_distance(spec, c) < NEAR_GRIP * d_max
    teeth = getattr(eng.law, "n_teeth", None)
    soft = teeth is not None and int(np.max(teeth, initial=1)) > 1
    reg = (teeth == 1) & np.isfinite(spec.strength) if soft else np.zeros(spec.m, bool)
    return EnergyBudget(
        released=float(released),
        teeth=float(e.sum()),
        on_path=float(e[on].sum()),
        path_area=float(area[on].sum()),
        ligament=float(lig),
        path_interfaces=int(on.sum()),
        damaged=int(damaged.sum()),
        tiling=tiling_ratio(spec),
        near_grip=float(e[grip].sum()),
        regularized=float(e[reg].sum()),
    )
