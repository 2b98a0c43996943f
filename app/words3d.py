"""The 3D explorer's words: what the picture shows (the panel's "What am I seeing?") and its
legend, checked against docs/model.md as the 2D ones are."""

from __future__ import annotations

from .layers import BAND_LABELS, COLORS

EXPLAIN3D = """\
**Spheres** are the aggregate grains, taken as rigid spheres (drawn at 0.8 of their radius, so
that the facets between them show). Tan: a sphere that carries load; darker tan: one held by a
support or moved by the load; light grey: one that broke away. With the power geometry each
particle is drawn as its *power cell* instead, shrunk a little so the gaps outline the cells.

**Facets** join neighbouring spheres: a thin layer of mortar with a normal spring and two
shear springs. A facet is the circle where the two influence spheres (radius beta * r) meet
("chords") or the power cells' common polygon ("power"); its strength is R_v = A * f_t.

**Force levels**: a coloured facet is in tension, coloured by how close it is to cracking,
Q_n / R_v: blue 40-60 %, orange 60-80 %, red 80 % and more.

**Dark facets** are cracked: their normal spring is cut for good, but with the paper's elastic
shear their shear springs stay, so they still carry shear. They stay drawn; "Cracks only" shows
them alone. The yellow ones crack at the shown event.

**Section**: cuts away the front part of the prism (the side the camera starts on), hiding
the spheres and facets in front of the plane, to look inside.

**Drag** to orbit, right-drag to pan, scroll to zoom; "Reset view" fits the prism again.
**Click** a sphere or a facet to see its numbers (a facet's normal force Q_n and its shear in
the facet's plane)."""


def _hex(name: str) -> str:
    return "#{:02x}{:02x}{:02x}".format(*COLORS[name])


def legend3d_html() -> str:
    swatch = (
        '<span style="display:inline-block;width:14px;height:14px;background:{};'
        'border:1px solid #999;vertical-align:middle"></span> {}'
    )
    rows = [
        swatch.format(_hex(name), f"facet, Q<sub>n</sub>/R<sub>v</sub> {label}")
        for name, label in zip(("band40", "band60", "band80"), BAND_LABELS, strict=True)
    ]
    rows += [
        swatch.format(_hex("crack"), "cracked facet"),
        swatch.format(_hex("now"), "cracks at the shown event"),
        swatch.format(_hex("particle"), "sphere"),
        swatch.format(_hex("edge_particle"), "supported / loaded sphere"),
        swatch.format(_hex("left"), "sphere that broke away"),
        swatch.format(_hex("support"), "supported face (bottom, held)"),
        swatch.format(_hex("load"), "loaded face (top, moved by w)"),
        swatch.format(_hex("notch"), "notch plane"),
    ]
    return '<div style="font-size:14px;line-height:1.6">' + "<br>".join(rows) + "</div>"
