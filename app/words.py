"""The explorer's text in plain words: the status sentence and "What am I seeing?"."""

from __future__ import annotations

import html
from typing import Any

from .units import Units

STOP_WORDS = {
    "w_max": "the displacement reached the scene's limit",
    "max_events": "the scene's number of events is reached",
    "separated": "the specimen came apart: no load path is left",
    "no_tension": "no interface is in tension any more",
    "stop_load_ratio": "the load fell below the scene's fraction of the peak",
}


def stop_words(reason: str) -> str:
    if reason.startswith("error"):
        return f"the solver stopped ({reason})"
    return STOP_WORDS.get(reason, reason or "the run ended")


def status_html(info: dict[str, Any], u: Units, error: str = "") -> str:
    """The status as sentences a student reads: where the run is, load and displacement in the
    plots' units, what cracked. HTML, not markdown: the page re-renders it every frame, and
    markdown is parsed again each time."""
    if not info:
        text = "Building the specimen ..."
        return _p(text + (f"<br><b>Could not build it:</b> {html.escape(error)}" if error else ""))
    n, k = info["events"], info["shown"]
    if info.get("running"):
        where = "running"
    elif info["finished"] and k == n:
        where = f"finished: {stop_words(info['stop_reason'])}; Run replays it"
    else:
        where = "paused"
    lines = [
        f"{info['particles']} particles, {info['interfaces']} interfaces.",
        f"<b>Event {k} of {n}</b> ({where}).",
    ]
    if k == 0:
        lines.append(
            f"Nothing has cracked yet; the first crack comes at load P = {u.F(info['P'])}, "
            f"displacement w = {u.W(info['w'])}."
            if n
            else "Nothing has cracked yet. Press Run or Step."
        )
    else:
        now = info.get("cracked_now", 0)
        lines.append(
            f"At w = {u.W(info['w'])} the load is P = {u.F(info['P'])}: "
            f"{now} interface{'s' if now != 1 else ''} cracked at this event, "
            f"{info['cracked']} in all"
            + (f"; {info['left']} particles have broken away." if info["left"] else ".")
        )
    P_peak, w_peak = info["peak"]
    if n:
        lines.append(f"Highest load so far: {u.F(P_peak)} at w = {u.W(w_peak)}.")
    if error:
        lines.append(f"<b>Problem:</b> {html.escape(error)}")
    return _p("<br>".join(lines))


def _p(body: str) -> str:
    return f'<p style="font-size:14px;margin:0 0 0 8px;line-height:1.45">{body}</p>'


_EXPLAIN = """\
**Particles** are the aggregate grains, taken as rigid discs. Each is drawn as its *cell*: the
part of the disc's influence circle (radius beta * r) that is its own. Tan: a particle that
carries load; darker tan: one held by a support or moved by the load; light grey: one that
broke away or was taken out before the test (it carries nothing).

**Interfaces** join neighbouring particles: a thin layer of mortar with a normal and a shear
spring. Its strength is R_v = A * t * f_t (chord length A, thickness t, tensile strength f_t).

**Force bands**: each line from centre to centre is an interface in tension, coloured by how
close it is to cracking, Q_n / R_v (normal force over strength): blue 40-60 %, orange 60-80 %,
red 80 % and more. A red line is about to crack.

**Wavy lines** are cracked interfaces: their normal spring is cut for good (no tension, and
no closing again), but with the paper's elastic shear their shear spring stays, so they still
carry shear; that shear
is what carries the load of the long tail after the peak. The notch (purple) is cut before the
test: no interface crosses it.

**P-w**: the load P needed to hold the top edge displaced by w. At each event the interface
closest to its strength cracks (ties crack together): P drops at the same w (a tooth of the
saw). After the peak the specimen softens.

**W_f** is the energy the cracks used (the sum of R_v^2 / (2 k_n) over the cracked interfaces);
"released" is the energy the specimen gave up at the drops (the triangles between successive
secant lines). They are not equal; both grow as the crack runs.

**Click** a particle or an interface to see its numbers; the interfaces that crack at the shown
event are drawn thick and yellow.

**Displacement scale** (Display): SCALE_WORDS"""


def scale_words(scale: float) -> str:
    """What the displacement scale does, at ``scale``."""
    if scale <= 0:
        return (
            "now 0: the specimen is drawn undeformed, as in the paper's figures. Above 0 the "
            "particles are drawn moved by that many times their displacement, and turned by "
            "that many times their rotation about their centres."
        )
    return (
        f"now x{scale:g}: each particle is drawn moved by {scale:g} times its displacement and "
        f"turned by {scale:g} times its rotation about its centre, so the cracks' opening shows "
        "(magnified; the specimen's outline, supports and notch stay where they were). "
        "Only the picture changes: the run and the numbers are the same. 0 draws it undeformed."
    )


def explain(scale: float = 0.0) -> str:
    """ "What am I seeing?" at the displacement scale ``scale``."""
    return _EXPLAIN.replace("SCALE_WORDS", scale_words(scale))


EXPLAIN = explain(0.0)


def scene_words(scene, spec, u: Units) -> str:
    """The scene's description written from its current parameters and specimen."""
    p = spec.packing
    grad = scene.get("particles.gradation")
    sizes = (
        f"Fuller grading q = {scene.get('particles.q'):g}, d {u.L(scene.get('particles.d_min'), 3)}"
        f" to {u.L(scene.get('particles.d_max'), 3)}"
        if grad == "fuller"
        else "the paper's grading"
    )
    notch = scene.get("notch.depth")
    soft = scene.get("interfaces.softening")
    shear = scene.get("interfaces.shear")
    law = "brittle cracking" if soft == "brittle" else f"{soft} tension softening"
    law += ", elastic shear" if shear == "elastic" else ", Mohr-Coulomb shear failure"
    return (
        f"{spec.n_kept} particles ({sizes}, seed {scene.get('particles.seed')}) in a "
        f"{u.L(p.width, 3)} x {u.L(p.height, 3)} specimen, "
        + (f"{u.L(notch, 3)} edge notch" if notch > 0 else "no notch")
        + f", beta = {scene.get('interfaces.beta'):g}; {law}."
    )
