"""The explorer's logic without a browser: build_app on a real viser server (port 0)."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import viser
from rigidint_app import build_app
from rigidint_app.export import curve_csv, picture_svg
from rigidint_app.panel import curve_data, nice_ceiling
from rigidint_app.view import unlit_glb

from rigidint.errors import RigidintError


def _paper_counts() -> tuple[int, int]:
    """(kept particles, interfaces) of the default scene, from the solver itself."""
    from pathlib import Path

    from rigidint.model.pipeline import build
    from rigidint.scene import load_scene

    spec = build(load_scene(Path(__file__).resolve().parents[1] / "scenes" / "paper1987.toml"))
    return spec.n_kept, spec.m


KEPT, INTERFACES = _paper_counts()


def test_builds_the_paper_specimen_paused_at_event_0(app):
    info = app.sim.info()
    assert (info["particles"], info["interfaces"], info["events"]) == (KEPT, INTERFACES, 0)
    assert info["runs"] == {"packing": 1, "network": 1, "specimen": 1}
    assert app.view.sent["cells"] == 1
    assert app.server.get_port() > 0
    assert f"{INTERFACES} interfaces" in app.panel.status.content


def test_step_adds_exactly_one_event_and_the_plots_get_it(app):
    app.panel.step._impl.update_cb[0](None)  # what a click does
    assert app.sim.wait_idle(10)
    hist = app.sim.history()
    assert len(hist) == 1
    w, P, mark = app.panel.plot_P.data
    assert len(w) == 4 and P[1] == pytest.approx(hist[0].P_peak)  # (0, 0), peak, after, pad
    assert P[2] == pytest.approx(hist[0].P_after)
    assert np.isfinite(mark[1:3]).all() and np.isnan(mark[[0, 3]]).all()  # the shown event
    assert (app.panel.event.max, app.panel.event.value) == (1, 1)
    app.sim.step(2)
    assert app.sim.wait_idle(10)
    assert len(app.sim.history()) == 3
    assert len(app.panel.plot_E.data[0]) == 5


def test_beta_rebuilds_the_network_not_the_packing(app):
    app.panel.beta.value = 1.3  # through the slider's callback, as a browser's change
    assert app.sim.wait_idle(10)
    info = app.sim.info()
    assert info["runs"] == {"packing": 1, "network": 2, "specimen": 2}
    assert info["interfaces"] != INTERFACES
    assert f"{info['interfaces']} interfaces" in app.panel.status.content
    assert app.view.sent["cells"] == 2  # new cells (they depend on beta)


def test_notch_rebuilds_only_the_specimen_and_seed_everything(app):
    app.panel.notch.value = 2.0
    assert app.sim.wait_idle(10)
    assert app.sim.info()["runs"] == {"packing": 1, "network": 1, "specimen": 2}
    app.panel.seed.value = 3
    assert app.sim.wait_idle(10)
    assert app.sim.info()["runs"] == {"packing": 2, "network": 2, "specimen": 3}


def test_invalid_value_is_refused_and_reverted(app):
    with pytest.raises(RigidintError, match="d_min"):
        app.sim.update_scene(**{"particles.d_min": 2.0})
    app.panel.d_min.value = 1.5  # valid (d_max = 1.6)
    assert app.sim.wait_idle(10)
    app.panel.d_max.value = 1.0  # below d_min: refused
    assert app.sim.wait_idle(10)
    assert app.panel.d_max.value == app.sim.scene.get("particles.d_max") == 1.6
    assert "d_min" in app.sim.info()["error"]
    assert app.sim.scene.get("particles.d_min") == 1.5  # the valid change stays


def test_a_scene_that_cannot_be_built_keeps_the_old_one(app):
    app.sim.update_scene(**{"specimen.height": 1.0})  # valid values, but no specimen
    assert app.sim.wait_idle(10)
    info = app.sim.info()
    assert "does not fit" in info["error"] and info["reverts"] == 1
    assert app.sim.scene.get("specimen.height") == 16.0 and info["interfaces"] == INTERFACES
    app.panel.beta.value = 1.3  # the next change builds on the scene on screen
    assert app.sim.wait_idle(10)
    assert not app.sim.info()["error"] and app.sim.info()["interfaces"] != INTERFACES


def test_a_change_during_a_run_cancels_it_and_restarts(app):
    app.sim.set_speed(50)
    app.sim.run()
    time.sleep(0.3)
    gen = app.sim.info()["generation"]
    assert 0 < len(app.sim.history()) < 40
    app.panel.beta.value = 1.25
    time.sleep(0.15)
    info = app.sim.info()
    assert info["generation"] == gen + 1 and info["running"] and not info["error"]
    assert len(app.sim.history()) < 15  # restarted from event 0
    app.sim.pause()
    assert app.sim.wait_idle(10)


def test_frames_are_throttled_while_every_event_is_computed(app):
    app.sim.set_speed(0)  # as fast as the solver goes
    f0 = app.sim.frames
    t0 = time.perf_counter()
    app.sim.run()
    assert app.sim.wait_idle(60)
    dt = time.perf_counter() - t0
    info = app.sim.info()
    assert info["finished"] and info["stop_reason"] == "w_max"
    n = info["events"]
    frames = app.sim.frames - f0
    assert n > 50
    assert frames <= dt * app.sim.fps + 3
    assert app.panel.event.value == n  # the last frame shows the last event


def test_show_any_computed_event(app):
    app.sim.step(12)
    assert app.sim.wait_idle(10)
    hist = app.sim.history()
    app.panel.event._impl.value = 5
    app.sim.show(5)
    assert app.sim.wait_idle(10)
    f = app.sim.last_frame
    assert f.shown == 5 and not app.sim.info()["running"]
    assert f.state.cracked.sum() == sum(len(ev.cracked) for ev in hist[:5])
    assert app.panel.plot_P.data[2][10] == pytest.approx(hist[4].P_after)
    app.sim.reset()
    assert app.sim.wait_idle(10)
    assert len(app.sim.history()) == 0 and app.sim.last_frame.shown == 0


def test_exports(app):
    app.sim.step(8)
    assert app.sim.wait_idle(10)
    f = app.sim.last_frame
    csv = curve_csv(f).decode().splitlines()
    assert csv[0].startswith("event,w,P_peak,P_after") and len(csv) == 9
    svg = ET.fromstring(picture_svg(f))
    ns = "{http://www.w3.org/2000/svg}"
    assert len(svg.findall(f".//{ns}polygon")) == sum(len(p) >= 3 for p in f.cells.polygons)
    cracks = svg.find(f".//{ns}g[@id='cracks']")
    assert len(cracks) == len(f.lines.cracks) > 0


def test_cell_mesh_is_unlit_glb(app):
    import trimesh

    m = trimesh.Trimesh(vertices=np.eye(3), faces=[[0, 1, 2]], vertex_colors=[[255, 0, 0, 255]] * 3)
    glb = unlit_glb(m)
    assert glb[:4] == b"glTF" and struct.unpack_from("<I", glb, 8)[0] == len(glb)
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    assert "KHR_materials_unlit" in doc["materials"][0]["extensions"]
    trimesh.load(trimesh.util.wrap_as_stream(glb), file_type="glb")  # still a valid GLB


def test_curve_helpers():
    assert nice_ceiling(1432 * 1.05) == 2000.0 and nice_ceiling(0.0) == 1.0
    assert nice_ceiling(3.0) == 3.0 and nice_ceiling(0.051) == 0.075

    class F:
        history = ()
        shown = 0

    w, P, mark = curve_data(F())  # type: ignore[arg-type]
    assert w.tolist() == [0.0, 1.0] and mark[0] == 0.0 and np.isnan(P[1])


def test_solver_does_not_import_the_app():
    code = (
        "import sys, rigidint.cli.main, rigidint.cli.serve; "
        "rigidint.cli.main.parser().parse_args(['serve', '--port', '0']); "
        "print('rigidint_app' in sys.modules, 'viser' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
    out = subprocess.run(
        [sys.executable, "-m", "rigidint_app", "--help"], capture_output=True, text=True, check=True
    )
    assert "--host" in out.stdout and "--port" in out.stdout


def test_cracks_are_sent_in_chunks_and_rebuilt_when_going_back(app):
    from rigidint_app.view import CRACK_CHUNK

    app.sim.step(60)
    assert app.sim.wait_idle(10)
    v, f = app.view, app.sim.last_frame
    n = len(f.lines.cracked)
    assert len(v._chunks) == n // CRACK_CHUNK and len(v._tail) == n % CRACK_CHUNK
    assert np.array_equal(np.union1d(v._frozen, v._tail), f.lines.cracked)
    app.sim.show(3)
    assert app.sim.wait_idle(10)
    n3 = len(app.sim.last_frame.lines.cracked)
    assert len(v._chunks) == n3 // CRACK_CHUNK and len(v._tail) == n3 % CRACK_CHUNK


def test_cell_classes_mark_particles_that_left(app):
    from rigidint_app.layers import cell_classes, cell_vertex_colors

    f = app.sim.last_frame
    active = f.spec.kept.copy()
    gone = np.flatnonzero(active)[:5]
    active[gone] = False
    cls = cell_classes(f.spec, active)
    assert set(cls[gone]) == {"left"}
    edge = np.setdiff1d(np.concatenate([f.spec.top, f.spec.bottom]), gone)
    assert set(cls[edge]) == {"edge_particle"}
    colors = cell_vertex_colors(f.cells, cls)
    left_rgb = colors[np.isin(f.cells.owner, gone)][:, :3]
    assert len(np.unique(left_rgb, axis=0)) == 1


def test_fuller_preset_fixes_the_width_and_back(app):
    app.panel.gradation.value = "fuller"
    assert app.sim.wait_idle(20)
    info, sc = app.sim.info(), app.sim.scene
    assert not info["error"], info["error"]
    assert sc.get("specimen.width") != "auto" and sc.get("particles.gradation") == "fuller"
    assert not app.panel.d_max.disabled and info["particles"] > KEPT
    app.panel.d_max.value = 1.2  # a Fuller input now changes the packing
    assert app.sim.wait_idle(20)
    assert app.sim.info()["runs"]["packing"] == 3
    app.panel.gradation.value = "paper1987"
    assert app.sim.wait_idle(20)
    assert app.sim.scene.get("specimen.width") == "auto" and app.panel.d_max.disabled
    assert app.sim.info()["particles"] == KEPT


def test_a_scene_that_cannot_be_built_fails_build_app_at_once(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[specimen]\nheight = 1.0\n")
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        t0 = time.perf_counter()
        with pytest.raises(RigidintError, match="does not fit"):
            build_app(server, bad)
        assert time.perf_counter() - t0 < 10
    finally:
        server.stop()


def test_cells_are_kept_for_a_beta_seen_before(app):
    app.panel.beta.value = 1.3
    assert app.sim.wait_idle(10)
    cells13 = app.sim.last_frame.cells
    app.panel.beta.value = 1.2
    assert app.sim.wait_idle(10)
    app.panel.beta.value = 1.3
    assert app.sim.wait_idle(10)
    assert app.sim.last_frame.cells is cells13
    assert app.sim.info()["runs"]["network"] == 4  # the network is still rebuilt


def test_rigidint_serve_prints_the_url_and_serves_the_page():
    import signal
    import urllib.request

    proc = subprocess.Popen(
        [sys.executable, "-m", "rigidint", "serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = None
        t0 = time.monotonic()
        while url is None and time.monotonic() - t0 < 60:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("rigidint explorer: "):
                url = line.split()[2]
        assert url and url.startswith("http://localhost:")
        with urllib.request.urlopen(url.replace("localhost", "127.0.0.1"), timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read().lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) in (0, 130)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_run_shows_the_newest_event_again_and_reset_pauses(app):
    app.sim.step(10)
    assert app.sim.wait_idle(10)
    app.sim.show(4)
    assert app.sim.wait_idle(10) and app.sim.last_frame.shown == 4
    app.sim.set_speed(0)
    app.sim.run()
    assert app.sim.wait_idle(30)
    n = app.sim.info()["events"]
    assert app.sim.info()["finished"] and app.sim.last_frame.shown == n
    app.sim.show(2)
    assert app.sim.wait_idle(10) and app.sim.last_frame.shown == 2
    app.sim.run()  # finished: nothing to compute, but the newest event comes back
    assert app.sim.wait_idle(10) and app.sim.last_frame.shown == n
    app.sim.reset()
    assert app.sim.wait_idle(10)
    info = app.sim.info()
    assert info["events"] == 0 and not info["running"] and app.sim.last_frame.shown == 0
