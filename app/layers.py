"""What the explorer draws, as plain arrays: one batch per layer, built from ``rigidint.cells``.

Nothing here knows about viser: the view (``app.view``) sends these arrays, the SVG export
(``rigidint_app.export``) writes them. Coordinates are the specimen's (in); the view lies in z = 0.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rigidint.model.cells import (
    center_segments,
    crack_lines,
    force_levels,
    particle_cells,
    polyline_segments,
)
from rigidint.model.specimen import LOAD, NEG_LOAD, Specimen
from rigidint.solve.engine import State

#: sRGB colors (0-255) of the layers; the legend in the panel uses the same ones
COLORS = {
    "particle": (214, 196, 160),  # cell of a particle that carries load
    "edge_particle": (190, 170, 130),  # cell of a supported or loaded particle
    "left": (236, 236, 236),  # cell of a particle that left the system (or was pruned)
    "band40": (40, 110, 230),  # 40-60 % of strength
    "band60": (245, 150, 20),  # 60-80 %
    "band80": (215, 20, 30),  # >= 80 %
    "crack": (20, 20, 20),
    "notch": (120, 0, 140),
    "support": (0, 120, 60),  # a support region that holds (tension: the bottom edge, u_y = 0)
    "load": (200, 0, 120),  # a region moved by w (tension: the top edge, u_y = w)
    "now": (255, 205, 0),  # interfaces that crack at the shown event (their chords)
    "selection": (0, 170, 220),  # the clicked particle's cell outline or interface's chord
}
#: line widths (screen pixels) of the force bands: the paper's dotted / dashed / solid. The
#: thinnest is 2 px: a software renderer's canvas is drawn at 0.75 of the screen's pixels
#: (page.SOFTWARE_DPR), where 1.5 px quads broke into dots
BAND_WIDTH = (2.0, 3.0, 5.0)
BAND_LABELS = ("40-60 %", "60-80 %", ">= 80 %")


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) sRGB 0-255 -> linear 0-255 (viser and glTF read vertex colors as linear)."""
    c = np.asarray(rgb, float) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return np.round(lin * 255.0).astype(np.uint8)


@dataclass(frozen=True)
class Cells:
    """All particle cells of a specimen, triangulated once (fans of the convex polygons)."""

    vertices: np.ndarray  # (V, 2) float64, in: the mesh (shrunk by CELL_INSET, arcs thinned)
    faces: np.ndarray  # (F, 3) int64: vertex ids
    owner: np.ndarray  # (V,) int64: particle id of each vertex
    polygons: list[np.ndarray]  # per particle (K, 2), in (empty (0, 2) when clipped away)


CELL_INSET = 0.04  # the mesh draws each cell shrunk by this fraction: the gaps outline the cells
#: the mesh keeps every corner of a cell (where chords meet the arc or each other) and every
#: ARC_STEP-th point of its arcs (rigidint.model.cells samples a full circle at 48 points, so
#: 4 gives 30 degree arcs): a software-rendered browser (SwiftShader, 4x MSAA) draws a frame's
#: cells about twice as fast as with every point (measured: docs/explorer.md, Smoothness)
ARC_STEP = 4
CORNER_TURN = np.radians(12.0)  # a turn sharper than this is a corner (arc points turn 7.5 deg)


def mesh_polygon_points(polys: list[np.ndarray]) -> list[np.ndarray]:
    """Per polygon, the indices of its points the mesh keeps (all of a polygon under 3 kept)."""
    lens = np.array([len(p) for p in polys], np.int64)
    big = lens >= 3
    if not big.any():
        return [np.arange(k) for k in lens]
    P = np.concatenate([p for p, b in zip(polys, big, strict=True) if b])
    n = lens[big]
    start = np.repeat(np.cumsum(n) - n, n)
    local = np.arange(len(P)) - start
    length = np.repeat(n, n)
    prev = start + (local - 1) % length
    nxt = start + (local + 1) % length
    e1, e2 = P - P[prev], P[nxt] - P
    turn = np.abs(np.arctan2(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0], np.sum(e1 * e2, axis=1)))
    corner = turn > CORNER_TURN
    reset = corner | (local == 0)
    run = np.arange(len(P)) - np.maximum.accumulate(np.where(reset, np.arange(len(P)), 0))
    keep = corner | (run % ARC_STEP == 0)
    out, pos = [], 0
    for k, b in zip(lens.tolist(), big.tolist(), strict=True):
        if not b:
            out.append(np.arange(k))
            continue
        idx = np.flatnonzero(keep[pos : pos + k])
        out.append(idx if len(idx) >= 3 else np.arange(k))
        pos += k
    return out


