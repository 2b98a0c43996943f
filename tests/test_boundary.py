"""Boundary interfaces (the paper's second way), bonded layers, and the engines on both."""

import re

import numpy as np
import pytest

from rigidint.errors import RigidintError
from rigidint.model.pipeline import build
from rigidint.scene import default_scene, load_scene
from rigidint.solve.assembly import kinematic_matrix, row_stiffness
from rigidint.solve.engine import Engine
from rigidint.solve.events import StopRules
from rigidint.solve.solvers import available_engines

FAST = available_engines()[1:]  # lowrank always; cholmod where scikit-sparse is installed
PAPER = {"notch.depth": 4.0}
INTERFACES = {**PAPER, "specimen.boundary": "interfaces"}
CLAMPED = """
[[supports]]
region = "bottom"
ux = "fixed"
uy = "fixed"
[[supports]]
region = "top"
ux = "fixed"
uy = "load"
"""
ROTATION = """
[[supports]]
region = "bottom"
uy = "fixed"
rotation = "fixed"
[[supports]]
region = "top"
uy = "load"
"""


def scene(**values):
    return default_scene().with_values(**values)


def with_supports(tmp_path, text, **values):
    f = tmp_path / "s.toml"
    f.write_text(text)
    return load_scene(f).with_values(**values)


@pytest.fixture(scope="module")
def iface():
    return build(scene(**INTERFACES, **{"specimen.boundary_strength": 1.7}))


def test_boundary_interfaces_follow_the_rules(iface):
    """Center on the edge, A = the chord, h = surface to edge, k and R_v by the same rules."""
    spec = iface
    nd = spec.n_generated
    x, r = spec.packing.x[:nd], spec.packing.r[:nd]
    R = spec.network.beta * r
    H = spec.packing.height
    b = np.flatnonzero(spec.is_boundary)
    disc, point = spec.i[b], spec.j[b]
    assert np.all(disc < nd) and np.all(point >= nd) and np.all(spec.packing.r[point] == 0)
    # every kept disc whose influence circle crosses the bottom or the top edge has one per edge
    d_bot, d_top = x[:, 1], H - x[:, 1]
    crossing = spec.kept[:nd] & ((d_bot < R) | (d_top < R))
    assert set(disc.tolist()) == set(np.flatnonzero(crossing).tolist())
    assert len(b) == int(
        np.sum(spec.kept[:nd] & (d_bot < R)) + np.sum(spec.kept[:nd] & (d_top < R))
    )
    top = spec.packing.x[point, 1] > H / 2
    d = np.where(top, d_top[disc], d_bot[disc])
    c = spec.network.c[spec.network_id[b]]
    assert np.allclose(c[:, 0], x[disc, 0], rtol=0, atol=1e-12)
    assert np.allclose(c[:, 1], np.where(top, H, 0.0), rtol=0, atol=1e-12)
    A = 2 * np.sqrt(R[disc] ** 2 - d**2)
    h = d - r[disc]
    mat, t = spec.material, spec.thickness
    assert np.allclose(spec.kn[b], mat.E * A * t / h, rtol=1e-12)
    assert np.allclose(spec.kt[b], mat.G * A * t / h, rtol=1e-12)
    assert np.allclose(spec.strength[b], 1.7 * mat.ft * A * t, rtol=1e-12)
    inner = ~spec.is_boundary
    assert np.allclose(
        spec.strength[inner], mat.ft * spec.network.A[spec.network_id[inner]] * t, rtol=1e-12
    )
    # the displacement is prescribed at the points (u_y; rotation held, it acts on nothing),
    # not at the discs
    fixed = set(spec.fixed_dofs.tolist())
    loaded = set(spec.loaded_dofs.tolist())
    assert set(spec.top.tolist()) == set(point[top].tolist())
    assert all(3 * p + 1 in loaded for p in point[top])
    assert all(3 * p + 1 in fixed for p in point[~top])
    assert not any(3 * p + k in fixed | loaded for p in disc for k in range(3))


@pytest.mark.parametrize("mode", [(1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0), (0.3, -0.7, 0.2)])
def test_rigid_body_modes_give_zero_boundary_interface_displacement(iface, mode):
    spec = iface
    x = spec.packing.x - np.array([3.0, -2.0])
    ux, uy, th = mode
    u = np.column_stack([ux - th * x[:, 1], uy + th * x[:, 0], np.full(len(x), th)])
    v = kinematic_matrix(spec) @ u.reshape(-1)
    assert np.abs(v).max() < 1e-13 * 20


