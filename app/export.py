"""Downloads from the panel: the curve (CSV) and the picture (SVG from the geometry, or PNG)."""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np

from rigidint.io.outputs import write_events

from .layers import BAND_WIDTH, COLORS, frame_segments
from .simulation import Frame


def curve_csv(frame: Frame) -> bytes:
    """The events so far, in the same columns as ``rigidint run``'s events.csv."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "events.csv"
        write_events(path, frame.history)
        return path.read_bytes()


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def picture_svg(frame: Frame, px_per_in: float = 40.0) -> str:
    """The shown event as an SVG drawing (y up, like the view)."""
    spec = frame.spec
    W, H = spec.packing.width, spec.packing.height
    pad = 0.3
    out = io.StringIO()
    wpx, hpx = (W + 2 * pad) * px_per_in, (H + 2 * pad) * px_per_in
    out.write(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{wpx:.0f}" height="{hpx:.0f}" '
        f'viewBox="{-pad:.3f} {-pad:.3f} {W + 2 * pad:.3f} {H + 2 * pad:.3f}">\n'
        f'<rect x="{-pad:.3f}" y="{-pad:.3f}" width="{W + 2 * pad:.3f}" '
        f'height="{H + 2 * pad:.3f}" fill="white"/>\n'
        f'<g transform="translate(0 {H:.6g}) scale(1 -1)">\n'
    )
    px = 1.0 / px_per_in  # one screen pixel, in
    for p, poly in enumerate(frame.cells.polygons):
        if len(poly) < 3:
            continue
        pts = " ".join(f"{x:.4f},{y:.4f}" for x, y in poly)
        fill = _hex(COLORS[frame.classes[p]])
        out.write(f'<polygon points="{pts}" fill="{fill}" stroke="#ffffff" stroke-width="{px}"/>\n')

    def segs(seg: np.ndarray, color: tuple[int, int, int], width: float, name: str) -> None:
        out.write(f'<g id="{name}" stroke="{_hex(color)}" stroke-width="{width * px:.4f}" ')
        out.write('stroke-linecap="round">\n')
        for (x0, y0), (x1, y1) in np.asarray(seg).reshape(-1, 2, 2):
            out.write(f'<line x1="{x0:.4f}" y1="{y0:.4f}" x2="{x1:.4f}" y2="{y1:.4f}"/>\n')
        out.write("</g>\n")

    for k, (b, width) in enumerate(zip(frame.lines.bands, BAND_WIDTH, strict=True)):
        segs(b, COLORS[("band40", "band60", "band80")[k]], width, f"band{k}")
    segs(frame.lines.cracks, COLORS["crack"], 2.0, "cracks")
    fs = frame_segments(spec)
    segs(fs["outline"], (150, 150, 150), 1.0, "outline")
    segs(fs["support"], COLORS["support"], 5.0, "support")
    segs(fs["load"], COLORS["load"], 5.0, "load")
    segs(fs["notch"], COLORS["notch"], 5.0, "notch")
    out.write("</g>\n</svg>\n")
    return out.getvalue()


def png_bytes(image: np.ndarray) -> bytes:
    """(H, W, 3|4) uint8 -> PNG file contents."""
    import imageio.v3 as iio  # a dependency of viser

    return iio.imwrite("<bytes>", np.ascontiguousarray(image), extension=".png")