def build_cells(spec: Specimen) -> Cells:
    polys = particle_cells(spec)
    x = spec.packing.x
    verts, faces, owner = [], [], []
    base = 0
    for p, (poly, idx) in enumerate(zip(polys, mesh_polygon_points(polys), strict=True)):
        k = len(idx)
        if len(poly) < 3:
            continue
        verts.append(x[p] + (1.0 - CELL_INSET) * (poly[idx] - x[p]))
        owner.append(np.full(k, p))
        t = np.arange(1, k - 1)
        faces.append(np.column_stack([np.zeros(k - 2, int), t, t + 1]) + base)
        base += k
    return Cells(
        vertices=np.concatenate(verts) if verts else np.zeros((0, 2)),
        faces=np.concatenate(faces) if faces else np.zeros((0, 3), np.int64),
        owner=np.concatenate(owner) if owner else np.zeros(0, np.int64),
        polygons=polys,
    )


CELL_CACHE = 8  # specimens (packing, beta) whose cells are kept, shared by every session
IMAGE_CACHE = 4  # pictures of cells kept, shared by every session
_cells: dict[tuple, tuple[object, Any]] = {}
_images: dict[tuple, tuple[object, Any]] = {}
_cells_lock = threading.Lock()
_building: dict[tuple, threading.Event] = {}  # keys being built, and the event set when done


def _shared(store: dict, limit: int, key: tuple, owner: object, build: Callable[[], Any]) -> Any:
    """``build()``, kept in ``store`` (at most ``limit``, the oldest out first) under ``key``,
    whose first part is ``id(owner)``: the owner is kept with it, so that its id is not reused.
    One thread builds a key at a time; the others asking meanwhile wait for its value (a class
    of 30 moving beta together built the same cells 30 times: a quarter of the server's work)."""
    while True:
        with _cells_lock:
            hit = store.get(key)
            if hit is not None and hit[0] is owner:
                return hit[1]
            wait = _building.get(key)
            if wait is None:
                done = _building[key] = threading.Event()
                break
        wait.wait()  # another thread builds it: then look again (built, or it failed)
    try:
        value = build()
        with _cells_lock:
            while len(store) >= limit:
                del store[next(iter(store))]
            store[key] = (owner, value)
        return value
    finally:
        with _cells_lock:
            del _building[key]
        done.set()


def shared_cells(spec: Specimen) -> Cells:
    """``build_cells(spec)``, built once per process for every session that shows this
    specimen's packing and beta (fuller_large: 1.2 s at load 3, which a new browser no longer
    waits for; the explorer builds its scene's cells before any browser comes)."""
    key = (id(spec.packing), spec.network.beta)
    return _shared(_cells, CELL_CACHE, key, spec.packing, lambda: build_cells(spec))


def cell_classes(spec: Specimen, active: np.ndarray) -> np.ndarray:
    """(N,) str: "particle", "edge_particle" or "left" for each particle."""
    cls = np.full(spec.packing.n, "particle", dtype=object)
    edge = np.zeros(spec.packing.n, bool)
    edge[spec.bottom] = True
    edge[spec.top] = True
    cls[edge] = "edge_particle"
    cls[~active] = "left"
    return cls


#: a specimen whose cell mesh has more triangles than this is drawn as one picture of its cells
#: instead (fuller_large: 70,000 triangles, one frame took SwiftShader 260 ms; the picture 80 ms)
MESH_TRIANGLES = 12_000
IMAGE_PX = 2048  # the picture's longer side, pixels
IMAGE_GAP = (255, 255, 255)  # between the cells: the page's white, as around the mesh's cells


def shared_cell_image(cells: Cells, classes: np.ndarray, spec: Specimen) -> np.ndarray:
    """``cell_image(cells, classes, spec)`` (read-only), kept for every session that shows the
    same cells in the same classes (fuller_large: 0.5 s, which a browser's first picture then
    does not wait for; the explorer draws its scene's event 0 before any browser comes)."""

    def draw() -> np.ndarray:
        image = cell_image(cells, classes, spec)
        image.flags.writeable = False
        return image

    return _shared(_images, IMAGE_CACHE, _in_classes(cells, classes), cells, draw)


GLB_CACHE = 8  # meshes of cells in their classes (bytes) kept, shared by every session
_glbs: dict[tuple, tuple[object, Any]] = {}


def shared_cell_mesh(cells: Cells, classes: np.ndarray, build: Callable[[], bytes]) -> bytes:
    """``build()``, the cells' mesh in these classes as the view sends it (a GLB), made once for
    every session that shows them (30 sessions moving beta together made it 30 times)."""
    return _shared(_glbs, GLB_CACHE, _in_classes(cells, classes), cells, build)


