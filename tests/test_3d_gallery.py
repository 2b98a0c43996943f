"""The 3D scenes (docs/model3d.md), pinned like the 2D gallery: each runs small in the suite (a
smaller prism of the same spheres and law, its first events) against pinned numbers; the full
scenes run in the slow set. A pin that moves means the packing, the facets or the mechanics
changed: re-pin with the reason in the commit."""

from __future__ import annotations

from pathlib import Path

import pytest

from rigidint.pipeline import build, make_engine
from rigidint.scene import load_scene
from rigidint.solve.engine import Engine

SCENES = Path(__file__).resolve().parents[1] / "scenes"
ALL3D = sorted(p.name for p in SCENES.glob("*3d*.toml"))
EVENTS = 30
PRISM = ["specimen.width=3.0", "specimen.height=4.5", "specimen.depth=2.0", "notch.depth=0.75"]
SMALL = {
    "prism3d.toml": PRISM,
    "prism3d_softening.toml": PRISM,
    "cube3d_compression.toml": ["specimen.width=2.5", "specimen.height=2.5", "specimen.depth=2.5"],
}
#: (spheres, facets, P0 lbf/in, P_peak of events 1-3 lbf, W_f after event 30 lbf in)
PINS = {
    "prism3d.toml": (
        256, 919, 43254989.18043422, (285.828, 306.68, 337.27), 0.00046262998721620624
    ),
    "prism3d_softening.toml": (
        256, 919, 43254989.18043422, (282.233, 278.968, 263.248), 0.0004540424961571424
    ),
    "cube3d_compression.toml": (
        147, 516, 105177793.47862184, (831.233, 856.657, 789.694), 0.0005136393665669816
    ),
}  # fmt: skip


def small(name: str, events: int = EVENTS):
    return load_scene(SCENES / name, [f"run.max_events={events}", *SMALL[name]])


def test_every_3d_scene_is_pinned():
    assert ALL3D == sorted(PINS) == sorted(SMALL)
    for name in ALL3D:
        sc = load_scene(SCENES / name)
        assert sc["specimen"]["dimension"] == 3 and sc.title and sc.description


@pytest.mark.parametrize("name", ALL3D)
def test_3d_scene_small_is_pinned(name):
    sc = small(name)
    spec = build(sc)
    eng = make_engine(sc, spec)
    events = list(eng.run())
    n, m, P0, peaks, W_f = PINS[name]
    assert (spec.n_kept, spec.m) == (n, m)
    assert eng.P0 == pytest.approx(P0, rel=1e-9)
    assert [round(ev.P_peak, 3) for ev in events[:3]] == list(peaks)
    assert len(events) == EVENTS
    assert events[-1].W_f == pytest.approx(W_f, rel=1e-9)
    assert all(ev.P_after <= ev.P_peak * (1 + 1e-9) for ev in events)


@pytest.mark.parametrize("name", ALL3D)
def test_3d_scene_small_fast_equals_reference(name):
    sc = small(name, 20)
    spec = build(sc)
    ref = list(make_engine(sc, spec, "reference").run())
    got = list(make_engine(sc, spec, "lowrank").run())
    assert [e.cracked for e in ref] == [e.cracked for e in got]
    assert all(abs(a.P_peak - b.P_peak) <= 1e-9 * a.P_peak for a, b in zip(ref, got, strict=True))


STOPS = {"prism3d.toml": ("w_max",), "prism3d_softening.toml": ("separated", "no_tension"),
         "cube3d_compression.toml": ("stop_load_ratio",)}  # fmt: skip


@pytest.mark.parametrize("name", ALL3D)
def test_3d_scene_small_runs_to_its_stop(name):
    sc = load_scene(SCENES / name, SMALL[name])
    eng: Engine = make_engine(sc, build(sc))
    events = list(eng.run())
    assert eng.finished and eng.stop_reason in STOPS[name], eng.stop_reason
    assert eng.peak[0] == max(ev.P_peak for ev in events) > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL3D)
def test_3d_scene_full_runs_to_its_stop(name):
    sc = load_scene(SCENES / name)
    eng = make_engine(sc, build(sc))
    events = list(eng.run())
    assert eng.finished and eng.stop_reason in STOPS[name], eng.stop_reason
    assert events
