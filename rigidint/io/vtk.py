"""ParaView output: ``run.pvd`` and one ``vtk/state_KKKKK.vtu`` per written state (meshio).

Each file is one unstructured grid of two cell blocks over one point array:

- points ``0..N-1`` are the particles' centres (z = 0), each a ``vertex`` cell; points ``N..N+2m-1``
  are the two ends of every interface's facet (its chord, c -/+ A/2 t), each interface a ``line``
  cell between its two ends, in the interface ids of interfaces.csv.
- point data: ``r`` (in; 0 at facet ends), ``displacement`` (in, 3 components, z = 0: a particle's
  (u_x, u_y); at a facet end the mean of the two particles' rigid motions there, so ParaView's
  "Warp By Vector" moves the facets with the particles) and ``rotation`` (rad; 0 at facet ends).
- cell data, on both blocks (a particle's interface fields are NaN, an interface's particle fields
  likewise): ``kind`` (0 particle, 1 interface), ``id`` (particle or interface id), ``active``
  (particle in the system; interface not gone), and for interfaces ``Qn``, ``Qt`` (lbf), ``ratio``
  (Qn / R_v, 0 on cracked and gone interfaces), ``cracked`` (0/1; -1 on particles),
  ``crack_event`` (the first event whose ``cracked`` list holds it, -1: none yet), ``opening``
  and ``slip`` (in: the relative
  displacement v_n, v_t of the interface centre, docs/model.md's kinematics).
- ``vtk/states.csv``: ``file,event,before,w,P`` of every written state (w in, P lbf).

``run.pvd`` lists the files with the event index as ParaView's time (w need not grow: snap-back).

In 3D (docs/model3d.md) the points are the spheres' centres and the corners of every facet's
polygon (the power facets' own polygons; a chord's circle, radius sqrt(A / pi) about c in the
plane of its normal, as a regular polygon of ``CIRCLE`` corners, counter-clockwise about n); each
interface is a ``polygon`` cell (blocks by corner count, ascending; ``id`` names the interface);
``displacement`` is (u_x, u_y, u_z), ``rotation`` the vector w (3 components); ``Qt`` and
``slip`` are the shear's magnitude.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..model.network import facet_frame
from ..model.specimen import Specimen
from ..solve.events import Event
from ..solve.kinematics import relative_motion

#: pick_instants' thresholds (studies/instants.py), tracked while the run goes on
PLATEAU, DECLINE, TAIL = 0.9, 0.6, 0.2

FOLDER = "vtk"
COLLECTION = "run.pvd"
STATES = f"{FOLDER}/states.csv"  # file,event,before,w,P of every written state
#: corners of the polygon that draws a chord's circular facet in 3D
CIRCLE = 16


def facet_polygons(spec: Specimen) -> list[np.ndarray]:
    """3D: the corners (k, 3) of every interface's facet polygon, interface by interface: the
    network's polygons where it has them, else the facet circle (radius sqrt(A / pi) about c,
    counter-clockwise about n) as a regular polygon of CIRCLE corners."""
    net, nid = spec.network, spec.network_id
    poly = net.polygons
    if poly is not None and len(poly.offsets) == net.m + 1:
        return [poly.vertices[poly.offsets[e] : poly.offsets[e + 1]] for e in nid]
    t1, t2 = facet_frame(net.n[nid])
    rho = np.sqrt(net.A[nid] / np.pi)
    th = 2 * np.pi * np.arange(CIRCLE) / CIRCLE
    ring = np.cos(th)[None, :, None] * t1[:, None, :] + np.sin(th)[None, :, None] * t2[:, None, :]
    pts = net.c[nid][:, None, :] + rho[:, None, None] * ring
    return list(pts)


def crack_events(events: Sequence[Event], m: int) -> np.ndarray:
    """(m,) int64: the first event whose ``cracked`` list holds each interface; -1: none."""
    first = np.full(m, -1, np.int64)
    for ev in reversed(events):
        if ev.cracked:
            first[list(ev.cracked)] = ev.index
    return first


class VtkWriter:
    """Writes states into ``folder/vtk`` and, on ``close()``, ``folder/run.pvd``."""

    def __init__(self, folder: Path, spec: Specimen):
        self.folder = Path(folder)
        (self.folder / FOLDER).mkdir(exist_ok=True)
        self.spec = spec
        self.written: dict[str, float] = {}  # file (relative to folder) -> time
        self.states: dict[str, tuple[int, bool, float, float]] = {}  # file -> (k, before, w, P)
        if spec.dim == 3:
            self._init3d()
            return
        p, net, nid = spec.packing, spec.network, spec.network_id
        c, n, A = net.c[nid], net.n[nid], net.A[nid]
        t = np.column_stack([-n[:, 1], n[:, 0]])
        ends = np.stack([c - 0.5 * A[:, None] * t, c + 0.5 * A[:, None] * t], axis=1)  # (m,2,2)
        self._ends = ends.reshape(-1, 2)
        xy = np.vstack([p.x, self._ends])
        self.points = np.column_stack([xy, np.zeros(len(xy))])
        N, m = p.n, spec.m
        self.cells = [
            ("vertex", np.arange(N, dtype=np.int64)[:, None]),
            ("line", (N + np.arange(2 * m, dtype=np.int64)).reshape(m, 2)),
        ]

    def _init3d(self) -> None:
        """Points: the centres, then every facet's corners; cells: vertices, polygons."""
        spec = self.spec
        polys = facet_polygons(spec)
        sizes = np.array([len(q) for q in polys], np.int64)
        start = spec.packing.n + np.concatenate([[0], np.cumsum(sizes)[:-1]])
        self.points = np.vstack([spec.packing.x, *polys]) if polys else spec.packing.x.copy()
        #: (V,) the interface of every facet corner
        self._corner_of = np.repeat(np.arange(spec.m), sizes)
        self.cells = [("vertex", np.arange(spec.packing.n, dtype=np.int64)[:, None])]
        self._order = []  # interface ids per polygon block
        for k in np.unique(sizes):
            es = np.flatnonzero(sizes == k)
            self.cells.append(("polygon", start[es][:, None] + np.arange(k)))
            self._order.append(es)

    def write(self, state, events: Sequence[Event], before: bool = False) -> Path:
        """One state (an engine State) as a .vtu: ``vtk/state_KKKKK.vtu`` after event K's cracks
        (K = 0: the intact specimen at the first event's w), ``vtk/state_KKKKK_before.vtu``
        just before them (``before``); ``events``: the run's events (for ``crack_event``)."""
        spec, N, m = self.spec, self.spec.packing.n, self.spec.m
        if spec.dim == 3:
            return self._write3d(state, events, before)
        u = np.asarray(state.u, np.float64)
        opening, slip = relative_motion(spec, u)
        disp = np.zeros((N + 2 * m, 3))
        disp[:N, :2] = u[:, :2]
        disp[N:, :2] = self._end_motion(u)
        r = np.zeros(N + 2 * m)
        r[:N] = spec.packing.r
        rot = np.zeros(N + 2 * m)
        rot[:N] = u[:, 2]
        return self._mesh(state, events, before, r, disp, rot, opening, slip, lambda v: [v])

    def _mesh(self, state, events, before, r, disp, rot, opening, slip, blocks) -> Path:
        """The .vtu of ``state``: the points' data as given, every cell's data (the particles'
        vertices first, then the interfaces' cells in ``blocks(values)``' order)."""
        import meshio

        N, m, k = self.spec.packing.n, self.spec.m, int(state.event)
        upto = k - 1 if before else k
        first = crack_events([ev for ev in events if ev.index <= upto], m)
        nan, none = np.full(N, np.nan), np.full(N, -1)

        def cells(particles, interfaces, dtype=np.float64) -> list[np.ndarray]:
            return [np.asarray(particles, dtype), *blocks(np.asarray(interfaces, dtype))]

        cell_data = {
            "kind": cells(np.zeros(N), np.ones(m), np.int32),
            "id": cells(np.arange(N), np.arange(m), np.int32),
            "active": cells(state.active, ~state.gone, np.int32),
            "Qn": cells(nan, state.Qn),
            "Qt": cells(nan, state.Qt),
            "ratio": cells(nan, state.ratio),
            "cracked": cells(none, state.cracked, np.int32),
            "crack_event": cells(none, first, np.int32),
            "opening": cells(nan, opening),
            "slip": cells(nan, slip),
        }
        mesh = meshio.Mesh(
            self.points,
            self.cells,
            point_data={"r": r, "displacement": disp, "rotation": rot},
            cell_data=cell_data,
        )
        return self._save(mesh, state, k, before)

    def _save(self, mesh, state, k: int, before: bool) -> Path:
        import meshio

        name = f"{FOLDER}/state_{k:05d}{'_before' if before else ''}.vtu"
        path = self.folder / name
        # binary, uncompressed: zlib took 0.9 s of a 1 s write (floats do not compress)
        meshio.write(path, mesh, file_format="vtu", binary=True, compression=None)
        self.states[name] = (k, before, float(state.w), float(state.P))
        self.written[name] = k - 0.5 if before else float(k)
        return path

    def _write3d(self, state, events: Sequence[Event], before: bool) -> Path:
        spec, N = self.spec, self.spec.packing.n
        u = np.asarray(state.u, np.float64)
        V = len(self.points)
        disp = np.zeros((V, 3))
        disp[:N] = u[:, :3]
        corners = self.points[N:]
        e = self._corner_of
        for p in (spec.i[e], spec.j[e]):  # the mean of the two spheres' rigid motions
            disp[N:] += 0.5 * (u[p, :3] + np.cross(u[p, 3:], corners - spec.packing.x[p]))
        r = np.zeros(V)
        r[:N] = spec.packing.r
        rot = np.zeros((V, 3))
        rot[:N] = u[:, 3:]
        return self._mesh(
            state, events, before, r, disp, rot, state.opening, state.slip,
            lambda v: [v[es] for es in self._order],
        )  # fmt: skip

    def _end_motion(self, u: np.ndarray) -> np.ndarray:
        """(2m, 2) in: at each facet end, the mean of its two particles' rigid motions."""
        spec, m = self.spec, self.spec.m
        ends = self._ends.reshape(m, 2, 2)
        out = np.zeros((m, 2, 2))
        for p in (spec.i, spec.j):
            d = ends - spec.packing.x[p][:, None, :]
            w = u[p, 2][:, None]
            out[..., 0] += 0.5 * (u[p, 0][:, None] - w * d[..., 1])
            out[..., 1] += 0.5 * (u[p, 1][:, None] + w * d[..., 0])
        return out.reshape(-1, 2)

    def close(self) -> Path:
        """``run.pvd``: the written states by event."""
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
        ]
        for f, time in sorted(self.written.items(), key=lambda kv: kv[1]):
            lines.append(
                f'    <DataSet timestep="{time:g}" group="" part="0" file={quoteattr(f)}/>'
            )
        lines += ["  </Collection>", "</VTKFile>", ""]
        path = self.folder / COLLECTION
        path.write_text("\n".join(lines))
        with open(self.folder / STATES, "w", newline="") as fh:
            fh.write("file,event,before,w,P\n")
            for f, (k, before, w, P) in sorted(self.states.items(), key=lambda kv: kv[1][:2]):
                fh.write(f"{f},{k},{int(before)},{w!r},{P!r}\n")
        return path