def test_particles_is_the_default_and_adds_nothing():
    spec = build(scene(**PAPER))
    assert spec.boundary == "particles" and spec.n_generated == spec.packing.n
    assert not spec.is_boundary.any() and not spec.bonded.any()


def cases():
    yield "interfaces", INTERFACES
    yield "interfaces, boundary_strength 2.5", {**INTERFACES, "specimen.boundary_strength": 2.5}
    yield "interfaces, bonded 1.6", {**INTERFACES, "specimen.bonded_layer": 1.6}
    yield "particles, bonded 2.0", {**PAPER, "specimen.bonded_layer": 2.0}


def run_all(spec, stop):
    ref = list(Engine(spec, stop, "reference").run())
    assert len(ref) > 5
    for engine in FAST:
        fast = list(Engine(spec, stop, engine).run())
        assert [e.cracked for e in fast] == [e.cracked for e in ref], engine
        assert [e.left for e in fast] == [e.left for e in ref], engine
        for a, b in zip(ref, fast, strict=True):
            assert b.P_peak == pytest.approx(a.P_peak, rel=1e-9)
            assert b.P_after == pytest.approx(a.P_after, rel=1e-9, abs=1e-9 * a.P_peak)
    return ref


@pytest.mark.parametrize("name,values", list(cases()))
def test_fast_engines_equal_the_reference_with_every_option(name, values):
    run_all(build(scene(**values)), StopRules(w_max_over_peak=6.0, max_events=90))


@pytest.mark.parametrize("boundary", ["particles", "interfaces"])
def test_clamped_loaded_grips(tmp_path, boundary):
    """u_x fixed and u_y = w on the same particles: loaded (not also 'supported'), and runs."""
    sc = with_supports(tmp_path, CLAMPED, **PAPER, **{"specimen.boundary": boundary})
    spec = build(sc)
    top_ux = 3 * spec.top
    assert np.all(np.isin(top_ux, spec.fixed_dofs))
    assert np.all(np.isin(3 * spec.top + 1, spec.loaded_dofs))
    assert not np.intersect1d(spec.top, spec.bottom).size
    hist = run_all(spec, StopRules(w_max_over_peak=3.0, max_events=60))
    assert hist[0].P_peak > 0


def test_bonded_layer_never_cracks():
    L = 1.6
    spec = build(scene(**INTERFACES, **{"specimen.bonded_layer": L}))
    H = spec.packing.height
    cy = spec.network.c[spec.network_id, 1]
    near = np.minimum(cy, H - cy) < L
    assert np.array_equal(spec.bonded, near) and near.any()
    assert np.all(spec.is_boundary <= spec.bonded)  # centers on the edge: all bonded
    eng = Engine(spec, StopRules(w_max_over_peak=6.0))
    hist = list(eng.run())
    cracked = np.concatenate([list(e.cracked) for e in hist])
    assert len(cracked) > 20 and not near[cracked].any()
    assert np.isfinite(hist[-1].W_f)


def test_energy_balance_with_boundary_interfaces(iface):
    eng = Engine(iface, StopRules(max_events=40))
    hist = list(eng.run())
    work, w_prev, S_prev = 0.0, 0.0, hist[0].P_peak / hist[0].w
    for ev in hist:
        work += S_prev * (ev.w**2 - w_prev**2) / 2
        w_prev, S_prev = ev.w, ev.P_after / ev.w
    st = eng.state_at(len(hist))
    k = row_stiffness(iface, st.cracked, st.gone)
    q = np.empty(2 * iface.m)
    q[0::2], q[1::2] = st.Qn, st.Qt
    stored = float(np.sum(np.divide(q * q, 2 * k, out=np.zeros_like(q), where=k > 0)))
    assert work == pytest.approx(hist[-1].energy_released + stored, rel=1e-9)


@pytest.mark.parametrize(
    "values,name",
    [
        ({"specimen.boundary": "edges"}, "specimen.boundary"),
        ({"specimen.boundary_strength": 0.0}, "specimen.boundary_strength"),
        ({"specimen.bonded_layer": -1.0}, "specimen.bonded_layer"),
    ],
)
def test_bad_boundary_values(values, name):
    with pytest.raises(RigidintError, match=re.escape(name)):
        scene(**values)


def test_rotation_on_an_edge_of_interfaces_is_refused(tmp_path):
    sc = with_supports(tmp_path, ROTATION, **INTERFACES)
    with pytest.raises(RigidintError, match=re.escape("supports[0].rotation")):
        build(sc)
