"""The one summary of a run: what summary.json holds, what a sweep row and the explorer read."""

from __future__ import annotations

import platform
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import scipy

from .version import __version__

if TYPE_CHECKING:
    from .model.specimen import Specimen
    from .scene import Scene
    from .solve.engine import Engine


class Run(Protocol):
    """What a summary reads: a ``rigidint.Simulation`` is one."""

    @property
    def scene(self) -> Scene: ...
    @property
    def specimen(self) -> Specimen: ...
    @property
    def engine(self) -> Engine: ...
    @property
    def timings(self) -> dict[str, float]: ...


def summary(sim: Run, interrupted: bool = False) -> dict[str, Any]:
    """Counts, peak, final values, stop reason, numerics, timings, parameters and versions."""
    spec, eng, scene = sim.specimen, sim.engine, sim.scene
    hist = eng.history
    left = sorted({p for ev in hist for p in ev.left})
    P_peak, w_peak = eng.peak
    last = hist[-1] if hist else None
    return {
        "title": scene.title,
        "counts": {
            "generated": spec.n_generated,
            "kept": spec.n_kept,
            "pruned": spec.n_generated - spec.n_kept,
            "interfaces": spec.m,
            "cut_by_notch": int(spec.cut.sum()),
            "events": len(hist),
            # failed interfaces (with the paper's law: those of the events; a sawtooth tooth
            # that leaves stiffness is an event but not a crack)
            "cracked": int(eng.cracked.sum()),
            # discs that left (the boundary interfaces' points, r = 0, go with them uncounted)
            "left": int(np.count_nonzero(~spec.is_point[np.asarray(left, np.int64)])),
        },
        "peak": {"P": P_peak, "w": w_peak},
        "final": {
            "w": last.w if last else 0.0,
            "P_after": last.P_after if last else 0.0,
            "W_f": last.W_f if last else 0.0,
            "energy_released": last.energy_released if last else 0.0,
        },
        "stop_reason": "interrupted" if interrupted else eng.stop_reason,
        "area_fraction": spec.packing.area_fractions(),
        "specimen": {"width": spec.packing.width, "height": spec.packing.height}
        | ({"depth": spec.packing.depth, "dimension": 3} if spec.dim == 3 else {}),
        "engine": eng.solver.name,
        "numerics": eng.numerics(),
        "timings": dict(sim.timings),
        "parameters": scene.as_dict(),
        "seed": scene["particles"]["seed"],
        "versions": {
            "rigidint": __version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
    }
