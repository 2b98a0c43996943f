"""Command line: ``rigidint run | scenes | bench | stress | report | sweep | serve``.

An adapter: parse, call the library, write outputs, print one clear line on error. Each
subcommand is a module of this package with ``add_parser(sub)`` and ``main(args)``; each imports
its heavy dependencies (matplotlib, dask, viser) only when it runs.
"""

from __future__ import annotations

import argparse
import os

# one BLAS thread: the per-event dense products are small, and threads oversubscribe 2 cores
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import sys
from typing import NoReturn

from .. import __version__
from ..errors import RigidintError
from . import bench, report, run, scenes, serve, stress, sweep

COMMANDS = {
    "run": run,
    "scenes": scenes,
    "bench": bench,
    "stress": stress,
    "report": report,
    "sweep": sweep,
    "serve": serve,
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2, no usage dump
        print(f"rigidint: error: {message}", file=sys.stderr)
        sys.exit(2)


def parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="rigidint",
        description="The interface-element model of fracture in concrete "
        "(Zubelewicz & Bazant 1987), event by event.",
    )
    ap.add_argument("--version", action="version", version=f"rigidint {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(COMMANDS[args.command].main(args) or 0)
    except RigidintError as e:
        print(f"rigidint: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rigidint: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
