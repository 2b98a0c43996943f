"""The five instants of loading of the paper's Figs. 3a and 4-8, picked from a run's events.

The paper marks them by eye; here each has a rule over the event list (P_max = the highest
``P_peak``, k1 its first event):

1. **peak**: event k1, the state just before its cracks (the top of the highest tooth).
2. **plateau**: the last event k >= k1 with ``P_peak >= 0.9 P_max`` ("the load is still about the
   same, but numerous cracks have formed"), before its cracks.
3. **decline**: the first event after instant 2 with ``P_peak <= 0.6 P_max`` ("the load is reduced
   by about 40 %"), before its cracks.
4. **tail**: the first event after instant 3 with ``P_peak <= 0.2 P_max`` ("about 1/5 of the
   maximum load"), before its cracks.
5. **final**: the last event of the run (the paper: w about 6x the displacement at peak), the state
   after its cracks.

When a run never reaches the target of instant 3 or 4 (a short run, or a load that stays above
it), the instant is the event after the previous instant, other than the last one, with the lowest
``P_peak``, and ``reached`` is False; when there is no such event it repeats the previous instant.
Instants 1-4 are tooth tops (w_k, P_peak_k) of the sawtooth; instant 5 is (w_k, P_after_k).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..solve.events import Event

PLATEAU = 0.9  # instant 2: P_peak >= PLATEAU * P_max
DECLINE = 0.6  # instant 3: P_peak <= DECLINE * P_max
TAIL = 0.2  # instant 4: P_peak <= TAIL * P_max

NAMES = ("peak", "plateau", "decline", "tail", "final")


@dataclass(frozen=True)
class Instant:
    """One marked point of the load-displacement diagram."""

    number: int  # 1..5
    name: str  # one of NAMES
    event: int  # event index (1-based)
    before: bool  # the state before the event's cracks (True) or after them
    w: float  # in
    P: float  # lbf: P_peak of the event if ``before``, else P_after
    reached: bool  # False: the rule's target load was never reached; the nearest event instead


def pick_instants(history: Sequence[Event]) -> list[Instant]:
    """The five instants of a run (see the module docstring); [] for a run without events."""
    if not history:
        return []
    P_max = max(ev.P_peak for ev in history)
    k1 = next(ev.index for ev in history if ev.P_peak == P_max)
    last = history[-1].index
    after = [ev for ev in history if ev.index >= k1]
    k2 = max(ev.index for ev in after if ev.P_peak >= PLATEAU * P_max)
    k3, r3 = _first_below(history, k2, DECLINE * P_max, last)
    k4, r4 = _first_below(history, k3, TAIL * P_max, last)
    out = []
    for num, (k, before, reached) in enumerate(
        [(k1, True, True), (k2, True, True), (k3, True, r3), (k4, True, r4), (last, False, True)],
        start=1,
    ):
        ev = history[k - 1]
        out.append(
            Instant(
                number=num,
                name=NAMES[num - 1],
                event=k,
                before=before,
                w=ev.w,
                P=ev.P_peak if before else ev.P_after,
                reached=reached,
            )
        )
    return out


def _first_below(history: Sequence[Event], prev: int, target: float, last: int) -> tuple[int, bool]:
    later = [ev for ev in history if prev < ev.index]
    for ev in later:
        if ev.P_peak <= target:
            return ev.index, True
    inner = [ev for ev in later if ev.index < last]
    if not inner:
        return prev, False
    return min(inner, key=lambda ev: ev.P_peak).index, False
