"""``rigidint run``: a scene event by event, and only the outputs the scene asks for."""

from __future__ import annotations

import argparse
import sys
import time

from ..api import Simulation
from ..io.outputs import OutputDir, write_events, write_interfaces, write_json, write_particles
from ..solve.guard import check_resources
from ..solve.names import ENGINES
from . import progress as bars
from .args import load, scene_args


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run a scene event by event and write its outputs")
    scene_args(p)
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--engine", choices=list(ENGINES), help="linear algebra engine")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument(
        "--force", action="store_true", help="run even where the estimated memory is too much"
    )


class Progress:
    """A one-line progress display on a terminal (nothing when output is not a terminal)."""

    def __init__(self, sim: Simulation, enabled: bool):
        self.sim = sim
        self.enabled = enabled and sys.stderr.isatty()
        self.last = 0.0

    def update(self, _event=None, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.2):
            return
        self.last = now
        hist = self.sim.events
        ev = hist[-1] if hist else None
        text = f"  {len(hist)} events" + (
            f", w = {ev.w:.4g} in, P = {ev.P_after:.4g} lbf, peak {self.sim.peak[0]:.4g} lbf"
            if ev
            else ""
        )
        print("\r" + text.ljust(78), end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            self.update(force=True)
            print(file=sys.stderr)


def run_to_end(sim: Simulation, progress: Progress | None = None) -> bool:
    """Run ``sim`` to its stop rule; True if Ctrl-C interrupted it (the events so far stay)."""
    try:
        sim.run(progress.update if progress else None)
        return False
    except KeyboardInterrupt:
        return True
    finally:
        if progress:
            progress.close()


def main(args: argparse.Namespace) -> int:
    scene = load(args)
    check_resources(scene, force=args.force)
    out = OutputDir(args.out)
    try:
        on = bars.enabled(args.quiet)
        with bars.stage("building and factorizing", on):
            sim = Simulation(scene, engine=args.engine)
        interrupted = run_to_end(sim, bars.EventBar(sim, on))  # type: ignore[arg-type]
        o, spec = scene["output"], sim.specimen
        if o["particles"]:
            write_particles(out.path("particles.csv"), spec)
        if o["interfaces"]:
            write_interfaces(out.path("interfaces.csv"), spec)
        if o["events"]:
            write_events(out.path("events.csv"), sim.events)
        if o["summary"]:
            write_json(out.path("summary.json"), sim.summary(interrupted))
    except BaseException:
        out.discard()
        raise
    out.commit()
    P, w = sim.peak
    print(
        f"{len(sim.events)} events ({sim.stop_reason or 'interrupted'}), peak {P:.6g} lbf at "
        f"w = {w:.6g} in, {spec.n_kept}/{spec.n_generated} particles, {spec.m} interfaces "
        f"-> {args.out}"
    )
    return 130 if interrupted else 0
