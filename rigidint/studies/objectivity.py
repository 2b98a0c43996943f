"""The energy check of docs/mechanics.md (5a): a notched tension specimen run to separation,
its released energy per unit ligament area over G_F, over seeds, with the particles as in the
scene and halved (d_min, d_max and the bonded layer, all over 2), and the energy budget of each
run (``energy.budget``).

    python -m rigidint.studies.objectivity [SCENE] --seeds 0:10 [--set key=value ...]
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ..api import Simulation, load_scene
from ..errors import RigidintError
from .energy import EnergyBudget, budget
from .seeds import parse_seeds

PARTS = ("released", "on_path", "off_path", "redistribution", "tortuosity", "tiling")


def halved(scene) -> dict[str, Any]:
    """The overrides that halve the particles (and the bonded layer) of a Fuller scene."""
    p, s = scene["particles"], scene["specimen"]
    out: dict[str, Any] = {"particles.d_min": p["d_min"] / 2, "particles.d_max": p["d_max"] / 2}
    if s["bonded_layer"]:
        out["specimen.bonded_layer"] = s["bonded_layer"] / 2
    return out


def run_budget(name: str, overrides: dict[str, Any]) -> tuple[EnergyBudget, float, str]:
    """(budget, G_F, stop reason) of one run of scene ``name`` with ``overrides``."""
    sim = Simulation(load_scene(name, overrides))
    sim.run()
    G_F = float(sim.scene["interfaces"]["G_F"])
    return budget(sim.engine), G_F, sim.stop_reason


def study(name: str, seeds: list[int], over: dict[str, Any]) -> dict[str, dict[str, np.ndarray]]:
    """{"as is" | "halved": {part: (len(seeds),) array of budget shares}}."""
    half = halved(load_scene(name, over))
    out: dict[str, dict[str, np.ndarray]] = {}
    for label, extra in (("as is", {}), ("halved", half)):
        rows = []
        for s in seeds:
            b, G_F, stop = run_budget(name, over | extra | {"particles.seed": s})
            if stop != "separated":
                raise RigidintError(f"seed {s}: the run stopped by {stop}, not separated")
            rows.append(b.shares(G_F))
        out[label] = {k: np.array([r[k] for r in rows]) for k in PARTS}
    return out


def sem(v: np.ndarray) -> float:
    """The standard error of the mean of ``v`` (0 for one value)."""
    return float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0


def table(res: dict[str, dict[str, np.ndarray]]) -> str:
    """Each part's mean ± standard error (s.d. in brackets) over the seeds, as is and halved."""
    lines = ["particles | " + " | ".join(PARTS) + "  (mean ± standard error (s.d.))"]
    for label, parts in res.items():
        cells = [
            f"{v.mean():.2f} ± {sem(v):.2f} ({v.std(ddof=1) if len(v) > 1 else 0:.2f})"
            for v in parts.values()
        ]
        lines.append(f"{label} | " + " | ".join(cells))
    ra, rh = (res[k]["released"] for k in ("as is", "halved"))
    a, h = ra.mean(), rh.mean()
    e = 100 * np.hypot(sem(ra), sem(rh)) / a  # the two sets are independent realizations
    lines.append(f"halving changes the released energy by {100 * (h / a - 1):+.0f} % (± {e:.0f} %)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rigidint.studies.objectivity")
    ap.add_argument("scene", nargs="?", default="tension_softening")
    ap.add_argument("--seeds", default="0:5")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    try:
        over: dict[str, Any] = {}
        for kv in a.set:
            k, _, v = kv.partition("=")
            over[k] = _value(v)
        print(table(study(a.scene, list(parse_seeds(a.seeds)), over)))
    except RigidintError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def _value(v: str) -> Any:
    import tomllib

    try:
        return tomllib.loads(f"x = {v}")["x"]
    except tomllib.TOMLDecodeError:
        return v


if __name__ == "__main__":
    sys.exit(main())
