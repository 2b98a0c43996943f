"""The explorer in a real headless Chromium (Debian's, through playwright; see VISER.md).

These must run in CI, so a missing playwright or chromium fails them instead of skipping them
(``pip install -e ".[test]"`` and ``apt-get install chromium``, as .ci/run does).
"""

from __future__ import annotations

import io
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import playwright.sync_api as sync_api
import pytest
from rigidint_app.browser import CHROMIUM, launch


def _paper_counts() -> tuple[int, int]:
    """(kept particles, interfaces) of the default scene, from the solver itself."""
    from pathlib import Path

    from rigidint.model.pipeline import build
    from rigidint.scene import load_scene

    spec = build(load_scene(Path(__file__).resolve().parents[1] / "scenes" / "paper1987.toml"))
    return spec.n_kept, spec.m


KEPT, INTERFACES = _paper_counts()


pytestmark = pytest.mark.browser

HIDE_NOTICES = ".mantine-Notifications-root{display:none !important}"
CELL_RGB = np.array([211, 202, 180])  # a carrying particle's cell, as measured on screen
SCREENSHOT = Path(__file__).resolve().parent.parent / "docs" / "explorer.png"


@pytest.fixture(scope="module")
def playwright():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} missing: apt-get install chromium (.ci/run does)")
    with sync_api.sync_playwright() as pw:
        yield pw


@pytest.fixture
def browser(playwright, app):
    """A fresh browser per test, closed before the app's server stops (else stop() waits 6 s
    for the browser's idle connections)."""
    with tempfile.TemporaryDirectory() as tmp:
        ctx = launch(playwright, tmp, accept_downloads=True)
        yield ctx
        ctx.close()


def open_page(browser, app):
    page = browser.new_page()
    page.goto(f"http://127.0.0.1:{app.server.get_port()}")
    page.get_by_role("button", name="Step").wait_for(timeout=15000)
    page.add_style_tag(content=HIDE_NOTICES)
    page.wait_for_function(
        """() => {
            const cs = [...document.querySelectorAll('canvas')];
            const c = cs.sort((a, b) => b.width * b.height - a.width * a.height)[0];
            for (let e = c; e; e = e.parentElement)
                if (parseFloat(getComputedStyle(e).opacity) < 1) return false;
            return c.width > 100;
        }""",
        timeout=15000,
    )
    return page


def canvas_rgb(page) -> np.ndarray:
    """The largest canvas (the 3D view) as an (H, W, 3) image."""
    import imageio.v3 as iio

    canvases = page.locator("canvas")
    sizes = [canvases.nth(k).evaluate("c => c.width * c.height") for k in range(canvases.count())]
    png = canvases.nth(int(np.argmax(sizes))).screenshot()
    return iio.imread(io.BytesIO(png))[..., :3].astype(int)


def cell_fraction(img: np.ndarray) -> float:
    return float((np.abs(img - CELL_RGB).max(axis=-1) < 24).mean())


def status(page) -> str:
    return page.locator("p").filter(has_text=re.compile(r"\d+ interfaces")).first.inner_text()


def interfaces(text: str) -> int:
    return int(re.search(r"(\d+) interfaces", text).group(1))


def wait_status(page, pattern, timeout: float = 10.0) -> str:
    """The status text once it matches ``pattern`` (a regex or a predicate), or at the timeout."""
    ok = pattern if callable(pattern) else (lambda t: re.search(pattern, t))
    end = time.monotonic() + timeout
    while True:
        text = status(page)
        if ok(text) or time.monotonic() > end:
            return text
        time.sleep(0.1)


def number_input(page, label: str):
    return page.locator(
        f"xpath=//label[text()='{label}']/ancestor::div"
        "[.//input[contains(@class,'mantine-NumberInput-input')]][1]"
        "//input[contains(@class,'mantine-NumberInput-input')]"
    ).first


def settle(page, seconds: float = 0.6) -> None:
    page.wait_for_timeout(seconds * 1000)  # SwiftShader draws the last update


