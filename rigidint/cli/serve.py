"""``rigidint serve [SCENE] [--host H] [--port P] [--sessions private|shared] [--token T]``.

A thin adapter: the explorer lives in the ``rigidint_app`` package (the repo's app/ folder) and is
imported only when the command runs, so the solver never imports viser. Its arguments are defined
here once; ``python -m rigidint_app`` uses the same ``add_arguments``.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scene", nargs="?", help="a packaged scene's name or a TOML file (default: the paper's)"
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default: 8080; busy: the next)")
    p.add_argument(
        "--sessions",
        choices=("private", "shared"),
        default="private",
        help="private (default): each browser tab runs its own simulation; shared: one that "
        "every browser follows (a demo; the first browser may lock the controls)",
    )
    p.add_argument(
        "--token",
        help="a browser must give this token before it sees anything (required, and generated "
        "when not given, for a --host other than loopback)",
    )


def add_parser(sub) -> None:
    add_arguments(sub.add_parser("serve", help="open the browser explorer on a scene"))


def main(args: argparse.Namespace) -> int:
    from rigidint_app.explorer import serve

    return serve(args)
