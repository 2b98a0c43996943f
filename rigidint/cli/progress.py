"""Progress bars on a terminal (tqdm): building (packing, network, factorization) and events.

Shown only when stderr is a terminal and only for what lasts longer than 2 s (tqdm's ``delay``);
nothing otherwise, so pipes, logs and tests see only the result line.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

DELAY_S = 2.0


def enabled(quiet: bool) -> bool:
    return not quiet and sys.stderr.isatty()


@contextmanager
def stage(desc: str, on: bool) -> Iterator[None]:
    """A bar with elapsed time for one blocking stage (e.g. packing and factorizing)."""
    if not on:
        yield
        return
    from tqdm import tqdm

    bar = tqdm(total=None, desc=desc, delay=DELAY_S, leave=False, file=sys.stderr, unit="")
    done = threading.Event()

    def tick() -> None:
        while not done.wait(0.5):
            bar.refresh()

    t = threading.Thread(target=tick, daemon=True)
    t.start()
    try:
        yield
    finally:
        done.set()
        t.join()
        bar.close()


class EventBar:
    """Events so far, with w and P of the latest (total: the scene's max_events if any)."""

    def __init__(self, sim, on: bool):
        self.sim = sim
        self.bar = None
        if on:
            from tqdm import tqdm

            total = sim.engine.stop.max_events
            self.bar = tqdm(total=total, desc="events", delay=DELAY_S, file=sys.stderr)

    def update(self, ev=None) -> None:
        if self.bar is None or ev is None:
            return
        self.bar.update(1)
        self.bar.set_postfix_str(
            f"w = {ev.w:.4g} in, P = {ev.P_after:.4g} lbf, peak {self.sim.peak[0]:.4g} lbf",
            refresh=False,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