def _events_with_a_red_band(n_min: int = 40, n_max: int = 120) -> int:
    """The first event count from n_min on after which a few interfaces stand at >= 80 %."""
    from rigidint.model.pipeline import build, make_engine
    from rigidint.scene import load_scene

    scene = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "paper1987.toml")
    eng = make_engine(scene, build(scene))
    for k in range(1, n_max + 1):
        eng.step()
        if k >= n_min and np.sum(eng.state_at(k).ratio >= 0.8) >= 3:
            return k
    raise AssertionError("no state with a >= 80 % band in the first events")


def test_page_shows_the_particles_and_the_status(browser, app):
    k = _events_with_a_red_band()
    app.sim.step(k)  # something to look at in the screenshot
    assert app.sim.wait_idle(10)
    page = open_page(browser, app)
    assert re.search(
        rf"{KEPT} particles.*{INTERFACES} interfaces", wait_status(page, f"{k} events"), re.S
    )
    settle(page)
    img = canvas_rgb(page)
    assert cell_fraction(img) > 0.25  # the cells cover a good part of the view
    red = (img[..., 0] > 180) & (img[..., 1] < 60) & (img[..., 2] < 60)
    assert red.sum() > 50  # the >= 80 % band is drawn
    SCREENSHOT.parent.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOT))
    page.close()


def test_beta_changes_the_interface_count_and_the_picture(browser, app):
    page = open_page(browser, app)
    settle(page)
    before = canvas_rgb(page)
    box = number_input(page, "beta")
    box.fill("1.35")
    box.press("Enter")
    n = interfaces(wait_status(page, lambda t: interfaces(t) != INTERFACES))
    assert n != INTERFACES and n == app.sim.info()["interfaces"]
    assert app.sim.info()["runs"]["packing"] == 1  # beta does not repack
    settle(page)
    after = canvas_rgb(page)
    assert np.abs(after - before).max(axis=-1).astype(bool).mean() > 0.01
    page.close()


def test_step_adds_exactly_one_event_and_the_plots_get_it(browser, app):
    page = open_page(browser, app)
    plot = page.locator(".uplot", has_text="Load P vs displacement w").first
    plot.scroll_into_view_if_needed()
    settle(page, 0.3)
    before = plot.screenshot()
    page.get_by_role("button", name="Step").click()
    text = wait_status(page, r"\b1 events")
    assert re.search(r"\b1 events", text)
    assert app.sim.wait_idle(10)
    assert len(app.sim.history()) == 1
    assert len(app.panel.plot_P.data[0]) == 4
    assert number_input(page, "Event").input_value() == "1"
    settle(page, 0.3)
    assert plot.screenshot() != before  # the curve now has its first secant
    with page.expect_download(timeout=10000) as dl:  # and the export has it too
        page.get_by_role("button", name="Curve (CSV)").click()
    rows = Path(dl.value.path()).read_text().splitlines()
    assert rows[0].startswith("event,w,P_peak") and len(rows) == 2
    page.close()


def test_a_second_browser_sees_the_same_state_and_may_leave(browser, app):
    a = open_page(browser, app)
    b = open_page(browser, app)
    for _ in range(2):
        a.get_by_role("button", name="Step").click()
        wait_status(a, r"events")
    assert re.search(r"\b2 events", wait_status(b, r"\b2 events"))
    assert number_input(b, "Event").input_value() == "2"
    box = number_input(b, "Notch depth (in)")
    box.fill("2")
    box.press("Enter")
    wait_status(a, r"\b0 events")
    assert number_input(a, "Notch depth (in)").input_value() == "2"
    assert app.sim.info()["runs"] == {"packing": 1, "network": 1, "specimen": 2}
    app.sim.set_speed(100)  # the paper's 107 events in about a second
    a.get_by_role("button", name="Run").click()
    wait_status(b, "running")
    assert not app.sim.info()["finished"]
    b.close()  # leaves mid-run
    assert app.sim.wait_idle(30)
    assert app.sim.info()["finished"] and not app.sim.info()["error"]
    assert re.search(r"finished", wait_status(a, "finished"))
    assert len(app.server.get_clients()) == 1
    a.close()
