"""Packing and network properties over many seeds."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from rigidint.errors import RigidintError
from rigidint.model.gradation import Gradation
from rigidint.model.network import build_network
from rigidint.model.packing import pack
from rigidint.model.specimen import Material, Notch, build_specimen


def check_packing(p, gap_lo):
    x, r = p.x, p.r
    # inside the specimen, with at least the minimum wall gap
    assert np.all(x[:, 0] - r >= gap_lo * r * (1 - 1e-9))
    assert np.all(x[:, 1] - r >= gap_lo * r * (1 - 1e-9))
    assert np.all(x[:, 1] + r <= p.height - gap_lo * r * (1 - 1e-9))
    assert np.all(x[:, 0] + r <= p.width)
    pairs = cKDTree(x).query_pairs(2 * r.max() * 1.5, output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    gap = d - r[pairs[:, 0]] - r[pairs[:, 1]]
    rmin = np.minimum(r[pairs[:, 0]], r[pairs[:, 1]])
    assert np.all(gap > 0)
    assert np.all(gap >= gap_lo * rmin * (1 - 1e-9))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), beta=st.floats(1.1, 1.5))
def test_paper_packing_dense_and_connected(seed, beta):
    p = pack(Gradation(), None, 16.0, seed)
    assert p.n == 264
    check_packing(p, 0.02)
    assert p.area_fractions()["all"] > 0.7
    spec = build_specimen(p, build_network(p, beta), Material(), Notch(4.0))
    # dense by construction: (almost) every disc is in the load-carrying network
    assert spec.n_kept >= 0.97 * p.n


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), q=st.floats(0.3, 1.0))
def test_fuller_packing(seed, q):
    g = Gradation("fuller", 0.3, 1.0, q, None)  # fill the specimen
    p = pack(g, 12.0, 10.0, seed)
    check_packing(p, 0.02)
    assert p.area_fractions()["all"] > 0.7
    assert np.max(p.x[:, 0] + p.r) > p.width - 1.0  # filled to the right edge
    spec = build_specimen(p, build_network(p, 1.2), Material(), Notch(0.0))
    assert spec.n_kept >= 0.95 * p.n


def test_reproducible_from_seed():
    a = pack(Gradation(), None, 16.0, 5)
    b = pack(Gradation(), None, 16.0, 5)
    c = pack(Gradation(), None, 16.0, 6)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.r, b.r)
    assert not np.array_equal(a.x, c.x)


def test_impossible_requests_fail_fast_naming_the_parameter():
    with pytest.raises(RigidintError, match="aggregate_fraction"):
        pack(Gradation("fuller", 0.3, 1.0, 0.5, 0.85), 8.0, 8.0, 0)  # more than fits
    with pytest.raises(RigidintError, match="aggregate_fraction.*empty"):
        pack(Gradation("fuller", 0.3, 1.0, 0.5, 0.4), 12.0, 8.0, 0)  # far less than dense
    with pytest.raises(RigidintError, match="d_max"):
        Gradation("fuller", 1.0, 0.5)
    with pytest.raises(RigidintError, match="specimen.width: the discs do not fit.* about"):
        pack(Gradation(), 8.0, 8.0, 0)
    with pytest.raises(RigidintError, match="beta"):
        build_network(pack(Gradation(), None, 16.0, 0), 1.0)


def test_network_geometry_matches_model():
    p = pack(Gradation(), None, 16.0, 2)
    net = build_network(p, 1.2)
    R = 1.2 * p.r
    d = np.linalg.norm(p.x[net.j] - p.x[net.i], axis=1)
    assert np.all(net.i < net.j)
    assert np.all((d < R[net.i] + R[net.j]) & (d > np.abs(R[net.i] - R[net.j])))
    # the chord ends lie on both influence circles
    t = net.t
    for s in (-1, 1):
        end = net.c + s * (net.A / 2)[:, None] * t
        assert np.allclose(np.linalg.norm(end - p.x[net.i], axis=1), R[net.i], rtol=1e-12)
        assert np.allclose(np.linalg.norm(end - p.x[net.j], axis=1), R[net.j], rtol=1e-12)
    assert np.allclose(net.a_i + net.a_j, d)
    # lexicographic order
    key = net.i * p.n + net.j
    assert np.all(np.diff(key) > 0)


@pytest.mark.parametrize("seed", [0, 1])
def test_large_packing(seed):
    """Thousands of discs: the same properties, reproducible."""
    g = Gradation("fuller", 0.25, 1.0, 0.5, None)
    p = pack(g, 24.0, 24.0, seed)
    assert p.n > 2500
    check_packing(p, 0.02)
    assert p.area_fractions()["all"] > 0.78
    assert np.max(p.x[:, 0] + p.r) > p.width - 1.0
    again = pack(g, 24.0, 24.0, seed)
    assert np.array_equal(p.x, again.x)
    spec = build_specimen(p, build_network(p, 1.2), Material(), Notch(6.0))
    assert spec.n_kept >= 0.97 * p.n
