"""What the interface geometry changes: the paper's chords against power-diagram facets.

For a scene and a list of seeds, each geometry runs the same specimen: "chords" is the scene as
written (the paper's chords, stiffness over the gap, its own boundary), "power" the same scene
with ``geometry = "power"``, ``stiffness = "length"`` and ``boundary = "interfaces"`` (the
patch-test-exact variant, docs/power.md), and grips bonded 1 d_max deep. Per run: the peak
load, the specimen's elastic modulus from the first event's secant (E_eff = (P / w) H / (W t)),
the process zone's width (fpz.process_zone, in d_max) and the P-w tail: the envelope of the
sawtooth, the largest P_peak at w >= k w_peak, over the peak (k = 2, 3.5; 0 where the specimen
separated before).

    python -m rigidint.studies.geometry paper1987 100:110 out_dir [max_events [variants]]
    python -m rigidint.studies.geometry table out_dir/paper1987_geometry.json   (markdown)
    python -m rigidint.studies.geometry cracks paper1987 100 cracks.png
    python -m rigidint.studies.geometry speed [pairs [side]]   (network build, both geometries)
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..model.pipeline import build, gradation, make_engine
from ..scene import Scene, load_scene
from .fpz import largest_diameter, process_zone
from .seeds import parse_seeds

POWER = {
    "interfaces.geometry": "power",
    "interfaces.stiffness": "length",
    "specimen.boundary": "interfaces",
}
TAIL_AT = (2.0, 3.5)
#: the variants: the scene as written, its power variant, and the chords with the power
#: variant's supports (boundary interfaces, bonded grips): the geometry's effect alone
GEOMETRIES = ("chords", "chords_grips", "power")


@dataclass(frozen=True)
class Run:
    geometry: str
    seed: int
    P_peak: float  # lbf
    w_peak: float  # in
    E_eff: float  # psi
    band_dmax: float  # process zone width over d_max (NaN: too few cracks)
    tail: tuple[float, ...]  # envelope P at w >= k w_peak over P_peak, k in TAIL_AT
    events: int
    stop: str
    curve: tuple[tuple[float, float, float], ...]  # (w, P_peak, P_after) per event


def variant(scene: Scene, geometry: str) -> Scene:
    """The scene as written (chords), or its power variant: with bonded grips 1 d_max deep
    (``bonded_layer``), as paper1987_grips: in the uniform field every facet on the loaded edge
    reaches its strength at once, and without them the specimen separates there."""
    grips = {
        "specimen.boundary": "interfaces",
        "specimen.bonded_layer": gradation(scene).largest_diameter,
    }
    if geometry == "chords_grips":  # the chords with the power variant's supports
        return scene.with_values(**grips)
    if geometry != "power":
        return scene
    return scene.with_values(**{**POWER, **grips})


def run_one(scene: Scene, geometry: str, seed: int, max_events: int = 0) -> Run:
    sc = variant(scene, geometry).with_values(**{"particles.seed": seed})
    if max_events:
        sc = sc.with_values(**{"run.max_events": max_events})
    spec = build(sc)
    eng = make_engine(sc, spec)
    history = list(eng.run())
    p = spec.packing
    first = history[0]
    E_eff = first.P_peak / first.w * p.height / (p.width * spec.thickness)
    k = int(np.argmax([ev.P_peak for ev in history]))
    peak = history[k]
    curve = tuple((float(ev.w), float(ev.P_peak), float(ev.P_after)) for ev in history)
    tail = tail_of(curve, str(eng.stop_reason))
    d_max = largest_diameter(sc, spec)
    zone = process_zone(spec, history, d_max)
    return Run(
        geometry,
        seed,
        float(peak.P_peak),
        float(peak.w),
        float(E_eff),
        float(zone.width / d_max),
        tail,
        len(history),
        str(eng.stop_reason),
        curve,
    )


def tail_of(curve, stop: str) -> tuple[float, ...]:
    """The sawtooth's envelope at w >= k w_peak over the peak, k in TAIL_AT; a specimen that
    separated before k w_peak carries nothing there (0)."""
    c = np.asarray(curve, float)
    w, P = c[:, 0], c[:, 1]
    k = int(np.argmax(P))
    gone = 0.0 if stop == "separated" else math.nan
    return tuple(
        float(P[w >= f * w[k]].max() / P[k]) if np.any(w >= f * w[k]) else gone for f in TAIL_AT
    )


def markdown(runs: list[dict]) -> str:
    """The comparison table from stored runs (the JSON's "runs"), tails from their curves."""
    head = (
        "| geometry | seeds | P_peak (lbf) | cv | E_eff (psi) | cv | band / d_max | "
        + " | ".join(f"tail at {f:g} w_peak" for f in TAIL_AT)
        + " | separated | events (mean) |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for geometry in GEOMETRIES:
        rs = [r for r in runs if r["geometry"] == geometry]
        if not rs:
            continue

        def cell(values, fmt=".3f", cv=False):
            m, se, n = stats(values)
            text = f"{m:{fmt}} +- {se:{fmt}} ({n})"
            if cv:
                sd = float(np.std([v for v in values if math.isfinite(v)], ddof=1))
                text += f" | {sd / m:.3f}"
            return text

        tails = [tail_of(r["curve"], r["stop"]) for r in rs]
        row = [
            geometry,
            f"{rs[0]['seed']}-{rs[-1]['seed']}",
            cell([r["P_peak"] for r in rs], ".0f", cv=True),
            cell([r["E_eff"] for r in rs], ".4g", cv=True),
            cell([r["band_dmax"] for r in rs], ".2f"),
            *(cell([t[k] for t in tails]) for k in range(len(TAIL_AT))),
            f"{sum(r['stop'] == 'separated' for r in rs)}/{len(rs)}",
            f"{np.mean([r['events'] for r in rs]):.0f}",
        ]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def stats(values: list[float]) -> tuple[float, float, int]:
    """(mean, standard error, count) over the finite values."""
    v = np.array([x for x in values if math.isfinite(x)])
    if len(v) == 0:
        return math.nan, math.nan, 0
    se = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
    return float(v.mean()), se, len(v)


def table(runs: list[Run]) -> list[dict]:
    rows = []
    for geometry in GEOMETRIES:
        rs = [r for r in runs if r.geometry == geometry]
        if not rs:
            continue
        row: dict = {"geometry": geometry, "seeds": [r.seed for r in rs]}
        for key in ("P_peak", "E_eff", "band_dmax"):
            m, se, n = stats([getattr(r, key) for r in rs])
            sd = float(np.nanstd([getattr(r, key) for r in rs], ddof=1)) if n > 1 else math.nan
            row[key] = {"mean": m, "se": se, "n": n, "cv": sd / m if m else math.nan}
        for f, k in zip(TAIL_AT, range(len(TAIL_AT)), strict=True):
            m, se, n = stats([r.tail[k] for r in rs])
            row[f"tail_{f:g}"] = {"mean": m, "se": se, "n": n}
        rows.append(row)
    return rows


def envelope(curve, grid: np.ndarray) -> np.ndarray:
    """The tail envelope: the largest P_peak at w >= g w_peak over the peak, on the grid g."""
    c = np.asarray(curve, float)
    w, P = c[:, 0], c[:, 1]
    k = int(np.argmax(P))
    x = w / w[k]
    return np.array([P[x >= g].max() / P[k] if np.any(x >= g) else np.nan for g in grid])


def figure(runs: list[dict], path: Path, title: str) -> None:
    """Each run's tail envelope (thin) and their mean (thick), each geometry in its colour."""
    from matplotlib.figure import Figure

    grid = np.linspace(1.0, 6.0, 101)
    fig = Figure(figsize=(6.4, 4.0), dpi=110)
    ax = fig.add_subplot()
    for geometry, colour in (
        ("chords", "tab:blue"),
        ("chords_grips", "tab:green"),
        ("power", "tab:red"),
    ):
        rs = [r for r in runs if r["geometry"] == geometry]
        if not rs:
            continue
        env = np.array([envelope(r["curve"], grid) for r in rs])
        for e in env:
            ax.plot(grid, e, color=colour, lw=0.6, alpha=0.4)
        ax.plot(
            grid,
            np.nanmean(env, axis=0),
            color=colour,
            lw=2.2,
            label=f"{geometry} ({len(rs)} seeds)",
        )
    ax.set_xlabel("w / w_peak")
    ax.set_ylabel("largest P at or beyond w, over P_peak")
    ax.set_title(title, fontsize=9)
    ax.set_ylim(0, 1.02)
    ax.legend(frameon=False, fontsize=8)
    fig.savefig(path)


def crack_figure(scene: Scene, seed: int, path: Path) -> None:
    """The cells and the cracks at the run's end, chords beside power, one seed."""
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.figure import Figure

    from ..model.cells import chord_ends, particle_cells

    fig = Figure(figsize=(9.0, 4.6), dpi=110)
    for k, geometry in enumerate(("chords", "power")):
        sc = variant(scene, geometry).with_values(**{"particles.seed": seed})
        spec = build(sc)
        eng = make_engine(sc, spec)
        n = len(list(eng.run()))
        ax = fig.add_subplot(1, 2, k + 1)
        nd = spec.n_generated
        cells = [c for c in particle_cells(spec, np.arange(nd)) if len(c)]
        ax.add_collection(PolyCollection(cells, facecolor="0.9", edgecolor="0.6", lw=0.3))
        ends = chord_ends(spec, np.flatnonzero(eng.cracked))
        ax.add_collection(LineCollection(list(ends), colors="tab:red", lw=1.4))
        p = spec.packing
        ax.set_xlim(-0.2, p.width + 0.2)
        ax.set_ylim(-0.2, p.height + 0.2)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(f"{geometry}: {int(eng.cracked.sum())} cracks, {n} events", fontsize=9)
    fig.savefig(path)


def speed(pairs: int = 5, side: float = 115.0, seed: int = 100) -> list[dict[str, float]]:
    """The network build for about 1e5 discs (Fuller 0.2-0.8 in, q = 0.5, side x side in):
    chords against power in one process, alternating which goes first; wall and CPU seconds."""
    import os
    import time

    from ..model.gradation import Gradation
    from ..model.network import build_network
    from ..model.packing import pack

    p = pack(Gradation("fuller", 0.2, 0.8, 0.5, None), side, side, seed)
    print(f"{p.n} discs", flush=True)
    build_network(p, 1.2, "power")  # the compiled code loaded
    rows = []
    for k in range(pairs):
        row: dict[str, float] = {}
        for g in ("chords", "power") if k % 2 == 0 else ("power", "chords"):
            t0, c0 = time.perf_counter(), time.process_time()
            build_network(p, 1.2, g)
            row[g], row[g + "_cpu"] = time.perf_counter() - t0, time.process_time() - c0
        row["load"] = os.getloadavg()[0]
        rows.append(row)
        print(
            f"pair {k + 1}: chords {row['chords']:.3f} s (CPU {row['chords_cpu']:.3f}), "
            f"power {row['power']:.3f} s (CPU {row['power_cpu']:.3f}), power / chords "
            f"{row['power'] / row['chords']:.2f} (CPU "
            f"{row['power_cpu'] / row['chords_cpu']:.2f}), load {row['load']:.1f}",
            flush=True,
        )
    return rows


def main(argv: list[str]) -> int:
    if argv[0] == "speed":  # speed [PAIRS [SIDE]]
        speed(int(argv[1]) if len(argv) > 1 else 5, float(argv[2]) if len(argv) > 2 else 115.0)
        return 0
    if argv[0] == "cracks":  # cracks SCENE SEED FILE.png
        crack_figure(load_scene(argv[1]), int(argv[2]), Path(argv[3]))
        return 0
    if argv[0] == "table":  # table FILE.json [FILE.json ...] [FIGURE.png]
        files = [Path(a) for a in argv[1:] if a.endswith(".json")]
        runs = [r for f in files for r in json.loads(f.read_text())["runs"]]
        print(markdown(runs))
        if argv[-1].endswith(".png"):
            figure(runs, Path(argv[-1]), files[0].stem.replace("_geometry", ""))
        return 0
    name, seeds_text, out = argv[0], argv[1], Path(argv[2])
    max_events = int(argv[3]) if len(argv) > 3 else 0
    variants = argv[4].split(",") if len(argv) > 4 else ["chords", "power"]
    scene = load_scene(name)
    seeds = parse_seeds(seeds_text)
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for geometry in variants:
        for seed in seeds:
            r = run_one(scene, geometry, seed, max_events)
            print(geometry, seed, r.P_peak, r.E_eff, r.band_dmax, r.tail, r.events, flush=True)
            runs.append(r)
    rows = table(runs)
    (out / f"{name}_geometry.json").write_text(
        json.dumps({"rows": rows, "runs": [asdict(r) for r in runs]}, indent=1)
    )
    figure([asdict(r) for r in runs], out / f"{name}_geometry.png", f"{name}: chords and power")
    print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
