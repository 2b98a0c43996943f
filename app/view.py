"""The top-down 2D view in viser: one node per layer, only changed layers are sent.

Layers (z from the bottom up): particle cells (one trimesh with vertex colors: carrying,
supported/loaded, left), the three force bands, the wavy cracks, the specimen frame (outline,
support and loaded regions, notch).

The browser rebuilds a line node's whole geometry on every update. Cracks only accumulate while
a run goes on, so they are kept in chunks: full chunks stay as they are, only the newest (small)
chunk is sent each frame.
"""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import trimesh
import viser

from .layers import (
    BAND_WIDTH,
    COLORS,
    cell_vertex_colors,
    crack_segments,
    frame_segments,
    lift,
)
from .simulation import Frame

Z_BANDS, Z_CRACKS, Z_FRAME = 0.02, 0.03, 0.04
CRACK_CHUNK = 24  # cracks per frozen chunk node
_EMPTY = np.zeros((1, 2, 3), np.float32)  # a degenerate stand-in for an empty layer


def _rgb(name: str) -> np.ndarray:
    # measured with viser 1.1.1 + Chromium: line colors reach the screen as given (sRGB), unlike
    # the vertex colors of a GLB, which glTF defines as linear (see layers.cell_vertex_colors)
    return np.array(COLORS[name], np.uint8)


class View:
    """Scene nodes of the explorer; ``update(frame)`` is called by the solver worker."""

    def __init__(self, server: viser.ViserServer):
        self.server = server
        sc = server.scene
        sc.set_up_direction("+y")
        sc.world_axes.visible = False
        sc.configure_environment_map(hdri=None)
        sc.configure_default_lights(enabled=True, cast_shadow=False)
        self._cells_key: tuple | None = None
        self._frame_key: tuple | None = None
        self._lines_key: list[bytes | None] = [None] * 3  # per force band
        self.cells: viser.GlbHandle | None = None
        self.bands = [
            sc.add_line_segments(
                f"/bands/{k}",
                _EMPTY,
                _rgb(name),
                thickness=BAND_WIDTH[k],
                thickness_units="screen",
                visible=False,
            )
            for k, name in enumerate(("band40", "band60", "band80"))
        ]
        self.cracks = sc.add_line_segments(
            "/cracks/tail",
            _EMPTY,
            _rgb("crack"),
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )
        self._chunks: list = []  # frozen crack chunk nodes
        self._frozen = np.zeros(0, np.int64)  # interface ids drawn by the frozen chunks
        self._tail = np.zeros(0, np.int64)
        self._crack_spec: object | None = None
        self.sent = {"cells": 0, "lines": 0, "frame": 0}  # layer updates sent (for tests)

    def update(self, frame: Frame) -> None:
        with self.server.atomic():
            self._update_frame(frame)
            self._update_cells(frame)
            for k, seg in enumerate(frame.lines.bands):
                self._update_lines(k, self.bands[k], seg, Z_BANDS)
            self._update_cracks(frame)

    def _update_frame(self, frame: Frame) -> None:
        spec = frame.spec
        p = spec.packing
        key = (p.width, p.height, spec.notch, spec.supports)
        if key == self._frame_key:
            return
        self._frame_key = key
        sc = self.server.scene
        fs = frame_segments(spec)
        sc.add_line_segments(
            "/frame/outline",
            lift(fs["outline"], Z_FRAME),
            np.array((150, 150, 150), np.uint8),
            thickness=1.0,
            thickness_units="screen",
        )
        for name in ("support", "load", "notch"):
            seg = fs[name]
            sc.add_line_segments(
                f"/frame/{name}",
                lift(seg, Z_FRAME) if len(seg) else _EMPTY,
                _rgb(name),
                thickness=5.0,
                thickness_units="screen",
                visible=bool(len(seg)),
            )
        self.sent["frame"] += 1
        self.fit_camera(p.width, p.height)

    def fit_camera(self, W: float, H: float) -> None:
        """Look straight down at the specimen from far away (no orthographic camera in viser).

        Sets the camera of new browsers and of "Reset view"; a connected browser keeps its own
        zoom and pan.
        """
        cam = self.server.initial_camera
        dist = 200.0
        half = 0.56 * max(W, H)
        cam.position = (W / 2, H / 2, dist)
        cam.look_at = (W / 2, H / 2, 0.0)
        cam.up = (0.0, 1.0, 0.0)
        cam.fov = 2 * math.atan(half / dist)
        cam.far = 2 * dist

    def _update_cells(self, frame: Frame) -> None:
        classes = frame.classes
        key = (frame.cells, hash(tuple(classes)))  # (the cells object itself: ids get reused)
        old = self._cells_key
        if old is not None and old[0] is key[0] and old[1] == key[1]:
            return
        self._cells_key = key
        cells = frame.cells
        v = np.column_stack([cells.vertices, np.zeros(len(cells.vertices))])
        mesh = trimesh.Trimesh(
            vertices=v,
            faces=cells.faces,
            vertex_colors=cell_vertex_colors(cells, classes),
            process=False,
        )
        self.cells = self.server.scene.add_glb(
            "/cells", unlit_glb(mesh), cast_shadow=False, receive_shadow=False
        )
        self.sent["cells"] += 1

    def _update_cracks(self, frame: Frame) -> None:
        ids = frame.lines.cracked
        spec = frame.spec
        if spec is not self._crack_spec or not np.isin(self._frozen, ids).all():
            for h in self._chunks:  # another specimen, or back in time: start over
                h.remove()
            self._chunks, self._frozen, self._crack_spec = [], np.zeros(0, np.int64), spec
            self._tail = np.zeros(0, np.int64)
        tail = np.setdiff1d(ids, self._frozen)
        while len(tail) >= CRACK_CHUNK:
            part, tail = tail[:CRACK_CHUNK], tail[CRACK_CHUNK:]
            self._chunks.append(
                self.server.scene.add_line_segments(
                    f"/cracks/chunk{len(self._chunks)}",
                    lift(crack_segments(spec, part), Z_CRACKS),
                    _rgb("crack"),
                    thickness=2.0,
                    thickness_units="screen",
                )
            )
            self._frozen = np.union1d(self._frozen, part)
            self.sent["lines"] += 1
        if not np.array_equal(tail, self._tail):
            self._tail = tail
            self.cracks.points = lift(crack_segments(spec, tail), Z_CRACKS) if len(tail) else _EMPTY
            self.cracks.visible = bool(len(tail))
            self.sent["lines"] += 1

    def _update_lines(self, k: int, handle, seg: np.ndarray, z: float) -> None:
        pts = lift(seg, z) if len(seg) else _EMPTY
        key = pts.tobytes() if len(seg) else b""
        if key == self._lines_key[k]:
            return
        self._lines_key[k] = key
        handle.points = pts
        handle.visible = bool(len(seg))
        self.sent["lines"] += 1


def unlit_glb(mesh: trimesh.Trimesh) -> bytes:
    """GLB of ``mesh`` with an unlit (KHR_materials_unlit) material: vertex colors shown as given.

    trimesh writes vertex colors without a material, which viser lights (and darkens); the
    unlit extension, which three.js reads, keeps the legend's colors on screen.
    """
    glb = mesh.export(file_type="glb")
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
