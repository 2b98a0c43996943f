"""The top-down 2D view of one browser (or of the server, in tests): one node per layer, only
changed layers are sent.

Layers (z from the bottom up): the particle cells (one trimesh with vertex colors: carrying,
supported/loaded, left; the page's white shows in the gaps and outlines them; a large specimen's
cells are one picture instead, see layers.MESH_TRIANGLES), the three force bands, the wavy
cracks (both meshes of quads, one per segment), the interfaces that crack at the shown event
and the selection, the specimen frame (outline, support and loaded regions, notch).

The browser rebuilds a node's whole geometry on every update. Cracks only accumulate while
a run goes on, so they are kept in chunks: full chunks stay as they are, only the newest (small)
chunk is sent each frame. ``drawn`` mirrors what the browser's nodes hold (interface ids per
layer), so tests compare it with the engine's state at the shown event.

A displacement scale above 0 (``set_scale``) draws the specimen deformed: the cells moved by
scale * u and turned by scale * omega about their centres (one mesh per cell class, sent each
frame), the bands between the moved centres, every crack in one node (all move each frame).
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable

import numpy as np
import trimesh
import viser

from rigidint.model.cells import chord_ends, particle_cells

from .inspect import Pick
from .layers import (
    BAND_WIDTH,
    CLASSES,
    COLORS,
    MESH_TRIANGLES,
    Deformation,
    cell_vertex_colors,
    crack_segments,
    frame_segments,
    shared_cell_image,
    shared_cell_mesh,
)
from .layout import Layout
from .session import Frame

Z_BANDS, Z_CRACKS, Z_NOW, Z_SEL, Z_FRAME = 0.02, 0.03, 0.035, 0.038, 0.04
CRACK_CHUNK = 24  # cracks per frozen chunk node
CRACK_WIDTH = 2.0  # screen pixels (at the fitted zoom, as every width here)
CRACKS_ONLY_WIDTH = 4.0  # the "cracks only" view's (canvas pixels: 5.3 CSS px at 0.75)
PICK_PX = 6.0  # a click this close (canvas pixels) to an interface's band or chord picks it
#: the layers a viewer can hide (the panel's checkboxes); "ghosts" are the plots' earlier runs
LAYERS = {
    "cells": "Particles (cells)",
    "bands": "Force bands",
    "cracks": "Cracks",
    "now": "Cracking at the shown event",
    "ghosts": "Earlier runs (plots)",
}
NOW_WIDTH = 7.0  # the interfaces cracking at the shown event
SEL_WIDTH = 4.0  # the selection's outline
FRAME_WIDTH = 5.0  # supports, loaded edges, the notch
OUTLINE_WIDTH = 1.2  # the specimen's outline
OUTLINE_RGB = (150, 150, 150)
WIDTH_TOLERANCE = 0.05  # a fitted zoom this much finer or coarser sends the quads again
FIT_MARGIN = 1.06  # the fitted camera shows this much more than the specimen
CAMERA_DISTANCE = 200.0  # in: looking straight down from far away (no orthographic camera)


def fit_fov(W: float, H: float, aspect: float, top: float = 1.0) -> float:
    """Vertical field of view (rad) at CAMERA_DISTANCE that shows W x H whole in the top
    fraction ``top`` of a canvas of ``aspect`` (width / height)."""
    half = 0.5 * FIT_MARGIN * max(H / top, W / max(aspect, 1e-6))
    return 2 * math.atan(half / CAMERA_DISTANCE)


class View:
    """Scene nodes of one viewer; ``update(frame, selection)`` is called by the session worker.

    ``target`` is a ``viser.ClientHandle`` (one browser) or the ``ViserServer`` (every browser,
    for tests). ``on_click(x, y)`` gets clicks on the specimen, in its coordinates (in).
    """

    def __init__(self, target, on_click: Callable[[float, float], None] | None = None):
        self.target = target
        sc = target.scene
        self._on_click = on_click
        self._frame_key: tuple | None = None
        self._cells_key: tuple | None = None
        self._lines_key: list[bytes | None] = [None] * 3  # per force band
        self._size: tuple[float, float] | None = None
        self._aspect: float | None = None
        #: the page's report of its window (rigidint_app.layout): the part of the canvas that
        #: viser's panel leaves free; None (no report yet, or no script): the whole canvas
        self.layout: Layout | None = None
        self.cells: viser.GlbHandle | viser.ImageHandle | None = None
        self._world_px: float | None = None  # specimen units (in) per screen pixel, when fitted
        self.widths_changed = False  # (set by on_camera: the viewer then redraws)
        self.bands: list = []
        self.cracks = None
        self._chunks: list = []  # frozen crack chunk nodes
        #: the layers shown (LAYERS), and "cracks_only": only the cracks, CRACKS_ONLY_WIDTH wide
        self.shown = dict.fromkeys(LAYERS, True) | {"cracks_only": False}
        #: the displacement scale (layers.SCALE_MAX): 0 draws the undeformed specimen; above,
        #: the cells, bands, cracks and highlights at scale * u (and scale * omega), each frame
        self.scale = 0.0
        self._deform: Deformation | None = None  # the drawn frame's (None: undeformed)
        self._moved_cells: dict[str, viser.MeshHandle] = {}  # class -> mesh (deformed cells)
        self._make_layers()
        # the meshes' light: an ambient light of intensity pi shows a mesh's color as given
        # (three.js: ambient irradiance times albedo / pi; viser's default lights are off)
        sc.add_light_ambient("/light/ambient", intensity=math.pi)
        self.now = self._layer("/highlight/now", "now", NOW_WIDTH, z=Z_NOW)
        self.selection = self._layer("/highlight/selection", "selection", SEL_WIDTH, z=Z_SEL)
        self._frozen = np.zeros(0, np.int64)  # interface ids drawn by the frozen chunks
        self._tail: np.ndarray | None = None  # None: the tail node's content is unknown
        self._crack_spec: object | None = None
        self._now_key: tuple | None = None
        self._sel_key: tuple | None = None
        if on_click is not None:
            sc.on_click()(self._clicked)  # (anywhere: cells, bands, or the gaps between cells)
        self.sent = {"cells": 0, "lines": 0, "frame": 0}  # layer updates sent (for tests)
        #: what the browser's nodes hold: interface ids per layer, the cell classes, the event
        self.drawn: dict[str, object] = {}

    def update(self, frame: Frame, selection: Pick | None = None) -> None:
        scale = self.scale
        self._deform = Deformation(frame.spec, frame.state.u, scale) if scale > 0 else None
        with self.target.atomic():
            self._update_frame(frame)
            self._update_cells(frame)
            for k, (ids, seg) in enumerate(
                zip(frame.lines.band_ids, frame.lines.bands, strict=True)
            ):
                if self._deform is not None:
                    seg = self._deform.bands(ids)
                self._update_lines(k, self.bands[k], ids, seg, Z_BANDS)
            self._update_cracks(frame)
            self._update_now(frame)
            self._update_selection(frame, selection)
            self._apply_layers()
        self.drawn["event"] = frame.shown
        self.drawn["generation"] = frame.generation
        self.drawn["scale"] = scale

    def set_scale(self, scale: float) -> None:
        """The displacement scale (0: undeformed); drawn with the next frame."""
        self.scale = max(0.0, float(scale))

    # -- line layers: meshes of quads ----------------------------------------------------------
    def _make_layers(self) -> None:
        """Make the band and crack nodes, as meshes of quads (one per segment), not viser's
        line nodes: a software-rendered browser draws a segment as a quad of a mesh about 3x
        faster than with viser's line material (the paper scene: 14 -> 18 updates a second in
        that step, docs/explorer.md, "Smoothness"); on screen they look the same."""
        self.bands = [
            self._layer(f"/bands/{k}", name, BAND_WIDTH[k])
            for k, name in enumerate(("band40", "band60", "band80"))
        ]
        self.cracks = self._layer("/cracks/tail", "crack", self.crack_px)
        self._chunks, self._frozen, self._crack_spec = [], np.zeros(0, np.int64), None
        self._tail = None
        self._lines_key = [None] * 3

    def _layer(
        self,
        name: str,
        color: str | tuple[int, int, int],
        px: float,
        seg: np.ndarray | None = None,
        z=0.0,
    ):
        """A new node of ``seg`` ((n, 2, 2), in; None: empty and hidden), ``px`` screen pixels
        wide at the fitted zoom, in ``color`` (a name in COLORS, or sRGB)."""
        sc = self.target.scene
        seg = np.zeros((0, 2, 2)) if seg is None else seg
        shown = len(seg) > 0
        v, f = quads(seg, px * self.world_px, z)
        return sc.add_mesh_simple(
            name,
            v,
            f,
            color=COLORS[color] if isinstance(color, str) else color,
            material="toon3",
            side="double",
            cast_shadow=False,
            receive_shadow=False,
            visible=shown,
        )

    def _set(self, handle, seg: np.ndarray, z: float, px: float) -> None:
        """Put ``seg`` ((n, 2, 2), in) in a layer node; an empty one hides it."""
        v, f = quads(seg, px * self.world_px, z)
        handle.vertices, handle.faces = v, f
        handle.visible = bool(len(seg))

    @staticmethod
    def segments(handle) -> int:
        """Segments a layer node draws (0 when hidden)."""
        return len(handle.faces) // 2 if handle.visible else 0

    @property
    def world_px(self) -> float:
        """Specimen units (in) per screen pixel: the fitted camera's, else a 900 pixel tall
        canvas showing the whole specimen."""
        if self._world_px is not None:
            return self._world_px
        W, H = self._size or (1.0, 1.0)
        return FIT_MARGIN * max(W, H) / 900.0

    # -- the frame and the camera --------------------------------------------------------------
    def _update_frame(self, frame: Frame) -> None:
        spec = frame.spec
        p = spec.packing
        key = (p.width, p.height, spec.notch, spec.supports)
        if key == self._frame_key:
            return
        self._frame_key = key
        new_size = (p.width, p.height)
        if new_size != self._size:  # (first: the widths below are pixels at the fitted zoom)
            self._size = new_size
            self.fit_camera()
        fs = frame_segments(spec)
        self.frame_nodes = [
            self._layer("/frame/outline", OUTLINE_RGB, OUTLINE_WIDTH, fs["outline"], Z_FRAME)
        ]
        for name in ("support", "load", "notch"):
            self.frame_nodes.append(
                self._layer(f"/frame/{name}", name, FRAME_WIDTH, fs[name], Z_FRAME)
            )
        self.sent["frame"] += 1

    def fit_camera(self) -> None:
        """Look straight down at the whole specimen, fitted to this browser's window (its
        aspect); for the server target: the camera of browsers that connect later."""
        if self._size is None:
            return
        W, H = self._size
        target = self.target
        if isinstance(target, viser.ViserServer):
            cam = target.initial_camera
            cam.position = (W / 2, H / 2, CAMERA_DISTANCE)
            cam.look_at = (W / 2, H / 2, 0.0)
            cam.up = (0.0, 1.0, 0.0)
            cam.fov = fit_fov(W, H, 1.0)
            cam.far = 2 * CAMERA_DISTANCE
            return
        cam = target.camera
        try:
            aspect = cam.aspect
        except AssertionError:  # the browser has not sent its camera yet: fit when it does
            return
        self._aspect = aspect
        # (the free part, from the page's report in CSS pixels: the canvas' own pixels are
        # those times the page's pixel ratio, 0.75 on a software renderer)
        top = self.layout.top if self.layout is not None else 1.0
        fov = fit_fov(W, H, aspect, top)
        half = CAMERA_DISTANCE * math.tan(fov / 2)  # the canvas' half height, in
        if cam.image_height > 0:
            self._world_px = 2 * half / cam.image_height  # (mesh line widths, from now on)
        y = H / 2 - (1.0 - top) * half  # the specimen's centre in the middle of the top part
        with target.atomic():
            cam.up_direction = (0.0, 1.0, 0.0)
            cam.position = (W / 2, y, CAMERA_DISTANCE)
            cam.look_at = (W / 2, y, 0.0)
            cam.fov = fov
            cam.far = 2 * CAMERA_DISTANCE

    def on_layout(self, layout: Layout) -> None:
        """The page reported its window: fit again when the free part changed."""
        old, self.layout = self.layout, layout
        if layout.moved_from(old):
            before = self.world_px
            self.fit_camera()
            if abs(self.world_px - before) > WIDTH_TOLERANCE * before:
                self._widths_changed()

    def on_camera(self) -> None:
        """The browser's camera changed: fit again when its window changed shape (or on the
        first camera message)."""
        try:
            aspect = self.target.camera.aspect
        except AssertionError:
            return
        if self._aspect is None or abs(aspect - self._aspect) > 1e-3 * self._aspect:
            before = self.world_px
            self.fit_camera()
            if abs(self.world_px - before) > WIDTH_TOLERANCE * before:
                self._widths_changed()

    def _widths_changed(self) -> None:
        """The fitted zoom changed: every layer of quads is sent again at its widths (with the
        next frame: the viewer asks for it)."""
        for h in [*self.bands, *self._chunks, *([self.cracks] if self.cracks else [])]:
            h.remove()
        self._make_layers()
        self._frame_key = self._now_key = self._sel_key = None
        self.widths_changed = True

    def _clickable(self, handle) -> None:
        """(Clicks are taken anywhere in the scene: see ``_clicked``.)"""

    def _clicked(self, e) -> None:
        from .inspect import ray_to_plane

        xy = ray_to_plane(e.ray_origin, e.ray_direction)
        if xy is not None and self._on_click is not None:
            self._on_click(*xy)

    @property
    def pick_tolerance(self) -> float:
        """How near (in) a click must come to an interface's band or chord to pick it."""
        return PICK_PX * self.world_px

    @property
    def crack_px(self) -> float:
        return CRACKS_ONLY_WIDTH if self.shown.get("cracks_only") else CRACK_WIDTH

    def set_layers(self, shown: dict[str, bool]) -> None:
        """Show or hide layers (LAYERS' keys, and "cracks_only"); sent with the next frame."""
        wide = self.crack_px
        self.shown.update({k: bool(v) for k, v in shown.items() if k in self.shown})
        if self.crack_px != wide:  # the cracks at their new width
            for h in [*self._chunks, *([self.cracks] if self.cracks else [])]:
                h.remove()
            self._chunks, self._frozen, self._crack_spec = [], np.zeros(0, np.int64), None
            self.cracks = self._layer("/cracks/tail", "crack", self.crack_px)
            self._tail = None

    def _apply_layers(self) -> None:
        """Each layer node visible when it has something to draw and its layer is shown."""
        only = self.shown["cracks_only"]
        want = {
            "cells": self.shown["cells"] and not only,
            "bands": self.shown["bands"] and not only,
            "cracks": self.shown["cracks"] or only,
            "now": self.shown["now"] and not only,
        }
        nodes = {
            "cells": [
                *([self.cells] if self.cells is not None else []),
                *self._moved_cells.values(),
            ],
            "bands": self.bands,
            "cracks": [*self._chunks, *([self.cracks] if self.cracks else [])],
            "now": [self.now],
        }
        for key, handles in nodes.items():
            for h in handles:
                has = key == "cells" or len(h.faces) >= 2
                if h.visible != (want[key] and has):
                    h.visible = want[key] and has
        self.drawn["layers"] = want

    # -- layers --------------------------------------------------------------------------------
    def _update_cells(self, frame: Frame) -> None:
        if self._deform is not None:
            return self._update_moved_cells(frame, self._deform)
        for h in self._moved_cells.values():  # (back to the undeformed cells)
            h.remove()
        self._moved_cells = {}
        classes = frame.classes
        key = (frame.cells, hash(tuple(classes)))  # (the cells object itself: ids get reused)
        old = self._cells_key
        if old is not None and old[0] is key[0] and old[1] == key[1]:
            return
        self._cells_key = key
        cells = frame.cells
        if len(cells.faces) > MESH_TRIANGLES:
            p = frame.spec.packing
            self.cells = self.target.scene.add_image(
                "/cells",
                shared_cell_image(cells, classes, frame.spec),
                p.width,
                p.height,
                format="png",
                position=(p.width / 2, p.height / 2, 0.0),
                cast_shadow=False,
                receive_shadow=False,
            )
            self._clickable(self.cells)
            self.drawn["classes"] = np.array(classes)
            self.sent["cells"] += 1
            return

        def glb() -> bytes:
            v = np.column_stack([cells.vertices, np.zeros(len(cells.vertices))])
            mesh = trimesh.Trimesh(
                vertices=v,
                faces=cells.faces,
                vertex_colors=cell_vertex_colors(cells, classes),
                process=False,
            )
            return unlit_glb(mesh)

        self.cells = self.target.scene.add_glb(
            "/cells",
            shared_cell_mesh(cells, classes, glb),
            cast_shadow=False,
            receive_shadow=False,
        )
        self._clickable(self.cells)
        self.drawn["classes"] = np.array(classes)
        self.sent["cells"] += 1

    def _update_moved_cells(self, frame: Frame, moved: Deformation) -> None:
        """The cells moved (every frame: the displacements change): one mesh per cell class
        (one color each), in place of the undeformed cells' mesh or picture."""
        if self.cells is not None:
            self.cells.remove()
            self.cells, self._cells_key = None, None
        meshes = moved.cell_meshes(frame.cells, frame.classes)
        for name in CLASSES:
            h = self._moved_cells.get(name)
            if name not in meshes:
                if h is not None:
                    h.remove()
                    del self._moved_cells[name]
                continue
            v2, f = meshes[name]
            v = np.column_stack([v2, np.zeros(len(v2))]).astype(np.float32)
            if h is None:
                self._moved_cells[name] = self.target.scene.add_mesh_simple(
                    f"/cells_moved/{name}",
                    v,
                    f.astype(np.uint32),
                    color=COLORS[name],
                    material="toon3",
                    side="double",
                    cast_shadow=False,
                    receive_shadow=False,
                )
            else:
                h.vertices, h.faces = v, f.astype(np.uint32)
        self.drawn["classes"] = np.array(frame.classes)
        self.sent["cells"] += 1

    def _update_cracks(self, frame: Frame) -> None:
        ids = frame.lines.cracked
        spec = frame.spec
        if self._deform is not None:  # every crack moves each frame: all in the tail node
            for h in self._chunks:
                h.remove()
            self._chunks, self._frozen, self._crack_spec = [], np.zeros(0, np.int64), None
            self._set(self.cracks, self._deform.cracks(ids), Z_CRACKS, self.crack_px)
            self._tail = None  # (not the undeformed tail: sent again when the scale is 0)
            self.sent["lines"] += 1
            self.drawn["cracks"] = np.asarray(ids)
            return
        if spec is not self._crack_spec or not np.isin(self._frozen, ids).all():
            for h in self._chunks:  # another specimen, or back in time: start over
                h.remove()
            self._chunks, self._frozen, self._crack_spec = [], np.zeros(0, np.int64), spec
        tail = np.setdiff1d(ids, self._frozen)
        while len(tail) >= CRACK_CHUNK:
            part, tail = tail[:CRACK_CHUNK], tail[CRACK_CHUNK:]
            self._chunks.append(
                self._layer(
                    f"/cracks/chunk{len(self._chunks)}",
                    "crack",
                    self.crack_px,
                    crack_segments(spec, part),
                    Z_CRACKS,
                )
            )
            self._frozen = np.union1d(self._frozen, part)
            self.sent["lines"] += 1
        # the tail node holds what was last sent to it: compare with that, never with a guess
        # (an empty tail after a reset must still clear the node)
        if self._tail is None or not np.array_equal(tail, self._tail):
            self._tail = tail
            seg = crack_segments(spec, tail) if len(tail) else np.zeros((0, 2, 2))
            self._set(self.cracks, seg, Z_CRACKS, self.crack_px)
            self.sent["lines"] += 1
        self.drawn["cracks"] = np.union1d(self._frozen, self._tail)

    def _update_lines(self, k: int, handle, ids: np.ndarray, seg: np.ndarray, z: float) -> None:
        key = np.asarray(seg, float).tobytes()  # (z is the layer's own)
        self.drawn[f"band{k}"] = np.asarray(ids)
        if key == self._lines_key[k]:
            return
        self._lines_key[k] = key
        self._set(handle, seg, z, BAND_WIDTH[k])
        self.sent["lines"] += 1

    def _update_now(self, frame: Frame) -> None:
        ids = frame.cracked_now
        key = (id(frame.spec), tuple(ids.tolist()))
        self.drawn["now"] = ids
        if key == self._now_key:
            return
        self._now_key = key if self._deform is None else None
        seg = chord_ends(frame.spec, ids) if len(ids) else np.zeros((0, 2, 2))
        if self._deform is not None:
            seg = self._deform.chords(ids)
        self._set(self.now, seg, Z_NOW, NOW_WIDTH)

    def _update_selection(self, frame: Frame, sel: Pick | None) -> None:
        key = (id(frame.spec), sel)
        if key == self._sel_key:
            return
        self._sel_key = key if self._deform is None else None
        spec = frame.spec
        if sel is None:
            self._set(self.selection, np.zeros((0, 2, 2)), Z_SEL, SEL_WIDTH)
            return
        moved = self._deform
        if sel.kind == "interface":
            ids = np.array([sel.id])
            seg = chord_ends(spec, ids) if moved is None else moved.chords(ids)
        else:
            poly = particle_cells(spec, np.array([sel.id]))[0]
            if len(poly) < 3:  # clipped away: a square around the centre
                c, r = spec.packing.x[sel.id], spec.packing.r[sel.id]
                poly = c + r * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
            if moved is not None:
                poly = moved.particles(poly, np.full(len(poly), sel.id))
            seg = np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)
        self._set(self.selection, seg, Z_SEL, SEL_WIDTH)


