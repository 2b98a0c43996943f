"""Boundary conditions named by the scene ([[supports]]) and the bottom-edge notch."""

import re
from pathlib import Path

import numpy as np
import pytest

from rigidint.errors import RigidintError
from rigidint.model.pipeline import build, make_engine
from rigidint.scene import default_scene, load_scene
from rigidint.solve.engine import Engine
from rigidint.solve.events import StopRules

ROOT = Path(__file__).resolve().parents[1]
TENSION_TOML = """
[notch]
depth = 4.0
[[supports]]
region = "bottom"
uy = "fixed"
anchor = true
[[supports]]
region = "top"
uy = "load"
"""


def test_explicit_tension_supports_equal_the_default(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(TENSION_TOML)
    explicit = build(load_scene(f))
    implicit = build(default_scene().with_values(**{"notch.depth": 4.0}))
    assert np.array_equal(explicit.fixed_dofs, implicit.fixed_dofs)
    assert np.array_equal(explicit.loaded_dofs, implicit.loaded_dofs)
    a = list(Engine(explicit, StopRules(max_events=20)).run())
    b = list(Engine(implicit, StopRules(max_events=20)).run())
    assert [e.cracked for e in a] == [e.cracked for e in b]
    assert [e.P_peak for e in a] == [e.P_peak for e in b]


@pytest.fixture(scope="module")
def beam():
    scene = load_scene(ROOT / "scenes" / "three_point_bending.toml")
    return scene, build(scene)


def test_three_point_bending_cracks_at_the_notch_tip(beam):
    scene, spec = beam
    W, H = spec.packing.width, spec.packing.height
    # the notch from the bottom edge cuts interfaces crossing x = W/2 below its depth
    assert spec.cut.sum() > 0
    c = spec.network.c[spec.cut]
    assert np.all(np.abs(c[:, 0] - W / 2) < 1.0) and np.all(c[:, 1] < 2.0 + 1.0)
    assert np.all(spec.load_sign == -1)  # pushed down
    eng = make_engine(scene, spec)
    ev = eng.step()
    assert ev is not None and ev.P_peak > 0
    first = spec.network.c[spec.network_id[list(ev.cracked)]]
    # bending: the first crack opens in tension near the notch tip, not under the load
    assert np.all(np.abs(first[:, 0] - W / 2) < 3.0) and np.all(first[:, 1] < H / 2)


def test_three_point_bending_fast_equals_reference(beam):
    _, spec = beam
    stop = StopRules(max_events=60)
    ref = list(Engine(spec, stop, "reference").run())
    fast = list(Engine(spec, stop).run())
    assert [e.cracked for e in ref] == [e.cracked for e in fast]
    assert np.allclose([e.P_after for e in ref], [e.P_after for e in fast], rtol=1e-9)


@pytest.mark.parametrize(
    "text,name",
    [
        ('[[supports]]\nregion = "middle"\nuy = "load"\n', "supports[0].region"),
        ('[[supports]]\nregion = [0, 0, 1]\nuy = "load"\n', "supports[0].region"),
        ('[[supports]]\nregion = "top"\nuy = "pull"\n', "supports[0].uy"),
        ('[[supports]]\nregion = "top"\nuy = "fixed"\n', "no support is loaded"),
        ('[[supports]]\nregion = "top"\nuy = "load"\nforce = 1\n', "unknown key"),
        ('[notch]\nedge = "right"\n', "notch.edge"),
    ],
)
def test_bad_supports(tmp_path, text, name):
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(RigidintError, match=re.escape(name)):
        load_scene(f)