def _in_classes(cells: Cells, classes: np.ndarray) -> tuple:
    """The key of what is drawn of ``cells`` in ``classes`` (see _shared)."""
    return (id(cells), np.asarray(classes).astype(str).tobytes())


def cell_image(cells: Cells, classes: np.ndarray, spec: Specimen, px: int = IMAGE_PX) -> np.ndarray:
    """(h, w, 3) uint8 sRGB (a picture's colors reach the screen as given, unlike the mesh's
    vertex colors): the cells (shrunk as in the mesh) filled with their class'
    color on the gaps' white; row 0 is the specimen's bottom edge (y = 0), column 0 its left.
    """
    from PIL import Image, ImageDraw

    W, H = spec.packing.width, spec.packing.height
    s = px / max(W, H)
    im = Image.new("RGB", (max(1, round(W * s)), max(1, round(H * s))), IMAGE_GAP)
    draw = ImageDraw.Draw(im)
    lut = {k: COLORS[k] for k in CLASSES}
    x = spec.packing.x
    for p, poly in enumerate(cells.polygons):
        if len(poly) < 3:
            continue
        q = (x[p] + (1.0 - CELL_INSET) * (poly - x[p])) * s
        draw.polygon([tuple(v) for v in q.tolist()], fill=lut[classes[p]])
    return np.asarray(im)


CLASSES = ("particle", "edge_particle", "left")


def cell_vertex_colors(cells: Cells, classes: np.ndarray) -> np.ndarray:
    """(V, 4) uint8 linear RGBA for the vertices of ``cells``."""
    lut = {k: srgb_to_linear(np.array(COLORS[k])) for k in CLASSES}
    per_particle = np.array([lut[c] for c in classes], np.uint8).reshape(-1, 3)
    rgb = per_particle[cells.owner]
    return np.column_stack([rgb, np.full(len(rgb), 255, np.uint8)])


@dataclass(frozen=True)
class Lines:
    """The line layers at one state: (n, 2, 2) segments, in."""

    bands: tuple[np.ndarray, np.ndarray, np.ndarray]  # 40-60, 60-80, >= 80 % (center to center)
    band_ids: tuple[np.ndarray, np.ndarray, np.ndarray]  # (b,) int64: the interfaces of each band
    cracked: np.ndarray  # (c,) int64: cracked interfaces still in the system, ascending
    cracks: np.ndarray  # wavy polylines along their chords, as segments


def crack_segments(spec: Specimen, ids: np.ndarray) -> np.ndarray:
    """(len(ids) * (crack_points(spec) - 1), 2, 2): the wavy crack symbol of each interface."""
    pts = crack_points(spec)
    return polyline_segments(crack_lines(spec, np.asarray(ids, np.int64), points=pts))


CRACK_POINTS = 9  # points of each wavy crack polyline (1.5 waves)
#: a large specimen's cracks are a few screen pixels long when it fits the window: 5 points
#: (4 segments) draw the same 1.5 waves there as 9, and a software-rendered browser spends its
#: frame on line segments (fuller_large at event 600: 4,800 crack segments cost 90 ms of a
#: 210 ms canvas frame, docs/explorer.md "Smoothness")
CRACK_POINTS_LARGE = 5
LARGE_INTERFACES = 8000  # a specimen with more interfaces than this is large


def crack_points(spec: Specimen) -> int:
    return CRACK_POINTS if spec.m <= LARGE_INTERFACES else CRACK_POINTS_LARGE


def build_lines(spec: Specimen, state: State) -> Lines:
    ids = force_levels(state.ratio, state.cracked, state.gone)
    bands = tuple(center_segments(spec, b) for b in ids)
    cracked = np.flatnonzero(state.cracked & ~state.gone)
    return Lines(
        bands=bands,  # type: ignore[arg-type]
        band_ids=tuple(ids),  # type: ignore[arg-type]
        cracked=cracked,
        cracks=crack_segments(spec, cracked),
    )


#: the displacement scale (the Display folder's slider): the cells drawn moved by scale * u and
#: turned by scale * omega about their centres; 0 draws the undeformed specimen (the paper's
#: figures). Concrete cracks at a strain of about 1e-4: x1000 shows that as 10 %
SCALE_MAX = 2000.0
SCALE_STEP = 10.0


