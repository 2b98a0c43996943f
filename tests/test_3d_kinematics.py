"""3D kinematics and forces (docs/model3d.md): B's rows, the frame, rigid modes, the compiled
force pass, and the simple cubic lattice's exact modulus."""

from __future__ import annotations

import numpy as np
import pytest
from lattice3d import chord_network3d, cubic_network, cubic_packing, jittered_packing

from rigidint.model.network import build_network, facet_frame
from rigidint.model.packing import Packing
from rigidint.model.specimen import Material, Notch, build_specimen
from rigidint.solve.assembly import Kinematics
from rigidint.solve.engine import Engine
from rigidint.solve.forces import ForcePass


def jittered_specimen(seed: int, notch: float = 0.0, **kw):
    p = jittered_packing(4, 5, 3, seed=seed)
    return build_specimen(p, chord_network3d(p, 2.0), Material(), Notch(notch), **kw)


@pytest.mark.parametrize("seed", range(5))
def test_frame_is_orthonormal_and_right_handed(seed):
    rng = np.random.default_rng(seed)
    n = rng.standard_normal((200, 3))
    n[:20] = np.eye(3)[rng.integers(0, 3, 20)]  # the axes (ties in |n_k|)
    n /= np.linalg.norm(n, axis=1)[:, None]
    t1, t2 = facet_frame(n)
    F = np.stack([n, t1, t2], axis=1)
    assert np.allclose(F @ F.transpose(0, 2, 1), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(F), 1.0, atol=1e-14)
    # t1 is perpendicular to the axis of the smallest |n_k|
    k = np.argmin(np.abs(n), axis=1)
    assert np.allclose(t1[np.arange(len(n)), k], 0.0, atol=1e-15)


@pytest.mark.parametrize("seed", range(4))
def test_six_rigid_modes_carry_no_force(seed):
    spec = jittered_specimen(seed)
    kin = Kinematics.of(spec)
    assert (kin.dof, kin.rows) == (6, 3)
    x = spec.packing.x
    k = kin.initial_rows(spec)
    scale = np.abs(kin.B).max() * np.max(np.abs(x)) * np.max(k)
    for mode in range(6):
        u = np.zeros((spec.packing.n, 6))
        if mode < 3:
            u[:, mode] = 1.0
        else:  # a rotation about a random point: u = theta x (x - x0)
            theta = np.eye(3)[mode - 3]
            x0 = np.random.default_rng(seed).uniform(0, 3, 3)
            u[:, :3] = np.cross(theta, x - x0)
            u[:, 3:] = theta
        q = k * (kin.B @ u.ravel())
        assert np.max(np.abs(q)) <= 1e-13 * scale, mode
    # and a deformation does carry force
    u = np.random.default_rng(seed).standard_normal(6 * spec.packing.n)
    assert np.max(np.abs(k * (kin.B @ u))) > 1e-3 * scale


def test_planar_rows_are_the_2d_rows():
    """A 2D network embedded in z = 0: on (u_x, u_y, w_z) the 3D normal row is the 2D one, the
    shear row along the 2D tangent is the 2D sliding row, and the shear along z sees none of
    the in-plane motion."""
    from helpers import triangular_lattice

    from rigidint.solve.assembly import kinematic_matrix
    from rigidint.solve.assembly3d import kinematic_matrix3d

    p2 = triangular_lattice(5, 5)
    spec2 = build_specimen(p2, build_network(p2, 1.3), Material(), Notch(0.0))
    net = spec2.network
    nid = spec2.network_id
    z = np.zeros((spec2.packing.n, 1))
    x3 = np.hstack([spec2.packing.x, z])
    c3 = np.hstack([net.c[nid], np.zeros((len(nid), 1))])
    n3 = np.hstack([net.n[nid], np.zeros((len(nid), 1))])
    B3 = kinematic_matrix3d(x3, spec2.i, spec2.j, c3, n3, spec2.packing.n).toarray()
    B2 = kinematic_matrix(spec2).toarray()
    planar = np.ravel(6 * np.arange(spec2.packing.n)[:, None] + np.array([0, 1, 5]))
    assert np.allclose(B3[0::3][:, planar], B2[0::2], atol=1e-15)
    # the 2D sliding row is the shear row of the 2D tangent t: (t . t1) row_t1 + (t . t2) row_t2
    t2d = np.hstack([net.t[nid], np.zeros((len(nid), 1))])
    t1, t2 = facet_frame(n3)
    a, b = np.sum(t2d * t1, axis=1), np.sum(t2d * t2, axis=1)
    shear = a[:, None] * B3[1::3] + b[:, None] * B3[2::3]
    assert np.allclose(shear[:, planar], B2[1::2], atol=1e-15)
    # the shear across the plane (along z) sees no in-plane motion
    across = b[:, None] * B3[1::3] - a[:, None] * B3[2::3]
    assert np.allclose(across[:, planar], 0.0, atol=1e-15)


