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


EXPLAIN = """\
**Particles** are the aggregate grains, taken as rigid discs. Each is drawn as its *cell*: the
part of the disc's influence circle (radius beta * r) that is its own. Tan: a particle that
carries load; darker tan: one held by a support or moved by the load; light grey: one that
broke away (or carries nothing).

**Interfaces** join neighbouring particles: a thin layer of mortar with a normal and a shear
spring. Its strength is R_v = A * t * f_t (chord length A, thickness t, tensile strength f_t).

**Force bands**: each line from centre to centre is an interface in tension, coloured by how
close it is to cracking, Q_n / R_v (normal force over strength): blue 40-60 %, orange 60-80 %,
red 80 % and more. A red line is about to crack.

**Wavy lines** are cracked interfaces: they carry nothing any more. The notch (purple) is cut
before the test.

**P-w**: the load P needed to hold the top edge displaced by w. Each event is one crack: P drops
at the same w (a tooth of the saw). After the peak the specimen softens.

**W_f** is the energy the cracks used (the sum of R_v^2 / (2 k_n) over the cracked interfaces);
"released" is the work the load gave back at the drops. Both grow as the crack runs.

**Click** a particle or an interface to see its numbers; the interfaces that crack at the shown
event are drawn thick and yellow."""
