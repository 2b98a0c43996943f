"""Power-diagram (Laguerre) interfaces: the diagram's identities, the exact patch test, the
affine limits for G != E, how far the paper's chords are from uniform, and every engine, law and
boundary option on the power geometry (docs/power.md)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from rigidint.errors import RigidintError
from rigidint.model import power_clip
from rigidint.model.cells import _clip, particle_cells
from rigidint.model.network import build_network
from rigidint.model.pipeline import Pipeline, build, make_engine, make_packing
from rigidint.model.power import hull_facets, power_facets
from rigidint.scene import default_scene, load_scene
from rigidint.solve.assembly import kinematic_matrix, row_stiffness
from rigidint.solve.engine import Engine
from rigidint.solve.events import StopRules
from rigidint.solve.solvers import available_engines

SCENES = Path(__file__).resolve().parents[1] / "scenes"
FAST = available_engines()[1:]
E = 2.84e6
POWER = {"interfaces.geometry": "power", "interfaces.stiffness": "length"}
PATCH = {**POWER, "specimen.boundary": "interfaces", "material.G": E}
FULLER = {
    "particles.gradation": "fuller",
    "particles.d_min": 0.3,
    "particles.d_max": 1.0,
    "particles.aggregate_fraction": "auto",
    "specimen.width": 12.0,
    "specimen.height": 12.0,
}
LATTICE = "lattice.toml"


def scene(**values):
    return default_scene().with_values(**values)


def packings():
    """(label, scene values) of the paper's gradation and Fuller's, seeds 0-9."""
    out = []
    for seed in range(10):
        out.append((f"paper1987-{seed}", {"particles.seed": seed}))
        out.append((f"fuller-{seed}", {**FULLER, "particles.seed": seed}))
    return out


def patch_scene(values):
    if values == LATTICE:
        return load_scene(SCENES / LATTICE).with_values(**PATCH)
    return scene(**PATCH, **values)


CASES = [*packings(), ("lattice", LATTICE)]


@functools.cache
def patch_stages(label):
    """(pipeline, specimen) of a case, built once for the identities (the pipeline's packing and
    network stages) and the patch test (the specimen); the stages are frozen."""
    pipe = Pipeline()
    return pipe, pipe.specimen(patch_scene(dict(CASES)[label]))


# -- the diagram's identities ------------------------------------------------------------------


def cell_sums(net, x):
    """Per disc: sum of A n over its facets (outward), and its area sum A a / 2."""
    N = len(x)
    An = np.zeros((N, 2))
    area = np.zeros(N)
    inner = net.A * net.n.T
    np.add.at(An, net.i, inner.T)
    np.add.at(An, net.j, -inner.T)
    np.add.at(area, net.i, net.A * net.a_i / 2)
    np.add.at(area, net.j, net.A * net.a_j / 2)
    ed = net.edges
    normal = np.array([(0.0, -1.0), (0.0, 1.0), (-1.0, 0.0), (1.0, 0.0)])[ed.edge]
    np.add.at(An, ed.disc, ed.A[:, None] * normal)
    dist = np.einsum("ij,ij->i", ed.c - x[ed.disc], normal)
    np.add.at(area, ed.disc, ed.A * dist / 2)
    return An, area


@pytest.mark.parametrize("label,values", CASES, ids=[c[0] for c in CASES])
def test_cells_close_tile_the_specimen_and_facets_are_perpendicular(label, values):
    pipe, _ = patch_stages(label)
    p, net = pipe.packing, pipe.network
    assert p is not None and net is not None and net.edges is not None
    size = max(p.width, p.height)
    An, area = cell_sums(net, p.x)
    # every closed cell: sum A n = 0 (the inner facets from both sides and those on the edges)
    assert np.abs(An).max() < 1e-12 * size
    # the cells tile the specimen: their areas sum to W H
    assert area.sum() == pytest.approx(p.width * p.height, rel=1e-12)
    assert np.all(area >= -1e-12 * size**2)
    # the edges are covered exactly once, edge by edge
    ed = net.edges
    for k, length in enumerate((p.width, p.width, p.height, p.height)):
        assert ed.A[ed.edge == k].sum() == pytest.approx(length, rel=1e-12)
    # every facet perpendicular to the line between its two centers, on the radical axis
    R = net.beta * p.r
    f = power_facets(p.x, R * R, p.width, p.height)
    along = f.ends[:, 1] - f.ends[:, 0]
    d = p.x[f.j] - p.x[f.i]
    cos = np.einsum("ij,ij->i", along, d) / (
        np.linalg.norm(along, axis=1) * np.linalg.norm(d, axis=1)
    )
    assert np.abs(cos).max() < 1e-9
    for e in (0, 1):
        pw_i = np.sum((f.ends[:, e] - p.x[f.i]) ** 2, axis=1) - R[f.i] ** 2
        pw_j = np.sum((f.ends[:, e] - p.x[f.j]) ** 2, axis=1) - R[f.j] ** 2
        assert np.abs(pw_i - pw_j).max() < 1e-9 * size**2
    # the chord of crossing circles lies on the same radical axis: same n and a_i
    chords = build_network(p, net.beta)
    key_c = chords.i * p.n + chords.j
    key_p = net.i * p.n + net.j
    both, ic, ip = np.intersect1d(key_c, key_p, return_indices=True)
    assert len(both) > 0.5 * len(key_c)
    assert np.allclose(chords.n[ic], net.n[ip], rtol=0, atol=1e-12)
    assert np.allclose(chords.a_i[ic], net.a_i[ip], rtol=0, atol=1e-9)


def brute_force_cells(x, w, width, height):
    """Each power cell by clipping the rectangle with the half-plane of every other disc."""
    rect = np.array([[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]])
    polys = []
    for i in range(len(x)):
        poly = rect
        for j in range(len(x)):
            if j == i or len(poly) < 3:
                continue
            # |p - x_i|^2 - w_i <= |p - x_j|^2 - w_j  <=>  2 p . (x_j - x_i) <= ...
            n = 2 * (x[j] - x[i])
            a = x[j] @ x[j] - w[j] - x[i] @ x[i] + w[i]
            poly = _clip(poly, n, a)
        polys.append(poly)
    return polys


def shoelace(poly):
    if len(poly) < 3:
        return 0.0
    xs, ys = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(xs * np.roll(ys, -1) - np.roll(xs, -1) * ys))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cells_equal_an_independent_clipping(seed):
    sc = scene(
        **POWER,
        **{**FULLER, "specimen.width": 6.0, "specimen.height": 5.0, "particles.seed": seed},
    )
    spec = build(sc)
    p = spec.packing
    R = spec.network.beta * p.r
    brute = brute_force_cells(p.x, R * R, p.width, p.height)
    cells = particle_cells(spec)
    for k in range(p.n):
        assert shoelace(cells[k]) == pytest.approx(shoelace(brute[k]), rel=1e-9, abs=1e-12)
    # the neighbours are those of the diagram: a facet of positive length between them
    pairs = set(zip(spec.network.i.tolist(), spec.network.j.tolist(), strict=True))
    for i in range(p.n):
        for j in range(i + 1, p.n):
            a, b = brute[i], brute[j]
            if len(a) < 3 or len(b) < 3:
                assert (i, j) not in pairs
                continue
            # shared boundary: vertices of a on the radical axis and inside b's cell
            n = 2 * (p.x[j] - p.x[i])
            off = p.x[j] @ p.x[j] - R[j] ** 2 - p.x[i] @ p.x[i] + R[i] ** 2
            on = np.abs(a @ n - off) < 1e-9 * np.linalg.norm(n) * p.width
            pts = a[on]
            length = np.ptp(pts @ np.array([-n[1], n[0]]) / np.linalg.norm(n)) if len(pts) else 0
            assert ((i, j) in pairs) == (length > 1e-9), (i, j, length)


def assert_same_facets(x, w, width, height):
    """The clipped cells (the compiled construction) against the lifted hull (qhull): the same
    pairs in the same order, the same facets on the edges, centres and lengths to 1e-12."""
    a, b = power_facets(x, w, width, height), hull_facets(x, w, width, height)
    size = max(width, height)
    assert np.array_equal(a.i, b.i) and np.array_equal(a.j, b.j)
    assert np.array_equal(a.edge, b.edge) and np.array_equal(a.edge_disc, b.edge_disc)
    for ea, eb in ((a.ends, b.ends), (a.edge_ends, b.edge_ends)):
        assert np.abs(ea.mean(axis=1) - eb.mean(axis=1)).max() < 1e-12 * size
        la = np.linalg.norm(ea[:, 1] - ea[:, 0], axis=1)
        lb = np.linalg.norm(eb[:, 1] - eb[:, 0], axis=1)
        assert np.abs(la - lb).max() < 1e-12 * size
    assert np.abs(a.edge_ends - b.edge_ends).max() < 1e-12 * size  # same orientation
    return a


@pytest.mark.parametrize("seed", range(20))
def test_clipped_cells_equal_the_lifted_hull_on_packings(seed):
    for values in ({"particles.seed": seed}, {**FULLER, "particles.seed": seed}):
        pk = make_packing(scene(**values))
        R = 1.2 * pk.r
        assert_same_facets(pk.x, R * R, pk.width, pk.height)


def test_clipped_cells_equal_the_lifted_hull_on_a_lattice():
    spec = build(load_scene(SCENES / LATTICE).with_values(**POWER))
    p = spec.packing
    R = spec.network.beta * p.r[: spec.n_generated]
    f = assert_same_facets(p.x[: spec.n_generated], R * R, p.width, p.height)
    assert len(f.i) > 0


@pytest.mark.parametrize("seed", range(10))
def test_clipped_cells_equal_the_lifted_hull_on_sparse_points_and_empty_cells(seed):
    """Points far apart (neighbours far beyond any chord's reach) with weights from 0 to much
    more than the spacing squared, so that many cells are empty: the search goes ring after
    ring until no disc can cut the cell."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 400))
    width, height = 10.0 * rng.uniform(0.2, 3.0), 10.0
    x = rng.uniform([0, 0], [width, height], (n, 2))
    spacing2 = width * height / n
    w = rng.uniform(0, 1, n) ** 4 * spacing2 * rng.uniform(0.01, 20.0)
    f = assert_same_facets(x, w, width, height)
    if seed == 0:
        assert len(np.unique(np.concatenate([f.i, f.j, f.edge_disc]))) < n  # some are empty


def test_a_cell_beyond_the_clipping_buffer_falls_back_to_the_hull():
    """A large disc inside a ring of more small discs than the clipping holds vertices."""
    k = 2 * power_clip.MAXV
    angle = np.linspace(0, 2 * np.pi, k, endpoint=False)
    x = np.vstack([[5.0, 5.0], 5.0 + 3.0 * np.column_stack([np.cos(angle), np.sin(angle)])])
    w = np.concatenate([[4.0], np.full(k, 0.01)])
    f = assert_same_facets(x, w, 10.0, 10.0)
    assert np.count_nonzero(f.i == 0) == k  # the big cell has a facet to every small disc


def test_explorer_cells_are_the_power_cells():
    spec = build(scene(**PATCH))
    cells = particle_cells(spec)
    nd = spec.n_generated
    total = sum(shoelace(c) for c in cells[:nd])
    assert total == pytest.approx(spec.packing.width * spec.packing.height, rel=1e-9)
    assert all(len(c) == 0 for c in cells[nd:])  # the boundary interfaces' points
    assert all(shoelace(c) > 0 for c in cells[:nd] if len(c))  # counter-clockwise


# -- the patch test ----------------------------------------------------------------------------


def affine(spec, ex=0.0):
    """(3N,) u = (ex x, y / H) relative to the anchor: w = 1, rotations 0."""
    x = spec.packing.x
    u = np.zeros((spec.packing.n, 3))
    u[:, 0] = ex * (x[:, 0] - x[spec.anchor, 0])
    u[:, 1] = x[:, 1] / spec.packing.height
    return u.ravel()


@pytest.mark.parametrize("label,values", CASES, ids=[c[0] for c in CASES])
def test_patch_test_is_exact(label, values):
    """power, length, G = E, top and bottom through boundary interfaces, sides free: the first
    event's secant stiffness is E t W / H, and the affine field is an equilibrium."""
    sc = patch_scene(values)
    spec = patch_stages(label)[1]
    p = spec.packing
    first = next(iter(make_engine(sc, spec).run()))
    assert first.P_peak / first.w == pytest.approx(
        E * spec.thickness * p.width / p.height, rel=1e-9
    )
    k = row_stiffness(spec, np.zeros(spec.m, bool), np.zeros(spec.m, bool))
    B = kinematic_matrix(spec)
    q = k * (B @ affine(spec))
    r = B.T @ q
    free = spec.free_mask(spec.kept, np.zeros(p.n, bool))
    scale = np.abs(q).max()
    # every disc's force (u_x, u_y) and moment (omega, times a length: lbf in / r) is zero
    res = r.reshape(-1, 3)
    lever = np.where(p.r > 0, p.r, 1.0)
    res[:, 2] /= lever
    assert np.abs(res.ravel()[free]).max() < 2e-11 * scale  # round-off: forces of 1e5 lbf
    assert spec.n_kept == spec.n_generated or label == "lattice"  # pruning leaves no hole


def solve_unit(spec):
    """(u, P) for w = 1 by a direct solve of the free DOFs (the specimen's own supports)."""
    from scipy.sparse import diags
    from scipy.sparse.linalg import spsolve

    B = kinematic_matrix(spec)
    k = row_stiffness(spec, np.zeros(spec.m, bool), np.zeros(spec.m, bool))
    K = (B.T @ diags(k) @ B).tocsr()
    u0 = spec.unit_displacement()
    free = spec.free_mask(spec.kept, np.zeros(spec.packing.n, bool))
    f = np.flatnonzero(free)
    u = u0.copy()
    u[f] = spsolve(K[f][:, f].tocsc(), -(K[f] @ u0))
    r = K @ u
    return u, float(r[spec.loaded_dofs] @ spec.load_sign), K


def measure(spec):
    """(E_eff, nu, E_affine): measured moduli, and the stiffness of the best affine field (an
    admissible field: the true stiffness is at most it)."""
    u, P, K = solve_unit(spec)
    p = spec.packing
    W, H, t = p.width, p.height, spec.thickness
    E_eff = P * H / (W * t)
    disc = np.flatnonzero(spec.kept[: spec.n_generated])
    ux = u.reshape(-1, 3)[disc, 0]
    xs = p.x[disc, 0]
    slope = np.polyfit(xs, ux, 1)[0]
    nu = -slope * H
    u0, u1 = affine(spec), affine(spec, 1.0) - affine(spec)
    a = -(u1 @ (K @ u0)) / (u1 @ (K @ u1))
    ua = u0 + a * u1
    E_aff = float(ua @ (K @ ua)) * H / (W * t)
    return E_eff, nu, E_aff


def affine_limit(alpha):
    """The isotropic affine (kinematically constrained) limit in 2D, alpha = k_t / k_n = G / E:
    E_2D / E = 2 (1 + alpha) / (3 + alpha), nu = (1 - alpha) / (3 + alpha) (docs/power.md)."""
    return 2 * (1 + alpha) / (3 + alpha), (1 - alpha) / (3 + alpha)


@pytest.mark.parametrize("alpha", [1.0, 0.5, 0.25])
def test_moduli_for_g_below_e_against_the_affine_limit(alpha):
    E_lim, nu_lim = affine_limit(alpha)
    Es, nus = [], []
    for seed in range(4):
        sc = scene(**{**PATCH, "material.G": alpha * E, "particles.seed": seed})
        spec = build(sc)
        E_eff, nu, E_aff = measure(spec)
        assert E_eff <= E_aff * (1 + 1e-9)  # minimum potential energy
        Es.append(E_eff / E)
        nus.append(nu)
    if alpha == 1.0:
        assert np.allclose(Es, 1.0, rtol=1e-9) and np.allclose(nus, 0.0, atol=1e-9)
    else:
        # below the affine limit (rotations and fluctuations relax it), not far below; the
        # lateral contraction above the affine one (measured on seeds 100-109, alpha 0.5:
        # E 0.843 +- 0.001 E against 0.857, nu 0.169 +- 0.001 against 0.143; docs/power.md)
        assert all(0.85 * E_lim < e < E_lim for e in Es), (Es, E_lim)
        assert all(nu_lim < n < 2 * nu_lim for n in nus), (nus, nu_lim)


def test_chords_are_not_uniform():
    """The paper's chords (gap and length stiffness): E_eff scatters over seeds and the affine
    field leaves residual forces; the power geometry's E_eff does not scatter at all."""
    spread = {}
    for geometry, stiffness in (("chords", "gap"), ("chords", "length"), ("power", "length")):
        Es, res = [], []
        for seed in range(5):
            sc = scene(
                **{
                    "interfaces.geometry": geometry,
                    "interfaces.stiffness": stiffness,
                    "specimen.boundary": "interfaces",
                    "material.G": E,
                    "particles.seed": seed,
                }
            )
            spec = build(sc)
            E_eff, _, _ = measure(spec)
            Es.append(E_eff)
            k = row_stiffness(spec, np.zeros(spec.m, bool), np.zeros(spec.m, bool))
            B = kinematic_matrix(spec)
            q = k * (B @ affine(spec))
            free = spec.free_mask(spec.kept, np.zeros(spec.packing.n, bool))
            res.append(np.abs((B.T @ q)[free]).max() / np.abs(q).max())
        spread[geometry, stiffness] = np.std(Es) / np.mean(Es)
        if geometry == "chords":
            assert min(res) > 1e-3
            assert spread[geometry, stiffness] > 1e-3
        else:
            assert max(res) < 1e-12 and spread[geometry, stiffness] < 1e-12


# -- everything else works with it -------------------------------------------------------------


def compare(spec, stop, engine, ref=None):
    """The fast engine's events against the reference's (``ref``: those, already run)."""
    ref = list(Engine(spec, stop, "reference").run()) if ref is None else ref
    fast = list(Engine(spec, stop, engine).run())
    assert len(ref) == len(fast) > 0
    for a, b in zip(ref, fast, strict=True):
        assert a.cracked == b.cracked and a.left == b.left
        assert b.P_peak == pytest.approx(a.P_peak, rel=1e-9)
        assert b.P_after == pytest.approx(a.P_after, rel=1e-9, abs=1e-9 * a.P_peak)
        assert b.W_f == pytest.approx(a.W_f, rel=1e-9)
    return ref


@pytest.mark.parametrize("engine", FAST)
@pytest.mark.parametrize(
    "values",
    [
        {**POWER, "notch.depth": 4.0},
        {**POWER, "notch.depth": 4.0, "specimen.boundary": "interfaces"},
        {**POWER, "interfaces.stiffness": "gap", "notch.depth": 4.0, "particles.seed": 3},
        {**POWER, **FULLER, "notch.depth": 3.0},
    ],
    ids=["particles", "interfaces", "gap", "fuller"],
)
def test_fast_engines_equal_the_reference_event_by_event(values, engine, reference_runs):
    # the reference runs once per scene for every fast engine
    key = repr(sorted(values.items()))
    if key not in reference_runs:
        spec = build(scene(**values))
        reference_runs[key] = spec, list(Engine(spec, STOP_120, "reference").run())
    spec, ref = reference_runs[key]
    compare(spec, STOP_120, engine, ref)


STOP_120 = StopRules(max_events=120)


@pytest.fixture(scope="module")
def reference_runs():
    """(specimen, reference events) by scene values, shared by the fast engines' tests."""
    return {}


def test_compiled_force_pass_equals_the_sparse_one_off_the_center_line():
    from rigidint.solve.forces import ForcePass

    spec = build(scene(**PATCH, **{"notch.depth": 4.0}))
    assert np.abs(spec.network.s).max() > 0.01  # the facets' centers are off the center line
    B = kinematic_matrix(spec)
    u0 = spec.unit_displacement()
    k = row_stiffness(spec, np.zeros(spec.m, bool), np.zeros(spec.m, bool))
    rng = np.random.default_rng(0)
    u = rng.normal(size=3 * spec.packing.n)
    free = spec.free_mask(spec.kept, np.zeros(spec.packing.n, bool))
    a = ForcePass.of(spec, B, B.T.tocsr(), u0, compiled=False)(u, k, free)
    b = ForcePass.of(spec, B, B.T.tocsr(), u0, compiled=True)(u, k, free)
    for x, y in zip(a[0][1:3], b[0][1:3], strict=True):
        assert np.allclose(x, y, rtol=1e-12, atol=1e-9)
    assert a[0][3] == pytest.approx(b[0][3], rel=1e-12)
    assert a[1] == pytest.approx(b[1], rel=1e-9)


def test_rigid_body_motions_give_no_relative_displacement():
    spec = build(scene(**PATCH))
    x = spec.packing.x
    B = kinematic_matrix(spec)
    for u in (
        np.tile([1.0, 0.0, 0.0], spec.packing.n),
        np.tile([0.0, 1.0, 0.0], spec.packing.n),
        np.column_stack([-x[:, 1], x[:, 0], np.ones(len(x))]).ravel(),
    ):
        assert np.abs(B @ u).max() < 1e-12 * max(spec.packing.width, 1.0)


@pytest.mark.parametrize(
    "values",
    [
        {"interfaces.softening": "linear", "interfaces.teeth": 4},
        {"interfaces.shear": "mohr_coulomb"},
        {"interfaces.closure": True},
        {"notch.edge": "bottom", "notch.depth": 4.0},
        {"specimen.bonded_layer": 1.0, "specimen.boundary": "interfaces"},
    ],
    ids=["linear", "mohr_coulomb", "closure", "bottom_notch", "bonded"],
)
def test_laws_notches_and_boundary_options_run(values):
    sc = scene(**{**POWER, "notch.depth": 4.0, "run.max_events": 40, **values})
    spec = build(sc)
    events = list(make_engine(sc, spec).run())
    assert len(events) >= 5
    assert all(ev.P_after <= ev.P_peak * (1 + 1e-9) + 1e-9 for ev in events) or values.get(
        "interfaces.closure"
    )


def test_box_supports_three_point_bending():
    sc = load_scene(
        SCENES / "three_point_bending.toml",
        ["run.max_events=20", 'interfaces.geometry="power"', 'interfaces.stiffness="length"'],
    )
    spec = build(sc)
    events = list(make_engine(sc, spec).run())
    assert len(events) >= 5 and events[0].P_peak > 0


def test_geometry_reruns_the_network_stage_only_and_stiffness_the_specimen():
    pipe = Pipeline()
    base = scene(**{"notch.depth": 4.0})
    pipe.specimen(base)
    pipe.specimen(base.with_values(**{"interfaces.geometry": "power"}))
    assert pipe.runs == {"packing": 1, "network": 2, "specimen": 2}
    pipe.specimen(
        base.with_values(**{"interfaces.geometry": "power", "interfaces.stiffness": "length"})
    )
    assert pipe.runs == {"packing": 1, "network": 2, "specimen": 3}


def test_chords_stay_the_default_and_unchanged():
    sc = scene(**{"notch.depth": 4.0})
    assert sc.get("interfaces.geometry") == "chords" and sc.get("interfaces.stiffness") == "gap"
    spec = build(sc)
    assert not spec.network.s.any() and spec.network.edges is None
    assert np.allclose(
        spec.kn, E * spec.network.A[spec.network_id] / spec.network.h[spec.network_id]
    )


@pytest.mark.parametrize(
    "key,value",
    [("interfaces.geometry", "voronoi"), ("interfaces.stiffness", "gaps")],
)
def test_bad_values_name_the_key(key, value):
    with pytest.raises(RigidintError, match=key.replace(".", r"\.")):
        scene(**{key: value})


def test_gallery_scene_is_the_uniform_one():
    sc = load_scene(SCENES / "paper1987_power.toml")
    assert sc.get("interfaces.geometry") == "power"
    assert sc.get("interfaces.stiffness") == "length"
    assert sc.get("specimen.boundary") == "interfaces"


def test_explorer_geometry_choice_reruns_the_network_stage_only():
    """The explorer's "Interface geometry" dropdown: packing kept, network and after re-run, and
    the cells shown are the power cells (they tile the specimen)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from rigidint_app import build_app
    from rigidint_app.page import make_server
    from test_app import assert_true_picture

    server = make_server("127.0.0.1", 0)
    a = build_app(server, sessions="shared")
    a.viewer = a.attach(server)
    try:
        s, v = a.shared, a.viewer
        assert s.wait_idle(20)
        runs = dict(s.info()["runs"])
        v.panel.choices["interfaces.geometry"].value = "power"
        assert s.wait_idle(30) and s.scene.get("interfaces.geometry") == "power"
        after = s.info()["runs"]
        assert after["packing"] == runs["packing"]
        assert after["network"] == runs["network"] + 1
        s.step(3)
        assert_true_picture(a, 3)
        v.panel.choices["interfaces.geometry"].value = "hexagons"  # not an option: refused
        assert s.wait_idle(30) and s.scene.get("interfaces.geometry") == "power"
    finally:
        a.close()
        server.stop()


def test_geometry_study_measures_both_geometries():
    from rigidint.studies.geometry import run_one, table

    sc = scene(**{"notch.depth": 4.0, "run.max_events": 30})
    runs = [run_one(sc, g, seed) for g in ("chords", "power") for seed in (0, 1)]
    rows = table(runs)
    assert [r["geometry"] for r in rows] == ["chords", "power"]
    chords, power = rows
    # the gap stiffness makes the chords' specimen far stiffer than the mortar; the power
    # facets with l give a modulus below E (G = E / 2: at most the affine 0.857 E)
    assert chords["E_eff"]["mean"] > 5 * E
    assert 0.5 * E < power["E_eff"]["mean"] < 0.86 * E
    assert all(r.events >= 1 and r.P_peak > 0 for r in runs)


def test_the_moment_balance_needs_the_facet_midpoint():
    """With the normal force on the center line (s dropped) the affine field leaves moments."""
    import dataclasses

    spec = build(scene(**PATCH))
    flat = dataclasses.replace(
        spec, network=dataclasses.replace(spec.network, s=np.zeros(spec.network.m))
    )
    nd = spec.n_generated
    out = []
    for sp in (spec, flat):
        B = kinematic_matrix(sp)
        k = row_stiffness(sp, np.zeros(sp.m, bool), np.zeros(sp.m, bool))
        q = k * (B @ affine(sp))
        r = (B.T @ q).reshape(-1, 3)[:nd]
        out.append(np.abs(r[:, 2] / sp.packing.r[:nd]).max() / np.abs(q).max())
    assert out[0] < 1e-12 and out[1] > 0.1  # measured 1.4e-14 and 0.65 (seed 0)


def test_geometry_table_from_stored_runs():
    from rigidint.studies.geometry import markdown, tail_of

    curve = ((1.0, 10.0, 5.0), (2.0, 8.0, 4.0), (4.0, 3.0, 0.0))
    assert tail_of(curve, "w_max") == (0.8, 0.3)
    assert tail_of(curve[:2], "separated") == (0.8, 0.0)
    runs = [
        {"geometry": g, "seed": s, "P_peak": 10.0 + s, "E_eff": 1.0, "band_dmax": 2.0,
         "curve": curve, "stop": "w_max", "events": 3}
        for g in ("chords", "power") for s in (0, 1)
    ]  # fmt: skip
    text = markdown(runs).splitlines()
    assert len(text) == 4 and text[0].count("|") == text[1].count("|") == text[2].count("|")
    assert "10 +- 0 (2)" in text[2] or "11 +- 0 (2)" in text[2]


def test_geometry_study_variants():
    from rigidint.studies.geometry import variant

    sc = scene(**{"notch.depth": 4.0})
    assert variant(sc, "chords") is sc
    p, g = variant(sc, "power"), variant(sc, "chords_grips")
    assert p.get("interfaces.geometry") == "power" and p.get("interfaces.stiffness") == "length"
    for v in (p, g):
        assert v.get("specimen.boundary") == "interfaces"
        assert v.get("specimen.bonded_layer") == 1.6  # 1 d_max of the paper's gradation
    assert g.get("interfaces.geometry") == "chords"


def test_geometry_speed_command_times_both_geometries_alternating(capsys):
    from rigidint.studies.geometry import main

    assert main(["speed", "2", "6"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith(" discs") and int(lines[0].split()[0]) > 20
    assert [ln.split(":")[0] for ln in lines[1:]] == ["pair 1", "pair 2"]
    assert all("chords" in ln and "power" in ln and "load" in ln for ln in lines[1:])


def test_bench_takes_the_geometry_and_refuses_a_bad_one_in_one_line(capsys):
    from rigidint.cli.main import main

    assert main(["bench", "--sizes", "paper", "--set", "interfaces.geometry=cubes"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interfaces.geometry" in err[0]
