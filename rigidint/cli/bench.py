"""``rigidint bench``: run time against error for each engine and mode."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmark engines: run time against error")
    p.add_argument("--out", default="bench", help="output folder (default: bench)")
    p.add_argument("--big", action="store_true", help="also 100k particles")
    p.add_argument("--sizes", default="paper,3k,3k-lowcoord,10k,30k", help="comma list of sizes")
    p.add_argument("--repeat", type=int, default=3, help="timing repeats (median)")


def main(args: argparse.Namespace) -> int:
    from ..studies.bench import run_benchmark

    run_benchmark(args.sizes.split(","), Path(args.out), args.repeat, args.big)
    return 0
