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
    from ..errors import RigidintError
    from ..studies.bench import BIG, BUILT, SIZES, run_benchmark

    try:  # bench.png (was a ModuleNotFoundError traceback after the whole benchmark)
        import matplotlib  # noqa: F401
    except ImportError:
        raise RigidintError(
            "bench: needs matplotlib; install the extra: pip install 'rigidint[report]'"
        ) from None
    known = ["paper"] + [s[0] for s in SIZES + BUILT + BIG]
    wanted = [w.strip() for w in args.sizes.split(",")]
    bad = [w for w in wanted if w not in known]
    if bad or not wanted:  # was ignored: an empty table and a matplotlib warning
        raise RigidintError(
            f"--sizes: {', '.join(repr(b) for b in bad)} unknown (a comma list of: "
            f"{', '.join(known)})"
        )
    if args.repeat < 1:  # was an AssertionError traceback
        raise RigidintError(f"--repeat: must be >= 1, got {args.repeat}")
    out = Path(args.out)
    if not args.out.strip() or (out.exists() and not out.is_dir()):
        raise RigidintError(f"--out: {args.out!r} is not a folder")
    run_benchmark(wanted, out, args.repeat, args.big)
    return 0
