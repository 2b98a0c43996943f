"""A finished run of a scene with its five instants: what every figure and number reads."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ...api import Simulation
from ...errors import RigidintError
from ...model.specimen import Specimen
from ...scene import Scene
from ...solve.engine import Engine
from ..fpz import InstantZone, largest_diameter, run_instants
from ..seeds import parse_seeds  # noqa: F401  (the one seed grammar, shared with sweep)


@dataclass(frozen=True)
class RunResult:
    """A finished run of a scene with its instants."""

    sim: Simulation
    d_max: float  # in
    zones: list[InstantZone]
    seconds: float  # build + run

    @property
    def scene(self) -> Scene:
        return self.sim.scene

    @property
    def spec(self) -> Specimen:
        return self.sim.specimen

    @property
    def engine(self) -> Engine:
        return self.sim.engine


def run(scene: Scene) -> RunResult:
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
    return RunResult(sim, d_max, zones, time.perf_counter() - t0)