@pytest.mark.parametrize("seed", range(3))
def test_compiled_force_pass_equals_sparse(seed):
    spec = jittered_specimen(seed, notch=1.0)
    kin = Kinematics.of(spec)
    sparse = ForcePass.of(spec, kin.B, kin.Bt, kin.u0, compiled=False)
    fast = ForcePass.of(spec, kin.B, kin.Bt, kin.u0, compiled=True)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(kin.B.shape[1])
    k = kin.initial_rows(spec) * rng.uniform(0, 1, kin.B.shape[0])
    k[1::3] = k[2::3]  # a facet's shear rows share one stiffness
    free = spec.free_mask(spec.kept, np.zeros(spec.packing.n, bool))
    (_, qn, qt, P), res = sparse(u, k, free)
    (_, qn2, qt2, P2), res2 = fast(u, k, free)
    q = k * (kin.B @ u)
    assert np.allclose(qt, np.hypot(q[1::3], q[2::3]), rtol=1e-13)
    assert np.allclose(qn2, qn, rtol=1e-12, atol=1e-12 * np.abs(qn).max())
    assert np.allclose(qt2, qt, rtol=1e-12, atol=1e-12 * np.abs(qt).max())
    assert P2 == pytest.approx(P, rel=1e-12)
    assert res2 == pytest.approx(res, rel=1e-9)
    inv = np.divide(1.0, k, out=np.zeros_like(k), where=k > 0)
    assert fast.energy(qn, qt, inv) == pytest.approx(sparse.energy(qn, qt, inv), rel=1e-12)
    es = np.arange(0, spec.m, 3)
    assert np.allclose(fast.openings(u, es, 6), (kin.B @ u)[3 * es], atol=1e-14)


LATTICE = (3, 5, 4)


@pytest.mark.parametrize("G_over_E", [1.0, 0.4, 0.05])
def test_cubic_lattice_modulus_is_exact(G_over_E):
    """Square facets of area s^2, "length" stiffness, sides free: uniaxial stress is carried
    with E_eff = E for any G, Poisson's ratio 0 (docs/model3d.md)."""
    nx, ny, nz = LATTICE
    s, E = 1.5, 3.0e6
    p = cubic_packing(nx, ny, nz, spacing=s, radius=0.45 * s)
    net = cubic_network(p, spacing=s)
    mat = Material(E=E, G=G_over_E * E)
    inter = build_specimen(p, net, mat, Notch(0), stiffness="length", boundary="interfaces")
    eng = Engine(inter)
    assert eng.P0 == pytest.approx(E * (nx * s) * (nz * s) / (ny * s), rel=1e-12)
    # the forces (unique; the lattice's checkerboard rotations are mechanisms, pinned): every
    # vertical facet carries E s^2 eps, every other row nothing
    _, Qn, Qt, _ = eng.unit_solution()
    vertical = np.abs(inter.network.n[inter.network_id, 1]) == 1.0
    eps = 1.0 / (ny * s)
    assert np.allclose(Qn[vertical], E * s * s * eps, rtol=1e-12)
    assert np.max(np.abs(Qn[~vertical])) <= 1e-12 * E * s * s * eps
    assert np.max(np.abs(Qt)) <= 1e-12 * E * s * s * eps
    part = build_specimen(p, net, mat, Notch(0), stiffness="length")
    assert Engine(part).P0 == pytest.approx(E * nx * nz * s / (ny - 1), rel=1e-12)
    gap = build_specimen(p, net, mat, Notch(0))
    h = s - 2 * 0.45 * s
    assert Engine(gap).P0 == pytest.approx(E * nx * nz * s * s / ((ny - 1) * h), rel=1e-12)


def test_3d_packing_dimension():
    p = cubic_packing(2, 3, 4)
    assert p.dim == 3 and p.depth == 4.0
    flat = Packing(x=np.zeros((3, 2)), r=np.ones(3), width=1.0, height=1.0)
    assert flat.dim == 2 and flat.depth == 0.0
