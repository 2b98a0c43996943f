"""Command line: ``rigidint run | bench | stress | report | sweep | serve``.

An adapter: parse, call the pipeline, write outputs, print one clear line on error.
"""

from __future__ import annotations

import argparse
import importlib
import os

# one BLAS thread: the per-event dense products are small, and threads oversubscribe 2 cores
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy

from . import __version__
from .engine import Engine
from .errors import RigidintError
from .io import OutputDir, write_events, write_interfaces, write_json, write_particles
from .network import build_network
from .pipeline import make_engine, make_packing, make_specimen
from .scene import Scene, load_scene
from .solvers import ENGINES


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        print(f"rigidint: error: {message}", file=sys.stderr)
        sys.exit(2)


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--particles", metavar="FILE.csv", help="particles from a CSV (x,y,r)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="table.key=value",
        help="override a scene value (repeatable)",
    )


def parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="rigidint",
        description="The interface-element model of fracture in concrete "
        "(Zubelewicz & Bazant 1987), event by event.",
    )
    ap.add_argument("--version", action="version", version=f"rigidint {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a scene event by event and write its outputs")
    _scene_args(run)
    run.add_argument("--out", default="out", help="output folder (default: out)")
    run.add_argument("--engine", choices=list(ENGINES), help="linear algebra engine")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    for module in _PLUGINS.values():  # each imports its heavy dependencies only when it runs
        importlib.import_module(module).add_parser(sub)
    return ap


#: subcommands that live in their own modules: name -> module with add_parser(sub) and main(args)
_PLUGINS = {
    "bench": "rigidint.bench",
    "stress": "rigidint.stress",
    "report": "rigidint.report",
    "sweep": "rigidint.sweep",
    "serve": "rigidint.serve",
}


def load(args: argparse.Namespace) -> Scene:
    overrides = list(args.overrides)
    if getattr(args, "particles", None):
        overrides.append(f"particles.file={Path(args.particles).resolve().as_posix()!r}")
    return load_scene(args.scene, overrides)


class Progress:
    """A one-line progress display on a terminal (nothing when output is not a terminal)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.last = 0.0

    def update(self, eng: Engine, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.2):
            return
        self.last = now
        ev = eng.history[-1] if eng.history else None
        text = f"  {len(eng.history)} events" + (
            f", w = {ev.w:.4g} in, P = {ev.P_after:.4g} lbf, peak {eng.peak[0]:.4g} lbf"
            if ev
            else ""
        )
        print("\r" + text.ljust(78), end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)


def run_scene(scene: Scene, engine: str | None = None, progress: Progress | None = None):
    """All stages and the run; returns (specimen, engine, timings, interrupted)."""
    t = {}
    t0 = time.perf_counter()
    packing = make_packing(scene)
    t["packing_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    network = build_network(packing, scene["interfaces"]["beta"])
    t["network_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    spec = make_specimen(scene, packing, network)
    t["specimen_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    eng = make_engine(scene, spec, engine)
    interrupted = False
    try:
        for _ in eng.run():
            if progress:
                progress.update(eng)
    except KeyboardInterrupt:
        interrupted = True
    if progress:
        progress.update(eng, force=True)
        progress.close()
    t["run_s"] = time.perf_counter() - t0
    return spec, eng, t, interrupted


def summary(
    scene: Scene, spec, eng: Engine, timings: dict[str, float], interrupted: bool = False
) -> dict[str, Any]:
    hist = eng.history
    left = sorted({p for ev in hist for p in ev.left})
    P_peak, w_peak = eng.peak
    return {
        "title": scene.title,
        "counts": {
            "generated": spec.n_generated,
            "kept": spec.n_kept,
            "pruned": spec.n_generated - spec.n_kept,
            "interfaces": spec.m,
            "cut_by_notch": int(spec.cut.sum()),
            "events": len(hist),
            "cracked": int(sum(len(ev.cracked) for ev in hist)),
            "left": len(left),
        },
        "peak": {"P": P_peak, "w": w_peak},
        "final": {
            "w": hist[-1].w if hist else 0.0,
            "P_after": hist[-1].P_after if hist else 0.0,
            "W_f": hist[-1].W_f if hist else 0.0,
            "energy_released": hist[-1].energy_released if hist else 0.0,
        },
        "stop_reason": "interrupted" if interrupted else eng.stop_reason,
        "area_fraction": spec.packing.area_fractions(),
        "specimen": {"width": spec.packing.width, "height": spec.packing.height},
        "engine": eng.solver.name,
        "numerics": {
            "max_relative_residual": eng.max_residual,
            "regularized_solves": eng.solver.regularized_solves,
            "factorizations": getattr(eng.solver, "factorizations", len(hist) + 1),
            "rank_one_updates": getattr(eng.solver, "updates", 0),
        },
        "timings": timings,
        "parameters": scene.as_dict(),
        "seed": scene["particles"]["seed"],
        "versions": {
            "rigidint": __version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
    }


def cmd_run(args: argparse.Namespace) -> int:
    scene = load(args)
    out = OutputDir(args.out)
    try:
        spec, eng, timings, interrupted = run_scene(scene, args.engine, Progress(not args.quiet))
        o = scene["output"]
        if o["particles"]:
            write_particles(out.path("particles.csv"), spec)
        if o["interfaces"]:
            write_interfaces(out.path("interfaces.csv"), spec)
        if o["events"]:
            write_events(out.path("events.csv"), eng.history)
        if o["summary"]:
            write_json(out.path("summary.json"), summary(scene, spec, eng, timings, interrupted))
    except BaseException:
        out.discard()
        raise
    out.commit()
    P, w = eng.peak
    print(
        f"{len(eng.history)} events ({eng.stop_reason or 'interrupted'}), peak {P:.6g} lbf at "
        f"w = {w:.6g} in, {spec.n_kept}/{spec.n_generated} particles, {spec.m} interfaces "
        f"-> {args.out}"
    )
    return 130 if interrupted else 0


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    try:
        if args.command == "run":
            return cmd_run(args)
        mod = importlib.import_module(_PLUGINS[args.command])
        return int(mod.main(args) or 0)
    except RigidintError as e:
        print(f"rigidint: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rigidint: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
