"""``rigidint stress``: the numerical-stability stress cases."""

from __future__ import annotations

import argparse

from ..studies.stress import cases, check


def add_parser(sub) -> None:
    p = sub.add_parser("stress", help="numerical-stability stress cases (slow)")
    p.add_argument("--quick", action="store_true", help="the fast subset CI runs")


def main(args: argparse.Namespace) -> int:
    bad = 0
    print(
        "| case | particles | events | stop | max rel err (per event) | max err / peak load | "
        "max residual | left | regularized | ok |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for c in cases(args.quick):
        r = check(c)
        bad += not r["ok"]
        print(
            f"| {r['case']} | {r['particles']} | {r['events']} | {r['stop']} | "
            f"{r['max_rel_err']:.1e} | {r['max_err_over_peak']:.1e} | "
            f"{r['max_residual']:.1e} | {r['left']} | "
            f"{r['regularized_solves']} | {'yes' if r['ok'] else 'NO'} |",
            flush=True,
        )
    return 1 if bad else 0
