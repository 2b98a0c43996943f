"""Particle cells: exact convex polygons of the influence disk cut by the chords."""

import numpy as np
from helpers import lattice_specimen

from rigidint.model.cells import particle_cells
from rigidint.model.pipeline import build
from rigidint.scene import default_scene


def area(q):
    x, y = q[:, 0], q[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def test_cells_are_convex_inside_their_disk_and_chords():
    spec = build(default_scene().with_values(**{"notch.depth": 4.0, "particles.seed": 3}))
    net, p = spec.network, spec.packing
    R = net.beta * p.r
    cells = particle_cells(spec)
    assert len(cells) == p.n
    for k, q in enumerate(cells):
        d = q - p.x[k]
        assert area(q) > 0  # counter-clockwise
        assert np.all(np.linalg.norm(d, axis=1) <= R[k] * (1 + 1e-12))
        # convex: every turn is a left turn
        e = np.roll(q, -1, axis=0) - q
        assert np.all(
            e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
            >= -1e-12 * R[k] ** 2
        )
    # no two cells overlap: each lies on its own side of every chord it shares
    for e in range(net.m):
        i, j = net.i[e], net.j[e]
        assert np.all((cells[i] - net.c[e]) @ net.n[e] <= 1e-9)
        assert np.all((cells[j] - net.c[e]) @ net.n[e] >= -1e-9)


def test_lattice_interior_cells_are_congruent():
    spec = lattice_specimen(8, 9)
    cells = particle_cells(spec)
    deg = np.bincount(np.concatenate([spec.i, spec.j]), minlength=spec.packing.n)
    a = np.array([area(cells[k]) for k in np.flatnonzero(deg == 6)])
    assert len(a) > 10 and np.ptp(a) < 1e-12 * a.mean()
    # the hexagon of inradius h = 1/2 (spacing 1) cut by the influence circle R = 1.2 * 0.45:
    # the disk less six circular segments beyond the chords; the arcs are polygons, so a bit less
    R, h = 1.2 * 0.45, 0.5
    exact = np.pi * R**2 - 6 * (R**2 * np.arccos(h / R) - h * np.sqrt(R**2 - h**2))
    assert exact * (1 - 1e-3) < a.mean() < exact


def test_subset_of_particles():
    spec = lattice_specimen(4, 4)
    some = particle_cells(spec, np.array([3, 5]))
    allc = particle_cells(spec)
    assert np.allclose(some[0], allc[3]) and np.allclose(some[1], allc[5])
