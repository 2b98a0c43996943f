"""The 3D packing: spheres in a prism, no overlaps, every gap at least gap[0] times the smaller
radius, dense, deterministic, every kept sphere held, volume fractions per size class."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rigidint.errors import RigidintError
from rigidint.model.gradation import Gradation
from rigidint.model.packing import Packing
from rigidint.model.packing3d import (
    MIN_HOLDS,
    holds,
    keep_held,
    lattice_packing3d,
    pack_spheres,
    sphere_radii,
)

FULLER = Gradation("fuller")
GAP = (0.02, 0.1)


def gaps(p: Packing) -> tuple[np.ndarray, np.ndarray]:
    """(sphere-sphere gaps over the smaller radius, sphere-wall gaps over the radius), every pair
    that could touch."""
    pairs = cKDTree(p.x).query_pairs(2 * p.r.max() * 1.5, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(p.x[a] - p.x[b], axis=1)
    g = (d - p.r[a] - p.r[b]) / np.minimum(p.r[a], p.r[b])
    L = np.array([p.width, p.height, p.depth])
    wall = np.minimum(p.x - p.r[:, None], L - p.x - p.r[:, None]) / p.r[:, None]
    return g, wall.ravel()


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("kind", ["fuller", "paper1987"])
def test_spheres_do_not_overlap_and_keep_their_gaps(seed, kind):
    p = pack_spheres(6.0, 7.0, 5.0, Gradation(kind), seed, gap=GAP)
    assert p.dim == 3 and p.x.shape == (p.n, 3) and p.depth == 5.0
    g, wall = gaps(p)
    assert g.min() >= GAP[0] * (1 - 1e-9)
    assert wall.min() >= GAP[0] * (1 - 1e-9)


def test_every_sphere_touches_three_others_or_walls_within_the_gap():
    """Each sphere after the first is placed within gap[1] of three placed spheres or walls."""
    p = pack_spheres(6.0, 6.0, 6.0, FULLER, 3, gap=GAP)
    g_hi = GAP[1] * (1 + 1e-9)
    L = np.array([p.width, p.height, p.depth])
    for k in range(1, p.n):
        d = np.linalg.norm(p.x[:k] - p.x[k], axis=1)
        near = (d - p.r[:k] - p.r[k]) <= g_hi * np.minimum(p.r[:k], p.r[k])
        wall = np.concatenate([p.x[k] - p.r[k], L - p.x[k] - p.r[k]]) <= g_hi * p.r[k]
        assert near.sum() + wall.sum() >= 3, k


def test_the_same_seed_gives_the_same_packing():
    a = pack_spheres(5.0, 5.0, 5.0, FULLER, 7)
    b = pack_spheres(5.0, 5.0, 5.0, FULLER, 7)
    c = pack_spheres(5.0, 5.0, 5.0, FULLER, 8)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.r, b.r)
    assert a.n != c.n or not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_prism_is_filled_densely_and_evenly(seed):
    p = pack_spheres(12.0, 8.0, 8.0, FULLER, seed)
    fr = p.area_fractions()
    assert fr["all"] > 0.54
    # the front leaves no side of the prism sparser than the rest: each third along x
    v = 4 / 3 * np.pi * p.r**3
    third = p.width / 3
    bins = np.minimum((p.x[:, 0] // third).astype(int), 2)
    share = np.bincount(bins, weights=v, minlength=3) / (third * p.height * p.depth)
    assert share.min() > 0.5 and share.max() - share.min() < 0.06


def test_volume_fractions_per_class_add_up_to_the_whole():
    p = pack_spheres(7.0, 7.0, 7.0, FULLER, 0)
    fr = p.area_fractions()
    total = float(np.sum(4 / 3 * np.pi * p.r**3) / (7.0**3))
    assert fr["all"] == pytest.approx(total, rel=1e-12)
    assert sum(v for k, v in fr.items() if k != "all") == pytest.approx(total, rel=1e-12)
    assert len(fr) == len(FULLER.class_edges())  # K classes and "all"


def test_fuller_grading_by_volume():
    """The placed spheres follow the volume grading P(d) = (d^q - d_min^q)/(d_max^q - d_min^q):
    each class's share of the spheres' volume, against P at the class edges."""
    g = Gradation("fuller", d_min=0.4, d_max=1.6, q=0.5)
    p = pack_spheres(12.0, 8.0, 8.0, g, 4)
    e = g.class_edges()
    P = (e**g.q - g.d_min**g.q) / (g.d_max**g.q - g.d_min**g.q)
    fr = p.area_fractions()
    share = np.array([v for k, v in fr.items() if k != "all"]) / fr["all"]
    assert np.abs(share - np.diff(P)).max() < 0.03


def test_radii_drawn_by_volume_follow_the_grading():
    """The drawn radii (before packing): volume share below the median diameter of the grading."""
    g = Gradation("fuller", d_min=0.4, d_max=1.6, q=0.5)
    r = sphere_radii(g, np.random.default_rng(0), 20000.0)
    d = 2 * r
    v = d**3
    dm = ((g.d_min**g.q + g.d_max**g.q) / 2) ** (1 / g.q)  # P(dm) = 1/2
    assert v[d < dm].sum() / v.sum() == pytest.approx(0.5, abs=0.01)
    assert np.pi / 6 * v.sum() == pytest.approx(0.95 * 20000.0, rel=0.01)


def test_paper_mix_keeps_the_papers_proportions_by_number():
    p = pack_spheres(10.0, 10.0, 10.0, Gradation("paper1987"), 0)
    d = 2 * p.r
    n = np.array([np.sum(d < 0.8), np.sum((d >= 0.8) & (d < 1.2)), np.sum(d >= 1.2)])
    # small spheres fill holes: the small class is a few points over its share by number
    assert np.abs(n / n.sum() - np.array([84, 148, 32]) / 264).max() < 0.05


def test_a_fixed_fraction_is_placed_whole():
    g = Gradation("fuller", aggregate_fraction=0.5)
    p = pack_spheres(7.0, 7.0, 7.0, g, 1)
    assert p.area_fractions()["all"] == pytest.approx(0.5, abs=0.5 * 0.006)


def test_a_fraction_above_the_dense_one_is_one_clear_error():
    with pytest.raises(RigidintError, match="particles.aggregate_fraction"):
        pack_spheres(6.0, 6.0, 6.0, Gradation("fuller", aggregate_fraction=0.85), 0)


def test_a_fraction_far_below_the_dense_one_is_one_clear_error():
    with pytest.raises(RigidintError, match="below the dense"):
        pack_spheres(20.0, 5.0, 5.0, Gradation("fuller", aggregate_fraction=0.2), 0)


def brute_holds(p: Packing, beta: float) -> np.ndarray:
    R = beta * p.r
    d = np.linalg.norm(p.x[:, None] - p.x[None], axis=2)
    cross = (d < R[:, None] + R[None]) & (d > np.abs(R[:, None] - R[None]))
    np.fill_diagonal(cross, False)
    L = np.array([p.width, p.height, p.depth])
    walls = (p.x - R[:, None] < 0).sum(1) + (p.x + R[:, None] > L).sum(1)
    return cross.sum(1) + walls


@pytest.mark.parametrize("beta", [1.05, 1.2])
def test_holds_count_crossing_influence_spheres_and_faces(beta):
    p = pack_spheres(5.0, 5.0, 5.0, FULLER, 2)
    assert np.array_equal(holds(p, beta), brute_holds(p, beta))


@pytest.mark.parametrize("beta", [1.05, 1.2])
def test_every_kept_sphere_is_held(beta):
    full = pack_spheres(6.0, 6.0, 6.0, FULLER, 5)
    p = pack_spheres(6.0, 6.0, 6.0, FULLER, 5, beta=beta)
    h = brute_holds(p, beta)
    assert h.min() >= MIN_HOLDS
    # only what is not held goes, and the packing is otherwise the same
    assert p.n <= full.n and np.isin(p.r, full.r).all()
    assert (brute_holds(full, beta) < MIN_HOLDS).any() == (p.n < full.n)


def test_keep_held_is_the_repeated_removal():
    """A chain: removing its loose end unholds the next sphere, and so on."""
    x = np.array([[1.0, 1.0, 1.0], [2.0, 1.0, 1.0], [3.0, 1.0, 1.0], [4.0, 1.0, 1.0]])
    p = Packing(x=x, r=np.full(4, 0.45), width=5.0, height=2.0, depth=2.0)
    # beta 1.2: R = 0.54 crosses the neighbours at 1 and the faces y=0, z=0 (at 1 > 0.54: none)
    assert holds(p, 1.2).tolist() == [1, 2, 2, 1]
    assert keep_held(p, 1.2).n == 0
    assert keep_held(p, 1.2, min_holds=1).n == 4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"depth": 0.0}, "specimen.depth"),
        ({"width": -1.0}, "specimen.width"),
        ({"height": float("nan")}, "specimen.height"),
        ({"depth": 1.0}, "does not fit"),
        ({"gap": (0.2, 0.1)}, "particles.gap"),
        ({"beta": 0.9}, "interfaces.beta"),
    ],
)
def test_bad_input_is_one_error_naming_the_parameter(kwargs, match):
    args = {"width": 5.0, "height": 5.0, "depth": 5.0, "gradation": FULLER, "seed": 0}
    args.update(kwargs)
    with pytest.raises(RigidintError, match=match):
        pack_spheres(**args)


def test_numpy_numbers_are_numbers():
    a = pack_spheres(np.int64(4), np.float64(4.0), 4, FULLER, 0)
    b = pack_spheres(4.0, 4.0, 4.0, FULLER, 0)
    assert np.array_equal(a.x, b.x) and isinstance(a.width, float)


def test_lattice_packing3d():
    p = lattice_packing3d(3, 4, 5, 2.0, 0.9)
    assert p.n == 60 and p.dim == 3
    assert (p.width, p.height, p.depth) == (6.0, 8.0, 10.0)
    assert np.array_equal(np.unique(p.x[:, 1]), np.array([1.0, 3.0, 5.0, 7.0]))
    assert p.area_fractions()["all"] == pytest.approx(60 * 4 / 3 * np.pi * 0.9**3 / 480.0)


def test_a_2d_packing_stays_2d():
    p = Packing(x=np.zeros((1, 2)), r=np.ones(1), width=4.0, height=2.0)
    assert p.dim == 2 and p.depth == 0.0
    assert p.area_fractions()["all"] == pytest.approx(np.pi / 8)
