"""Where the first crack starts, over seeds: at the notch tip, or at a thin gap elsewhere.

``python -m rigidint.studies.tipband SCENE --seeds 100:120 [--set key=value ...]`` runs the scene
on each seed and prints, per seed, the first crack's distance to the notch tip and the nearest
crack's distance to a grip (both in d_max), and the gap h of the first crack's interface over the
median gap of the specimen; then the held-out numbers of docs/validation.md: the count of seeds
whose first crack is within 2 d_max of the tip, and of seeds with no crack within 2 d_max of a
grip, over the whole run (every event to the stop rule) and over the events up to the peak load
(each with its count of seeds), and the means with their standard errors.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..api import Simulation, load_scene
from .fpz import NEAR_TIP, grip_distance, largest_diameter, notch_tip
from .seeds import parse_seeds
from .validation import fmt, mean_se

#: d_max: "closer than 2 d_max to a grip" (the crack-band target)
GRIP_CLEAR = 2.0


@dataclass(frozen=True)
class TipRun:
    """One seed's answer."""

    seed: int
    first_tip_dmax: float  # the first event's nearest crack to the notch tip / d_max
    grip_min_dmax: float  # the nearest cracked interface to a loaded or supported region / d_max
    grip_share2: float  # cracked interfaces within GRIP_CLEAR d_max of a grip, over all cracked
    grip_min_peak_dmax: float  # the same nearest crack, over the events up to the peak load
    first_gap_over_median: float  # h of the first crack's interface / median h of the specimen
    P_peak: float  # lbf

    @property
    def at_tip(self) -> bool:
        return self.first_tip_dmax <= NEAR_TIP

    @property
    def grips_clear(self) -> bool:
        """No crack within GRIP_CLEAR d_max of a grip over the whole run (to its stop)."""
        return self.grip_min_dmax >= GRIP_CLEAR

    @property
    def grips_clear_to_peak(self) -> bool:
        """The same over the events up to the peak load (the event of the largest P_peak)."""
        return self.grip_min_peak_dmax >= GRIP_CLEAR


def tip_run(scene: Any, seed: int) -> TipRun:
    sc = scene.with_values(**{"particles.seed": int(seed)})
    sim = Simulation(sc)
    sim.run()
    spec, hist = sim.specimen, sim.engine.history
    d_max = largest_diameter(sc, spec)
    net = spec.network
    c = net.c[spec.network_id]
    h = net.h[spec.network_id]
    cracked = sorted({int(i) for ev in hist for i in ev.cracked})
    first = np.asarray(hist[0].cracked)
    tip = notch_tip(spec)
    dist_tip = np.hypot(*(c[first] - tip).T)
    g = grip_distance(spec, c[cracked]) / d_max
    nearest = first[int(np.argmin(dist_tip))]
    k_peak = int(np.argmax([ev.P_peak for ev in hist]))  # the first event at the peak load
    to_peak = sorted({int(i) for ev in hist[: k_peak + 1] for i in ev.cracked})
    g_peak = grip_distance(spec, c[to_peak]) / d_max
    return TipRun(
        seed=int(seed),
        first_tip_dmax=float(dist_tip.min() / d_max),
        grip_min_dmax=float(g.min()) if len(g) else math.inf,
        grip_share2=float(np.mean(g < GRIP_CLEAR)) if len(g) else 0.0,
        grip_min_peak_dmax=float(g_peak.min()) if len(g_peak) else math.inf,
        first_gap_over_median=float(h[nearest] / np.median(h)),
        P_peak=float(sim.engine.peak[0]),
    )


def summary(runs: list[TipRun]) -> list[str]:
    """The held-out lines: counts out of the seeds, and mean ± s.e. (n)."""
    n = len(runs)
    tip = sum(r.at_tip for r in runs)
    clear = sum(r.grips_clear for r in runs)
    clear_peak = sum(r.grips_clear_to_peak for r in runs)
    return [
        f"first crack within {NEAR_TIP:g} d_max of the notch tip: {tip}/{n} seeds",
        f"no crack within {GRIP_CLEAR:g} d_max of a grip (the whole run): {clear}/{n} seeds",
        f"no crack within {GRIP_CLEAR:g} d_max of a grip up to the peak: {clear_peak}/{n} seeds",
        "first crack to tip / d_max: " + fmt(*mean_se([r.first_tip_dmax for r in runs])),
        "nearest crack to a grip / d_max: " + fmt(*mean_se([r.grip_min_dmax for r in runs])),
        f"share of cracks within {GRIP_CLEAR:g} d_max of a grip: "
        + fmt(*mean_se([r.grip_share2 for r in runs])),
        "first crack's gap / median gap: " + fmt(*mean_se([r.first_gap_over_median for r in runs])),
        "peak load P (lbf): " + fmt(*mean_se([r.P_peak for r in runs])),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rigidint.studies.tipband")
    ap.add_argument("scene", nargs="?", default="paper1987_grips")
    ap.add_argument("--seeds", default="100:120")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    sc = load_scene(a.scene, dict(kv.split("=", 1) for kv in a.set))
    runs = []
    for s in parse_seeds(a.seeds):
        r = tip_run(sc, s)
        runs.append(r)
        print(
            f"seed {s}: first crack {r.first_tip_dmax:.2f} d_max from the tip, nearest crack "
            f"{r.grip_min_dmax:.2f} d_max from a grip, first gap {r.first_gap_over_median:.2f} "
            "x median",
            flush=True,
        )
    print("\n".join(summary(runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