class Deformation:
    """The specimen's particles moved by ``scale`` times their displacement at a state: each
    particle p by scale * (u_x, u_y) and turned by scale * omega about its centre. Points of a
    particle (its cell) move with it; points of an interface (its chord, its crack) move with
    the mean of its two particles' motions; a force band joins the two moved centres."""

    def __init__(self, spec: Specimen, u: np.ndarray, scale: float):
        self.spec, self.scale = spec, float(scale)
        x = spec.packing.x
        self.shift = self.scale * np.asarray(u[:, :2], float)  # (N, 2) in
        self.angle = self.scale * np.asarray(u[:, 2], float)  # (N,) rad
        self.centres = x + self.shift

    def particles(self, points: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """(k, 2): ``points`` ((k, 2), in) of particles ``owner`` ((k,)), moved with them."""
        x = self.spec.packing.x[owner]
        a = self.angle[owner]
        c, s = np.cos(a), np.sin(a)
        d = np.asarray(points, float) - x
        turned = np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]])
        return x + self.shift[owner] + turned

    def interfaces(self, points: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """(n, K, 2): ``points`` ((n, K, 2), in) of interfaces ``ids``: the mean of where their
        two particles' motions take them."""
        pts = np.asarray(points, float)
        n, k = pts.shape[:2]
        flat = pts.reshape(-1, 2)
        ids = np.asarray(ids, np.int64)
        i = np.repeat(self.spec.i[ids], k)
        j = np.repeat(self.spec.j[ids], k)
        return (0.5 * (self.particles(flat, i) + self.particles(flat, j))).reshape(n, k, 2)

    def bands(self, ids: np.ndarray) -> np.ndarray:
        """(n, 2, 2): the force bands of interfaces ``ids``, centre to moved centre."""
        ids = np.asarray(ids, np.int64)
        c = self.centres
        return np.stack([c[self.spec.i[ids]], c[self.spec.j[ids]]], axis=1).reshape(-1, 2, 2)

    def cracks(self, ids: np.ndarray) -> np.ndarray:
        """The wavy crack symbols of ``ids`` (as ``crack_segments``), moved."""
        ids = np.asarray(ids, np.int64)
        if not len(ids):
            return np.zeros((0, 2, 2))
        spec = self.spec
        lines = crack_lines(spec, ids, points=crack_points(spec))
        return polyline_segments(self.interfaces(lines, ids))

    def chords(self, ids: np.ndarray) -> np.ndarray:
        """(n, 2, 2): the chords of interfaces ``ids``, moved."""
        from rigidint.model.cells import chord_ends

        ids = np.asarray(ids, np.int64)
        if not len(ids):
            return np.zeros((0, 2, 2))
        return self.interfaces(chord_ends(self.spec, ids), ids)

    def cell_meshes(self, cells: Cells, classes: np.ndarray) -> dict[str, tuple]:
        """Per cell class (CLASSES) with cells: (vertices (k, 2), faces (f, 3)) of its moved
        cells (a mesh per class: one color each)."""
        moved = self.particles(cells.vertices, cells.owner)
        cls = np.asarray(classes).astype(str)[cells.owner]  # (V,) class of each vertex
        out = {}
        for name in CLASSES:
            keep = cls == name
            if not keep.any():
                continue
            new = np.cumsum(keep) - 1  # old vertex id -> id among the kept
            faces = cells.faces[keep[cells.faces[:, 0]]]
            out[name] = (moved[keep], new[faces])
        return out


def frame_segments(spec: Specimen) -> dict[str, np.ndarray]:
    """Static lines, (n, 2, 2) each: the specimen outline, the support regions that only hold
    ("support"), those that move with w ("load"), and the notch."""
    p = spec.packing
    W, H = p.width, p.height
    edges = {
        "bottom": [[0.0, 0.0], [W, 0.0]],
        "top": [[0.0, H], [W, H]],
        "left": [[0.0, 0.0], [0.0, H]],
        "right": [[W, 0.0], [W, H]],
    }
    out: dict[str, list] = {"support": [], "load": []}
    for sup in spec.supports:
        loaded = any(c in (LOAD, NEG_LOAD) for c in (sup.ux, sup.uy, sup.rotation))
        reg = sup.region
        if isinstance(reg, str):
            segs = [edges[reg]]
        else:  # a box [x0, y0, x1, y1]
            x0, y0, x1, y1 = reg
            segs = [
                [[x0, y0], [x1, y0]],
                [[x1, y0], [x1, y1]],
                [[x1, y1], [x0, y1]],
                [[x0, y1], [x0, y0]],
            ]
        out["load" if loaded else "support"].extend(segs)
    res = {k: np.array(v, float).reshape(-1, 2, 2) for k, v in out.items()}
    res["outline"] = np.array([edges["left"], edges["right"], edges["bottom"], edges["top"]])
    if spec.notch.depth > 0:
        res["notch"] = spec.notch.segment(W, H)[None]
    else:
        res["notch"] = np.zeros((0, 2, 2))
    return res
