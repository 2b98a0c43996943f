"""Frame acknowledgement: the page says which frame it has drawn, so the server never sends a
browser more frames than it draws.

A software-rendered browser (SwiftShader) needs 0.1-0.3 s per canvas frame; frames sent faster
than that only queue up in the page, and a Pause or a slider change waits behind them (16.9 s on
fuller_large before this). So each viewer (``rigidint_app.viewer.Viewer``) keeps at most
IN_FLIGHT frames in flight: a newer frame waits, replacing any older waiting one, until the page
acknowledges one, or ACK_TIMEOUT_S passed. The frame a browser finally shows is always the
newest one: frames in between are skipped whole, never in part.

How the page acknowledges (viser has no such message): the status carries the frame's number
(``data-rigidint-frame``); a script (run once by a failing image's handler, as the page title
is set) watches it, waits for the next animation frame (viser applies a batch of messages and
renders it in one animation frame) and types the number into a text box of the panel, which it
hides. A browser without script, or a test's websocket client, never acknowledges: it gets every
frame, as before.
"""

from __future__ import annotations

import html

from .layers import LARGE_INTERFACES

ACK_LABEL = "frame shown"  # the hidden text box's label
ACK_TIMEOUT_S = 1.0  # a frame not acknowledged by then no longer holds the next one back
#: frames sent and not yet acknowledged, at most. One: the page applies every message it holds
#: at its next animation frame, so a second frame in flight arrived with the first and was
#: never shown (traced), and a Pause waited behind it (fuller_large, 21:59, load 7-8: Pause on
#: screen 0.67 / 0.46 s with one, 0.91 / 0.72 s with two; updates 1.6 / 1.8 against 1.6 / 2.2)
IN_FLIGHT = 1
#: paced (the page reports its canvas frame time with each acknowledgement): a further frame
#: goes out one page frame after the last, while fewer than this are unacknowledged, so that
#: about one frame arrives per canvas frame instead of one per acknowledgement's round trip
#: (3-5 canvas frames); whatever the page holds at an animation frame it applies at once, so
#: these never delay a Pause by more than the frame being drawn. fuller_large at 20 events/s
#: (measure large, load 2-4): 3.8-5.4 updates shown per second with 3, 5.7-5.8 with 5; 1.7-2.2
#: with one frame in flight and no pacing
PACED_AHEAD = 5
#: only a specimen with more interfaces than this gets flow control: a small specimen's frames
#: are small, viser draws only the newest of those a page holds, and the acknowledgement's round
#: trip cost the paper scene a third of its updates (7.7 -> 5.2 /s at load 2, docs/explorer.md)
FLOW_INTERFACES = LARGE_INTERFACES  # (the same "large" as the short cracks, layers.crack_points)


def flow_controlled(m: int) -> bool:
    """Whether a specimen of m interfaces gets flow control (its frames ask to be
    acknowledged and wait for it, or are paced)."""
    return m > FLOW_INTERFACES


FRAME_ATTR = "data-rigidint-frame"
#: marks a frame the server wants acknowledged (a large specimen's): the page acknowledges no
#: other, so a small specimen's page types nothing
ACK_ATTR = "data-rigidint-ack"
HOLD_MS = 150  # no acknowledgement this soon after the user touched the page (see _JS)
THROTTLE_MS = 50  # viser's page sends at most one GUI message per this, holding the rest
GAP_MS = THROTTLE_MS + 15  # between two acknowledgements, at least (see _JS)

