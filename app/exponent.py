"""Number boxes that read ``1e9`` as a number.

viser's number boxes (Mantine's NumberInput) drop the letter e as it is typed: ``1e9`` became
19, ``1e309`` 1309, and the server ran those values, in range and silently wrong. A script in
the page (run once by a failing image's handler, as the page title is set) writes a number typed
with an exponent out in plain digits before the box sees it, so the server gets the number meant
and clamps it to the control's range like any other (``1e9`` in a box that goes to 2000 shows
2000):

- text that arrives whole (pasted, filled by a script): a capture-phase ``input`` listener
  rewrites ``1e9`` as ``1000000000`` before the box's own handler runs;
- typed key by key: after ``e`` the box shows the number so far, mantissa times ten to the
  exponent typed after the ``e`` (``1``, ``e``, ``9`` shows 1000000000); Backspace takes back an
  exponent digit, any other key ends the exponent. The mantissa is what the user typed, not what
  the box shows (a box that goes to 0.5 shows 0.5 once 1 is typed; 1e-1 still means 0.1).

A number beyond a double (``1e309``) is written as the largest double, so it is clamped to the
control's maximum; below the smallest (``1e-400``) it is 0.
"""

from __future__ import annotations

import html

BOX_CLASS = "mantine-NumberInput-input"

_JS = """(() => {
if (window.__rigidintExponent) return; window.__rigidintExponent = true;
const isBox = (el) => el instanceof HTMLInputElement && el.classList.contains('%(box)s');
const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
const plain = (x) => {
  if (!Number.isFinite(x)) x = Math.sign(x) * Number.MAX_VALUE;
  return x.toLocaleString('en-US', {useGrouping: false, maximumFractionDigits: 20});
};
const WHOLE = /^[-+]?(\\d+\\.?\\d*|\\.\\d+)[eE][-+]?\\d+$/;
// what the user's last input left in the box, before the box (or the server's echo) clamps it:
// typing 1 in a box that goes to 0.5 shows 0.5, but 1e-1 means 0.1
const raw = new WeakMap();
document.addEventListener('input', (ev) => {
  const el = ev.target; if (!isBox(el)) return;
  const t = el.value.trim(); if (WHOLE.test(t)) setter.call(el, plain(Number(t)));
  raw.set(el, el.value);
}, true);
const typing = new WeakMap();  // box -> {m: mantissa, e: exponent typed so far}
const show = (el, s) => {
  const e = s.e === '' || s.e === '-' || s.e === '+' ? '0' : s.e;
  setter.call(el, plain(Number(s.m + 'e' + e)));
  el.dispatchEvent(new Event('input', {bubbles: true}));
};
document.addEventListener('keydown', (ev) => {
  const el = ev.target; if (!isBox(el)) return;
  const s = typing.get(el);
  if (ev.key === 'e' || ev.key === 'E') {
    const m = (raw.has(el) ? raw.get(el) : el.value).trim();
    if (!s && m !== '' && Number.isFinite(Number(m))) typing.set(el, {m: m, e: ''});
    ev.preventDefault(); return;
  }
  if (!s) return;
  if (/^[0-9]$/.test(ev.key) || ((ev.key === '-' || ev.key === '+') && s.e === '')) s.e += ev.key;
  else if (ev.key === 'Backspace' && s.e !== '') s.e = s.e.slice(0, -1);
  else { typing.delete(el); if (ev.key === 'Backspace') ev.preventDefault(); return; }
  ev.preventDefault(); show(el, s);
}, true);
document.addEventListener('focusout',
  (ev) => { typing.delete(ev.target); raw.delete(ev.target); }, true);
})()"""


def exponent_script_html() -> str:
    """An invisible element whose error handler installs the script."""
    js = _JS % {"box": BOX_CLASS}
    return (
        '<img src="data:image/gif;base64,invalid" style="display:none" '
        f'onerror="{html.escape(js, quote=True)}">'
    )
