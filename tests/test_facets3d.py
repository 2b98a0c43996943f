"""The 3D facets: the chords' circles and the power cells' polygons on the radical planes, their
identities (sum A n = 0 per closed cell, the cells tile the prism) and the simple cubic lattice;
the power cells against an independent construction (half-space intersection, qhull)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from rigidint.errors import RigidintError
from rigidint.model import facets3d
from rigidint.model.facets3d import FACES
from rigidint.model.gradation import Gradation
from rigidint.model.network import Network, build_network
from rigidint.model.packing import Packing
from rigidint.model.packing3d import lattice_packing3d, pack_spheres

BETA = 1.2
SEEDS = [0, 1, 2]


def random_packing(seed: int, kind: str = "fuller") -> Packing:
    return pack_spheres(5.0, 6.0, 4.0, Gradation(kind), seed)


def face_normals(edge: np.ndarray) -> np.ndarray:
    ax = np.array([a for a, _ in FACES])[edge]
    sgn = np.array([1.0 if s else -1.0 for _, s in FACES])[edge]
    n = np.zeros((len(edge), 3))
    n[np.arange(len(edge)), ax] = sgn
    return n


def size(p: Packing) -> np.ndarray:
    return np.array([p.width, p.height, p.depth])


def cell_sums(p: Packing, net: Network) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sphere: sum A n (outward), the volume by the divergence theorem (1/3) sum A (c - x).n,
    and the surface area; boundary facets included."""
    N = p.n
    e = net.edges
    assert e is not None
    ne = face_normals(e.edge)
    F = np.zeros((N, 3))
    V = np.zeros(N)
    S = np.zeros(N)
    np.add.at(F, net.i, net.A[:, None] * net.n)
    np.add.at(F, net.j, -net.A[:, None] * net.n)
    np.add.at(F, e.disc, e.A[:, None] * ne)
    for own, nrm, A, c in (
        (net.i, net.n, net.A, net.c),
        (net.j, -net.n, net.A, net.c),
        (e.disc, ne, e.A, e.c),
    ):
        np.add.at(V, own, A * np.einsum("ij,ij->i", c - p.x[own], nrm) / 3)
        np.add.at(S, own, A)
    return F, V, S


