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

PARTS = (
    "released",
    "on_path",
    "off_path",
    "redistribution",
    "tortuosity",
    "tiling",
    "near_grip",
    "regularized",
)
#: the confidence of the intervals of the change on halving
CONFIDENCE = 0.95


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


def study(
    name: str, seeds: list[int], over: dict[str, Any], progress: bool = False
) -> dict[str, dict[str, np.ndarray]]:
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
            if progress:
                cells = ", ".join(f"{k} {v:.4g}" for k, v in rows[-1].items())
                print(f"{label}, seed {s}: {cells}", file=sys.stderr, flush=True)
        out[label] = {k: np.array([r[k] for r in rows]) for k in PARTS}
    return out


def sem(v: np.ndarray) -> float:
    """The standard error of the mean of ``v`` (0 for one value)."""
    return float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0


def change(a: np.ndarray, h: np.ndarray) -> tuple[float, float, float, float]:
    """Halved minus as is, of two independent sets of realizations: (difference of the means,
    its standard error sqrt(se_a^2 + se_h^2), and the CONFIDENCE interval's two ends from
    Welch's t with the Welch-Satterthwaite degrees of freedom)."""
    from scipy.stats import t as t_dist

    d = float(h.mean() - a.mean())
    va, vh = sem(a) ** 2, sem(h) ** 2
    se = float(np.sqrt(va + vh))
    if se == 0:
        return d, 0.0, d, d
    dof = (va + vh) ** 2 / (va**2 / (len(a) - 1) + vh**2 / (len(h) - 1))
    q = float(t_dist.ppf(0.5 + CONFIDENCE / 2, dof)) * se
    return d, se, d - q, d + q


def table(res: dict[str, dict[str, np.ndarray]]) -> str:
    """Each part's mean ± standard error (s.d. in brackets) over the seeds, as is and halved,
    then the change on halving of each part with its standard error and confidence interval."""
    lines = ["particles | " + " | ".join(PARTS) + "  (mean ± standard error (s.d.))"]
    for label, parts in res.items():
        cells = [
            f"{v.mean():.2f} ± {sem(v):.2f} ({v.std(ddof=1) if len(v) > 1 else 0:.2f})"
            for v in parts.values()
        ]
        lines.append(f"{label} | " + " | ".join(cells))
    if len(res) == 2 and all(len(v["released"]) > 1 for v in res.values()):
        lines.append(f"halved - as is | mean ± s.e. [{100 * CONFIDENCE:g} % interval]")
        for k in PARTS:
            a_, h_ = res["as is"][k], res["halved"][k]
            ok = np.isfinite(a_) & np.isfinite(h_) if len(a_) == len(h_) else slice(None)
            d, se, lo, hi = change(a_[ok], h_[ok])
            lines.append(f"  {k}: {d:+.3f} ± {se:.3f} [{lo:+.3f}, {hi:+.3f}]")
    ra, rh = (res[k]["released"] for k in ("as is", "halved"))
    a, h = ra.mean(), rh.mean()
    e = 100 * np.hypot(sem(ra), sem(rh)) / a  # the two sets are independent realizations
    n = f"n = {len(ra)} and {len(rh)}"
    line = f"halving changes the released energy by {100 * (h / a - 1):+.0f} % (± {e:.0f} %, {n})"
    if len(ra) > 1 and len(rh) > 1:
        _, _, lo, hi = change(ra, rh)
        line += f", {100 * CONFIDENCE:g} % interval [{100 * lo / a:+.0f} %, {100 * hi / a:+.0f} %]"
    lines.append(line)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rigidint.studies.objectivity")
    ap.add_argument("scene", nargs="?", default="tension_softening")
    ap.add_argument("--seeds", default="0:5")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default="", help="also write each run's shares to this JSON file")
    a = ap.parse_args(argv)
    try:
        over: dict[str, Any] = {}
        for kv in a.set:
            k, _, v = kv.partition("=")
            over[k] = _value(v)
        res = study(a.scene, list(parse_seeds(a.seeds)), over, progress=True)
        print(table(res))
        if a.json:
            import json

            doc = {"scene": a.scene, "seeds": a.seeds, "set": a.set}
            doc["runs"] = {k: {p: v.tolist() for p, v in parts.items()} for k, parts in res.items()}
            with open(a.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=1)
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