def quads(seg: np.ndarray, width: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A mesh of one quad per segment ((n, 2, 2), in): ``width`` wide, each end extended by half
    of it (a wavy crack's joints close), at height z: vertices (4n, 3) float32 and faces (2n, 3)
    uint32; for no segments, one degenerate triangle (a mesh node needs one)."""
    seg = np.asarray(seg, float).reshape(-1, 2, 2)
    n = len(seg)
    if n == 0:
        return np.zeros((3, 3), np.float32), np.array([[0, 1, 2]], np.uint32)
    a, b = seg[:, 0], seg[:, 1]
    d = b - a
    length = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.divide(d, length, out=np.tile([1.0, 0.0], (n, 1)), where=length > 0) * (width / 2)
    nrm = np.column_stack([-d[:, 1], d[:, 0]])
    a, b = a - d, b + d
    v = np.empty((n, 4, 3), np.float32)
    v[:, :, 2] = z
    v[:, 0, :2], v[:, 1, :2], v[:, 2, :2], v[:, 3, :2] = a - nrm, a + nrm, b + nrm, b - nrm
    i = 4 * np.arange(n, dtype=np.uint32)[:, None]
    f = np.concatenate([i + [0, 1, 2], i + [0, 2, 3]], axis=1).reshape(-1, 3)
    return v.reshape(-1, 3), f.astype(np.uint32)


def unlit_glb(mesh: trimesh.Trimesh) -> bytes:
    """GLB of ``mesh`` with an unlit (KHR_materials_unlit) material: vertex colors shown as given.

    trimesh writes vertex colors without a material, which viser lights (and darkens); the
    unlit extension, which three.js reads, keeps the legend's colors on screen.
    """
    glb = mesh.export(file_type="glb")
    if not isinstance(glb, bytes):
        raise TypeError("trimesh: a GLB export is bytes")
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    doc["materials"] = [
        {
            "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0},
            "doubleSided": True,
            "extensions": {"KHR_materials_unlit": {}},
        }
    ]
    for m in doc["meshes"]:
        for prim in m["primitives"]:
            prim["material"] = 0
    doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), "KHR_materials_unlit"})
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    rest = glb[20 + n :]
    total = 12 + 8 + len(js) + len(rest)
    return (
        struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js + rest
    )
