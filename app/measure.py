"""Measure the explorer's targets: ``python -m rigidint_app.measure [--cycles N] [--no-browser]``.

1. regenerate latency: a slider change (beta, notch depth, seed) until its frame is sent
   (server), and until the new status is in the page and two animation frames later (browser);
2. frames per second while running (sent by the server, and received by the page);
3. memory over a long session: N cycles of (new seed, run to the end), process RSS and the
   page's JS heap.

The browser part needs playwright and Debian's chromium (as the browser tests do).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import viser

from .browser import FLAGS as BROWSER_FLAGS
from .browser import launch
from .explorer import build_app

#: memory figures and a forced GC for the memory-flatness measurement
FLAGS = [*BROWSER_FLAGS, "--enable-precise-memory-info", "--js-flags=--expose-gc"]

# in the page: time from the Enter key to the status text changing, then two animation frames
WATCH = """() => {
  const p = [...document.querySelectorAll('p')].find(e => / interfaces/.test(e.innerText));
  window.__t0 = null; window.__t1 = null; window.__t2 = null; window.__n = 0;
  window.__times = []; let last = p.innerText;
  document.addEventListener('keydown', e => {
    if (e.key === 'Enter') window.__t0 = performance.now();
  }, {capture: true, once: true});
  if (window.__obs) window.__obs.disconnect();
  window.__obs = new MutationObserver(() => {
    const t = performance.now();
    if (p.innerText === last) return;  // one new status text = one frame received
    last = p.innerText;
    window.__n += 1; window.__times.push(t);
    if (window.__t0 !== null && window.__t1 === null) {
      window.__t1 = t;
      requestAnimationFrame(() => requestAnimationFrame(() => {
        window.__t2 = performance.now();
      }));
    }
  });
  window.__obs.observe(p, {childList: true, subtree: true, characterData: true});
}"""


def rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def server_latency(app, trials: int = 5) -> dict[str, list[float]]:
    p = app.panel
    plans = {  # values not seen before (cells are cached per packing and beta)
        "beta": (p.beta, [round(1.21 + 0.01 * k, 2) for k in range(3 * trials)]),
        "notch": (p.notch, [2.0, 3.0, 4.0] * trials),
        "seed": (p.seed, list(range(1, 3 * trials + 1))),
    }
    out: dict[str, list[float]] = {}
    for name, (handle, values) in plans.items():
        times = []
        for v in values:
            f0 = app.sim.frames
            t0 = time.perf_counter()
            handle.value = v
            app.sim.wait_idle(30)
            assert app.sim.frames > f0
            times.append(time.perf_counter() - t0)
        out[name] = times
    return out


def browser_part(app, cycles: int) -> dict[str, object]:
    from playwright.sync_api import sync_playwright

    res: dict[str, object] = {}
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as tmp:
        ctx = launch(pw, tmp, FLAGS)
        page = ctx.pages[0] if ctx.pages else ctx.new_page()
        page.goto(f"http://127.0.0.1:{app.server.get_port()}")
        page.get_by_role("button", name="Step").wait_for(timeout=30000)
        page.wait_for_timeout(1500)
        box = page.locator(
            "xpath=//label[text()='beta']/ancestor::div"
            "[.//input[contains(@class,'mantine-NumberInput-input')]][1]"
            "//input[contains(@class,'mantine-NumberInput-input')]"
        ).first
        lat = []
        for v in [round(1.40 + 0.01 * k, 2) for k in range(9)]:  # not seen before
            page.evaluate(WATCH)
            box.fill(str(v))
            box.press("Enter")
            page.wait_for_function("() => window.__t2 !== null", timeout=10000)
            t0, t2 = page.evaluate("() => [window.__t0, window.__t2]")
            lat.append((t2 - t0) / 1000)
            app.sim.wait_idle(10)
        res["browser_latency_s"] = lat
        # frames per second while running: a long run (to 30x the w at peak), 200 events/s
        app.sim.update_scene(**{"run.w_max_over_peak": 30.0})
        app.sim.set_speed(200)
        app.sim.wait_idle(10)
        page.evaluate(WATCH)
        f0, t0 = app.sim.frames, time.perf_counter()
        app.sim.run()
        app.sim.wait_idle(120)
        dt = time.perf_counter() - t0
        times = page.evaluate("() => window.__times")
        n_events = app.sim.info()["events"]
        res["run_events"] = n_events
        res["run_s"] = dt
        res["server_fps"] = (app.sim.frames - f0) / dt
        if len(times) > 2:
            res["browser_fps"] = (len(times) - 1) / ((times[-1] - times[0]) / 1000)
        # memory over a long session: new seed, run to the end, repeat
        app.sim.set_speed(0)
        heap = []
        rss = []
        for k in range(cycles):
            app.panel.seed.value = (k + 1) % 7
            app.sim.run()
            app.sim.wait_idle(60)
            if k in (0, cycles // 2, cycles - 1):
                rss.append(rss_mib())
                page.evaluate("() => window.gc()")
                heap.append(page.evaluate("() => performance.memory.usedJSHeapSize") / 2**20)
        res["rss_mib"] = rss
        res["js_heap_mib"] = heap
        res["frames_total"] = app.sim.frames
        ctx.close()
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rigidint_app.measure", description=__doc__)
    ap.add_argument("--cycles", type=int, default=100, help="long-session cycles (default 100)")
    ap.add_argument("--no-browser", action="store_true", help="server-side numbers only")
    args = ap.parse_args(argv)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = build_app(server, autorun=False)
    app.sim.wait_idle(30)
    try:
        lat = server_latency(app)
        for name, ts in lat.items():
            print(
                f"regenerate on {name}: median {1e3 * statistics.median(ts):.0f} ms, "
                f"max {1e3 * max(ts):.0f} ms (server: change -> frame sent, {len(ts)} changes)"
            )
        if not args.no_browser:
            res = browser_part(app, args.cycles)
            bl = res["browser_latency_s"]
            print(
                f"regenerate on beta, in the browser: median {1e3 * statistics.median(bl):.0f} "
                f"ms, max {1e3 * max(bl):.0f} ms (Enter -> new status + 2 animation frames)"
            )
            print(
                f"running ({res['run_events']} events at 200 events/s, {res['run_s']:.1f} s): "
                f"{res['server_fps']:.1f} frames/s sent, "
                f"{res.get('browser_fps', float('nan')):.1f} frames/s received by the page"
            )
            print(
                f"memory over {args.cycles} cycles (new seed + full run each): RSS "
                + " -> ".join(f"{x:.0f}" for x in res["rss_mib"])
                + " MiB; page JS heap "
                + " -> ".join(f"{x:.1f}" for x in res["js_heap_mib"])
                + f" MiB; {res['frames_total']} frames in all"
            )
    finally:
        app.close()
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
