"""Immutable records of crack events, and the stop rules of a run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Event:
    """One step of the secant algorithm: interfaces crack at w = w_c together."""

    index: int  # 1, 2, ...
    w: float  # in: top displacement at which the event happens (w_c = 1 / Y)
    P_peak: float  # lbf: load just before the cracks
    P_after: float  # lbf: load just after the cracks, same w
    cracked: tuple[int, ...]  # interface ids cracked in this event (ascending)
    W_f: float  # lbf*in: sum over all cracked interfaces of R_v^2 / (2 k_n), after this event
    energy_released: float  # lbf*in: sum over events so far of w_c * (P_peak - P_after) / 2
    left: tuple[int, ...] = ()  # particle ids that left the system at this event


@dataclass(frozen=True)
class StopRules:
    """When a run ends (whichever comes first); None = rule off."""

    max_events: int | None = None
    w_max: float | None = None  # in: stop before an event beyond this w
    w_max_over_peak: float | None = None  # stop before an event beyond this multiple of w at peak
    stop_load_ratio: float | None = None  # stop after an event with P_after below ratio * peak

    def w_limit(self, w_at_peak: float) -> float:
        lim = np.inf
        if self.w_max is not None:
            lim = self.w_max
        if self.w_max_over_peak is not None and w_at_peak > 0:
            lim = min(lim, self.w_max_over_peak * w_at_peak)
        return float(lim)
