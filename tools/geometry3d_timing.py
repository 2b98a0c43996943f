"""Times the 3D packing and facets (docs/geometry3d.md): CPU and wall seconds per stage.

    nice -n 10 python tools/geometry3d_timing.py 10000 [100000 ...] [--seeds 100 101 ...]

For each target count N: a cube of Fuller spheres (0.4-1.6 in, q = 0.5, filled; or the paper's
mix with --gradation paper1987) sized to hold about N Fuller spheres; prints the spheres packed,
the volume fraction and per size class, and the CPU and wall times of pack_spheres,
build_network "chords" and "power".
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from rigidint.model.gradation import Gradation
from rigidint.model.network import build_network
from rigidint.model.packing3d import MIN_HOLDS, holds, pack_spheres

#: spheres per in^3 of this grading when the prism is filled (measured: 8903 in a 14 in cube)
DENSITY = 8903 / 14.0**3


def timed(fn, *args):
    c, w = time.process_time(), time.perf_counter()
    out = fn(*args)
    return out, time.process_time() - c, time.perf_counter() - w


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("counts", type=int, nargs="+")
    ap.add_argument("--seeds", type=int, nargs="+", default=[100])
    ap.add_argument("--no-power", action="store_true")
    ap.add_argument("--gradation", choices=["fuller", "paper1987"], default="fuller")
    args = ap.parse_args()
    g = Gradation(args.gradation)
    pack_spheres(4.0, 4.0, 4.0, g, 0)  # compile (or load the cache) outside the timing
    for n in args.counts:
        side = round((n / DENSITY) ** (1 / 3), 2)
        rows = []
        for seed in args.seeds:
            p, pc, pw = timed(pack_spheres, side, side, side, g, seed)
            row = {
                "target": n,
                "side_in": side,
                "seed": seed,
                "spheres": p.n,
                "fraction": p.area_fractions(),
                "pack_cpu_s": round(pc, 2),
                "pack_wall_s": round(pw, 2),
                "unheld": int(np.sum(holds(p, 1.2) < MIN_HOLDS)),  # at beta 1.2
            }
            net, cc, cw = timed(build_network, p, 1.2, "chords")
            row.update(chords=net.m, chords_cpu_s=round(cc, 2), chords_wall_s=round(cw, 2))
            if not args.no_power:
                net, qc, qw = timed(build_network, p, 1.2, "power")
                row.update(power=net.m, power_cpu_s=round(qc, 2), power_wall_s=round(qw, 2))
            print(json.dumps(row, default=float), flush=True)
            rows.append(row)
        if len(rows) > 1:
            print(json.dumps({"target": n, "seeds": len(rows), **summary(rows)}), flush=True)


def summary(rows: list[dict]) -> dict[str, str]:
    """Mean +- standard error of the fractions and times over the seeds."""
    out = {}
    keys = [f"fraction {k}" for k in rows[0]["fraction"]]
    counts = ("spheres", "unheld", "chords", "power")
    keys += [k for k in rows[0] if k.endswith("_s") or k in counts]
    for k in keys:
        v = np.array([r["fraction"][k[9:]] if k.startswith("fraction ") else r[k] for r in rows])
        out[k] = f"{v.mean():.4g} +- {v.std(ddof=1) / np.sqrt(len(v)):.2g}"
    return out


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
