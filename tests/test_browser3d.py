"""The 3D explorer in a real headless Chromium (software WebGL), on a lattice prism of
tests/synthetic3d.py: fitted at several windows, the panel's Step and status, what the nodes
hold against the state at the shown event, clicks on a sphere and on a facet, the section
plane and "cracks only". Few and fast (they run in CI); they fail, never skip, without a
browser (as tests/test_browser.py)."""

from __future__ import annotations

import numpy as np
import pytest
import synthetic3d as s3
import test_browser as tb
from rigidint_app.explorer import default_scene_name
from rigidint_app.meshes3d import section_z

import rigidint

pytestmark = pytest.mark.browser

playwright, chromium, browser = tb.playwright, tb.chromium, tb.browser  # (the fixtures)


class Chords(s3.FakeSimulation):
    polygons = False  # (chord facets: the spheres are drawn)


def explorer3d(simulation):
    """An explorer whose scene is a 3D one, on the synthetic lattice's stand-in simulation."""
    with pytest.MonkeyPatch.context() as mp:
        import rigidint_app.explorer
        import rigidint_app.session

        mp.setattr(rigidint_app.session, "Simulation", simulation)
        mp.setattr(rigidint_app.explorer, "Simulation", simulation)
        scene = s3.scene3d(rigidint.load_scene(default_scene_name()))
        srv = tb.Server(scene=scene)
        yield srv
        srv.close()


@pytest.fixture(scope="module")
def server3d():
    """Chords: spheres drawn as one instanced mesh."""
    yield from explorer3d(Chords)


@pytest.fixture(scope="module")
def cells3d():
    """Power facets: the cells drawn."""
    yield from explorer3d(s3.FakeSimulation)


def screen_of(page, v):
    """A function (x, y, z) in -> (x, y) CSS px on the page, from the viewer's camera."""
    canvases = page.locator("canvas")
    sizes = [canvases.nth(k).evaluate("c => c.width * c.height") for k in range(canvases.count())]
    box = canvases.nth(int(np.argmax(sizes))).bounding_box()
    cam = v.target.camera
    pos, look = np.asarray(cam.position), np.asarray(cam.look_at)
    f = (look - pos) / np.linalg.norm(look - pos)
    r = np.cross(f, np.asarray(cam.up_direction))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    T = np.tan(cam.fov / 2)
    aspect = box["width"] / box["height"]

    def to_screen(p) -> tuple[float, float]:
        q = np.asarray(p, float) - pos
        d = q @ f
        sx, sy = (q @ r) / d / (T * aspect), (q @ u) / d / T
        return box["x"] + box["width"] / 2 * (1 + sx), box["y"] + box["height"] / 2 * (1 - sy)

    return to_screen


def content_box(img: np.ndarray) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1) of what differs from the background (the canvas' corner colour)."""
    bg = img[2, 2]
    mask = np.abs(img - bg).max(axis=-1) > 40
    ys = np.flatnonzero(mask.mean(axis=1) > 0.01)
    xs = np.flatnonzero(mask.mean(axis=0) > 0.01)
    if not len(ys) or not len(xs):
        return None
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())


def fit_error(img: np.ndarray, top: float) -> str:
    """ "" when the prism is whole in the free part (the top ``top`` of the canvas), centred
    within 5 % and filling at least 75 % of it in one direction."""
    img = img[: int(round(img.shape[0] * top))]
    box = content_box(img)
    if box is None:
        return "nothing drawn"
    x0, y0, x1, y1 = box
    h, w = img.shape[:2]
    if x0 <= 1 or y0 <= 1 or x1 >= w - 2 or y1 >= h - 2:
        return f"cut at the border: {box} in {w} x {h}"
    if abs((x0 + x1) / 2 - w / 2) > 0.05 * w or abs((y0 + y1) / 2 - h / 2) > 0.05 * h:
        return f"not centred: {box} in {w} x {h}"
    fill = max((x1 - x0) / w, (y1 - y0) / h)
    return "" if fill >= 0.75 else f"not fitted: fills {fill:.2f} ({box} in {w} x {h})"


