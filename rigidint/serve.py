"""``rigidint serve [SCENE] [--host 127.0.0.1] [--port 8080]``: the browser explorer.

A thin adapter: the explorer lives in the ``app`` package and is imported only when the command
runs, so the solver never imports viser.
"""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser("serve", help="open the browser explorer on a scene")
    p.add_argument("scene", nargs="?", help="scene file (TOML); default: the paper's specimen")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default: 8080; busy: the next)")


def main(args: argparse.Namespace) -> int:
    from app.explorer import serve

    return serve(args)
