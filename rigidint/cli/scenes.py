"""``rigidint scenes``: the packaged scenes, by name, with their titles."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    sub.add_parser("scenes", help="list the packaged scenes (use a name wherever a scene goes)")


def main(args: argparse.Namespace) -> int:
    from ..api import scenes
    from ..scene import gallery

    files = gallery()
    width = max(map(len, files), default=0)
    for name, title in scenes().items():
        print(f"{name.ljust(width)}  {title}")
    return 0