def test_the_prism_is_fitted_at_every_window(browser, cells3d):
    for size in ((1400, 900), (800, 600), (390, 844)):
        page, v = tb.open_page(browser, cells3d, size=size)
        tb.wait_for(lambda v=v: v.layout is not None, 20, "the page's layout report")
        problem = [""]

        def fits(page=page, v=v, problem=problem) -> bool:
            problem[0] = fit_error(tb.canvas_rgb(page), v.layout.top)
            return not problem[0]

        try:
            tb.wait_for(fits, 20, f"the prism to fit at {size}")
        except AssertionError:
            raise AssertionError(f"{size}: {problem[0]}") from None
        page.close()


def test_step_pick_section_and_cracks_only(browser, server3d):
    page, v = tb.open_page(browser, server3d, size=(1400, 900))
    s = v.session
    tb.wait_status(page, r"Event 0 of 1\b")
    s.step(39)
    tb.step_button(page).click()  # (the 40th, from the page)
    tb.wait_status(page, r"Event 40 of 40\b")
    assert s.wait_idle(20)
    tb.wait_for(lambda: v.caught_up, 20, "the newest frame sent")
    f = s.last_frame
    sim = type(s.simulation)(f.scene)  # (an independent one of the same kind)
    for _ in range(40):
        sim.step()
    state = sim.state(40)
    spec = f.spec
    d = v.view.drawn
    from rigidint.model.cells import force_levels

    for b, ids in enumerate(force_levels(state.ratio, state.cracked, state.gone)):
        assert np.array_equal(d[f"band{b}"], ids)
    assert np.array_equal(d["cracks"], np.flatnonzero(state.cracked))
    assert np.array_equal(d["now"], sim.events[-1].cracked)
    # a click on a front sphere's centre selects it
    tb.settled_canvas(page)
    to_screen = screen_of(page, v)
    x = spec.packing.x
    front = np.flatnonzero(x[:, 2] == x[:, 2].max())
    p = front[np.argmin(np.linalg.norm(x[front, :2] - [3.0, 4.5], axis=1))]
    page.mouse.click(*to_screen(x[p]))
    tb.wait_for(lambda: v.selection is not None and v.selection.id == p, 20, f"sphere {p}")
    assert v.selection.kind == "particle"
    page.get_by_text(f"Sphere {p} at event 40").wait_for(timeout=10000)
    # a click on a cracked facet of the front layer, near its front edge, selects it
    net = spec.network
    q = next(
        int(q)
        for q in d["cracks"]
        if abs(net.n[q, 1]) == 1 and net.c[q, 2] == x[:, 2].max() and 1 < net.c[q, 0] < 5
    )
    page.mouse.click(*to_screen(net.c[q] + [0.0, 0.0, 0.4]))
    tb.wait_for(lambda: v.selection == tb_pick("interface", q), 20, f"facet {q}")
    page.get_by_text(f"Facet {q} between spheres").wait_for(timeout=10000)
    # the section plane: half of the depth cut away, from the page's number box
    before = tb.settled_canvas(page)
    box = tb.number_box(page, "Section")
    box.fill("50")
    box.press("Enter")
    zc = section_z(spec, 0.5)
    tb.wait_for(lambda: d.get("section") == zc, 20, "the section")
    want = np.flatnonzero(x[:, 2] <= zc)
    assert np.array_equal(d["spheres"], want) and len(want) == len(x) // 2
    assert all((net.c[d[f"band{b}"], 2] <= zc).all() for b in range(3))
    assert (net.c[d["cracks"], 2] <= zc).all() and len(d["cracks"]) < int(state.cracked.sum())
    after = tb.settled_canvas(page)
    assert (np.abs(after - before).max(axis=-1) > 40).mean() > 0.02  # the picture changed
    # cracks only: no spheres, no force levels, the cracks behind the plane
    page.get_by_label("Cracks only").check()
    tb.wait_for(lambda: not d["layers"]["cells"], 20, "cracks only")
    assert len(d["spheres"]) == 0 and all(len(d[f"band{b}"]) == 0 for b in range(3))
    assert not v.view.spheres.visible and v.view.cracks.visible


def tb_pick(kind: str, q: int):
    from rigidint_app.inspect import Pick

    return Pick(kind, q)
