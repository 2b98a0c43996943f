"""The explorer: one viser server, one shared simulation, a view and a panel.

Every browser that connects sees the same simulation (the classroom case): the same scene, run
and shown event, the same panel values. Each browser keeps its own camera (zoom, pan) and gets
its own downloads. A browser that leaves costs nothing: no state is kept per browser.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import viser

from rigidint.errors import RigidintError
from rigidint.scene import Scene, load_scene

from .panel import Panel
from .simulation import Frame, Simulation
from .view import View

#: the packaged scene the explorer opens when none is named
DEFAULT_SCENE = "paper1987"


@dataclass
class App:
    server: viser.ViserServer
    sim: Simulation
    view: View
    panel: Panel

    def on_frame(self, frame: Frame) -> None:
        with self.server.atomic():
            self.view.update(frame)
            self.panel.update(frame)

    def close(self) -> None:
        """Stop the worker (the caller owns the server)."""
        self.sim.close()


def open_scene(scene_path: str | Path | None) -> Scene:
    return load_scene(DEFAULT_SCENE if scene_path is None else scene_path)


def build_app(
    server: viser.ViserServer,
    scene_path: str | Path | None = None,
    *,
    scene: Scene | None = None,
    autorun: bool = True,
    speed: float = 20.0,
    fps: float = 30.0,
) -> App:
    """Set up the explorer on ``server`` and start its solver worker (default: the paper's scene).

    ``autorun=False`` starts paused at event 0 (tests); ``speed`` is in events per second.
    Returns once the first frame is sent; a scene that cannot be built raises RigidintError.
    """
    scene = scene or open_scene(scene_path)
    sim = Simulation(scene, fps=fps, speed=speed, autorun=autorun)
    view = View(server)
    panel = Panel(server, sim)
    app = App(server, sim, view, panel)
    sim.on_frame = app.on_frame
    sim.start()
    if not sim.wait_frames(1, timeout=60.0):  # the camera fits the specimen before a browser comes
        error = sim.info()["error"]
        sim.close()
        raise RigidintError(error or "the specimen took more than 60 s to build")
    return app


def serve(args: argparse.Namespace) -> int:
    """Run the explorer until Ctrl-C."""
    import time

    scene = open_scene(args.scene)  # a bad scene fails here, before a server starts
    server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    try:
        app = build_app(server, scene=scene)
    except BaseException:
        server.stop()
        raise
    local = args.host in ("127.0.0.1", "localhost", "0.0.0.0", "::")
    url = f"http://{'localhost' if local else args.host}:{server.get_port()}"
    where = f" (listening on {args.host})" if args.host in ("0.0.0.0", "::") else ""
    print(f"rigidint explorer: {url}{where}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        app.close()
        server.stop()
    return 0


def main(argv: list[str] | None = None) -> int:
    from rigidint.cli.serve import add_arguments

    ap = argparse.ArgumentParser(
        prog="python -m rigidint_app", description="rigidint browser explorer"
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    try:
        return serve(args)
    except RigidintError as e:
        print(f"rigidint: error: {e}", flush=True)
        return 2
