"""A finished run of a scene with its five instants: what every figure and number reads."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ...errors import RigidintError
from ...model.specimen import Specimen
from ...scene import Scene
from ...solve.engine import Engine
from ..fpz import InstantZone, largest_diameter, run_instants


@dataclass(frozen=True)
class RunResult:
    """A finished run of a scene with its instants."""

    scene: Scene
    spec: Specimen
    engine: Engine
    d_max: float  # in
    zones: list[InstantZone]
    seconds: float  # build + run


def run(scene: Scene) -> RunResult:
    from ...api import Simulation

    t0 = time.perf_counter()
    sim = Simulation(scene)
    sim.run()
    spec, eng = sim.specimen, sim.engine
    if not eng.history:
        raise RigidintError(
            "report: the run has no crack events (no interface in tension); nothing to draw"
        )
    d_max = largest_diameter(scene, spec)
    zones = run_instants(spec, eng, d_max)
    return RunResult(scene, spec, eng, d_max, zones, time.perf_counter() - t0)


def parse_seeds(text: str) -> list[int]:
    """'0:10' (Python range), '3' or '1,4,7' -> seeds."""
    try:
        if ":" in text:
            a, b = text.split(":", 1)
            seeds = list(range(int(a), int(b)))
        else:
            seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise RigidintError(
            f"--seeds: {text!r} must be A:B (seeds A..B-1) or a comma list, e.g. 0:10"
        ) from None
    if not seeds or min(seeds) < 0:
        raise RigidintError(f"--seeds: {text!r} gives no seeds >= 0")
    return seeds
