"""The energy budget of a tension specimen (studies/energy.py, docs/mechanics.md 5a): its parts
add up exactly, and the crack path is a separating set of broken interfaces."""

from __future__ import annotations

import numpy as np
import pytest

import rigidint
from rigidint.studies import energy, fpz


@pytest.mark.parametrize("softening", ["linear", "brittle"])
def test_budget_parts_add_up_and_the_path_separates(softening):
    sim = rigidint.Simulation(
        rigidint.load_scene("tension_softening", {"interfaces.softening": softening})
    )
    ev = sim.run()
    eng, spec = sim.engine, sim.specimen
    assert sim.stop_reason == "separated"
    b = energy.budget(eng)
    assert b.released == ev[-1].energy_released
    assert b.teeth == pytest.approx(ev[-1].W_f, rel=1e-9)
    assert b.on_path + b.off_path == pytest.approx(b.teeth, rel=1e-12)
    assert 0 < b.on_path < b.teeth and b.redistribution > 0  # a jump releases more than W_f
    e = energy.tooth_energy(eng)
    path = energy.crack_path(spec, e, energy.broken(eng))
    # the path alone separates the specimen, up to a few hinges (intact, carrying nothing)
    intact_on_path = int((path & ~energy.broken(eng)).sum())
    assert fpz.cracks_to_separate(spec, path, np.zeros(spec.m, bool)) == 0
    assert intact_on_path <= energy.MAX_INTACT
    # minimal: giving back any one broken path interface with energy reconnects top and bottom
    k = int(np.flatnonzero(path & (e > 0))[0])
    less = path.copy()
    less[k] = False
    assert fpz.cracks_to_separate(spec, less, np.zeros(spec.m, bool)) > 0
    assert b.tiling == energy.tiling_ratio(spec) and 0.7 < b.tiling < 1.0  # arcs: below 1
    assert b.path_area == pytest.approx(
        float((spec.network.A[spec.network_id] * spec.thickness)[path].sum())
    )


@pytest.mark.parametrize("beta", [1.2, 1.27, 1.4])
def test_tiling_ratio_of_the_triangular_lattice_is_sqrt3_A_over_d(beta):
    """Equal discs on a triangular lattice (spacing d = 1.1 in, six equal chords A per disc): the
    chords' triangles cover sqrt(3) A / d of the area, 1 where R = beta r = d / sqrt(3) (beta =
    1.27: the chords are the sides of the hexagonal cells, a tiling). Within 3 %: the window's
    edge cuts cells (measured 1.3-1.7 %)."""
    spec = rigidint.Simulation(rigidint.load_scene("lattice", {"interfaces.beta": beta})).specimen
    A = spec.network.A
    assert np.ptp(A) < 1e-9 * A[0]  # equal to the csv coordinates' rounding
    want = np.sqrt(3) * A[0] / 1.1
    assert energy.tiling_ratio(spec) == pytest.approx(want, rel=0.03)
    if beta == 1.27:
        assert energy.tiling_ratio(spec) == pytest.approx(1.0, rel=0.03)


def test_boundary_and_regularized_shares_are_their_interfaces_teeth():
    """The budget's "boundary" part is the tooth energy of the interfaces within NEAR_GRIP of the
    largest disc's diameter from a grip, its "regularized" part that of the one-tooth (too
    brittle) interfaces; a small G_F makes some too brittle, the brittle law has none."""
    over = {"interfaces.G_F": 0.0005, "run.max_events": 400}
    sim = rigidint.Simulation(rigidint.load_scene("tension_softening", over))
    sim.run()
    eng, spec = sim.engine, sim.specimen
    b = energy.budget(eng)
    e = energy.tooth_energy(eng)
    d = 2 * float(spec.packing.r[: spec.n_discs].max())
    g = fpz.grip_distance(spec, spec.network.c[spec.network_id]) < energy.NEAR_GRIP * d
    assert b.near_grip == float(e[g].sum()) and b.near_grip < b.teeth
    one = (eng.law.n_teeth == 1) & np.isfinite(spec.strength)
    assert one.any() and eng.law.brittle == int(one.sum())
    assert b.regularized == float(e[one].sum()) and 0 < b.regularized < b.teeth
    shares = b.shares(0.0005)
    assert shares["regularized"] == pytest.approx(b.regularized / (0.0005 * b.ligament))
    brittle = rigidint.Simulation(
        rigidint.load_scene("tension_softening", {"interfaces.softening": "brittle"})
    )
    brittle.run()
    assert energy.budget(brittle.engine).regularized == 0.0
