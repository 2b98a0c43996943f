"""Measure the 3D explorer in headless Chromium (software WebGL): ``python tests/measure3d.py
{browser,render} [--side 11.2] [--geometry chords|power] [--changes 10]`` (a harness beside
the tests).

The scene is a real 3D packing (geom3d's pack_spheres, Fuller grading) of a cube of ``side`` in
with its chord or power facets; the events are tests/synthetic3d.py's stand-in (one facet cracks
per event, no solve), so what is timed is the explorer's: the session's frames, the view's
meshes, the websocket and the page's drawing.

- updates shown per second while running (distinct status texts the page shows, seen by a
  MutationObserver), at the explorer's default speed and as fast as the events come;
- the time from a control's change to the page's next frame on screen (its status changed,
  plus two animation frames): Step, the event slider, the section plane, "Cracks only";
- ``render``: the canvas' frames per second at event 20 with every layer, only the spheres,
  only the force levels, or nothing shown (a tiny node toggles 20 times a second).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time

import numpy as np
import synthetic3d as s3
from measure import RAF_RATE, WATCH, _page, _viewer

import rigidint


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/measure3d.py", description=__doc__)
    ap.add_argument("what", choices=("browser", "render"))
    ap.add_argument("--side", type=float, default=11.2)
    ap.add_argument("--geometry", default="chords", choices=("chords", "power"))
    ap.add_argument("--changes", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=8.0)
    args = ap.parse_args(argv)
    import rigidint_app.explorer
    import rigidint_app.session
    from playwright.sync_api import sync_playwright
    from rigidint_app.explorer import build_app, default_scene_name
    from rigidint_app.page import make_server

    class Sim(s3.PackedSimulation):
        side, geometry, events_max = args.side, args.geometry, 100000

    t0 = time.perf_counter()
    spec = s3.packed_specimen(args.side, args.geometry)
    print(
        f"{args.geometry}, cube of {args.side:g} in: {spec.packing.n} spheres, {spec.m} facets "
        f"(packed in {time.perf_counter() - t0:.1f} s)"
    )
    rigidint_app.session.Simulation = Sim
    rigidint_app.explorer.Simulation = Sim
    server = make_server("127.0.0.1", 0)
    app = build_app(server, scene=s3.scene3d(rigidint.load_scene(default_scene_name())))
    try:
        with sync_playwright() as pw, tempfile.TemporaryDirectory() as tmp:
            ctx, page, t_open = _page(pw, tmp, f"http://127.0.0.1:{server.get_port()}", 120000)
            page.wait_for_function(
                "() => [...document.querySelectorAll('p')]"
                ".some(e => /Event 0 of/.test(e.innerText))",
                timeout=120000,
            )
            print(
                f"  panel and first status {time.perf_counter() - t_open:.1f} s after the page "
                "was asked for"
            )
            v = _viewer(app)
            s = v.session
            s.wait_idle(60)
            page.wait_for_timeout(2000)
            if args.what == "render":
                render(server, page, v)
                return 0
            for speed in (s.speed, 0.0):
                s.set_speed(speed)
                page.evaluate(WATCH)
                s.run()
                time.sleep(args.seconds)
                s.pause()
                s.wait_idle(60)
                times = page.evaluate("() => window.__times")
                n = len(times)
                rate = (n - 1) / ((times[-1] - times[0]) / 1000) if n > 2 else float("nan")
                print(
                    f"  running at {speed:g} events/s (0: as fast as they come): {n} updates "
                    "shown, "
                    f"{rate:.1f} per second; page frame {1e3 * v.pacer.page_frame_s:.0f} ms, "
                    f"session {s.frame_fps:.1f} frames/s at most, event {s.info()['shown']}"
                )
            panel = v.panel
            assert panel.section is not None

            def step() -> None:
                s.step()

            k = [0]

            def slider() -> None:
                k[0] += 1
                panel.event.value = max(1, s.info()["shown"] - 3 * (k[0] % 2) - 1)

            def section() -> None:
                k[0] += 1
                panel.section.value = 20 * (k[0] % 3)

            def only() -> None:
                panel.cracks_only.value = not panel.cracks_only.value

            for name, change in (
                ("Step", step),
                ("event slider", slider),
                ("section plane", section),
                ("cracks only", only),
            ):
                lat = []
                for _ in range(args.changes):
                    s.wait_idle(30)
                    page.wait_for_timeout(300)
                    page.evaluate(WATCH)
                    page.evaluate("() => { window.__t0 = performance.now(); }")
                    t_0 = page.evaluate("() => window.__t0")
                    change()
                    try:
                        page.wait_for_function("() => window.__t2 !== null", timeout=10000)
                    except Exception:
                        lat.append(float("inf"))
                        continue
                    lat.append((page.evaluate("() => window.__t2") - t_0) / 1000)
                print(
                    f"  {name}: change -> on screen median {1e3 * statistics.median(lat):.0f} ms, "
                    f"max {1e3 * max(lat):.0f} ms ({len(lat)} changes)"
                )
            ctx.close()
    finally:
        app.close()
        server.stop()
    return 0


def render(server, page, v) -> None:
    tick = server.scene.add_line_segments(
        "/measure/tick", np.zeros((1, 2, 3), np.float32), (255, 255, 255), thickness=1.0
    )
    v.session.step(20)
    v.session.wait_idle(60)
    page.wait_for_timeout(3000)
    view = v.view
    d = view.drawn
    print(
        f"  event 20: {[len(d[f'band{k}']) for k in range(3)]} facets in the force levels, "
        f"{len(d['cracks'])} cracked"
    )
    layers = {
        "spheres": [view.spheres, *view.cells],
        "levels": list(view.bands),
        "cracks": [view.cracks],
        "frame": list(view.frame_nodes),
    }
    for config in ("all", "only spheres", "only levels", "nothing"):
        for name, hs in layers.items():
            for h in hs:
                if h is not None:
                    h.visible = config == "all" or config == "only " + name
        page.wait_for_timeout(1500)
        stop = threading.Event()

        def pump(stop=stop) -> None:
            k = 0
            while not stop.is_set():
                tick.visible = bool(k % 2)
                k += 1
                time.sleep(0.05)

        th = threading.Thread(target=pump, daemon=True)
        th.start()
        rates = [page.evaluate(RAF_RATE) for _ in range(3)]
        stop.set()
        th.join()
        print(f"  {config:12s}: {statistics.median(rates):5.1f} canvas frames/s", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