_JS = """(() => {
if (window.__rigidintAck) return; window.__rigidintAck = true;
let last = null, box = null;
const find = () => {
  if (box && box.isConnected) return box;
  const lab = [...document.querySelectorAll('label')].find(l => l.textContent === '%(label)s');
  if (!lab) return null;
  let row = lab;
  while (row.parentElement && !row.querySelector('input, textarea')) row = row.parentElement;
  box = row.querySelector('input, textarea');
  while (row.parentElement && row.parentElement.querySelectorAll('input, textarea').length <= 1)
    row = row.parentElement;
  row.style.display = 'none';
  return box;
};
// viser sends a panel's messages through one throttle that keeps only the newest message of
// each 50 ms: an acknowledgement right after a click or a typed value would replace it. So an
// acknowledgement waits until HOLD_MS have passed since the user last touched the page, and
// it is always typed from a timer task, never from the animation-frame callback itself: on a
// busy page the animation frame can run before the throttle's own overdue timer, which still
// holds the user's message; timers run in the order they fall due, so the user's goes first.
let touched = -1e9;
for (const t of ['pointerdown', 'pointerup', 'click', 'keydown', 'keyup', 'input', 'change'])
  document.addEventListener(t, (e) => { if (e.target !== box) touched = performance.now(); }, true);
document.addEventListener('pointermove',
  (e) => { if (e.buttons) touched = performance.now(); }, true);
// The throttle sends a message at once only when its own timer (THROTTLE_MS after its last
// send) has run; else it holds the message until that timer runs, which on a page busy drawing
// is one canvas frame later, and its late send starts the next window just when the next
// acknowledgement comes: every acknowledgement went out a frame late. So an acknowledgement is
// typed GAP_MS after its frame's status came (and after the previous one): the throttle's
// timer, set no later than that, falls due first and runs first, and this one goes out at once.
// the page's canvas frame time: the median gap of the last animation frames while frames come
// (viser draws continuously then; this loop draws nothing and stops 0.6 s after the last one)
const gaps = []; let prev = null, until = 0, looping = false;
const tick = (t) => {
  if (prev !== null) { gaps.push(t - prev); if (gaps.length > 8) gaps.shift(); }
  prev = t;
  if (performance.now() < until) requestAnimationFrame(tick);
  else { looping = false; prev = null; }
};
const watch = () => {
  until = performance.now() + 600;
  if (!looping) { looping = true; requestAnimationFrame(tick); }
};
const frameMs = () => {
  if (gaps.length < 3) return 0;
  const s = [...gaps].sort((a, b) => a - b); return Math.round(s[s.length >> 1]);
};
let sent = -1e9;
const send = (id) => {
  const now = performance.now();
  const wait = Math.max(touched + %(hold)d, sent + %(gap)d) - now;
  if (wait > 0) { setTimeout(() => { if (id === last) send(id); }, wait); return; }
  const input = find(); if (!input) return;
  const set = Object.getOwnPropertyDescriptor(Object.getPrototypeOf(input), 'value').set;
  sent = now;
  set.call(input, id + ':' + frameMs()); input.dispatchEvent(new Event('input', {bubbles: true}));
};
new MutationObserver(() => {
  const s = document.querySelector('[%(attr)s]'); if (!s) return;
  const id = s.getAttribute('%(attr)s'); if (id === last) return; last = id;
  if (!s.hasAttribute('%(ack)s')) return;
  watch();
  setTimeout(() => { if (id === last) send(id); }, %(gap)d);
}).observe(document.body, {childList: true, subtree: true});
find();
})()"""


def ack_script_html() -> str:
    """An invisible element whose error handler installs the page's acknowledging script."""
    js = _JS % {
        "label": ACK_LABEL,
        "attr": FRAME_ATTR,
        "ack": ACK_ATTR,
        "hold": HOLD_MS,
        "gap": GAP_MS,
    }
    return (
        '<img src="data:image/gif;base64,invalid" style="display:none" '
        f'onerror="{html.escape(js, quote=True)}">'
    )


def with_frame(status: str, frame_id: int, ack: bool = True) -> str:
    """The status HTML, marked with the number of the frame that carries it (and, ``ack``,
    asking the page to acknowledge it)."""
    asks = f" {ACK_ATTR}" if ack else ""
    return f'<div {FRAME_ATTR}="{frame_id}"{asks}>{status}</div>'


def parse_ack(value: object) -> tuple[int, float] | None:
    """(frame number, the page's canvas frame time in s, 0 if not known) of an
    acknowledgement ``"k"`` or ``"k:ms"``, or None for anything else."""
    k_text, _, ms_text = str(value).partition(":")
    try:
        k = int(k_text)
        ms = float(ms_text) if ms_text else 0.0
    except ValueError:
        return None
    if k < 0 or not (0.0 <= ms <= 1e4):  # (NaN fails too)
        return None
    return k, ms / 1000.0
