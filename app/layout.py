"""What the page tells the server about its window: the canvas in CSS pixels, the part of it that
viser's panel leaves free, and two words of its address.

The server sees only the canvas' drawing-buffer size, which is the CSS size times the page's
pixel ratio (0.75 on a software renderer, see rigidint_app.page): a rule on those pixels cannot
tell a narrow window from a software-rendered one. So a script in the page (run once by a
failing image's handler, as the page title is set) reports, every time it changes:

- the canvas' CSS width and height, and the height of its top part that nothing covers (viser
  puts its panel over the lower part of a narrow window, as a bottom sheet);
- ``present``: the address asks for the presenter layout (``?present=1``);
- ``presenter``: the presenter token given in the address (``?presenter=...``), checked at the
  server (rigidint_app.explorer's shared session).

It types ``w h free present presenter`` into a text box of the panel, which it hides (and the
frame acknowledgement's box too, rigidint_app.ack). A page without script reports nothing: the
specimen is then fitted to the whole canvas.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

from .ack import ACK_LABEL

LAYOUT_LABEL = "page layout"  # the hidden text box's label
POLL_MS = 250  # the page looks at its layout this often

_JS = """(() => {
if (window.__rigidintLayout) return; window.__rigidintLayout = true;
const labels = ['%(label)s', '%(ack)s'];
const query = new URLSearchParams(location.search);
const present = query.get('present') === '1' ? 1 : 0;
const presenter = (query.get('presenter') || '-').replace(/\\s/g, '').slice(0, 120) || '-';
const rowOf = (lab) => {
  let row = lab;
  while (row.parentElement && !row.querySelector('input, textarea')) row = row.parentElement;
  const box = row.querySelector('input, textarea');
  while (row.parentElement && row.parentElement.querySelectorAll('input, textarea').length <= 1)
    row = row.parentElement;
  return [row, box];
};
let box = null, last = '';
const canvasOf = () => {
  const cs = [...document.querySelectorAll('canvas')];
  return cs.sort((a, b) => b.width * b.height - a.width * a.height)[0];
};
const covered = (c, x, y) => {
  const e = document.elementFromPoint(x, y);
  if (!e || e === c || e.contains(c) || c.parentElement.contains(e)) return false;
  return !e.closest('.mantine-Notifications-root');
};
const free = (c, r) => {
  // the top part of the canvas whose middle column nothing covers (the bottom sheet's top):
  // a bisection (viser's sheet covers a contiguous lower part)
  const x = r.left + r.width / 2;
  if (!covered(c, x, r.bottom - 2)) return r.height;
  let lo = r.top + 1, hi = r.bottom - 2;
  while (hi - lo > 2) { const m = (lo + hi) / 2; if (covered(c, x, m)) hi = m; else lo = m; }
  return lo - r.top;
};
let lastSize = '', lastT = 0;
const tick = () => {
  for (const lab of document.querySelectorAll('label')) {
    if (!labels.includes(lab.textContent)) continue;
    const [row, b] = rowOf(lab);
    if (row.style.display !== 'none') row.style.display = 'none';
    if (lab.textContent === labels[0]) box = b;
  }
  const c = canvasOf();
  if (!box || !box.isConnected || !c) return;
  const r = c.getBoundingClientRect();
  if (r.width < 10 || r.height < 10) return;
  // measured again when the window changed, else once a second (the sheet may be dragged)
  const size = [r.width, r.height, innerWidth, innerHeight].join(' ');
  const now = performance.now();
  if (size === lastSize && now - lastT < 1000 && last) return;
  lastSize = size; lastT = now;
  const text = [Math.round(r.width), Math.round(r.height), Math.round(free(c, r)),
                present, presenter].join(' ');
  if (text === last) return;
  last = text;
  const set = Object.getOwnPropertyDescriptor(Object.getPrototypeOf(box), 'value').set;
  set.call(box, text); box.dispatchEvent(new Event('input', {bubbles: true}));
};
setInterval(tick, %(poll)d);
})()"""


def layout_script_html() -> str:
    """An invisible element whose error handler installs the page's layout report."""
    js = _JS % {"label": LAYOUT_LABEL, "ack": ACK_LABEL, "poll": POLL_MS}
    return (
        '<img src="data:image/gif;base64,invalid" style="display:none" '
        f'onerror="{html.escape(js, quote=True)}">'
    )


@dataclass(frozen=True)
class Layout:
    """One page's report: the canvas (CSS px), its uncovered top part, what the address asks."""

    width: float
    height: float
    free: float  # CSS px from the canvas' top that nothing covers
    present: bool = False
    presenter: str = ""  # the presenter token the address gives ("" none)

    @property
    def top(self) -> float:
        """The uncovered fraction of the canvas' height (at least a fifth)."""
        return min(1.0, max(0.2, self.free / self.height))

    def moved_from(self, old: Layout | None) -> bool:
        """Whether the camera must be fitted again: a first report, a new window size, or a new
        uncovered part."""
        return (
            old is None
            or abs(old.top - self.top) > 1e-3
            or (old.width, old.height) != (self.width, self.height)
        )


def parse_layout(value: object) -> Layout | None:
    """The report ``"w h free present presenter"``, or None for anything else."""
    parts = str(value).split(" ")
    if len(parts) != 5:
        return None
    try:
        w, h, f = (float(p) for p in parts[:3])
    except ValueError:
        return None
    if not (10 <= w <= 1e5 and 10 <= h <= 1e5 and 0 <= f <= h) or parts[3] not in ("0", "1"):
        return None
    return Layout(w, h, f, parts[3] == "1", "" if parts[4] == "-" else parts[4])