def polygon_area_centroid(poly: np.ndarray, n: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed area about n (Newell) and centroid, by a fan from the first corner."""
    p0 = poly[0]
    area = 0.0
    cen = np.zeros(3)
    for k in range(1, len(poly) - 1):
        t = 0.5 * np.dot(np.cross(poly[k] - p0, poly[k + 1] - p0), n)
        area += t
        cen += t * (p0 + poly[k] + poly[k + 1]) / 3
    return area, cen / area


# -- the simple cubic lattice ------------------------------------------------------------------


def lattice_pairs(nx, ny, nz):
    idx = np.arange(nx * ny * nz).reshape(nx, ny, nz)
    pairs = [
        np.column_stack([idx[:-1].ravel(), idx[1:].ravel()]),
        np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()]),
        np.column_stack([idx[:, :, :-1].ravel(), idx[:, :, 1:].ravel()]),
    ]
    pr = np.concatenate(pairs)
    return pr[np.lexsort((pr[:, 1], pr[:, 0]))]


@pytest.mark.parametrize("spacing", [1.0, 2.5])
def test_lattice_chords_are_the_axis_neighbours_circles(spacing):
    nx, ny, nz = 3, 4, 5
    r = 0.45 * spacing
    p = lattice_packing3d(nx, ny, nz, spacing, r)
    # beta 1.2: 2 R = 1.08 spacing crosses the axis neighbours (spacing), not the face diagonals
    net = build_network(p, BETA, "chords")
    pr = lattice_pairs(nx, ny, nz)
    assert net.m == len(pr) == (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1)
    assert np.array_equal(np.column_stack([net.i, net.j]), pr)
    R = BETA * r
    a = R * R - (spacing / 2) ** 2  # the circle's radius squared
    assert np.allclose(net.A, np.pi * a, rtol=1e-14)
    assert np.allclose(net.a_i, spacing / 2, rtol=1e-14) and np.allclose(net.a_j, spacing / 2)
    assert np.allclose(net.h, spacing - 2 * r)
    assert np.allclose(np.abs(net.n).max(axis=1), 1.0) and np.allclose(net.s, 0.0)
    assert net.polygons is None and net.edges is None


@pytest.mark.parametrize("spacing", [1.0, 2.5])
def test_lattice_power_facets_are_unit_squares(spacing):
    nx, ny, nz = 3, 4, 5
    p = lattice_packing3d(nx, ny, nz, spacing, 0.45 * spacing)
    net = build_network(p, BETA, "power")
    assert np.array_equal(np.column_stack([net.i, net.j]), lattice_pairs(nx, ny, nz))
    assert np.allclose(net.A, spacing**2, rtol=1e-12)
    assert net.polygons is not None
    assert np.all(np.diff(net.polygons.offsets) == 4)
    # the square's corners: at half a spacing from the facet centre in both tangents
    corners = net.polygons.vertices.reshape(-1, 4, 3) - net.c[:, None]
    assert np.allclose(np.abs(corners[np.abs(corners) > 1e-9 * spacing]), spacing / 2)
    assert np.allclose(net.s, 0.0, atol=1e-12 * spacing)
    e = net.edges
    assert e is not None
    assert len(e.A) == 2 * (nx * ny + ny * nz + nx * nz) and np.allclose(e.A, spacing**2)
    # face by face in the contract's order, by sphere within a face
    assert np.all(np.diff(e.edge) >= 0)
    assert np.bincount(e.edge).tolist() == [nx * nz, nx * nz, ny * nz, ny * nz, nx * ny, nx * ny]
    for k in range(6):
        assert np.all(np.diff(e.disc[e.edge == k]) > 0)


# -- random packings: identities ----------------------------------------------------------------


@pytest.fixture(scope="module", params=SEEDS)
def power(request):
    p = random_packing(request.param)
    return p, build_network(p, BETA, "power")


def test_every_closed_cell_sums_A_n_to_zero(power):
    p, net = power
    F, _, S = cell_sums(p, net)
    scale = float(size(p).max())
    has = S > 0
    assert has.sum() > 0.9 * p.n
    assert np.abs(F[has]).max() <= 1e-12 * scale**2


def test_the_cells_tile_the_prism(power):
    p, net = power
    _, V, S = cell_sums(p, net)
    assert V.sum() == pytest.approx(p.width * p.height * p.depth, rel=1e-12)
    assert np.all(V[S > 0] > 0)


def test_the_normal_is_along_the_centre_line_and_the_facet_on_the_radical_plane(power):
    p, net = power
    scale = float(size(p).max())
    dvec = p.x[net.j] - p.x[net.i]
    d = np.linalg.norm(dvec, axis=1)
    assert np.all(net.i < net.j)
    assert np.allclose(np.linalg.norm(net.n, axis=1), 1.0, rtol=1e-14)
    assert np.abs(np.cross(net.n, dvec)).max() <= 1e-13 * scale
    assert np.allclose(np.einsum("ij,ij->i", net.n, dvec), d, rtol=1e-13)
    R = BETA * p.r
    a = (d * d + R[net.i] ** 2 - R[net.j] ** 2) / (2 * d)
    assert np.allclose(net.a_i, a, rtol=1e-12, atol=1e-13 * scale)
    assert np.allclose(net.a_i + net.a_j, d, rtol=1e-14)
    poly = net.polygons
    assert poly is not None
    owner = np.repeat(np.arange(net.m), np.diff(poly.offsets))
    off = np.einsum("ij,ij->i", poly.vertices - p.x[net.i[owner]], net.n[owner])
    assert np.abs(off - net.a_i[owner]).max() <= 1e-12 * scale
    # the power of every corner is the same for i and j, and no sphere has a smaller one
    pw = np.sum((poly.vertices[:, None] - p.x[None]) ** 2, axis=2) - R[None] ** 2
    pi_ = pw[np.arange(len(owner)), net.i[owner]]
    pj = pw[np.arange(len(owner)), net.j[owner]]
    assert np.abs(pi_ - pj).max() <= 1e-11 * scale**2
    assert np.all(pw.min(axis=1) >= pi_ - 1e-11 * scale**2)


def test_polygons_are_counter_clockwise_with_area_A_and_centroid_c(power):
    p, net = power
    poly = net.polygons
    assert poly is not None and len(poly.offsets) == net.m + 1
    t1, t2 = net.frame
    for k in range(net.m):
        v = poly.vertices[poly.offsets[k] : poly.offsets[k + 1]]
        assert len(v) >= 3
        area, cen = polygon_area_centroid(v, net.n[k])
        assert area == pytest.approx(net.A[k], rel=1e-10)
        assert np.allclose(cen, net.c[k], atol=1e-12 * p.width)
        # convex and counter-clockwise: every corner turns left about n
        e = np.roll(v, -1, axis=0) - v
        turn = np.einsum("ij,j->i", np.cross(e, np.roll(e, -1, axis=0)), net.n[k])
        assert np.all(turn > -1e-12 * p.width**2)
    c = p.x[net.i] + net.a_i[:, None] * net.n + net.s[:, :1] * t1 + net.s[:, 1:] * t2
    assert np.allclose(c, net.c, atol=1e-12 * p.width)


def test_boundary_facets_lie_on_their_faces_inside_the_prism(power):
    p, net = power
    e = net.edges
    assert e is not None and e.polygons is not None
    L = size(p)
    ax = np.array([a for a, _ in FACES])
    side = np.array([s for _, s in FACES])
    owner = np.repeat(np.arange(len(e.A)), np.diff(e.polygons.offsets))
    plane = np.where(side[e.edge[owner]] == 1, L[ax[e.edge[owner]]], 0.0)
    vv = e.polygons.vertices
    assert np.abs(vv[np.arange(len(vv)), ax[e.edge[owner]]] - plane).max() <= 1e-12 * L.max()
    assert np.all(vv >= -1e-12 * L.max()) and np.all(vv <= L + 1e-12 * L.max())
    assert net.polygons is not None
    inner = net.polygons.vertices
    assert np.all(inner >= -1e-12 * L.max()) and np.all(inner <= L + 1e-12 * L.max())
    ne = face_normals(e.edge)
    for k in range(len(e.A)):
        v = vv[e.polygons.offsets[k] : e.polygons.offsets[k + 1]]
        area, cen = polygon_area_centroid(v, ne[k])
        assert area == pytest.approx(e.A[k], rel=1e-10)
        assert np.allclose(cen, e.c[k], atol=1e-12 * L.max())
    # the faces' areas add up to the prism's surface
    W, H, D = L
    per_face = np.bincount(e.edge, weights=e.A, minlength=6)
    assert np.allclose(per_face, [W * D, W * D, H * D, H * D, W * H, W * H], rtol=1e-12)


def independent_cell(p: Packing, k: int, beta: float) -> tuple[float, float]:
    """(volume, surface area) of the power cell of sphere k clipped to the prism, from all the
    half-spaces (every other sphere's radical plane and the six faces) by qhull's half-space
    intersection, with an interior point from a linear program (the Chebyshev centre)."""
    R = beta * p.r
    o = np.arange(p.n) != k
    # |y - x_k|^2 - R_k^2 <= |y - x_j|^2 - R_j^2  <=>  2 (x_j - x_k).y <= |x_j|^2 - R_j^2 - ...
    A = 2 * (p.x[o] - p.x[k])
    b = (np.sum(p.x[o] ** 2, 1) - R[o] ** 2) - (np.sum(p.x[k] ** 2) - R[k] ** 2)
    L = size(p)
    A = np.vstack([A, np.eye(3), -np.eye(3)])
    b = np.concatenate([b, L, np.zeros(3)])
    norm = np.linalg.norm(A, axis=1)
    lp = linprog(
        np.r_[0, 0, 0, -1.0],
        A_ub=np.column_stack([A, norm]),
        b_ub=b,
        bounds=[(None, None)] * 3 + [(0, None)],
    )
    assert lp.status == 0
    hs = HalfspaceIntersection(np.column_stack([A, -b]), lp.x[:3])
    hull = ConvexHull(hs.intersections)
    return float(hull.volume), float(hull.area)


@pytest.mark.parametrize("seed", SEEDS)
def test_power_cells_equal_an_independent_construction(seed):
    p = random_packing(seed)
    net = build_network(p, BETA, "power")
    _, V, S = cell_sums(p, net)
    rng = np.random.default_rng(seed)
    # a cell at a corner, one on a face, and a few at random
    L = size(p)
    corner = int(np.argmin(np.sum(p.x**2, 1)))
    face = int(np.argmin(np.abs(p.x[:, 1] - L[1]) + np.abs(p.x[:, 0] - L[0] / 2)))
    for k in [corner, face, *rng.choice(p.n, 6, replace=False).tolist()]:
        vol, area = independent_cell(p, k, BETA)
        assert V[k] == pytest.approx(vol, rel=1e-9)
        assert S[k] == pytest.approx(area, rel=1e-9)


def test_sparse_points_need_the_wider_mirroring(monkeypatch):
    """Few points with small weights: the first mirrors do not close the cells (they reach a few
    influence radii only); the construction mirrors farther and still tiles the prism."""
    rng = np.random.default_rng(3)
    x = rng.uniform(1.0, 9.0, (12, 3))
    p = Packing(x=x, r=np.full(12, 0.05), width=10.0, height=10.0, depth=10.0)
    tries: list[bool] = []
    attempt = facets3d._attempt

    def counted(*args):
        out = attempt(*args)
        tries.append(out is not None)
        return out

    monkeypatch.setattr(facets3d, "_attempt", counted)
    net = build_network(p, BETA, "power")
    assert len(tries) > 1 and tries[-1] and not any(tries[:-1])
    F, V, _ = cell_sums(p, net)
    assert V.sum() == pytest.approx(1000.0, rel=1e-12)
    assert np.abs(F).max() <= 1e-12 * 100
    for k in range(3):
        assert V[k] == pytest.approx(independent_cell(p, k, BETA)[0], rel=1e-9)


# -- chords and power together ------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_chords_are_every_crossing_pair_on_the_power_facets_plane(seed):
    p = random_packing(seed, "paper1987")
    ch = build_network(p, BETA, "chords")
    R = BETA * p.r
    d = np.linalg.norm(p.x[:, None] - p.x[None], axis=2)
    cross = (d < R[:, None] + R[None]) & (d > np.abs(R[:, None] - R[None]))
    ii, jj = np.nonzero(np.triu(cross, 1))
    assert np.array_equal(ch.i, ii) and np.array_equal(ch.j, jj)
    dd = d[ii, jj]
    a = (dd**2 + R[ii] ** 2 - R[jj] ** 2) / (2 * dd)
    assert np.allclose(ch.A, np.pi * (R[ii] ** 2 - a**2), rtol=1e-12)
    # the circle is on the sphere of i and of j: radius^2 + a^2 = R^2 on both sides
    rad2 = ch.A / np.pi
    assert np.allclose(rad2 + ch.a_i**2, R[ii] ** 2) and np.allclose(rad2 + ch.a_j**2, R[jj] ** 2)
    assert np.allclose(ch.c, p.x[ii] + ch.a_i[:, None] * ch.n)
    assert ch.s.shape == (ch.m, 2) and not ch.s.any()
    pw = build_network(p, BETA, "power")
    key_c = ch.i * p.n + ch.j
    key_p = pw.i * p.n + pw.j
    both, kc, kp = np.intersect1d(key_c, key_p, return_indices=True)
    assert len(both) > 0.8 * ch.m
    assert np.allclose(ch.n[kc], pw.n[kp], rtol=0, atol=1e-14)
    assert np.allclose(ch.a_i[kc], pw.a_i[kp], rtol=1e-12)


def test_frame_is_orthonormal_right_handed_by_the_smallest_component():
    p = pack_spheres(4.0, 4.0, 4.0, Gradation("fuller"), 0)
    net = build_network(p, BETA, "chords")
    t1, t2 = net.frame
    n = net.n
    for u, v in ((n, t1), (n, t2), (t1, t2)):
        assert np.abs(np.einsum("ij,ij->i", u, v)).max() < 1e-14
    for u in (t1, t2):
        assert np.allclose(np.linalg.norm(u, axis=1), 1.0, rtol=1e-14)
    assert np.allclose(np.cross(n, t1), t2) and np.allclose(np.cross(t1, t2), n)
    k = np.argmin(np.abs(n), axis=1)
    assert np.abs(t1[np.arange(len(k)), k]).max() < 1e-15  # t1 = n x e_k is normal to e_k
    # ties: the lowest k (n = e_y: e_k = e_x, t1 = e_y x e_x = -e_z, t2 = e_y x -e_z = -e_x)
    lat = build_network(lattice_packing3d(2, 2, 1, 1.0, 0.45), BETA, "chords")
    t1, t2 = lat.frame
    ey = np.flatnonzero(np.isclose(lat.n[:, 1], 1.0))
    assert np.allclose(t1[ey], [0, 0, -1]) and np.allclose(t2[ey], [-1, 0, 0])


def test_frame_of_a_2d_network_is_an_error():
    x = np.array([[0.5, 0.5], [1.5, 0.5]])
    net = build_network(Packing(x=x, r=np.full(2, 0.45), width=2.0, height=1.0), BETA)
    with pytest.raises(ValueError, match="3D"):
        _ = net.frame


def test_overlapping_spheres_and_too_few_spheres_are_one_clear_error():
    x = np.array([[1.0, 1.0, 1.0], [1.5, 1.0, 1.0]])
    p = Packing(x=x, r=np.full(2, 0.3), width=3.0, height=2.0, depth=2.0)
    with pytest.raises(RigidintError, match="overlap"):
        build_network(p, BETA, "chords")
    with pytest.raises(RigidintError, match="interfaces.geometry"):
        build_network(p, BETA, "power")
    with pytest.raises(RigidintError, match="interfaces.beta"):
        build_network(p, 1.0, "chords")


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(6, 40),
    spread=st.floats(0.0, 3.0),
    grid=st.booleans(),
)
def test_power_diagram_of_random_weighted_points_tiles_the_prism(seed, n, spread, grid):
    """Any points and weights (also weights far apart, where some cells are empty; or points of
    a grid with equal weights, four and more of equal power at many corners): the facets close
    every cell and the cells tile the prism; an empty cell has no facet at all."""
    rng = np.random.default_rng(seed)
    L = np.array([3.0, 2.0, 1.5])
    if grid:  # a random subset of the 6 x 4 x 3 grid of spacing 0.5
        g = np.stack(np.meshgrid(*(np.arange(k) for k in (6, 4, 3)), indexing="ij"), -1)
        x = (rng.permutation(g.reshape(-1, 3))[:n] + 0.5) * 0.5
        w = np.full(n, 0.2**2)
    else:
        x = rng.uniform(0.05, 0.95, (n, 3)) * L
        w = (0.2 * np.exp(spread * rng.standard_normal(n))) ** 2
    f = facets3d.power_facets3d(x, w, L)
    N = n
    F = np.zeros((N, 3))
    V = np.zeros(N)
    ne = face_normals(f["edge"])
    d = np.linalg.norm(x[f["j"]] - x[f["i"]], axis=1)
    np.add.at(F, f["i"], f["A"][:, None] * f["n"])
    np.add.at(F, f["j"], -f["A"][:, None] * f["n"])
    np.add.at(F, f["edge_disc"], f["edge_A"][:, None] * ne)
    np.add.at(V, f["i"], f["A"] * f["a"] / 3)
    np.add.at(V, f["j"], f["A"] * (d - f["a"]) / 3)
    dist = np.einsum("ij,ij->i", f["edge_c"] - x[f["edge_disc"]], ne)
    np.add.at(V, f["edge_disc"], f["edge_A"] * dist / 3)
    assert V.sum() == pytest.approx(L.prod(), rel=1e-9)
    assert np.abs(F).max() <= 1e-10
    # every point whose power is the smallest somewhere in the prism has a cell: sample points
    s = rng.uniform(0, 1, (4000, 3)) * L
    owner = np.argmin(np.sum((s[:, None] - x[None]) ** 2, axis=2) - w[None], axis=1)
    has = np.zeros(N, bool)
    has[np.concatenate([f["i"], f["j"], f["edge_disc"]])] = True
    assert has[owner].all()
    assert np.all(V[has] > 0) and np.all(V[~has] == 0)