class VtkRecorder:
    """Which states a run writes: event 0 (the intact specimen at the first event's w), every
    ``every`` events (0: none of those), the paper's five instants (``pick``: the rule,
    studies.instants.pick_instants; None: no instants) and the last state.

    ``on_event(sim, ev)``, after each event, writes the periodic states from the engine's newest
    state (no solve) and keeps the state just before the events that may still become instants
    1-4 (the running candidates of pick_instants' rules, at most four; each is the state after the
    previous event rescaled to the event's w: every field is linear in w). ``finish(sim)``
    writes the instants and the last state and ``run.pvd``; it re-solves only an instant that was
    not kept (the fallback of a run that never reached an instant's target load).
    """

    def __init__(self, writer: VtkWriter, every: int, pick: Callable | None = None):
        self.writer, self.every, self.pick = writer, int(every), pick
        self._prev = None  # the engine's solution after the previous event (a Snapshot)
        self._kept: dict[int, object] = {}  # event -> the state just before its cracks
        self._max = -np.inf
        self._cand = [0, 0, 0, 0]  # running candidates of instants 1-4 (0: none)

    def start(self, sim) -> None:
        """Before the first event: the intact state per unit w, from the engine (no solve)."""
        if not sim.events:
            self._prev = sim.engine.snapshot()

    def _before(self, sim, ev: Event):
        """The state just before ``ev``'s cracks: the previous event's solution at ev.w."""
        if self._prev is None:  # started after events: re-solved
            return sim.state(ev.index, before=True)
        return sim.engine.state_from(self._prev, ev.w, event=ev.index)

    def _track(self, ev: Event) -> None:
        """pick_instants' rules (peak, plateau, decline, tail) over the events so far."""
        c, P = self._cand, ev.P_peak
        if P > self._max:
            self._max = P
            c[:] = [ev.index, ev.index, 0, 0]
        elif P >= PLATEAU * self._max:
            c[1:] = [ev.index, 0, 0]
        elif not c[2] and P <= DECLINE * self._max:
            c[2] = ev.index
        elif c[2] and not c[3] and P <= TAIL * self._max:
            c[3] = ev.index

    def on_event(self, sim, ev: Event) -> None:
        k = ev.index
        if self.pick is not None:
            self._track(ev)
        if k == 1 or k in self._cand:
            self._kept[k] = self._before(sim, ev)
        self._kept = {e: st for e, st in self._kept.items() if e in self._cand}
        if k == 1:
            self.writer.write(replace(self._before(sim, ev), event=0), sim.events)
        if self.every and k % self.every == 0:
            self.writer.write(sim.state(), sim.events)
        self._prev = sim.engine.snapshot()

    def finish(self, sim) -> Path:
        events = sim.events
        if events:
            if self.pick is not None:
                for ins in self.pick(events):
                    if ins.before and ins.event > 1:
                        st = self._kept.get(ins.event) or sim.state(ins.event, before=True)
                        self.writer.write(st, events, before=True)
            self.writer.write(sim.state(), events)
        return self.writer.close()
